"""Boundary models.

dynamic          Dynamic boundary particles (Crespo et al. 2007): wall particles take part in the
                 SPH sums, carry a density from the continuity equation and a Tait pressure.
mdbc             Modified dynamic boundaries (English et al. 2021): the wall density extrapolated
                 from the fluid around a ghost node (gsph.pairs.make_mdbc_wall,
                 gsph.physics.correction).
lennard_jones    GPUSPH's repulsive walls (Monaghan 1994): a wall particle k pushes a fluid
                 particle a within r0 with a_a = D ((r0/r)^12 - (r0/r)^6) x_ak / r^2; walls take
                 no part in the SPH sums (free slip unless the viscous coupling is on).
monaghan_kajtar  Monaghan & Kajtar (2009): a_a = K/beta x_ak / r^2 w(r/d) 2 m_k / (m_a + m_k),
                 w the (unnormalised, w(0) = 1) Wendland C2 shape with support 2d, beta = 1
                 (walls at the fluid spacing); walls take no part in the SPH sums.
Both repulsive forces return the acceleration factor f with a_a = f x_ak (x_ak = x_a - x_k).
"""

import math

BOUNDARY_MODELS = ("dynamic", "mdbc", "lennard_jones", "monaghan_kajtar")
REPULSIVE = ("lennard_jones", "monaghan_kajtar")
SLIP = ("no_slip", "free_slip")


def make_lennard_jones(F, jit=lambda f: f):
    ZERO = F(0.0)

    def lennard_jones(r2, m_i, m_k, strength, r0):
        """strength = D (m^2/s^2), r0 the range (the particle spacing)."""
        r02 = r0 * r0
        if r2 >= r02:
            return ZERO
        x = r02 / r2
        x3 = x * x * x
        return strength * (x3 * x3 - x3) / r2

    return jit(lennard_jones)


def make_monaghan_kajtar(F, jit=lambda f: f):
    ZERO = F(0.0); ONE = F(1.0); HALF = F(0.5); TWO = F(2.0)

    def monaghan_kajtar(r2, m_i, m_k, strength, d):
        """strength = K / beta (m^2/s^2), d the range (support 2d)."""
        r = math.sqrt(r2)
        q = r / d
        if q >= TWO:
            return ZERO
        t = ONE - HALF * q
        t2 = t * t
        w = t2 * t2 * (TWO * q + ONE)
        return strength * w / r2 * TWO * m_k / (m_i + m_k)

    return jit(monaghan_kajtar)


def make_wall_force(name, F, jit=lambda f: f):
    if name == "lennard_jones":
        return make_lennard_jones(F, jit)
    if name == "monaghan_kajtar":
        return make_monaghan_kajtar(F, jit)
    raise ValueError(f"boundary {name!r} has no repulsive force; repulsive models: {', '.join(REPULSIVE)}")


def wall_force_defaults(name, g, height, dp):
    """(strength, range) of the repulsive force when the case says 'auto'.
    Lennard-Jones: D = 5 g H, r0 = dp (GPUSPH's defaults); Monaghan-Kajtar: K = 10 g H, d = dp
    (K = 2 g H let a hydrostatic column sink to within dp/20 of the wall face)."""
    if name == "lennard_jones":
        return 5.0 * g * height, dp
    if name == "monaghan_kajtar":
        return 10.0 * g * height, dp
    return 0.0, dp

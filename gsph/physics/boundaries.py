"""Boundary models.

dynamic          Dynamic boundary particles (Crespo et al. 2007): wall particles take part in the
                 SPH sums, carry a density from the continuity equation and a Tait pressure.
mdbc             Modified dynamic boundaries (English et al. 2021): the wall density extrapolated
                 from the fluid around a ghost node (gsph.pairs.make_mdbc_wall,
                 gsph.physics.correction).
lennard_jones    GPUSPH's repulsive walls (Monaghan 1994): a wall particle k pushes a fluid
                 particle a within r0 with a_a = D ((r0/r)^12 - (r0/r)^6) x_ak / r^2 (free slip
                 unless the viscous coupling is on).
monaghan_kajtar  Monaghan & Kajtar (2009): a_a = K/beta x_ak / r^2 w(r/d) 2 m_k / (m_a + m_k),
                 w the (unnormalised, w(0) = 1) Wendland C2 shape with support 2d, beta = 1
                 (walls at the fluid spacing).
Both repulsive forces return the acceleration factor f with a_a = f x_ak (x_ak = x_a - x_k).
Without the wall mirror (below) the repulsive walls take no part in the SPH sums; with it
(physics.wall_mirror, the default) they also fill the kernel of the fluid next to them.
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


def wall_force_defaults(name, g, height, dp, mirror=True):
    """(strength, range) of the repulsive force when the case says 'auto'.
    Lennard-Jones: D = 5 g H, r0 = dp (GPUSPH's defaults: no push at the resting spacing dp
    between the fluid and the first wall row). Monaghan-Kajtar: K = 10 g H; with the wall mirror
    d = dp/2, its support 2d that spacing too (d = dp pushed the resting fluid 0.35 dp off the
    walls, narrowing the tank); without it d = dp (d = dp/2 lets a column through the floor,
    K = 2 g H let it sink to dp/20 of the face)."""
    if name == "lennard_jones":
        return 5.0 * g * height, dp
    if name == "monaghan_kajtar":
        return 10.0 * g * height, (0.5 * dp if mirror else dp)
    return 0.0, dp


# ---------------------------------------------------------------------------------------------
# The wall mirror (physics.wall_mirror, repulsive walls and analytic planes). Walls outside the
# SPH sums leave a fluid particle within 2h of them a truncated kernel: its pressure gradient
# pushes it into the wall by ~2 p / (rho h), its continuity ignores the wall and the density
# diffusion pulls it off hydrostatic. The mirror fills the wall's share of the kernel with the
# particle's own state extended hydrostatically (the per-pair form of Adami et al. 2012):
#   p_k = max(p_i + rho_i g . (x_k - x_i), 0),  rho_k = rho_i + rho0/c0^2 g . (x_k - x_i),
# v_k the wall's velocity; a wall particle k then contributes to i's continuity, pressure gradient,
# Shepard sum and density diffusion as a fluid neighbour with that state would. The repulsive
# force stays, for impacts. An analytic plane has no particles: its share is the integral over the
# half-space behind it (HALF_SPACE_TABLES, functions of the distance d in front of it).

HALF_SPACE_TABLES = ("gamma", "Gamma", "m_nn", "d_ferrari")
HALF_SPACE_N = 41     # samples of d / h in [0, 2]
HALF_SPACE_DQ = 2.0 / (HALF_SPACE_N - 1)


def half_space_tables(kernel: str, dim: int, h: float) -> "np.ndarray":
    """(len(HALF_SPACE_TABLES), HALF_SPACE_N) integrals over the half-space behind a plane at the
    distance d = q h in front of a particle (q = 0, dq, ..., 2), n the plane's unit normal into
    the fluid, z = (x - x_i) . n < -d in the half-space, grad W = grad_i W(x_i - x), r = |x - x_i|:
        gamma     = int W dV                       (the Shepard share)
        Gamma     = int_plane W dA, so that int grad W dV = -Gamma n
        m_nn      = int z (grad W . n) dV          (the normal part of int (x - x_i) (x) grad W dV)
        d_ferrari = int z (-W'(r)) dV              (Ferrari's weight)
    and, by parts, the tangential part of int (x - x_i) (x) grad W dV is gamma and Molteni's
    weight int z (-W'(r) / r) dV is -Gamma. Midpoint sums on a (z, s) grid behind the plane (s
    along it: a line in 2D, rings in 3D)."""
    import numpy as np

    from .kernels import make_kernel, norms

    w, dw = make_kernel(kernel, float)
    wnorm, gnorm = norms(kernel, dim, h)
    qs = np.linspace(0.0, 2.0, 4001)
    wt = np.array([w(q) for q in qs]) * wnorm            # W(r)
    dwt = np.array([dw(q) for q in qs]) * gnorm          # W'(r) <= 0
    nz, ns = 400, 400
    out = np.zeros((len(HALF_SPACE_TABLES), HALF_SPACE_N))
    ds = 2.0 * h / ns
    s = (np.arange(ns) + 0.5) * ds
    line = np.full(ns, 2.0 * ds) if dim == 2 else 2.0 * np.pi * s * ds     # s and -s, or a ring
    for k in range(HALF_SPACE_N - 1):
        d = k * HALF_SPACE_DQ * h
        dz = (2.0 * h - d) / nz
        z = -d - (np.arange(nz) + 0.5) * dz
        Z, S = np.meshgrid(z, s, indexing="ij")
        R = np.hypot(Z, S)
        inside = R < 2.0 * h
        Wv = np.where(inside, np.interp(R / h, qs, wt), 0.0)
        Dv = np.where(inside, np.interp(R / h, qs, dwt), 0.0)
        dV = line[None, :] * dz
        out[0, k] = np.sum(Wv * dV)
        out[2, k] = np.sum(-Dv * Z * Z / R * dV)
        out[3, k] = np.sum(-Dv * Z * dV)
        rp = np.hypot(d, s)
        out[1, k] = np.sum(np.where(rp < 2.0 * h, np.interp(rp / h, qs, wt), 0.0) * line)
    return out


# Where a particle is within 2h of two or more planes (an edge or a corner of a box of planes) the
# half-spaces behind them overlap: their sum counts the overlap twice. The union is integrated
# along rays instead: along a direction u the region behind the planes starts at
# t*(u) = min_k d_k / (-u . n_k) (planes with u . n_k < 0), and for a radial kernel the integral
# along the ray from t* to 2h is a function of t* alone (RAY_TABLES, t^(dim-1) dt):
#     A(s) = int_s^2h W t^(dim-1) dt,  B(s) = int_s^2h W'(t) t^(dim-1) dt,  C(s) = int_s^2h W'(t) t^dim dt,
# so that over a region R of such rays (weights w_u summing to the full solid angle)
#     int_R W = sum w_u A,  int_R grad_i W = -sum w_u u B,  int_R (x - x_i) (x) grad_i W = -sum w_u u u C.
# The force kernel adds (union - sum of the single half-spaces) by this quadrature, PLANE_RAYS
# directions, to the exact single half-space integrals.
RAY_TABLES = ("A", "B", "C")
PLANE_RAYS = {2: 64, 3: 256}


def ray_tables(kernel: str, dim: int, h: float) -> "np.ndarray":
    """(3, HALF_SPACE_N): A, B, C (RAY_TABLES) at s = q h, q = 0, dq, ..., 2."""
    import numpy as np

    from .kernels import make_kernel, norms

    w, dw = make_kernel(kernel, float)
    wnorm, gnorm = norms(kernel, dim, h)
    t = np.linspace(0.0, 2.0 * h, 8001)
    W = np.array([w(x / h) for x in t]) * wnorm
    D = np.array([dw(x / h) for x in t]) * gnorm
    out = np.zeros((3, HALF_SPACE_N))
    for j, f in enumerate((W * t ** (dim - 1), D * t ** (dim - 1), D * t ** dim)):
        # cumulative trapezoid from the end: int_s^2h
        c = np.concatenate([[0.0], np.cumsum(0.5 * (f[1:] + f[:-1]) * np.diff(t))])
        tail = c[-1] - c
        out[j] = np.interp(np.arange(HALF_SPACE_N) * HALF_SPACE_DQ * h, t, tail)
    return out

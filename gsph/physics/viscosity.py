"""Viscosity models.

artificial  Monaghan's Pi_ij (enters the momentum sum beside p_i/rho_i^2 + p_j/rho_j^2).
laminar     Morris et al. (1997): dv_i/dt += sum_j m_j (mu_i + mu_j) r_ij . grad_i W_ij
            / (rho_i rho_j (r_ij^2 + eta^2)) v_ij, with mu = rho0 nu constant.
sps         laminar + the Sub-Particle-Scale stress of Dalrymple & Rogers (2006), a Smagorinsky
            LES: tau/rho = 2 nu_t S - 2/3 nu_t tr(S) I - 2/3 C_I dp^2 |S|^2 I, nu_t = (C_s dp)^2 |S|,
            |S| = sqrt(2 S:S), C_s = 0.12 (Smagorinsky), C_I = 0.0066 (Blin et al.); the stress is
            computed per particle in a pass before the forces (`sps_stress`) and enters the
            momentum sum as sum_j m_j (tau_i/rho_i^2 + tau_j/rho_j^2) . grad_i W_ij.
"""

import math

VISCOSITY_MODELS = ("artificial", "laminar", "sps", "none")
LAMINAR_MODELS = ("laminar", "sps")
SMAGORINSKY = 0.12
BLIN = 0.0066


def make_artificial(F, jit=lambda f: f):
    ZERO = F(0.0); HALF = F(0.5)

    def artificial_pi(vr, r2, rho_i, rho_j, h, c0, alpha, beta, eta2):
        """vr = (v_i - v_j) . (x_i - x_j); only approaching pairs (vr < 0) are damped."""
        if vr >= ZERO:
            return ZERO
        mu = h * vr / (r2 + eta2)
        return (-alpha * c0 * mu + beta * mu * mu) / (HALF * (rho_i + rho_j))

    return jit(artificial_pi)


def make_no_viscosity(F, jit=lambda f: f):
    ZERO = F(0.0)

    def no_pi(vr, r2, rho_i, rho_j, h, c0, alpha, beta, eta2):
        return ZERO

    return jit(no_pi)


def make_laminar(F, jit=lambda f: f):
    def laminar(r2, fgrad, m_j, rho_i, rho_j, two_mu, eta2):
        """Factor k of the laminar acceleration k (v_i - v_j) (Morris 1997, mu_i = mu_j = mu):
        k = m_j 2 mu (r . grad W) / (rho_i rho_j (r^2 + eta^2)), r . grad W = fgrad r^2 (< 0)."""
        return m_j * two_mu * fgrad * r2 / (rho_i * rho_j * (r2 + eta2))

    return jit(laminar)


def make_sps_stress(F, jit=lambda f: f):
    """tau/rho of one particle from its velocity-gradient sums (2D: the z entries are zero)."""
    TWO = F(2.0); THIRD2 = F(2.0 / 3.0); HALF = F(0.5)

    def sps_stress(dudx, dudy, dudz, dvdx, dvdy, dvdz, dwdx, dwdy, dwdz, smag, blin):
        """smag = (C_s dp)^2, blin = 2/3 C_I dp^2. Returns (xx, xy, xz, yy, yz, zz)."""
        sxy = HALF * (dudy + dvdx); sxz = HALF * (dudz + dwdx); syz = HALF * (dvdz + dwdy)
        s2 = TWO * (dudx * dudx + dvdy * dvdy + dwdz * dwdz) + TWO * TWO * (sxy * sxy + sxz * sxz + syz * syz)
        s = math.sqrt(s2)
        nut = smag * s
        iso = THIRD2 * nut * (dudx + dvdy + dwdz) + blin * s2
        return (TWO * nut * dudx - iso, TWO * nut * sxy, TWO * nut * sxz,
                TWO * nut * dvdy - iso, TWO * nut * syz, TWO * nut * dwdz - iso)

    return jit(sps_stress)


def make_viscosity(name, F, jit=lambda f: f):
    """The Pi_ij function of the artificial viscosity (a zero function for the other models)."""
    if name == "artificial":
        return make_artificial(F, jit)
    if name in ("none",) + LAMINAR_MODELS:
        return make_no_viscosity(F, jit)
    raise ValueError(f"unknown viscosity {name!r}; allowed: {', '.join(VISCOSITY_MODELS)}")

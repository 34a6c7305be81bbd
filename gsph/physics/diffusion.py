"""Density diffusion terms added to the continuity equation (fluid-fluid pairs)."""

DIFFUSION_MODELS = ("none", "molteni")


def make_molteni(F, jit=lambda f: f):
    TWO = F(2.0)

    def molteni(rho_i, rho_j, r2, fgrad, vol_j, delta_h_c0, eta2):
        """Molteni & Colagrossi (2009): delta h c0 sum_j psi_ji . grad_i W_ij V_j with
        psi_ji = 2 (rho_j - rho_i) (x_j - x_i) / |x_ij|^2. With grad_i W = fgrad (x_i - x_j),
        psi_ji . grad_i W = -2 (rho_j - rho_i) fgrad r2 / (r2 + eta2)."""
        return -delta_h_c0 * TWO * (rho_j - rho_i) * fgrad * r2 / (r2 + eta2) * vol_j

    return jit(molteni)


def make_no_diffusion(F, jit=lambda f: f):
    ZERO = F(0.0)

    def none(rho_i, rho_j, r2, fgrad, vol_j, delta_h_c0, eta2):
        return ZERO

    return jit(none)


def make_diffusion(name, F, jit=lambda f: f):
    if name == "molteni":
        return make_molteni(F, jit)
    if name == "none":
        return make_no_diffusion(F, jit)
    raise ValueError(f"unknown density diffusion {name!r}; allowed: {', '.join(DIFFUSION_MODELS)}")

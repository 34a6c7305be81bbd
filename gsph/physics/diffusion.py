"""Density diffusion terms added to the continuity equation (fluid-fluid pairs).

All take the same arguments: diffuse(rho_i, rho_j, r, r2, fgrad, vol_j, coef, eta2, rho_h) with
grad_i W = fgrad (x_i - x_j) (fgrad < 0), and return the contribution to d rho_i/dt.
  molteni    Molteni & Colagrossi (2009): coef = delta h c0.
  ferrari    Ferrari et al. (2009): delta c0 sum_j V_j (rho_j - rho_i) |r . grad_i W| / r;
             coef = delta c0 (Ferrari's original term is delta = 1).
  fourtakas  Fourtakas et al. (2019): Molteni-Colagrossi on the density difference less its
             hydrostatic part rho_h = rho_j^H - rho_i^H (supplied by the pair loop); coef = delta h c0.
  antuono    Antuono et al. (2010, 2012), the delta-SPH term: Molteni-Colagrossi on the density
             difference less its linear part rho_h = (<grad rho>_i + <grad rho>_j) . (x_j - x_i) / 2,
             with the renormalised gradients of the density-gradient pass (the pair loop supplies
             rho_h); coef = delta h c0. A linear density field (hydrostatic, or a wave's dynamic
             pressure) gives no diffusion even where the kernel is cut by the free surface,
             where Molteni's and Fourtakas' terms diffuse its gradient.
"""

DIFFUSION_MODELS = ("none", "molteni", "ferrari", "fourtakas", "antuono")


def make_molteni(F, jit=lambda f: f):
    TWO = F(2.0)

    def molteni(rho_i, rho_j, r, r2, fgrad, vol_j, coef, eta2, rho_h):
        """delta h c0 sum_j psi_ji . grad_i W_ij V_j with psi_ji = 2 (rho_j - rho_i) (x_j - x_i) / |x_ij|^2.
        With grad_i W = fgrad (x_i - x_j), psi_ji . grad_i W = -2 (rho_j - rho_i) fgrad r2 / (r2 + eta2)."""
        return -coef * TWO * (rho_j - rho_i) * fgrad * r2 / (r2 + eta2) * vol_j

    return jit(molteni)


def make_ferrari(F, jit=lambda f: f):
    def ferrari(rho_i, rho_j, r, r2, fgrad, vol_j, coef, eta2, rho_h):
        return -coef * (rho_j - rho_i) * fgrad * r * vol_j

    return jit(ferrari)


def make_fourtakas(F, jit=lambda f: f):
    TWO = F(2.0)

    def fourtakas(rho_i, rho_j, r, r2, fgrad, vol_j, coef, eta2, rho_h):
        return -coef * TWO * (rho_j - rho_i - rho_h) * fgrad * r2 / (r2 + eta2) * vol_j

    return jit(fourtakas)


def make_no_diffusion(F, jit=lambda f: f):
    ZERO = F(0.0)

    def none(rho_i, rho_j, r, r2, fgrad, vol_j, coef, eta2, rho_h):
        return ZERO

    return jit(none)


# Antuono's term is Fourtakas' with the linear part of the difference for its hydrostatic part
_MAKERS = {"molteni": make_molteni, "ferrari": make_ferrari, "fourtakas": make_fourtakas,
           "antuono": make_fourtakas, "none": make_no_diffusion}


def make_diffusion(name, F, jit=lambda f: f):
    if name in _MAKERS:
        return _MAKERS[name](F, jit)
    raise ValueError(f"unknown density diffusion {name!r}; allowed: {', '.join(DIFFUSION_MODELS)}")


def diffusion_coefficient(name, delta, h, c0):
    """The run-time coefficient `coef` of the model."""
    if name in ("molteni", "fourtakas", "antuono"):
        return delta * h * c0
    if name == "ferrari":
        return delta * c0
    return 0.0

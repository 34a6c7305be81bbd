"""Viscosity models: Monaghan's artificial viscosity Pi_ij (enters the momentum sum beside
p_i/rho_i^2 + p_j/rho_j^2)."""

VISCOSITY_MODELS = ("artificial", "none")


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


def make_viscosity(name, F, jit=lambda f: f):
    if name == "artificial":
        return make_artificial(F, jit)
    if name == "none":
        return make_no_viscosity(F, jit)
    raise ValueError(f"unknown viscosity {name!r}; allowed: {', '.join(VISCOSITY_MODELS)}")

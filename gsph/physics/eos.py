"""Tait equation of state p = B ((rho / rho0)^gamma - 1), B = rho0 c0^2 / gamma."""

import math


def make_tait(F, gamma, jit=lambda f: f):
    """pressure(rho, inv_rho0, B). An integral gamma (7, 2, ...) is unrolled into products at
    factory time: a pow() per neighbour costs more than the rest of the pair."""
    ONE = F(1.0)
    G = F(gamma)
    n = int(round(gamma))

    if abs(gamma - n) < 1e-12 and 1 <= n <= 8:
        def power(x):
            # square-and-multiply, unrolled by the branches on the constant n
            x2 = x * x
            x4 = x2 * x2
            r = ONE
            if n & 1:
                r = r * x
            if n & 2:
                r = r * x2
            if n & 4:
                r = r * x4
            if n & 8:
                r = r * x4 * x4
            return r
    else:
        def power(x):
            return math.pow(x, G)

    power = jit(power)

    def pressure(rho, inv_rho0, B):
        return B * (power(rho * inv_rho0) - ONE)

    return jit(pressure)


def tait_B(rho0, c0, gamma):
    return rho0 * c0 * c0 / gamma


def hydrostatic_density(rho0, c0, gamma, g, depth):
    """Density giving p = rho0 g depth under the Tait law (initial condition)."""
    B = tait_B(rho0, c0, gamma)
    return rho0 * (1.0 + rho0 * g * depth / B) ** (1.0 / gamma)

"""Smoothing kernels W(r, h) = norm(dim) / h^dim * w(q), q = r / h, support q < 2:
Wendland C2, cubic spline, GPUSPH's quadratic and a truncated Gaussian.

`w(q)` is the unnormalised shape and `dw(q)` its derivative dw/dq, so that
dW/dr = norm / h^(dim+1) * dw(q) and grad_i W_ij = dW/dr * (x_i - x_j) / r.
"""

import math


def _plain(fn):
    return fn

KERNELS = ("wendland_c2", "cubic_spline", "quadratic", "gaussian")

_E4 = math.exp(-4.0)

# Normalisation constants (integral of W over the plane or space = 1).
NORM = {
    "wendland_c2": {2: 7.0 / (4.0 * math.pi), 3: 21.0 / (16.0 * math.pi)},
    "cubic_spline": {2: 10.0 / (7.0 * math.pi), 3: 1.0 / math.pi},
    # GPUSPH's quadratic kernel (Johnson, Stryk & Beissel 1996): w = 3/16 q^2 - 3/4 q + 3/4
    "quadratic": {2: 2.0 / math.pi, 3: 5.0 / (4.0 * math.pi)},
    # Gaussian truncated at q = 2 and shifted to vanish there (as GPUSPH's): w = exp(-q^2) - exp(-4)
    "gaussian": {2: 1.0 / (math.pi * (1.0 - 5.0 * _E4)),
                 3: 1.0 / (math.pi**1.5 * math.erf(2.0) - 44.0 / 3.0 * math.pi * _E4)},
}


def make_wendland_c2(F, jit=_plain):
    ONE = F(1.0); HALF = F(0.5); TWO = F(2.0); FIVE = F(5.0); ZERO = F(0.0)

    def w(q):
        if q >= TWO:
            return ZERO
        t = ONE - HALF * q
        t2 = t * t
        return t2 * t2 * (TWO * q + ONE)

    def dw(q):
        if q >= TWO:
            return ZERO
        t = ONE - HALF * q
        return -FIVE * q * t * t * t

    return jit(w), jit(dw)


def make_cubic_spline(F, jit=_plain):
    ONE = F(1.0); TWO = F(2.0); ZERO = F(0.0)
    C15 = F(1.5); C075 = F(0.75); C025 = F(0.25); C3 = F(3.0); C225 = F(2.25)

    def w(q):
        if q < ONE:
            return ONE - C15 * q * q + C075 * q * q * q
        if q < TWO:
            t = TWO - q
            return C025 * t * t * t
        return ZERO

    def dw(q):
        if q < ONE:
            return -C3 * q + C225 * q * q
        if q < TWO:
            t = TWO - q
            return -C075 * t * t
        return ZERO

    return jit(w), jit(dw)


def make_quadratic(F, jit=_plain):
    TWO = F(2.0); ZERO = F(0.0)
    A = F(3.0 / 16.0); B = F(0.75); C = F(0.375)

    def w(q):
        if q >= TWO:
            return ZERO
        return (A * q - B) * q + B

    def dw(q):
        if q >= TWO:
            return ZERO
        return C * q - B

    return jit(w), jit(dw)


def make_gaussian(F, jit=_plain):
    TWO = F(2.0); ZERO = F(0.0); MTWO = F(-2.0); E4 = F(_E4)

    def w(q):
        if q >= TWO:
            return ZERO
        return math.exp(-q * q) - E4

    def dw(q):
        if q >= TWO:
            return ZERO
        return MTWO * q * math.exp(-q * q)

    return jit(w), jit(dw)


_MAKERS = {"wendland_c2": make_wendland_c2, "cubic_spline": make_cubic_spline,
           "quadratic": make_quadratic, "gaussian": make_gaussian}


def make_kernel(name, F, jit=_plain):
    """(w, dw) for the kernel `name` in float type F, compiled by `jit`."""
    if name in _MAKERS:
        return _MAKERS[name](F, jit)
    raise ValueError(f"unknown kernel {name!r}; allowed: {', '.join(KERNELS)}")


def norms(name, dim, h):
    """(value factor, gradient factor): W = wnorm * w(q); dW/dr = gnorm * dw(q)."""
    c = NORM[name][dim]
    return c / h**dim, c / h ** (dim + 1)

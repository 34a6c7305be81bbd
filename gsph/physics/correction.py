"""First-order (linearly consistent) corrections: the small determinants behind mDBC and the
MLS density re-initialisation, written out in scalars so that one plain function serves the CPU
and the GPU (no local arrays).

mDBC (English et al. 2021, Comp. Part. Mech.; DualSPHysics): around the ghost node x_g of a wall
particle (its mirror image across the wall surface) the fluid gives
    A = sum_j V_j [W, x_gj W; grad W, x_gj (x) grad W]    (3x3 in 2D, 4x4 in 3D),
    b = sum_j m_j [W; grad W],
and (rho_g, -grad rho) = A^-1 b; the wall particle takes rho_g + grad rho . (x_b - x_g). Where
|det A| < 1e-3 the zeroth-order (Shepard) value sum_j m_j W / sum_j V_j W is used instead.

Renormalised gradient (Randles & Libersky 1996; Antuono et al. 2010's density diffusion):
<grad f>_i = A^-1 sum_j V_j (f_j - f_i) grad_i W_ij, A = sum_j V_j grad_i W_ij (x) (x_j - x_i):
exact for a linear f; uncorrected where |det A| < GRADIENT_DET_FRACTION (1 for a full support).

MLS density (Dilts 1999, Colagrossi & Landrini 2003): rho_i = sum_j m_j W_ij (beta . p_ij),
p_ij = (1, x_ij / h), beta = A^-1 e_1, A = sum_j V_j W_ij p_ij p_ij^T (i itself included):
a linear density field is reproduced exactly. A is symmetric, so beta is the first row of its
cofactors over det A; an ill-conditioned A (|det A| below a fraction of a full support's) falls
back to Shepard.
"""

from __future__ import annotations

import numpy as np

MDBC_DET_LIMIT = 1e-3          # DualSPHysics' determinant limit of the first-order mDBC
MLS_DET_FRACTION = 1e-2        # MLS: Shepard where det A < this fraction of a full support's
# Antuono's renormalised density gradient: its matrix is I for a full support, about 1/2 in the
# surface-normal direction at a free surface, det about 1/8 in a corner of a 3D tank (an octant of
# the kernel; less on the lattice: 0.1 left 64 of a small tank's 288 particles uncorrected); below
# this determinant (a thin film, a splash) the gradient is uncorrected
GRADIENT_DET_FRACTION = 0.01


def _plain(fn):
    return fn


def make_det3(F, jit=_plain):
    def det3(a11, a12, a13, a21, a22, a23, a31, a32, a33):
        return (a11 * (a22 * a33 - a23 * a32) - a12 * (a21 * a33 - a23 * a31)
                + a13 * (a21 * a32 - a22 * a31))

    return jit(det3)


def make_det4(F, jit=_plain):
    det3 = make_det3(F, jit)

    def det4(a11, a12, a13, a14, a21, a22, a23, a24, a31, a32, a33, a34, a41, a42, a43, a44):
        return (a11 * det3(a22, a23, a24, a32, a33, a34, a42, a43, a44)
                - a12 * det3(a21, a23, a24, a31, a33, a34, a41, a43, a44)
                + a13 * det3(a21, a22, a24, a31, a32, a34, a41, a42, a44)
                - a14 * det3(a21, a22, a23, a31, a32, a33, a41, a42, a43))

    return jit(det4)


def kernel_second_moment(kernel: str, dim: int) -> float:
    """m2 = integral of W(x) (x_1 / h)^2 over the support (h = 1): the diagonal of a full
    support's MLS matrix beyond its first entry (1), so that det A of a full support is
    about m2^dim."""
    from .kernels import make_kernel, norms

    w = make_kernel(kernel, float)[0]
    wnorm = norms(kernel, dim, 1.0)[0]
    q = (np.arange(20000) + 0.5) * (2.0 / 20000)
    wq = np.array([w(x) for x in q]) * wnorm
    dq = 2.0 / 20000
    # integral of W r^2 over the ball, divided by dim (one coordinate's share)
    if dim == 2:
        return float(np.sum(wq * q**2 * 2 * np.pi * q) * dq / 2)
    return float(np.sum(wq * q**2 * 4 * np.pi * q**2) * dq / 3)


def mls_det_limit(kernel: str, dim: int) -> float:
    return MLS_DET_FRACTION * kernel_second_moment(kernel, dim) ** dim

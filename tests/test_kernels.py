"""Smoothing kernels: normalisation, gradient, compact support, in 2D and 3D."""

import math

import numpy as np
import pytest

from gsph.physics.kernels import KERNELS, make_kernel, norms


def _lattice(dim, h, dx):
    g = np.arange(-2.2 * h, 2.2 * h + dx / 2, dx)
    grids = np.meshgrid(*([g] * dim), indexing="ij")
    return np.stack([x.ravel() for x in grids], axis=1)


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("name", KERNELS)
def test_normalisation(name, dim):
    h = 1.0
    w, _ = make_kernel(name, float)
    wnorm, _ = norms(name, dim, h)
    dx = h / (40 if dim == 2 else 16)
    pts = _lattice(dim, h, dx)
    q = np.linalg.norm(pts, axis=1) / h
    total = wnorm * np.vectorize(w)(q).sum() * dx**dim
    assert total == pytest.approx(1.0, abs=2e-3)


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("name", KERNELS)
def test_gradient_is_derivative_and_antisymmetric(name, dim):
    h = 0.7
    w, dw = make_kernel(name, float)
    wnorm, gnorm = norms(name, dim, h)
    rng = np.random.default_rng(1)
    for _ in range(50):
        xi, xj = rng.uniform(-h, h, dim), rng.uniform(-h, h, dim)
        rij = xi - xj
        r = np.linalg.norm(rij)
        q = r / h
        grad_i = gnorm * dw(q) / r * rij
        grad_j = gnorm * dw(q) / r * (-rij)
        np.testing.assert_allclose(grad_i, -grad_j)
        # dW/dr from a central difference of W
        eps = 1e-6
        fd = wnorm * (w((r + eps) / h) - w((r - eps) / h)) / (2 * eps)
        assert gnorm * dw(q) == pytest.approx(fd, rel=1e-5, abs=1e-9)
        assert gnorm * dw(q) <= 0.0


@pytest.mark.parametrize("name", KERNELS)
def test_compact_support(name):
    w, dw = make_kernel(name, float)
    for q in (2.0, 2.0001, 2.5, 10.0):
        assert w(q) == 0.0 and dw(q) == 0.0
    assert w(1.999) > 0.0
    assert w(0.0) > w(0.5) > w(1.0) > w(1.5) > 0.0


@pytest.mark.parametrize("name", KERNELS)
def test_single_precision_stays_single(name):
    w, dw = make_kernel(name, np.float32)
    for q in (np.float32(0.3), np.float32(1.4)):
        assert isinstance(w(q), np.float32) and isinstance(dw(q), np.float32)

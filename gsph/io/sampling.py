"""Kernel sums at fixed points, computed on the backend: the gauges, probes, fields, transect,
run-up lines and overtopping sections all reduce to them.

For a point x_k the per-point function sums over the *fluid* particles of the 3^dim cells
around the point's cell (cells are at least the support 2h wide):

    phi_k   = sum_j V_j W(|x_k - x_j|, h)          V_j = m_j / rho_j  (the fluid fraction)
    S_k[q]  = sum_j V_j W(|x_k - x_j|, h) q_j       q = p, u, v, w, rho   (`full` only)

`phi` is DualSPHysics' gauge mass sum divided by the reference mass; S / phi is the
Shepard-normalised interpolant. Only the small (n_points, ncol) result is copied to the host.

With MPI, each rank sums the particles it owns (`own = (x_lo, x_hi)`: particles with
x_lo <= x < x_hi, the rank's slab; halo copies lie outside it), then `sim.allreduce` sums the
small arrays, so that every rank holds the global sums.
"""

from __future__ import annotations

import math

import numpy as np

from ..pairs import FLUID, P_B, P_INV_H, P_INV_RHO0, P_SUPPORT2, P_WNORM, make_cell_coordinate
from ..physics.eos import make_tait
from ..physics.kernels import make_kernel

NCOL_FULL = 6  # phi, phi p, phi u, phi v, phi w, phi rho
COLUMNS = ("fluid_fraction", "p", "u", "v", "w", "rho")


def _plain(fn):
    return fn


def make_point_sums(phys, full: bool, jit=_plain):
    """The per-point function sums(k, pts, posm, velr, kind, offset, gridn, gridf, prm, own, out):
    out[k, 0] = phi and, when `full`, out[k, 1:6] = the V W-weighted sums of p, u, v, w, rho."""
    F = phys.float_type
    ZERO = F(0.0)
    U0 = np.uint32(0); U1 = np.uint32(1); U2 = np.uint32(2); U3 = np.uint32(3)
    U4 = np.uint32(4); U5 = np.uint32(5)
    I0 = np.int32(0); I1 = np.int32(1)
    THREE_D = phys.dim == 3
    FULL = bool(full)
    FLUID_K = np.uint8(FLUID)
    w, _dw = make_kernel(phys.kernel, F, jit)
    pressure = make_tait(F, phys.gamma, jit)

    cell_coordinate = make_cell_coordinate(F, jit)

    def point_sums(k, pts, posm, velr, kind, offset, gridn, gridf, prm, own, out):
        inv_h = prm[P_INV_H]; wnorm = prm[P_WNORM]; support2 = prm[P_SUPPORT2]
        inv_rho0 = prm[P_INV_RHO0]; B = prm[P_B]
        xk = pts[k, U0]; yk = pts[k, U1]; zk = pts[k, U2]
        x_lo = own[U0]; x_hi = own[U1]
        nx = np.int32(gridn[U0]); ny = np.int32(gridn[U1]); nz = np.int32(gridn[U2])
        # the column in the global grid, then in this rank's slab of it (gridn[3]: first column,
        # gridn[4]: columns of the global grid); a point beyond the slab finds no neighbour
        cx = cell_coordinate((xk - gridf[U0]) * gridf[U3], np.int32(gridn[U4])) - np.int32(gridn[U3])
        cx = np.int32(min(max(cx, I0), nx - I1))
        cy = cell_coordinate((yk - gridf[U1]) * gridf[U4], ny)
        cz = I0
        if THREE_D:
            cz = cell_coordinate((zk - gridf[U2]) * gridf[U5], nz)
        x0 = np.int32(max(cx - I1, I0)); x1 = np.int32(min(cx + I1, nx - I1))
        y0 = np.int32(max(cy - I1, I0)); y1 = np.int32(min(cy + I1, ny - I1))
        if THREE_D:
            z0 = np.int32(max(cz - I1, I0)); z1 = np.int32(min(cz + I1, nz - I1))
        else:
            z0 = cz; z1 = cz
        phi = ZERO; sp = ZERO; su = ZERO; sv = ZERO; sw = ZERO; sr = ZERO
        zz = z0
        while zz <= z1:
            yy = y0
            while yy <= y1:
                row = np.uint32((zz * ny + yy) * nx)
                j = np.uint32(offset[np.uint32(row + np.uint32(x0))])
                je = np.uint32(offset[np.uint32(row + np.uint32(x1) + U1)])
                while j < je:
                    xj = posm[j, U0]
                    if kind[j] == FLUID_K and xj >= x_lo and xj < x_hi:
                        rx = F(xk - xj); ry = F(yk - posm[j, U1]); rz = F(zk - posm[j, U2])
                        r2 = rx * rx + ry * ry + rz * rz
                        if r2 < support2:
                            rhoj = velr[j, U3]
                            vw = F(posm[j, U3]) / rhoj * wnorm * w(math.sqrt(r2) * inv_h)
                            phi += vw
                            if FULL:
                                sp += vw * pressure(rhoj, inv_rho0, B)
                                su += vw * velr[j, U0]
                                sv += vw * velr[j, U1]
                                sw += vw * velr[j, U2]
                                sr += vw * rhoj
                    j = np.uint32(j + U1)
                yy = np.int32(yy + I1)
            zz = np.int32(zz + I1)
        out[k, U0] = phi
        if FULL:
            out[k, U1] = sp; out[k, U2] = su; out[k, U3] = sv; out[k, U4] = sw; out[k, U5] = sr

    return jit(point_sums)


_LAUNCHERS: dict = {}


def point_launcher(backend, phys, full: bool):
    """The per-point function compiled for `backend` and wrapped in its launcher (cached)."""
    key = (repr(backend), phys, bool(full))
    if key not in _LAUNCHERS:
        fn = make_point_sums(phys, full, lambda f: backend.jit(f, fastmath=False))
        _LAUNCHERS[key] = backend.launcher(fn)
    return _LAUNCHERS[key]


class PointSampler:
    """Kernel sums at a fixed set of points (host array (n, 3) in case coordinates, the unused
    third component zero in 2D), computed on the simulation's backend."""

    def __init__(self, sim, points: np.ndarray, full: bool):
        b = sim.backend
        F = sim.phys.float_type
        pts = np.zeros((max(len(points), 1), 3), F)
        pts[: len(points), : points.shape[1]] = points
        self.n = len(points)
        self.full = full
        self.ncol = NCOL_FULL if full else 1
        self.backend = b
        self.points = np.asarray(points, float)
        self.d_pts = b.to_device(pts)
        self.d_out = b.zeros((max(self.n, 1), self.ncol), F)
        lo, hi = getattr(sim, "owned_x_range", (-math.inf, math.inf))
        self.d_own = b.to_device(np.array([lo, hi], F))
        self.launch = point_launcher(b, sim.phys, full)

    def sums(self, sim) -> np.ndarray:
        """(n, ncol) float64 sums over all ranks (column 0: phi)."""
        if self.n == 0:
            return np.zeros((0, self.ncol))
        ws = sim.ws
        s = ws.state
        lo, hi = getattr(sim, "owned_x_range", (-math.inf, math.inf))  # moves when slabs rebalance
        self.d_own = self.backend.to_device(np.array([lo, hi], sim.phys.float_type))
        self.launch(self.n, self.d_pts, s.posm, s.velr, s.kind, ws.offset, ws.gridn, ws.gridf, ws.prm,
                    self.d_own, self.d_out)
        local = np.asarray(self.backend.to_host(self.d_out)[: self.n], np.float64)
        return sim.allreduce(np.ascontiguousarray(local), "sum")


def shepard(sums: np.ndarray, min_fraction: float) -> np.ndarray:
    """(n, 6) sums -> (n, 6) values: phi, then p, u, v, w, rho = S / phi; NaN where phi < min."""
    out = np.full(sums.shape, np.nan)
    phi = sums[:, 0]
    out[:, 0] = phi
    wet = phi >= min_fraction
    out[wet, 1:] = sums[wet, 1:] / phi[wet, None]
    return out


# --------------------------------------------------------------------- vertical lines (gauges)
QUALITY_OK, QUALITY_SEVERAL, QUALITY_DRY, QUALITY_SUBMERGED = 0, 1, 2, 3
QUALITY_MEANINGS = ("single_crossing several_crossings dry_no_fluid_above_threshold "
                    "no_crossing_line_top_submerged")


def line_points(base: tuple, z_lo: float, z_hi: float, spacing: float, vertical: int, dim: int):
    """Check points from z_lo to z_hi (inclusive) every `spacing` on the vertical axis at the
    horizontal position `base` (x or (x, y))."""
    n = max(2, int(math.floor((z_hi - z_lo) / spacing + 1e-9)) + 1)
    z = z_lo + spacing * np.arange(n)
    pts = np.zeros((n, dim))
    for a, value in enumerate(base):
        pts[:, a] = value
    pts[:, vertical] = z
    return pts, z


def surface_crossing(phi: np.ndarray, z: np.ndarray, threshold: float):
    """DualSPHysics' SWL gauge: march up from the bed; once phi has been >= threshold, the first
    fall below it is the surface (linear interpolation). Returns (z_surface, quality, bottom),
    bottom the first z where phi reaches the threshold (the bed of the water column)."""
    above = phi >= threshold
    if not above.any():
        return float(z[0]), QUALITY_DRY, math.nan
    k0 = int(np.argmax(above))
    below_after = np.nonzero(~above[k0:])[0]
    bottom = float(z[k0])
    if len(below_after) == 0:
        return float(z[-1]), QUALITY_SUBMERGED, bottom
    k = k0 + int(below_after[0])  # phi[k-1] >= thr > phi[k]
    f0, f1 = phi[k - 1], phi[k]
    frac = (f0 - threshold) / (f0 - f1) if f0 != f1 else 0.0
    zs = float(z[k - 1] + frac * (z[k] - z[k - 1]))
    quality = QUALITY_SEVERAL if above[k:].any() else QUALITY_OK
    return zs, quality, bottom


def point_sums_ptx(phys, full: bool = True, cc=(9, 0)) -> str:
    """PTX of the per-point kernel (compile only, no GPU; see gsph.cuda.ptx)."""
    from numba import cuda, types

    from ..backend import per_particle_kernel
    from ..cuda.ptx import _compile_only_device

    _compile_only_device(cc)
    fn = make_point_sums(phys, full, lambda f: cuda.jit(device=True, fastmath=False)(f))
    Fs = types.float32 if phys.float_type is np.float32 else types.float64
    f2 = Fs[:, ::1]
    u1 = types.uint32[::1]
    sig = (types.uint32, types.Tuple((f2, f2, f2, types.uint8[::1], u1, u1, Fs[::1], Fs[::1], Fs[::1], f2)))
    ptx, _ = cuda.compile_ptx(per_particle_kernel(fn), sig, cc=cc, fastmath=False)
    return ptx

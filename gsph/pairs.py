"""Composes the chosen physics into the per-particle functions the launchers run.

Every function built here is a plain Python function of (particle index, arrays...) that calls the
physics functions it was composed from; `gsph.backend` compiles it for the CPU or the GPU, where
a thin launcher calls it once per particle (``prange`` or ``cuda.grid``). The model choices are
closure constants, so the compiler removes the code of the models a scene does not use.

Data layout (what the pair loop reads, packed per particle, as GPUSPH's float4):
    posm[i] = (x, y, z, mass)     velr[i] = (u, v, w, rho)     acc[i] = (ax, ay, az, drho/dt)
2D cases leave the third component at zero. kind[i]: 0 fluid, 1 fixed boundary particle.
Cells: particles are sorted by cell; offset[c] .. offset[c+1] are the particles of cell c, cells
numbered x fastest; a particle searches the 3^dim cells around the cell it was sorted into.
"""

from __future__ import annotations

import math

import numpy as np

from .physics.diffusion import make_diffusion
from .physics.eos import make_tait
from .physics.kernels import make_kernel
from .physics.viscosity import make_viscosity

FLUID = 0
WALL = 1


def _plain(fn):
    return fn

# Layout of the run-time parameter array (one small array, read once per thread).
PARAM_NAMES = ("h", "inv_h", "wnorm", "gnorm", "support2", "eps2", "inv_rho0", "B", "c0",
               "alpha", "beta", "eta2", "delta_h_c0", "gx", "gy", "gz", "rho0", "wself")
P = {name: k for k, name in enumerate(PARAM_NAMES)}
(P_H, P_INV_H, P_WNORM, P_GNORM, P_SUPPORT2, P_EPS2, P_INV_RHO0, P_B, P_C0, P_ALPHA, P_BETA,
 P_ETA2, P_DHC0, P_GX, P_GY, P_GZ, P_RHO0, P_WSELF) = range(len(PARAM_NAMES))

# Layout of the grid description arrays.
#   gridf = (lo_x, lo_y, lo_z, inv_cell_x, inv_cell_y, inv_cell_z, hi_x, hi_y, hi_z)
#   gridn = (nx, ny, nz)


def make_force_particle(phys, jit=_plain):
    """The gather pass: d rho/dt and dv/dt of particle i from its neighbours."""
    F = phys.float_type
    ZERO = F(0.0); ONE = F(1.0)
    U0 = np.uint32(0); U1 = np.uint32(1); U2 = np.uint32(2); U3 = np.uint32(3)
    I0 = np.int32(0); I1 = np.int32(1)
    THREE_D = phys.dim == 3
    SHEPARD = bool(phys.shepard)
    DIFFUSION = phys.diffusion != "none"
    VISCOSITY = phys.viscosity != "none"
    FLUID_K = np.uint8(FLUID)
    w, dw = make_kernel(phys.kernel, F, jit)
    pressure = make_tait(F, phys.gamma, jit)
    visc = make_viscosity(phys.viscosity, F, jit)
    diffuse = make_diffusion(phys.diffusion, F, jit)

    def force_particle(i, posm, velr, kind, cellid, offset, gridn, prm, acc):
        h = prm[P_H]; inv_h = prm[P_INV_H]; wnorm = prm[P_WNORM]; gnorm = prm[P_GNORM]
        support2 = prm[P_SUPPORT2]; eps2 = prm[P_EPS2]; inv_rho0 = prm[P_INV_RHO0]; B = prm[P_B]
        c0 = prm[P_C0]; alpha = prm[P_ALPHA]; beta = prm[P_BETA]; eta2 = prm[P_ETA2]
        dhc0 = prm[P_DHC0]

        xi = posm[i, U0]; yi = posm[i, U1]; zi = posm[i, U2]; mi = posm[i, U3]
        ui = velr[i, U0]; vi = velr[i, U1]; wi = velr[i, U2]; rhoi = velr[i, U3]
        fluid_i = kind[i] == FLUID_K
        pri = pressure(rhoi, inv_rho0, B) / (rhoi * rhoi)

        # unsigned division: no Python floor-division sign fix-ups
        unx = np.uint32(gridn[U0]); uny = np.uint32(gridn[U1])
        c = np.uint32(cellid[i])
        rest = np.uint32(c // unx)
        cx = np.int32(c - rest * unx)
        cz_u = np.uint32(rest // uny)
        cy = np.int32(rest - cz_u * uny); cz = np.int32(cz_u)
        nx = np.int32(unx); ny = np.int32(uny); nz = np.int32(gridn[U2])
        x0 = np.int32(max(cx - I1, I0)); x1 = np.int32(min(cx + I1, nx - I1))
        y0 = np.int32(max(cy - I1, I0)); y1 = np.int32(min(cy + I1, ny - I1))
        if THREE_D:
            z0 = np.int32(max(cz - I1, I0)); z1 = np.int32(min(cz + I1, nz - I1))
        else:
            z0 = cz; z1 = cz

        drho = ZERO; ax = ZERO; ay = ZERO; az = ZERO
        shep = ZERO
        zz = z0
        while zz <= z1:
            yy = y0
            while yy <= y1:
                # the x-neighbour cells of one row are consecutive: one contiguous range of j
                row = np.uint32((zz * ny + yy) * nx)
                j = np.uint32(offset[np.uint32(row + np.uint32(x0))])
                je = np.uint32(offset[np.uint32(row + np.uint32(x1) + U1)])
                while j < je:
                    rx = xi - posm[j, U0]; ry = yi - posm[j, U1]; rz = zi - posm[j, U2]
                    r2 = rx * rx + ry * ry + rz * rz
                    if r2 < support2 and r2 > eps2:
                        fluid_j = kind[j] == FLUID_K
                        if fluid_i or fluid_j:
                            r = math.sqrt(r2)
                            q = r * inv_h
                            fgrad = gnorm * dw(q) / r
                            mj = posm[j, U3]; rhoj = velr[j, U3]
                            du = ui - velr[j, U0]; dv = vi - velr[j, U1]; dwz = wi - velr[j, U2]
                            vr = du * rx + dv * ry + dwz * rz
                            drho += mj * vr * fgrad
                            if fluid_i:
                                volj = mj / rhoj
                                if SHEPARD:
                                    shep += volj * wnorm * w(q)
                                pij = pri + pressure(rhoj, inv_rho0, B) / (rhoj * rhoj)
                                if VISCOSITY:
                                    pij += visc(vr, r2, rhoi, rhoj, h, c0, alpha, beta, eta2)
                                s = -mj * pij * fgrad
                                ax += s * rx; ay += s * ry; az += s * rz
                                if DIFFUSION and fluid_j:
                                    drho += diffuse(rhoi, rhoj, r2, fgrad, volj, dhc0, eta2)
                    j = np.uint32(j + U1)
                yy = np.int32(yy + I1)
            zz = np.int32(zz + I1)

        if fluid_i:
            if SHEPARD:
                shep += mi / rhoi * prm[P_WSELF]
                inv = ONE / shep
                drho *= inv; ax *= inv; ay *= inv; az *= inv
            ax += prm[P_GX]; ay += prm[P_GY]; az += prm[P_GZ]
        else:
            ax = ZERO; ay = ZERO; az = ZERO
        acc[i, U0] = ax; acc[i, U1] = ay; acc[i, U2] = az; acc[i, U3] = drho

    return jit(force_particle)


def make_cell_of(phys, jit=_plain):
    """Cell index of particle i (x fastest), clamped into the grid (a slab of the global grid
    under MPI, see gsph.grid.Grid.slab): a particle outside the domain box is caught by the health check at the end of the step that moved it there."""
    U0 = np.uint32(0); U1 = np.uint32(1); U2 = np.uint32(2)
    THREE_D = phys.dim == 3
    I0 = np.int32(0); I1 = np.int32(1)

    def cell_coordinate(f, n):
        # clamped before the int conversion, which is undefined for NaN and huge values
        if not f >= 0:
            return I0
        if f >= n:
            return np.int32(n - I1)
        return np.int32(f)

    cell_coordinate = jit(cell_coordinate)

    U3 = np.uint32(3); U4 = np.uint32(4)

    def cell_of(i, posm, gridf, gridn, cellid):
        nx = np.int32(gridn[U0]); ny = np.int32(gridn[U1]); nz = np.int32(gridn[U2])
        fx = (posm[i, U0] - gridf[0]) * gridf[3]
        fy = (posm[i, U1] - gridf[1]) * gridf[4]
        # the column in the global grid, then in this slab of it (gridn[3] = first column,
        # gridn[4] = columns of the global grid; 0 and nx without a decomposition)
        cx = cell_coordinate(fx, np.int32(gridn[U4])) - np.int32(gridn[U3])
        cx = np.int32(min(max(cx, I0), nx - I1))
        cy = cell_coordinate(fy, ny)
        cz = I0
        if THREE_D:
            cz = cell_coordinate((posm[i, U2] - gridf[2]) * gridf[5], nz)
        cellid[i] = np.uint32((cz * ny + cy) * nx + cx)

    return jit(cell_of)


# Health-check problems, most telling first: a particle whose own state is broken names the
# failure better than its neighbours, whose rates it has poisoned.
PROBLEM_STATE, PROBLEM_OUTSIDE, PROBLEM_RATES = 1, 2, 3


def make_particle_stats(phys, jit=_plain):
    """(|a|^2, |v|^2, problem) of particle i for the time step and the health check.
    problem: 0 fine, PROBLEM_STATE (non-finite x, v or rho, or rho <= 0), PROBLEM_OUTSIDE (left
    the domain box), PROBLEM_RATES (non-finite dv/dt or drho/dt). Compiled without fastmath."""
    F = phys.float_type
    ZERO = F(0.0)
    U0 = np.uint32(0); U1 = np.uint32(1); U2 = np.uint32(2); U3 = np.uint32(3)
    FLUID_K = np.uint8(FLUID)
    THREE_D = phys.dim == 3
    STATE = np.uint8(PROBLEM_STATE); OUTSIDE = np.uint8(PROBLEM_OUTSIDE); RATES = np.uint8(PROBLEM_RATES)

    def particle_stats(i, posm, velr, acc, kind, gridf):
        x = posm[i, U0]; y = posm[i, U1]; z = posm[i, U2]
        u = velr[i, U0]; v = velr[i, U1]; w_ = velr[i, U2]; rho = velr[i, U3]
        ax = acc[i, U0]; ay = acc[i, U1]; az = acc[i, U2]; dr = acc[i, U3]
        problem = np.uint8(0)
        if not math.isfinite(x + y + z + posm[i, U3] + u + v + w_ + rho) or not rho > ZERO:
            problem = STATE
        elif not (x >= gridf[0] and x <= gridf[6] and y >= gridf[1] and y <= gridf[7]):
            problem = OUTSIDE
        elif THREE_D and not (z >= gridf[2] and z <= gridf[8]):
            problem = OUTSIDE
        elif not math.isfinite(ax + ay + az + dr):
            problem = RATES
        a2 = ZERO; v2 = ZERO
        if kind[i] == FLUID_K and problem == np.uint8(0):
            a2 = ax * ax + ay * ay + az * az
            v2 = u * u + v * v + w_ * w_
        return a2, v2, problem

    return jit(particle_stats)


def make_params(case, phys) -> np.ndarray:
    """The run-time parameter array for `make_force_particle` (in the run's float type)."""
    from .physics.eos import tait_B
    from .physics.kernels import norms, make_kernel as _mk

    h = case.h
    wnorm, gnorm = norms(phys.kernel, phys.dim, h)
    c0 = case.c0
    g = list(case.gravity) + [0.0] * (3 - phys.dim)
    w0 = _mk(phys.kernel, float)[0](0.0)
    values = dict(
        h=h, inv_h=1.0 / h, wnorm=wnorm, gnorm=gnorm, support2=(2.0 * h) ** 2, eps2=(1e-6 * h) ** 2,
        inv_rho0=1.0 / case.physics.rho0, B=tait_B(case.physics.rho0, c0, case.physics.gamma), c0=c0,
        alpha=case.physics.alpha if phys.viscosity == "artificial" else 0.0,
        beta=case.physics.beta if phys.viscosity == "artificial" else 0.0,
        eta2=0.01 * h * h,
        delta_h_c0=case.physics.delta * h * c0 if phys.diffusion != "none" else 0.0,
        gx=g[0], gy=g[1], gz=g[2], rho0=case.physics.rho0, wself=wnorm * w0,
    )
    return np.array([values[k] for k in PARAM_NAMES], dtype=phys.float_type)

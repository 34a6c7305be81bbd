"""Composes the chosen physics into the per-particle functions the launchers run.

Every function built here is a plain Python function of (particle index, arrays...) that calls the
physics functions it was composed from; `gsph.backend` compiles it for the CPU or the GPU, where
a thin launcher calls it once per particle (``prange`` or ``cuda.grid``). The model choices are
closure constants, so the compiler removes the code of the models a scene does not use.

Data layout (what the pair loop reads, packed per particle, as GPUSPH's float4):
    posm[i] = (x, y, z, mass)     velr[i] = (u, v, w, rho)     acc[i] = (ax, ay, az, drho/dt)
2D cases leave the third component at zero. kind[i]: 0 fluid, 1 fixed boundary particle.
Cells: particles are sorted by cell; offset[c] .. offset[c+1] are the particles of cell c, cells
numbered x fastest; a particle searches the (2 R + 1)^dim cells around the cell it was sorted into
(R = Physics.cell_reach: 1 with cells of 2h, 2 with cells of h), one contiguous range of cells
per (y, z) row.
"""

from __future__ import annotations

import math
import os

import numpy as np

from .physics.boundaries import (HALF_SPACE_DQ, HALF_SPACE_N, HALF_SPACE_TABLES, PLANE_RAYS, half_space_tables,
                                 make_wall_force, ray_tables)
from .physics.diffusion import make_diffusion
from .physics.eos import make_tait
from .physics.kernels import make_kernel
from .physics.viscosity import make_laminar, make_sps_stress, make_viscosity

FLUID = 0
WALL = 1
MOVING = 2


def _plain(fn):
    return fn

# Layout of the run-time parameter array (one small array, read once per thread).
PARAM_NAMES = ("h", "inv_h", "wnorm", "gnorm", "support2", "eps2", "inv_rho0", "B", "c0",
               "alpha", "beta", "eta2", "delta_h_c0", "gx", "gy", "gz", "rho0", "wself",
               # the model menu: laminar 2 mu, SPS (C_s dp)^2 and 2/3 C_I dp^2, Fourtakas rho0/c0^2,
               # repulsive walls' strength and range, XSPH epsilon, periodic lengths along x and y
               "two_mu", "smag", "blin", "hyd", "wall_k", "wall_r", "xsph_eps", "lx", "ly",
               # analytic planes: strength and range of their Lennard-Jones force
               "plane_k", "plane_r",
               # the cell grid (cells of h, trimmed rows): origin, cell sizes along y and z, 1 /
               # the cell size along x, and the margin of the drift since the last sort
               "glo_x", "glo_y", "glo_z", "gcell_y", "gcell_z", "ginv_x", "trim_m",
               # particle shifting: A h, 1 / W(dp) (unnormalised kernel), the free-surface threshold on div r
               "shift_ah", "shift_inv_wdp", "shift_fs")
P = {name: k for k, name in enumerate(PARAM_NAMES)}
(P_H, P_INV_H, P_WNORM, P_GNORM, P_SUPPORT2, P_EPS2, P_INV_RHO0, P_B, P_C0, P_ALPHA, P_BETA,
 P_ETA2, P_DHC0, P_GX, P_GY, P_GZ, P_RHO0, P_WSELF,
 P_TWO_MU, P_SMAG, P_BLIN, P_HYD, P_WALL_K, P_WALL_R, P_XSPH, P_LX, P_LY,
 P_PLANE_K, P_PLANE_R, P_GLO_X, P_GLO_Y, P_GLO_Z, P_GCELL_Y, P_GCELL_Z, P_GINV_X, P_TRIM_M,
 P_SHIFT_AH, P_SHIFT_INV_WDP, P_SHIFT_FS) = range(len(PARAM_NAMES))

# Cells of h: each of the 5 x 5 rows of cells around a particle is cut to the cells that can
# hold a neighbour (rows farther than the support plus the drift margin are skipped, the x
# range of the others is cut to the chord of the support): ~0.58 of the candidates at skin
# 0.25. GSPH_CELL_TRIM=0 searches the whole 5 x 5 x 5 block (the measurement's baseline).
CELL_TRIM = os.environ.get("GSPH_CELL_TRIM", "1") != "0"


def set_grid_params(prm, grid, skin: float, h: float):
    """The grid's entries of prm (see PARAM_NAMES) for the trimmed rows of cells of h: the
    margin is the largest drift of a particle from its cell between sorts (half the skin) and
    a thousandth of h for the float32 rounding of the cut."""
    prm[P_GLO_X:P_GLO_Z + 1] = grid.lo[:3]
    # a rank's slab (gsph.decomp) walks its own columns: the cut counts from its first column
    prm[P_GLO_X] = grid.lo[0] + grid.x0 * grid.cell[0]
    prm[P_GCELL_Y] = grid.cell[1]
    prm[P_GCELL_Z] = grid.cell[2]
    prm[P_GINV_X] = 1.0 / grid.cell[0]
    prm[P_TRIM_M] = 0.5 * max(skin, 0.0) + 1e-3 * h
    return prm
# after the named parameters: 6 numbers per analytic plane, a point of it and its unit normal
# (towards the fluid): prm[P_PLANES + 6 k + 0..5] = (px, py, pz, nx, ny, nz)
P_PLANES = len(PARAM_NAMES)

# Layout of the grid description arrays.
#   gridf = (lo_x, lo_y, lo_z, inv_cell_x, inv_cell_y, inv_cell_z, hi_x, hi_y, hi_z, wrap_lo_x, wrap_hi_x)
#   gridn = (nx, ny, nz, x0, nx_global, slab): see gsph.grid.Grid.gridn


def aux_layout(phys):
    """Columns of the per-particle auxiliary array `aux` (n, width): the SPS stress tau/rho
    (xx, xy, xz, yy, yz, zz), written by the strain pass before the forces, the XSPH
    correction (3), written by the force pass, the particle shift (3), written by the
    shifting pass after the step, and the renormalised density gradient (3) of Antuono's
    diffusion, written by the density-gradient pass before the forces. width 0: no model
    uses it (the workspace then holds a 1 x 1 dummy, which nothing reads)."""
    sps = phys.viscosity == "sps"
    tau = 0
    xsph = 6 if sps else 0
    shift = xsph + (3 if phys.xsph else 0)
    grad_rho = shift + (3 if phys.shifting else 0)
    width = grad_rho + (3 if uses_density_gradient(phys) else 0)
    return {"tau": tau, "xsph": xsph, "shift": shift, "grad_rho": grad_rho, "width": width}


def uses_morris(phys) -> bool:
    """No-slip laminar viscosity with dynamic boundaries: Morris et al.'s (1997) extrapolated
    wall velocity, which needs each wall particle's normal and depth (`wgeo`, by particle id)."""
    return phys.viscosity in ("laminar", "sps") and phys.boundary == "dynamic" and phys.wall_slip == "no_slip"


def uses_density_gradient(phys) -> bool:
    """Antuono's diffusion: the renormalised density gradient of every particle, from a neighbour
    pass before each force pass (`make_density_gradient_particle`, into aux)."""
    return phys.diffusion == "antuono"


def uses_wall_geometry(phys) -> bool:
    """The wall normals and depths (`wgeo`, by particle id): Morris' no-slip walls and mDBC."""
    return uses_morris(phys) or phys.boundary == "mdbc"


def make_walk(phys, body, jit=_plain):
    """The neighbour loop around a point, written once for every pass:
    ``walk(xi, yi, zi, c, posm, velr, kind, aux, offset, gridn, prm, ctx, acc)`` calls
    ``acc = body(ctx, j, rx, ry, rz, r2, posm, velr, kind, aux, acc)`` for each particle j
    within the support of the point (xi, yi, zi) that lies in the cell c or the cells around
    it, with (rx, ry, rz) = x_i - x_j (the minimum image across periodic faces); particles at
    the point itself (r2 <= eps2) are left out. `make_gather` walks around a particle,
    `make_gather_at` around any point (mDBC's ghost nodes)."""
    F = phys.float_type
    ZERO = F(0.0)
    U0 = np.uint32(0); U1 = np.uint32(1); U2 = np.uint32(2)
    I0 = np.int32(0); I1 = np.int32(1); I2 = np.int32(2)
    THREE_D = phys.dim == 3
    PX = bool(phys.periodic_x)
    PY = bool(phys.periodic_y)
    # cells searched on either side of the particle's cell: 1 with cells of 2h (+ skin), 2 with
    # cells of h (+ skin/2): 5^dim smaller cells cover less volume outside the support
    R = np.int32(phys.cell_reach)
    TRIM = CELL_TRIM and phys.cell_reach == 2 and not PX and not PY
    sqrt = math.sqrt

    def walk(xi, yi, zi, c, posm, velr, kind, aux, offset, gridn, prm, ctx, acc):
        support2 = prm[P_SUPPORT2]; eps2 = prm[P_EPS2]
        if TRIM:
            # the particle relative to the grid's origin (the cut of each row below)
            rxi = F(xi - prm[P_GLO_X]); ryi = F(yi - prm[P_GLO_Y]); rzi = F(zi - prm[P_GLO_Z])
            csy = prm[P_GCELL_Y]; csz = prm[P_GCELL_Z]; ivx = prm[P_GINV_X]; mt = prm[P_TRIM_M]
        # unsigned division: no Python floor-division sign fix-ups
        unx = np.uint32(gridn[U0]); uny = np.uint32(gridn[U1])
        rest = np.uint32(c // unx)
        cx = np.int32(c - rest * unx)
        cz_u = np.uint32(rest // uny)
        cy = np.int32(rest - cz_u * uny); cz = np.int32(cz_u)
        nx = np.int32(unx); ny = np.int32(uny); nz = np.int32(gridn[U2])
        x0 = np.int32(max(cx - R, I0)); x1 = np.int32(min(cx + R, nx - I1))
        if PY:
            y0 = np.int32(cy - R); y1 = np.int32(cy + R)
        else:
            y0 = np.int32(max(cy - R, I0)); y1 = np.int32(min(cy + R, ny - I1))
        if THREE_D:
            z0 = np.int32(max(cz - R, I0)); z1 = np.int32(min(cz + R, nz - I1))
        else:
            z0 = cz; z1 = cz
        # along a periodic x the row is one contiguous range of cells plus, near either end of
        # the grid, the wrapped cells xwa..xwb of the other end (the grid has >= 2R + 1 cells)
        nseg = I1; xwa = I0; xwb = I0; sxw = ZERO
        if PX and gridn[np.uint32(5)] == U0:   # a rank's slab has the images in its halo columns
            lx = prm[P_LX]
            if cx - R < I0:
                nseg = I2; xwa = np.int32(nx + cx - R); xwb = np.int32(nx - I1); sxw = lx
            elif cx + R > nx - I1:
                nseg = I2; xwa = I0; xwb = np.int32(cx + R - nx); sxw = -lx
        if PY:
            ly = prm[P_LY]
        zz = z0
        while zz <= z1:
            dz2 = ZERO
            if TRIM and THREE_D:
                za = F(zz) * csz
                dzv = max(max(za - rzi, rzi - (za + csz)) - mt, ZERO)
                dz2 = dzv * dzv
            yy = y0
            while yy <= y1:
                xa = x0; xb = x1
                if TRIM:
                    ya = F(yy) * csy
                    dyv = max(max(ya - ryi, ryi - (ya + csy)) - mt, ZERO)
                    d2 = dyv * dyv + dz2
                    if d2 < support2:
                        half = sqrt(support2 - d2) + mt
                        # truncation, not floor: below 0 it only widens the cut (x0 >= 0)
                        xa = max(np.int32((rxi - half) * ivx), x0)
                        xb = min(np.int32((rxi + half) * ivx), x1)
                    else:
                        xb = np.int32(x0 - I1)
                yc = yy; sy = ZERO
                if PY:
                    if yy < I0:
                        yc = np.int32(yy + ny); sy = ly
                    elif yy >= ny:
                        yc = np.int32(yy - ny); sy = -ly
                row = np.uint32((zz * ny + yc) * nx)
                seg = I0
                while seg < nseg:
                    if TRIM and xb < xa:
                        ka = row; kb = row   # (the row is cut away)
                    else:
                        ka = np.uint32(row + np.uint32(xa)); kb = np.uint32(row + np.uint32(xb) + U1)
                    sx = ZERO
                    if PX:
                        # the wrapped range as uint32 arithmetic on seg (0 or 1): a select
                        # between the two ranges is widened to 64 bits by the compiler
                        useg = np.uint32(seg)
                        ka = np.uint32(ka + useg * np.uint32(xwa - x0))
                        kb = np.uint32(kb + useg * np.uint32(xwb - x1))
                        if seg == I1:
                            sx = sxw
                    j = np.uint32(offset[ka])
                    je = np.uint32(offset[kb])
                    while j < je:
                        # mixed precision: float64 positions, the difference rounded to F
                        rx = F(xi - posm[j, U0])
                        if PX:
                            rx += sx
                        ry = F(yi - posm[j, U1])
                        if PY:
                            ry += sy
                        if THREE_D:
                            rz = F(zi - posm[j, U2])
                        else:
                            rz = ZERO
                        r2 = rx * rx + ry * ry + rz * rz
                        if r2 < support2 and r2 > eps2:
                            acc = body(ctx, j, rx, ry, rz, r2, posm, velr, kind, aux, acc)
                        j = np.uint32(j + U1)
                    seg = np.int32(seg + I1)
                yy = np.int32(yy + I1)
            zz = np.int32(zz + I1)
        return acc

    return jit(walk)


def make_gather(phys, body, jit=_plain):
    """The neighbour loop of particle i, written once for every pass: calls
    ``acc = body(ctx, j, rx, ry, rz, r2, posm, velr, kind, aux, acc)`` (aux: whatever the pass
    passes through, an array or a tuple of arrays) for each neighbour j of
    particle i inside the support (i itself excluded), with (rx, ry, rz) = x_i - x_j taken as
    the minimum image across periodic faces, and returns the accumulated tuple `acc`.

    Periodic axes (compile-time choices): the neighbour cells wrap around and a particle in a
    wrapped cell is shifted by the domain length (prm lx, ly). The grid needs >= 2 R + 1 cells
    along a periodic axis (checked with the case), so that no cell is visited twice."""
    U0 = np.uint32(0); U1 = np.uint32(1); U2 = np.uint32(2)
    walk = make_walk(phys, body, jit)

    def gather(i, posm, velr, kind, aux, cellid, offset, gridn, prm, ctx, acc):
        return walk(posm[i, U0], posm[i, U1], posm[i, U2], np.uint32(cellid[i]), posm, velr, kind,
                    aux, offset, gridn, prm, ctx, acc)

    return jit(gather)


def make_plane_union(phys, jit=_plain):
    """plane_union(xi, yi, zi, prm, gx, gy, gz): for a point within 2h of two or more analytic
    planes, the integrals over the union of the half-spaces behind them less their sum (the
    overlap the single half-space integrals count twice), by the ray quadrature of
    gsph.physics.boundaries (RAY_TABLES, PLANE_RAYS directions): (d gamma, d int grad W (3),
    d int (g . (x - x_i)) grad W (3), d int (g . (x - x_i)) (-W'/r), d int (g . (x - x_i)) (-W'))."""
    F = phys.float_type
    ZERO = F(0.0); ONE = F(1.0); TWO = F(2.0); HALF = F(0.5)
    U0 = np.uint32(0); U1 = np.uint32(1); U2 = np.uint32(2); U3 = np.uint32(3); U4 = np.uint32(4); U5 = np.uint32(5)
    U6 = np.uint32(6)
    THREE_D = phys.dim == 3
    NR = PLANE_RAYS[phys.dim]
    NRAYS = np.uint32(NR)
    NPLANES = np.uint32(phys.planes)
    PBASE = np.uint32(P_PLANES)
    TN = np.uint32(HALF_SPACE_N)
    RBASE = np.uint32(P_PLANES + 6 * phys.planes + len(HALF_SPACE_TABLES) * HALF_SPACE_N)
    INV_DQ = F(1.0 / HALF_SPACE_DQ)
    DTH = F(2.0 * math.pi / NR)
    INV_N = F(1.0 / NR)
    GOLDEN = F(math.pi * (3.0 - math.sqrt(5.0)))
    WEIGHT = F((4.0 * math.pi if THREE_D else 2.0 * math.pi) / NR)

    def interp(prm, base, u):
        t0 = np.uint32(u)
        fr = u - F(t0)
        t = np.uint32(base + t0)
        return prm[t] + fr * (prm[np.uint32(t + U1)] - prm[t])

    interp = jit(interp)

    def plane_union(xi, yi, zi, prm, gx, gy, gz):
        reach = TWO * prm[P_H]; sq = prm[P_INV_H] * INV_DQ
        dA = ZERO; gvx = ZERO; gvy = ZERO; gvz = ZERO; mgx = ZERO; mgy = ZERO; mgz = ZERO
        sB = ZERO; sC = ZERO
        m = U0
        while m < NRAYS:
            fm = F(m)
            if THREE_D:
                uz = ONE - (TWO * fm + ONE) * INV_N
                rs = math.sqrt(max(ONE - uz * uz, ZERO))
                ph = fm * GOLDEN
                ux = rs * math.cos(ph); uy = rs * math.sin(ph)
            else:
                th = (fm + HALF) * DTH
                ux = math.cos(th); uy = math.sin(th); uz = ZERO
            tmin = reach
            a = ZERO; bb = ZERO; c = ZERO
            k = U0
            while k < NPLANES:
                b = np.uint32(PBASE + k * U6)
                nx = prm[np.uint32(b + U3)]; ny = prm[np.uint32(b + U4)]; nz = prm[np.uint32(b + U5)]
                dist = (xi - prm[b]) * nx + (yi - prm[np.uint32(b + U1)]) * ny + (zi - prm[np.uint32(b + U2)]) * nz
                un = ux * nx + uy * ny + uz * nz
                if dist > ZERO and dist < reach and un < ZERO:
                    t = dist / (-un)
                    if t < reach:
                        q = t * sq
                        a -= interp(prm, RBASE, q)
                        bb -= interp(prm, np.uint32(RBASE + TN), q)
                        c -= interp(prm, np.uint32(RBASE + TN + TN), q)
                        if t < tmin:
                            tmin = t
                k = np.uint32(k + U1)
            if tmin < reach:
                q = tmin * sq
                a += interp(prm, RBASE, q)
                bb += interp(prm, np.uint32(RBASE + TN), q)
                c += interp(prm, np.uint32(RBASE + TN + TN), q)
                ug = ux * gx + uy * gy + uz * gz
                dA += a
                gvx += ux * bb; gvy += uy * bb; gvz += uz * bb
                cg = ug * c
                mgx += ux * cg; mgy += uy * cg; mgz += uz * cg
                sB += ug * bb; sC += cg
            m = np.uint32(m + U1)
        return (WEIGHT * dA, -WEIGHT * gvx, -WEIGHT * gvy, -WEIGHT * gvz,
                -WEIGHT * mgx, -WEIGHT * mgy, -WEIGHT * mgz, -WEIGHT * sB, -WEIGHT * sC)

    return jit(plane_union)


def make_force_particle(phys, jit=_plain):
    """The gather pass: d rho/dt and dv/dt of particle i from its neighbours (and, with XSPH,
    the position correction into aux)."""
    F = phys.float_type
    ZERO = F(0.0); ONE = F(1.0); TWO = F(2.0)
    U0 = np.uint32(0); U1 = np.uint32(1); U2 = np.uint32(2); U3 = np.uint32(3)
    SHEPARD = bool(phys.shepard)
    DIFFUSION = phys.diffusion != "none"
    FOURTAKAS = phys.diffusion == "fourtakas"
    ANTUONO = phys.diffusion == "antuono"
    ARTIFICIAL = phys.viscosity == "artificial"
    LAMINAR = phys.viscosity in ("laminar", "sps")
    SPS = phys.viscosity == "sps"
    REPULSIVE = phys.boundary in ("lennard_jones", "monaghan_kajtar")
    MIRROR = REPULSIVE and bool(phys.wall_mirror)
    NO_SLIP = phys.wall_slip == "no_slip"
    XSPH = bool(phys.xsph)
    MORRIS = uses_morris(phys)
    MDBC = phys.boundary == "mdbc"
    MDBC_IMPERMEABLE = MDBC and NO_SLIP and phys.mdbc_continuity == "impermeable"
    PLANES = phys.planes > 0
    NPLANES = np.uint32(phys.planes)
    PBASE = np.uint32(P_PLANES); U6 = np.uint32(6); U4 = np.uint32(4); U5 = np.uint32(5)
    plane_force = make_wall_force("lennard_jones", F, jit) if phys.planes else None
    MIRROR_PLANES = PLANES and bool(phys.wall_mirror)
    UNION = phys.planes > 1
    plane_union = make_plane_union(phys, jit) if MIRROR_PLANES and UNION else None
    MOLTENI = phys.diffusion == "molteni"
    FERRARI = phys.diffusion == "ferrari"
    TBASE = np.uint32(P_PLANES + 6 * phys.planes); TN = np.uint32(HALF_SPACE_N)
    INV_DQ = F(1.0 / HALF_SPACE_DQ)
    BETA_MAX = F(6.0)  # Morris et al. cap 1.5 for one wall layer; the DBC layers fill the support: up to 1 + 2.5 / 0.5
    lay = aux_layout(phys)
    T0 = np.uint32(lay["tau"]); X0 = np.uint32(lay["xsph"])
    T1 = np.uint32(T0 + 1); T2 = np.uint32(T0 + 2); T3 = np.uint32(T0 + 3); T4 = np.uint32(T0 + 4)
    T5 = np.uint32(T0 + 5); X1 = np.uint32(X0 + 1); X2 = np.uint32(X0 + 2)
    G0 = np.uint32(lay["grad_rho"]); G1 = np.uint32(G0 + 1); G2 = np.uint32(G0 + 2)
    HALF = F(0.5)
    FLUID_K = np.uint8(FLUID)
    WALL_K = np.uint8(WALL)
    w, dw = make_kernel(phys.kernel, F, jit)
    pressure = make_tait(F, phys.gamma, jit)
    visc = make_viscosity(phys.viscosity, F, jit)
    laminar = make_laminar(F, jit)
    diffuse = make_diffusion(phys.diffusion, F, jit)
    wall_force = make_wall_force(phys.boundary, F, jit) if REPULSIVE else None

    def make_body(fluid_i):
        # fluid_i is a compile-time constant: the loop of a wall particle (dynamic boundaries: its
        # continuity sum over fluid neighbours) is compiled apart from the loop of a fluid particle
        def body(ctx, j, rx, ry, rz, r2, posm, velr, kind, arrays, acc):
            aux, pid, wgeo = arrays
            (ui, vi, wi, rhoi, pri, mi, inv_h, gnorm, wnorm, inv_rho0, B, c0, h, alpha, beta,
             eta2, dcoef, two_mu, hyd, gx, gy, gz, wall_k, wall_r, txx, txy, txz, tyy, tyz, tzz,
             grx, gry, grz) = ctx
            drho, ax, ay, az, shep, xs, ys, zs = acc
            fluid_j = kind[j] == FLUID_K
            if not fluid_j:
                if not fluid_i:
                    return acc
                if REPULSIVE:
                    # a wall particle pushes (and, no-slip, drags); with the mirror it also shows
                    # fluid particle i its own state, extended hydrostatically, in the SPH sums
                    mj = F(posm[j, U3])
                    f = wall_force(r2, mi, mj, wall_k, wall_r)
                    ax += f * rx; ay += f * ry; az += f * rz
                    if MIRROR:
                        r = math.sqrt(r2)
                        q = r * inv_h
                        fgrad = gnorm * dw(q) / r
                        du = ui - velr[j, U0]; dv = vi - velr[j, U1]; dwz = wi - velr[j, U2]
                        drho += mj * (du * rx + dv * ry + dwz * rz) * fgrad
                        # g . (x_k - x_i): p_k = p_i + rho_i g . (x_k - x_i), rho_k = rho_i (+ hydrostatic)
                        gr = -(gx * rx + gy * ry + gz * rz)
                        pk = pri + gr / rhoi
                        if pk < ZERO:
                            pk = ZERO
                        s = -mj * (pri + pk) * fgrad
                        ax += s * rx; ay += s * ry; az += s * rz
                        volk = mj / rhoi
                        if SHEPARD:
                            shep += volk * wnorm * w(q)
                        if DIFFUSION and not FOURTAKAS and not ANTUONO:
                            # Fourtakas: rho_k - rho_i less its hydrostatic part is zero; Antuono:
                            # the mirror's hydrostatic extension is (nearly) i's own linear field
                            drho += diffuse(rhoi, rhoi + hyd * gr, r, r2, fgrad, volk, dcoef, eta2, ZERO)
                    if NO_SLIP and (ARTIFICIAL or LAMINAR):
                        r = math.sqrt(r2)
                        fgrad = gnorm * dw(r * inv_h) / r
                        du = ui - velr[j, U0]; dv = vi - velr[j, U1]; dwz = wi - velr[j, U2]
                        if ARTIFICIAL:
                            s = -mj * visc(du * rx + dv * ry + dwz * rz, r2, rhoi, rhoi, h, c0, alpha, beta, eta2) * fgrad
                            ax += s * rx; ay += s * ry; az += s * rz
                        if LAMINAR:
                            k = laminar(r2, fgrad, mj, rhoi, rhoi, two_mu, eta2)
                            ax += k * du; ay += k * dv; az += k * dwz
                    return (drho, ax, ay, az, shep, xs, ys, zs)
            r = math.sqrt(r2)
            q = r * inv_h
            fgrad = gnorm * dw(q) / r
            mj = F(posm[j, U3]); rhoj = velr[j, U3]
            du = ui - velr[j, U0]; dv = vi - velr[j, U1]; dwz = wi - velr[j, U2]
            vr = du * rx + dv * ry + dwz * rz
            vc = vr
            if MDBC_IMPERMEABLE and fluid_i and not fluid_j and kind[j] == WALL_K:
                # the no-slip wall shows s = -v_g (the viscous terms need it), a mirror whose
                # divergence is not zero where the flow speeds up along the wall: the continuity
                # equation sees the impermeable mirror 2 (s.n) n - s (v_g with its normal part
                # reversed), i.e. v_i - s plus twice s's tangential part
                pj = np.uint32(pid[j])
                if wgeo[pj, U3] > ZERO:
                    nx = wgeo[pj, U0]; ny = wgeo[pj, U1]; nz = wgeo[pj, U2]
                    su = velr[j, U0]; sv = velr[j, U1]; sw = velr[j, U2]
                    vc += TWO * ((su * rx + sv * ry + sw * rz)
                                 - (su * nx + sv * ny + sw * nz) * (nx * rx + ny * ry + nz * rz))
            drho += mj * vc * fgrad
            if fluid_i:
                volj = mj / rhoj
                wq = ZERO
                if SHEPARD or XSPH:
                    wq = wnorm * w(q)
                if SHEPARD:
                    shep += volj * wq
                pij = pri + pressure(rhoj, inv_rho0, B) / (rhoj * rhoj)
                if ARTIFICIAL:
                    if fluid_j or NO_SLIP:
                        pij += visc(vr, r2, rhoi, rhoj, h, c0, alpha, beta, eta2)
                s = -mj * pij * fgrad
                ax += s * rx; ay += s * ry; az += s * rz
                if LAMINAR:
                    if fluid_j or NO_SLIP:
                        k = laminar(r2, fgrad, mj, rhoi, rhoj, two_mu, eta2)
                        if MORRIS and not fluid_j:
                            # the wall velocity extrapolated through the wall (Morris et al. 1997):
                            # v_ij = beta (v_i - v_wall), beta = min(1.5, 1 + d_wall / d_fluid)
                            pj = np.uint32(pid[j])
                            d_b = wgeo[pj, U3]
                            d_a = wgeo[pj, U0] * rx + wgeo[pj, U1] * ry + wgeo[pj, U2] * rz - d_b
                            beta = ONE
                            if d_b > ZERO:
                                beta = BETA_MAX
                                if d_a > d_b / (BETA_MAX - ONE):
                                    beta = ONE + d_b / d_a
                            k *= beta
                        ax += k * du; ay += k * dv; az += k * dwz
                if SPS:
                    # sum_j m_j (tau_i/rho_i^2 + tau_j/rho_j^2) . grad_i W, tau/rho stored per particle
                    ir = ONE / rhoj
                    sxx = txx + aux[j, T0] * ir; sxy = txy + aux[j, T1] * ir; sxz = txz + aux[j, T2] * ir
                    syy = tyy + aux[j, T3] * ir; syz = tyz + aux[j, T4] * ir; szz = tzz + aux[j, T5] * ir
                    g = mj * fgrad
                    ax += g * (sxx * rx + sxy * ry + sxz * rz)
                    ay += g * (sxy * rx + syy * ry + syz * rz)
                    az += g * (sxz * rx + syz * ry + szz * rz)
                if DIFFUSION and fluid_j:
                    rho_h = ZERO
                    if FOURTAKAS:
                        # hydrostatic part of rho_j - rho_i, linearised: -rho0 (g . x_ij) / c0^2
                        rho_h = -hyd * (gx * rx + gy * ry + gz * rz)
                    if ANTUONO:
                        # linear part of rho_j - rho_i: (<grad rho>_i + <grad rho>_j) . (x_j - x_i) / 2
                        rho_h = -HALF * ((grx + aux[j, G0]) * rx + (gry + aux[j, G1]) * ry + (grz + aux[j, G2]) * rz)
                    drho += diffuse(rhoi, rhoj, r, r2, fgrad, volj, dcoef, eta2, rho_h)
                if XSPH and fluid_j:
                    cx = TWO * mj / (rhoi + rhoj) * wq
                    xs -= cx * du; ys -= cx * dv; zs -= cx * dwz
            return (drho, ax, ay, az, shep, xs, ys, zs)
        return jit(body)

    gather_fluid = make_gather(phys, make_body(True), jit)
    gather_wall = make_gather(phys, make_body(False), jit)

    def force_particle(i, posm, velr, kind, cellid, offset, gridn, prm, aux, pid, wgeo, acc):
        fluid_i = kind[i] == FLUID_K
        if REPULSIVE and not fluid_i:
            # walls of a repulsive model are fixed and carry no SPH state
            acc[i, U0] = ZERO; acc[i, U1] = ZERO; acc[i, U2] = ZERO; acc[i, U3] = ZERO
            return
        if MDBC and not fluid_i:
            if wgeo[np.uint32(pid[i]), U3] > ZERO:
                # an mDBC wall particle: its density comes from its ghost node (the mDBC pass)
                acc[i, U0] = ZERO; acc[i, U1] = ZERO; acc[i, U2] = ZERO; acc[i, U3] = ZERO
                return
        mi = F(posm[i, U3])
        ui = velr[i, U0]; vi = velr[i, U1]; wi = velr[i, U2]; rhoi = velr[i, U3]
        inv_rho0 = prm[P_INV_RHO0]; B = prm[P_B]
        pri = pressure(rhoi, inv_rho0, B) / (rhoi * rhoi)
        txx = ZERO; txy = ZERO; txz = ZERO; tyy = ZERO; tyz = ZERO; tzz = ZERO
        if SPS:
            ir = ONE / rhoi
            txx = aux[i, T0] * ir; txy = aux[i, T1] * ir; txz = aux[i, T2] * ir
            tyy = aux[i, T3] * ir; tyz = aux[i, T4] * ir; tzz = aux[i, T5] * ir
        gx = ZERO; gy = ZERO; gz = ZERO
        if FOURTAKAS or MIRROR:
            gx = prm[P_GX]; gy = prm[P_GY]; gz = prm[P_GZ]
        grx = ZERO; gry = ZERO; grz = ZERO
        if ANTUONO:
            grx = aux[i, G0]; gry = aux[i, G1]; grz = aux[i, G2]
        ctx = (ui, vi, wi, rhoi, pri, mi, prm[P_INV_H], prm[P_GNORM], prm[P_WNORM],
               inv_rho0, B, prm[P_C0], prm[P_H], prm[P_ALPHA], prm[P_BETA], prm[P_ETA2], prm[P_DHC0],
               prm[P_TWO_MU], prm[P_HYD], gx, gy, gz, prm[P_WALL_K], prm[P_WALL_R],
               txx, txy, txz, tyy, tyz, tzz, grx, gry, grz)
        zero8 = (ZERO, ZERO, ZERO, ZERO, ZERO, ZERO, ZERO, ZERO)
        if fluid_i:
            drho, ax, ay, az, shep, xs, ys, zs = gather_fluid(
                i, posm, velr, kind, (aux, pid, wgeo), cellid, offset, gridn, prm, ctx, zero8)
        else:
            drho, ax, ay, az, shep, xs, ys, zs = gather_wall(
                i, posm, velr, kind, (aux, pid, wgeo), cellid, offset, gridn, prm, ctx, zero8)
        if fluid_i:
            pax = ZERO; pay = ZERO; paz = ZERO
            if PLANES:
                # analytic planes (GPUSPH's planes): a_i = f(d) d n within r0 of each plane,
                # d the distance in front of it (a particle behind a plane is not pushed); with
                # the mirror, the half-space behind a plane within 2h fills the kernel
                # (gsph.physics.boundaries.half_space_tables)
                pk = prm[P_PLANE_K]; pr = prm[P_PLANE_R]
                xi = posm[i, U0]; yi = posm[i, U1]; zi = posm[i, U2]
                if MIRROR_PLANES:
                    reach = TWO * prm[P_H]; sq = prm[P_INV_H] * INV_DQ
                    gx = prm[P_GX]; gy = prm[P_GY]; gz = prm[P_GZ]
                near = U0
                k = U0
                while k < NPLANES:
                    b = np.uint32(PBASE + k * U6)
                    nx = prm[np.uint32(b + U3)]; ny = prm[np.uint32(b + U4)]; nz = prm[np.uint32(b + U5)]
                    dist = (F(xi - prm[b]) * nx + F(yi - prm[np.uint32(b + U1)]) * ny
                            + F(zi - prm[np.uint32(b + U2)]) * nz)
                    if dist > ZERO and dist < pr:
                        f = plane_force(dist * dist, mi, mi, pk, pr) * dist
                        pax += f * nx; pay += f * ny; paz += f * nz
                    if MIRROR_PLANES:
                        if dist > ZERO and dist < reach:
                            near = np.uint32(near + U1)
                            u = dist * sq
                            t0 = np.uint32(u)
                            fr = u - F(t0)
                            t = np.uint32(TBASE + t0)
                            gam = prm[t] + fr * (prm[np.uint32(t + U1)] - prm[t]); t = np.uint32(t + TN)
                            Gam = prm[t] + fr * (prm[np.uint32(t + U1)] - prm[t]); t = np.uint32(t + TN)
                            mnn = prm[t] + fr * (prm[np.uint32(t + U1)] - prm[t]); t = np.uint32(t + TN)
                            dfe = prm[t] + fr * (prm[np.uint32(t + U1)] - prm[t])
                            gn = gx * nx + gy * ny + gz * nz
                            # -(1/rho_i) int (p_i + p_k) grad W dV, p_k = p_i + rho_i g . (x - x_i):
                            # (2 p_i / rho_i) Gamma n - m_nn (g . n) n - gamma g_t (never a pull)
                            an = TWO * pri * rhoi * Gam - mnn * gn + gam * gn
                            if an < ZERO:
                                an = ZERO
                            ax += an * nx - gam * gx; ay += an * ny - gam * gy; az += an * nz - gam * gz
                            # continuity with the resting plane, Shepard share, diffusion towards
                            # the hydrostatic mirror density rho_i + rho0/c0^2 g . (x - x_i)
                            drho -= rhoi * Gam * (ui * nx + vi * ny + wi * nz)
                            if SHEPARD:
                                shep += gam
                            if MOLTENI:
                                drho -= TWO * prm[P_DHC0] * prm[P_HYD] * gn * Gam
                            if FERRARI:
                                drho += prm[P_DHC0] * prm[P_HYD] * gn * dfe
                    k = np.uint32(k + U1)
                if MIRROR_PLANES and UNION:
                    if near > U1:
                        # an edge or a corner: the half-spaces overlap; add (union - sum)
                        (dgam, Gx, Gy, Gz, Mx, My, Mz, sB, sC) = plane_union(xi, yi, zi, prm, gx, gy, gz)
                        c2 = TWO * pri * rhoi
                        ax -= c2 * Gx + Mx; ay -= c2 * Gy + My; az -= c2 * Gz + Mz
                        drho += rhoi * (ui * Gx + vi * Gy + wi * Gz)
                        if SHEPARD:
                            shep += dgam
                        if MOLTENI:
                            drho += TWO * prm[P_DHC0] * prm[P_HYD] * sB
                        if FERRARI:
                            drho += prm[P_DHC0] * prm[P_HYD] * sC
            if SHEPARD:
                shep += mi / rhoi * prm[P_WSELF]
                inv = ONE / shep
                drho *= inv; ax *= inv; ay *= inv; az *= inv
            ax += pax; ay += pay; az += paz
            ax += prm[P_GX]; ay += prm[P_GY]; az += prm[P_GZ]
            if XSPH:
                eps = prm[P_XSPH]
                aux[i, X0] = eps * xs; aux[i, X1] = eps * ys; aux[i, X2] = eps * zs
        else:
            ax = ZERO; ay = ZERO; az = ZERO
            if XSPH:
                aux[i, X0] = ZERO; aux[i, X1] = ZERO; aux[i, X2] = ZERO
        acc[i, U0] = ax; acc[i, U1] = ay; acc[i, U2] = az; acc[i, U3] = drho

    return jit(force_particle)


def make_strain_particle(phys, jit=_plain):
    """SPS pass before the forces: the velocity gradient of particle i, then its stress tau/rho
    (Dalrymple & Rogers 2006) into aux[i, tau ...]. grad v_i = -sum_j V_j (v_i - v_j) (x) grad_i W."""
    F = phys.float_type
    ZERO = F(0.0)
    U0 = np.uint32(0); U1 = np.uint32(1); U2 = np.uint32(2); U3 = np.uint32(3)
    T0 = np.uint32(aux_layout(phys)["tau"])
    FLUID_K = np.uint8(FLUID)
    REPULSIVE = phys.boundary in ("lennard_jones", "monaghan_kajtar")
    w, dw = make_kernel(phys.kernel, F, jit)
    stress = make_sps_stress(F, jit)

    def body(ctx, j, rx, ry, rz, r2, posm, velr, kind, aux, acc):
        ui, vi, wi, inv_h, gnorm = ctx
        if REPULSIVE:
            if kind[j] != FLUID_K:
                return acc
        r = math.sqrt(r2)
        c = -F(posm[j, U3]) / velr[j, U3] * gnorm * dw(r * inv_h) / r
        du = c * (ui - velr[j, U0]); dv = c * (vi - velr[j, U1]); dwz = c * (wi - velr[j, U2])
        a0, a1, a2, a3, a4, a5, a6, a7, a8 = acc
        return (a0 + du * rx, a1 + du * ry, a2 + du * rz, a3 + dv * rx, a4 + dv * ry, a5 + dv * rz,
                a6 + dwz * rx, a7 + dwz * ry, a8 + dwz * rz)

    gather = make_gather(phys, jit(body), jit)

    def strain_particle(i, posm, velr, kind, cellid, offset, gridn, prm, aux):
        if kind[i] != FLUID_K:
            aux[i, T0] = ZERO; aux[i, np.uint32(T0 + U1)] = ZERO; aux[i, np.uint32(T0 + U2)] = ZERO
            aux[i, np.uint32(T0 + U3)] = ZERO; aux[i, np.uint32(T0 + np.uint32(4))] = ZERO
            aux[i, np.uint32(T0 + np.uint32(5))] = ZERO
            return
        ctx = (velr[i, U0], velr[i, U1], velr[i, U2], prm[P_INV_H], prm[P_GNORM])
        g = gather(i, posm, velr, kind, aux, cellid, offset, gridn, prm, ctx,
                   (ZERO, ZERO, ZERO, ZERO, ZERO, ZERO, ZERO, ZERO, ZERO))
        t = stress(g[0], g[1], g[2], g[3], g[4], g[5], g[6], g[7], g[8], prm[P_SMAG], prm[P_BLIN])
        aux[i, T0] = t[0]; aux[i, np.uint32(T0 + U1)] = t[1]; aux[i, np.uint32(T0 + U2)] = t[2]
        aux[i, np.uint32(T0 + U3)] = t[3]; aux[i, np.uint32(T0 + np.uint32(4))] = t[4]
        aux[i, np.uint32(T0 + np.uint32(5))] = t[5]

    return jit(strain_particle)


def make_density_gradient_particle(phys, jit=_plain):
    """Antuono's diffusion, the pass before the forces: the renormalised density gradient of
    fluid particle i into aux[i, grad_rho ...] (Antuono et al. 2010; Randles & Libersky 1996):
    <grad rho>_i = A^-1 b, b = sum_j V_j (rho_j - rho_i) grad_i W_ij, A = sum_j V_j grad_i W_ij
    (x) (x_j - x_i) = -sum_j V_j fgrad x_ij (x) x_ij (symmetric), over the fluid neighbours: a
    linear density field gives its exact gradient, also where the free surface cuts the kernel.
    Where A is ill-conditioned (|det A| below a fraction of a full support's: a splash, a lone
    particle) the gradient is b, uncorrected. Walls hold zero (the diffusion is fluid-fluid)."""
    from .physics.correction import GRADIENT_DET_FRACTION, make_det3

    F = phys.float_type
    ZERO = F(0.0)
    U0 = np.uint32(0); U1 = np.uint32(1); U2 = np.uint32(2); U3 = np.uint32(3)
    G0 = np.uint32(aux_layout(phys)["grad_rho"]); G1 = np.uint32(G0 + U1); G2 = np.uint32(G0 + U2)
    FLUID_K = np.uint8(FLUID)
    THREE_D = phys.dim == 3
    # a full support gives A = I (the kernel's normalisation): det 1
    LIMIT = F(GRADIENT_DET_FRACTION)
    _, dw = make_kernel(phys.kernel, F, jit)
    det3 = make_det3(F, jit)

    def body(ctx, j, rx, ry, rz, r2, posm, velr, kind, aux, acc):
        rhoi, inv_h, gnorm = ctx
        if kind[j] != FLUID_K:
            return acc
        r = math.sqrt(r2)
        # V_j grad_i W = c (x_i - x_j)
        c = F(posm[j, U3]) / velr[j, U3] * gnorm * dw(r * inv_h) / r
        d = velr[j, U3] - rhoi
        b0, b1, b2, a11, a12, a13, a22, a23, a33 = acc
        return (b0 + c * d * rx, b1 + c * d * ry, b2 + c * d * rz,
                a11 - c * rx * rx, a12 - c * rx * ry, a13 - c * rx * rz,
                a22 - c * ry * ry, a23 - c * ry * rz, a33 - c * rz * rz)

    gather = make_gather(phys, jit(body), jit)

    def density_gradient_particle(i, posm, velr, kind, cellid, offset, gridn, prm, aux):
        if kind[i] != FLUID_K:
            aux[i, G0] = ZERO; aux[i, G1] = ZERO; aux[i, G2] = ZERO
            return
        b0, b1, b2, a11, a12, a13, a22, a23, a33 = gather(
            i, posm, velr, kind, aux, cellid, offset, gridn, prm, (velr[i, U3], prm[P_INV_H], prm[P_GNORM]),
            (ZERO, ZERO, ZERO, ZERO, ZERO, ZERO, ZERO, ZERO, ZERO))
        g0 = b0; g1 = b1; g2 = b2
        if THREE_D:
            det = det3(a11, a12, a13, a12, a22, a23, a13, a23, a33)
            if abs(det) >= LIMIT:
                # A symmetric: A^-1 = cofactors / det
                c11 = a22 * a33 - a23 * a23; c12 = a13 * a23 - a12 * a33; c13 = a12 * a23 - a13 * a22
                c22 = a11 * a33 - a13 * a13; c23 = a12 * a13 - a11 * a23; c33 = a11 * a22 - a12 * a12
                g0 = (c11 * b0 + c12 * b1 + c13 * b2) / det
                g1 = (c12 * b0 + c22 * b1 + c23 * b2) / det
                g2 = (c13 * b0 + c23 * b1 + c33 * b2) / det
        else:
            det = a11 * a22 - a12 * a12
            if abs(det) >= LIMIT:
                g0 = (a22 * b0 - a12 * b1) / det
                g1 = (a11 * b1 - a12 * b0) / det
        aux[i, G0] = g0; aux[i, G1] = g1; aux[i, G2] = g2

    return jit(density_gradient_particle)


def make_shepard_density(phys, jit=_plain):
    """Shepard density re-initialisation of fluid particle i into rho_out[i]:
    rho_i = sum_j m_j W_ij / sum_j (m_j / rho_j) W_ij, i itself included (walls copy their rho)."""
    F = phys.float_type
    ZERO = F(0.0)
    U3 = np.uint32(3)
    FLUID_K = np.uint8(FLUID)
    REPULSIVE = phys.boundary in ("lennard_jones", "monaghan_kajtar")
    w, dw = make_kernel(phys.kernel, F, jit)

    def body(ctx, j, rx, ry, rz, r2, posm, velr, kind, aux, acc):
        inv_h, wnorm = ctx
        if REPULSIVE:
            if kind[j] != FLUID_K:
                return acc
        mw = F(posm[j, U3]) * wnorm * w(math.sqrt(r2) * inv_h)
        return (acc[0] + mw, acc[1] + mw / velr[j, U3])

    gather = make_gather(phys, jit(body), jit)

    def shepard_density(i, posm, velr, kind, cellid, offset, gridn, prm, aux, rho_out):
        rhoi = velr[i, U3]
        if kind[i] != FLUID_K:
            rho_out[i] = rhoi
            return
        s = gather(i, posm, velr, kind, aux, cellid, offset, gridn, prm, (prm[P_INV_H], prm[P_WNORM]),
                   (ZERO, ZERO))
        mw = F(posm[i, U3]) * prm[P_WSELF]
        rho_out[i] = (s[0] + mw) / (s[1] + mw / rhoi)

    return jit(shepard_density)


def make_mls_density(phys, jit=_plain):
    """MLS density re-initialisation of fluid particle i into rho_out[i] (Dilts 1999; Colagrossi
    & Landrini 2003; gsph.physics.correction): rho_i = sum_j m_j W_ij (beta . p_ij) with the
    first-order correction beta = A^-1 e_1, A = sum_j V_j W_ij p_ij p_ij^T, p_ij = (1, x_ij / h),
    i itself included; Shepard where A is ill-conditioned (walls copy their rho)."""
    from .physics.correction import make_det3, make_det4, mls_det_limit

    F = phys.float_type
    ZERO = F(0.0)
    U3 = np.uint32(3)
    FLUID_K = np.uint8(FLUID)
    REPULSIVE = phys.boundary in ("lennard_jones", "monaghan_kajtar")
    THREE_D = phys.dim == 3
    LIMIT = F(mls_det_limit(phys.kernel, phys.dim))
    w, dw = make_kernel(phys.kernel, F, jit)
    det3 = make_det3(F, jit)
    det4 = make_det4(F, jit)

    def body2(ctx, j, rx, ry, rz, r2, posm, velr, kind, aux, acc):
        inv_h, wnorm = ctx
        if REPULSIVE:
            if kind[j] != FLUID_K:
                return acc
        mw = F(posm[j, U3]) * wnorm * w(math.sqrt(r2) * inv_h)
        vw = mw / velr[j, U3]
        x = rx * inv_h; y = ry * inv_h
        b0, b1, b2, a11, a12, a13, a22, a23, a33 = acc
        return (b0 + mw, b1 + mw * x, b2 + mw * y, a11 + vw, a12 + vw * x, a13 + vw * y,
                a22 + vw * x * x, a23 + vw * x * y, a33 + vw * y * y)

    def body3(ctx, j, rx, ry, rz, r2, posm, velr, kind, aux, acc):
        inv_h, wnorm = ctx
        if REPULSIVE:
            if kind[j] != FLUID_K:
                return acc
        mw = F(posm[j, U3]) * wnorm * w(math.sqrt(r2) * inv_h)
        vw = mw / velr[j, U3]
        x = rx * inv_h; y = ry * inv_h; z = rz * inv_h
        b0, b1, b2, b3, a11, a12, a13, a14, a22, a23, a24, a33, a34, a44 = acc
        return (b0 + mw, b1 + mw * x, b2 + mw * y, b3 + mw * z,
                a11 + vw, a12 + vw * x, a13 + vw * y, a14 + vw * z,
                a22 + vw * x * x, a23 + vw * x * y, a24 + vw * x * z,
                a33 + vw * y * y, a34 + vw * y * z, a44 + vw * z * z)

    if THREE_D:
        gather = make_gather(phys, jit(body3), jit)
        zero = (ZERO,) * 14
    else:
        gather = make_gather(phys, jit(body2), jit)
        zero = (ZERO,) * 9

    def mls_density(i, posm, velr, kind, cellid, offset, gridn, prm, aux, rho_out):
        rhoi = velr[i, U3]
        if kind[i] != FLUID_K:
            rho_out[i] = rhoi
            return
        s = gather(i, posm, velr, kind, aux, cellid, offset, gridn, prm, (prm[P_INV_H], prm[P_WNORM]), zero)
        mw = F(posm[i, U3]) * prm[P_WSELF]
        vw = mw / rhoi
        if THREE_D:
            b0, b1, b2, b3, a11, a12, a13, a14, a22, a23, a24, a33, a34, a44 = s
            a11 += vw; b0 += mw
            # first row of the cofactors of the symmetric A
            c1 = det3(a22, a23, a24, a23, a33, a34, a24, a34, a44)
            c2 = -det3(a12, a23, a24, a13, a33, a34, a14, a34, a44)
            c3 = det3(a12, a22, a24, a13, a23, a34, a14, a24, a44)
            c4 = -det3(a12, a22, a23, a13, a23, a33, a14, a24, a34)
            det = a11 * c1 + a12 * c2 + a13 * c3 + a14 * c4
            if abs(det) >= LIMIT:
                rho_out[i] = (c1 * b0 + c2 * b1 + c3 * b2 + c4 * b3) / det
            else:
                rho_out[i] = b0 / a11
        else:
            b0, b1, b2, a11, a12, a13, a22, a23, a33 = s
            a11 += vw; b0 += mw
            c1 = a22 * a33 - a23 * a23
            c2 = a13 * a23 - a12 * a33
            c3 = a12 * a23 - a13 * a22
            det = a11 * c1 + a12 * c2 + a13 * c3
            if abs(det) >= LIMIT:
                rho_out[i] = (c1 * b0 + c2 * b1 + c3 * b2) / det
            else:
                rho_out[i] = b0 / a11

    return jit(mls_density)


def make_point_cell(phys, jit=_plain):
    """point_cell(x, y, z, gridf, gridn): the cell (x fastest) of a point, clamped into the grid
    (a slab of the global grid under MPI, see make_cell_of)."""
    U0 = np.uint32(0); U1 = np.uint32(1); U2 = np.uint32(2); U3 = np.uint32(3); U4 = np.uint32(4)
    F = phys.float_type
    THREE_D = phys.dim == 3
    I0 = np.int32(0); I1 = np.int32(1)
    cell_coordinate = make_cell_coordinate(F, jit)

    def point_cell(x, y, z, gridf, gridn):
        nx = np.int32(gridn[U0]); ny = np.int32(gridn[U1]); nz = np.int32(gridn[U2])
        fx = (x - gridf[0]) * gridf[3]
        fy = (y - gridf[1]) * gridf[4]
        cx = cell_coordinate(fx, np.int32(gridn[U4])) - np.int32(gridn[U3])
        cx = np.int32(min(max(cx, I0), nx - I1))
        cy = cell_coordinate(fy, ny)
        cz = I0
        if THREE_D:
            cz = cell_coordinate((z - gridf[2]) * gridf[5], nz)
        return np.uint32((cz * ny + cy) * nx + cx)

    return jit(point_cell)


def make_mdbc_wall(phys, jit=_plain):
    """mDBC (English et al. 2021, as DualSPHysics; gsph.physics.correction): for wall particle i
    with a normal n and depth d (wgeo, by particle id) the ghost node x_g = x_i + 2 d n lies in
    the fluid, mirrored across the wall surface; the fluid around it gives the wall density
    (first order, or Shepard where |det A| < 1e-3; rho0 without fluid; kept >= rho0 as the
    dynamic walls are, so that walls never pull fluid in), written into velr[i, rho], and the
    velocity the wall shows the fluid into velr[i, u v w] (as DualSPHysics does): no-slip -v_g,
    free-slip v_g with its normal part reversed (v_g: the Shepard velocity at the ghost node).
    Fixed walls (kind 1: the tank and [[solids]] boxes, whose velocity is zero) with a normal,
    and the particles of floating bodies (kind 2, normals from the shape turned with the body,
    gsph.scene.floating): their density only, the velocity they show stays the body's own
    (DualSPHysics' default slip mode for mDBC); other boundary particles stay dynamic."""
    from .physics.correction import MDBC_DET_LIMIT, make_det3, make_det4

    F = phys.float_type
    ZERO = F(0.0); ONE = F(1.0); TWO = F(2.0)
    U0 = np.uint32(0); U1 = np.uint32(1); U2 = np.uint32(2); U3 = np.uint32(3)
    FLUID_K = np.uint8(FLUID)
    WALL_K = np.uint8(WALL)
    MOVING_K = np.uint8(MOVING)
    THREE_D = phys.dim == 3
    PX = bool(phys.periodic_x)
    PY = bool(phys.periodic_y)
    NO_SLIP = phys.wall_slip == "no_slip"
    LIMIT = F(MDBC_DET_LIMIT)
    w, dw = make_kernel(phys.kernel, F, jit)
    det3 = make_det3(F, jit)
    det4 = make_det4(F, jit)
    point_cell = make_point_cell(phys, jit)

    # (rx, ry, rz) = x_g - x_j; grad_g W = fg (rx, ry, rz)
    def body2(ctx, j, rx, ry, rz, r2, posm, velr, kind, aux, acc):
        inv_h, wnorm, gnorm = ctx
        if kind[j] != FLUID_K:
            return acc
        r = math.sqrt(r2)
        q = r * inv_h
        m = F(posm[j, U3])
        mw = m * wnorm * w(q)
        mg = m * gnorm * dw(q) / r
        ir = ONE / velr[j, U3]
        vw = mw * ir; vg = mg * ir
        vfx = vg * rx; vfy = vg * ry
        (b0, b1, b2, a11, a12, a13, a21, a22, a23, a31, a32, a33, su, sv) = acc
        return (b0 + mw, b1 + mg * rx, b2 + mg * ry,
                a11 + vw, a12 + rx * vw, a13 + ry * vw,
                a21 + vfx, a22 + rx * vfx, a23 + ry * vfx,
                a31 + vfy, a32 + rx * vfy, a33 + ry * vfy,
                su + vw * velr[j, U0], sv + vw * velr[j, U1])

    def body3(ctx, j, rx, ry, rz, r2, posm, velr, kind, aux, acc):
        inv_h, wnorm, gnorm = ctx
        if kind[j] != FLUID_K:
            return acc
        r = math.sqrt(r2)
        q = r * inv_h
        m = F(posm[j, U3])
        mw = m * wnorm * w(q)
        mg = m * gnorm * dw(q) / r
        ir = ONE / velr[j, U3]
        vw = mw * ir; vg = mg * ir
        vfx = vg * rx; vfy = vg * ry; vfz = vg * rz
        (b0, b1, b2, b3, a11, a12, a13, a14, a21, a22, a23, a24, a31, a32, a33, a34,
         a41, a42, a43, a44, su, sv, sw) = acc
        return (b0 + mw, b1 + mg * rx, b2 + mg * ry, b3 + mg * rz,
                a11 + vw, a12 + rx * vw, a13 + ry * vw, a14 + rz * vw,
                a21 + vfx, a22 + rx * vfx, a23 + ry * vfx, a24 + rz * vfx,
                a31 + vfy, a32 + rx * vfy, a33 + ry * vfy, a34 + rz * vfy,
                a41 + vfz, a42 + rx * vfz, a43 + ry * vfz, a44 + rz * vfz,
                su + vw * velr[j, U0], sv + vw * velr[j, U1], sw + vw * velr[j, U2])

    if THREE_D:
        walk = make_walk(phys, jit(body3), jit)
        zero = (ZERO,) * 23
    else:
        walk = make_walk(phys, jit(body2), jit)
        zero = (ZERO,) * 14

    def wrap(x, lo, hi):
        if x >= hi:
            return x - (hi - lo)
        if x < lo:
            return x + (hi - lo)
        return x

    wrap = jit(wrap)

    def mdbc_wall(i, posm, velr, kind, offset, gridn, gridf, prm, pid, wgeo, aux):
        ki = kind[i]
        if ki != WALL_K and ki != MOVING_K:
            return
        p = np.uint32(pid[i])
        d = wgeo[p, U3]
        if not d > ZERO:
            return
        nx = wgeo[p, U0]; ny = wgeo[p, U1]; nz = wgeo[p, U2]
        dx = TWO * d * nx; dy = TWO * d * ny; dz = TWO * d * nz   # ghost node - wall particle
        xg = posm[i, U0] + dx; yg = posm[i, U1] + dy; zg = posm[i, U2] + dz
        # x wraps over the periodic box (gridf[9:11]), except on a rank's slab (gridn[5] = 1),
        # whose halo columns hold the shifted images (gsph.decomp: the halo is wide enough)
        if PX and gridn[np.uint32(5)] == U0:
            xg = wrap(xg, gridf[9], gridf[10])
        if PY:
            yg = wrap(yg, gridf[1], gridf[7])
        c = point_cell(xg, yg, zg, gridf, gridn)
        ctx = (prm[P_INV_H], prm[P_WNORM], prm[P_GNORM])
        s = walk(xg, yg, zg, c, posm, velr, kind, aux, offset, gridn, prm, ctx, zero)
        rho0 = prm[P_RHO0]
        rho = rho0
        ug = ZERO; vg = ZERO; wg = ZERO
        if THREE_D:
            (b0, b1, b2, b3, a11, a12, a13, a14, a21, a22, a23, a24, a31, a32, a33, a34,
             a41, a42, a43, a44, su, sv, sw) = s
            if a11 > ZERO:
                det = det4(a11, a12, a13, a14, a21, a22, a23, a24, a31, a32, a33, a34, a41, a42, a43, a44)
                if abs(det) >= LIMIT:
                    # Cramer: (rho_g, -grad rho) = A^-1 b
                    rg = det4(b0, a12, a13, a14, b1, a22, a23, a24, b2, a32, a33, a34, b3, a42, a43, a44)
                    gx = det4(a11, b0, a13, a14, a21, b1, a23, a24, a31, b2, a33, a34, a41, b3, a43, a44)
                    gy = det4(a11, a12, b0, a14, a21, a22, b1, a24, a31, a32, b2, a34, a41, a42, b3, a44)
                    gz = det4(a11, a12, a13, b0, a21, a22, a23, b1, a31, a32, a33, b2, a41, a42, a43, b3)
                    # rho_b = rho_g + grad rho . (x_b - x_g) = (rg + (gx dx + gy dy + gz dz)) / det
                    rho = (rg + gx * dx + gy * dy + gz * dz) / det
                else:
                    rho = b0 / a11
                ug = su / a11; vg = sv / a11; wg = sw / a11
        else:
            (b0, b1, b2, a11, a12, a13, a21, a22, a23, a31, a32, a33, su, sv) = s
            if a11 > ZERO:
                det = det3(a11, a12, a13, a21, a22, a23, a31, a32, a33)
                if abs(det) >= LIMIT:
                    rg = det3(b0, a12, a13, b1, a22, a23, b2, a32, a33)
                    gx = det3(a11, b0, a13, a21, b1, a23, a31, b2, a33)
                    gy = det3(a11, a12, b0, a21, a22, b1, a31, a32, b2)
                    rho = (rg + gx * dx + gy * dy) / det
                else:
                    rho = b0 / a11
                ug = su / a11; vg = sv / a11
        velr[i, U3] = max(rho, rho0)
        if ki == MOVING_K:
            return
        if NO_SLIP:
            velr[i, U0] = -ug; velr[i, U1] = -vg; velr[i, U2] = -wg
        else:
            vn = ug * nx + vg * ny + wg * nz
            velr[i, U0] = ug - TWO * vn * nx; velr[i, U1] = vg - TWO * vn * ny; velr[i, U2] = wg - TWO * vn * nz

    return jit(mdbc_wall)


def make_set_density(phys, jit=_plain):
    U3 = np.uint32(3)

    def set_density(i, velr, rho):
        velr[i, U3] = rho[i]

    return jit(set_density)


def make_aux_move(phys, column: str, jit=_plain):
    """Moves fluid particle i by `scale` times the three aux columns of `column`
    (aux_layout): 'xsph', the XSPH correction from the last force pass (scale dt), or
    'shift', the particle shift of make_shift_particle (scale 1)."""
    U0 = np.uint32(0); U1 = np.uint32(1); U2 = np.uint32(2)
    X0 = np.uint32(aux_layout(phys)[column])
    X1 = np.uint32(X0 + 1); X2 = np.uint32(X0 + 2)
    FLUID_K = np.uint8(FLUID)

    def aux_move(i, posm, kind, aux, scale):
        if kind[i] == FLUID_K:
            posm[i, U0] += scale * aux[i, X0]
            posm[i, U1] += scale * aux[i, X1]
            posm[i, U2] += scale * aux[i, X2]

    return jit(aux_move)


def make_shift_particle(phys, jit=_plain):
    """Particle shifting (Lind et al. 2012) of fluid particle i into aux[i, shift ...], from the
    positions at the end of the step: dr_i = -A h |v_i| dt grad C_i with the concentration
    gradient grad C_i = sum_j V_j (1 + R (W_ij / W(dp))^4) grad_i W_ij (R = 0.2: Monaghan's tensile
    term, which also parts particles that pair up). At the free surface, where the divergence of
    position div r_i = -sum_j V_j r_ij . grad_i W_ij falls below the threshold, only the part
    along the surface is kept (normal n = -grad C / |grad C| from the plain kernel sum); half a
    unit below it, in splashes, none. Wall particles count as neighbours (their layers fill the
    kernel) but do not move. make_aux_move(phys, 'shift') then applies the shifts."""
    F = phys.float_type
    ZERO = F(0.0); ONE = F(1.0); HALF = F(0.5); TINY = F(1e-30)
    R = F(0.2)
    U0 = np.uint32(0); U1 = np.uint32(1); U2 = np.uint32(2); U3 = np.uint32(3)
    S0 = np.uint32(aux_layout(phys)["shift"])
    S1 = np.uint32(S0 + U1); S2 = np.uint32(S0 + U2)
    FLUID_K = np.uint8(FLUID)
    REPULSIVE = phys.boundary in ("lennard_jones", "monaghan_kajtar")
    w, dw = make_kernel(phys.kernel, F, jit)

    def body(ctx, j, rx, ry, rz, r2, posm, velr, kind, aux, acc):
        inv_h, gnorm, inv_wdp = ctx
        if REPULSIVE:
            if kind[j] != FLUID_K:
                return acc
        r = math.sqrt(r2)
        q = r * inv_h
        gw = F(posm[j, U3]) / velr[j, U3] * gnorm * dw(q) / r   # V_j grad_i W_ij = gw (rx, ry, rz)
        wr = w(q) * inv_wdp
        wr2 = wr * wr
        t = (ONE + R * wr2 * wr2) * gw
        a0, a1, a2, a3, a4, a5, a6 = acc
        return (a0 + t * rx, a1 + t * ry, a2 + t * rz, a3 + gw * rx, a4 + gw * ry, a5 + gw * rz, a6 - gw * r2)

    gather = make_gather(phys, jit(body), jit)

    def shift_particle(i, posm, velr, kind, cellid, offset, gridn, prm, aux, dt):
        if kind[i] != FLUID_K:
            aux[i, S0] = ZERO; aux[i, S1] = ZERO; aux[i, S2] = ZERO
            return
        g = gather(i, posm, velr, kind, aux, cellid, offset, gridn, prm,
                   (prm[P_INV_H], prm[P_GNORM], prm[P_SHIFT_INV_WDP]), (ZERO, ZERO, ZERO, ZERO, ZERO, ZERO, ZERO))
        u = velr[i, U0]; v = velr[i, U1]; wz = velr[i, U2]
        d = -prm[P_SHIFT_AH] * math.sqrt(u * u + v * v + wz * wz) * dt
        dx = d * g[0]; dy = d * g[1]; dz = d * g[2]
        fs = prm[P_SHIFT_FS]
        if g[6] < fs - HALF:
            dx = ZERO; dy = ZERO; dz = ZERO
        elif g[6] < fs:
            inv = ONE / math.sqrt(g[3] * g[3] + g[4] * g[4] + g[5] * g[5] + TINY)
            nx = g[3] * inv; ny = g[4] * inv; nz = g[5] * inv
            dn = dx * nx + dy * ny + dz * nz
            dx -= dn * nx; dy -= dn * ny; dz -= dn * nz
        aux[i, S0] = dx; aux[i, S1] = dy; aux[i, S2] = dz

    return jit(shift_particle)


def make_cell_coordinate(F, jit=_plain):
    """cell_coordinate(f, n): the cell index of a coordinate f in cell units, clamped to 0..n-1
    before the int conversion (undefined for NaN and huge values); compared in the float type F
    (an int32 operand would promote the comparison to float64)."""
    ZF = F(0.0)
    I0 = np.int32(0); I1 = np.int32(1)

    def cell_coordinate(f, n):
        if not f >= ZF:
            return I0
        if f >= F(n):
            return np.int32(n - I1)
        return np.int32(f)

    return jit(cell_coordinate)


def make_cell_of(phys, jit=_plain):
    """Cell index of particle i (x fastest), clamped into the grid (a slab of the global grid
    under MPI, see gsph.grid.Grid.slab): a particle outside the domain box is caught by the
    health check at the end of the step that moved it there (a fluid one is removed, a wall one
    stops the run). Along a periodic axis a particle
    that left the box re-enters on the other side: its position is wrapped here, before the
    cell sort."""
    U0 = np.uint32(0); U1 = np.uint32(1); U2 = np.uint32(2)
    F = phys.float_type
    THREE_D = phys.dim == 3
    PX = bool(phys.periodic_x)
    PY = bool(phys.periodic_y)
    I0 = np.int32(0); I1 = np.int32(1)

    point_cell = make_point_cell(phys, jit)

    def wrap(x, lo, hi):
        if x >= hi:
            return x - (hi - lo)
        if x < lo:
            return x + (hi - lo)
        return x

    wrap = jit(wrap)

    U5 = np.uint32(5)

    def cell_of(i, posm, gridf, gridn, cellid):
        # x wraps over the periodic box (gridf[9:11]), except on a rank's slab (gridn[5] = 1),
        # whose halo columns hold the shifted periodic images (see gsph.grid)
        if PX and gridn[U5] == U0:
            posm[i, U0] = wrap(posm[i, U0], gridf[9], gridf[10])
        if PY:
            posm[i, U1] = wrap(posm[i, U1], gridf[1], gridf[7])
        cellid[i] = point_cell(posm[i, U0], posm[i, U1], posm[i, U2], gridf, gridn)

    return jit(cell_of)


# Health-check problems, most telling first: a particle whose own state is broken names the
# failure better than its neighbours, whose rates it has poisoned. PROBLEM_LOST is no failure:
# a fluid particle that left the domain box (finite state) is removed from the run and counted.
PROBLEM_STATE, PROBLEM_OUTSIDE, PROBLEM_RATES, PROBLEM_LOST = 1, 2, 3, 4


def make_particle_stats(phys, jit=_plain):
    """(|a|^2, |v|^2, |rho/rho0 - 1|, problem) of particle i for the time step, the health check
    and the compressibility diagnostics (the last three over fluid particles only).
    problem: 0 fine, PROBLEM_STATE (non-finite x, v or rho, or rho <= 0), PROBLEM_OUTSIDE (a
    wall particle left the domain box), PROBLEM_RATES (non-finite dv/dt or drho/dt),
    PROBLEM_LOST (a fluid particle left the domain box: the Simulation removes it, or stops
    when domain.lost_particles = 'stop'). Compiled without fastmath."""
    F = phys.float_type
    ZERO = F(0.0); ONE = F(1.0)
    U0 = np.uint32(0); U1 = np.uint32(1); U2 = np.uint32(2); U3 = np.uint32(3)
    FLUID_K = np.uint8(FLUID)
    THREE_D = phys.dim == 3
    PX = bool(phys.periodic_x)
    PY = bool(phys.periodic_y)
    STATE = np.uint8(PROBLEM_STATE); OUTSIDE = np.uint8(PROBLEM_OUTSIDE); RATES = np.uint8(PROBLEM_RATES)
    LOST = np.uint8(PROBLEM_LOST)
    IRHO0 = np.uint32(P_INV_RHO0)

    def particle_stats(i, posm, velr, acc, kind, gridf, prm):
        x = posm[i, U0]; y = posm[i, U1]; z = posm[i, U2]
        u = velr[i, U0]; v = velr[i, U1]; w_ = velr[i, U2]; rho = velr[i, U3]
        ax = acc[i, U0]; ay = acc[i, U1]; az = acc[i, U2]; dr = acc[i, U3]
        fluid = kind[i] == FLUID_K
        problem = np.uint8(0)
        outside = False
        if not math.isfinite(x + y + z + posm[i, U3] + u + v + w_ + rho) or not rho > ZERO:
            problem = STATE
        elif not PX and not (x >= gridf[0] and x <= gridf[6]):
            outside = True
        elif not PY and not (y >= gridf[1] and y <= gridf[7]):
            outside = True
        elif THREE_D and not (z >= gridf[2] and z <= gridf[8]):
            outside = True
        if outside:
            problem = LOST if fluid else OUTSIDE
        elif problem == np.uint8(0) and not math.isfinite(ax + ay + az + dr):
            problem = RATES
        a2 = ZERO; v2 = ZERO; dv = ZERO
        if fluid and problem == np.uint8(0):
            a2 = ax * ax + ay * ay + az * az
            v2 = u * u + v * v + w_ * w_
            dv = abs(rho * prm[IRHO0] - ONE)
        return a2, v2, dv, problem

    return jit(particle_stats)


def make_lost_code(phys, jit=_plain):
    """code[i] = 1 for a fluid particle outside the domain box (a lost one, see
    make_particle_stats; with use_mask != 0 only where mask[i] != 0: the owned particles of a
    rank), else 0: the compaction that removes them keeps code 0."""
    stats = make_particle_stats(phys, jit)
    LOST = np.uint8(PROBLEM_LOST)

    def lost_code(i, posm, velr, acc, kind, gridf, prm, mask, use_mask, code):
        a2, v2, dv, problem = stats(i, posm, velr, acc, kind, gridf, prm)
        lost = problem == LOST
        if use_mask != np.int32(0):
            lost = lost and mask[i] != np.uint8(0)
        code[i] = np.uint32(1) if lost else np.uint32(0)

    return jit(lost_code)


def make_params(case, phys) -> np.ndarray:
    """The run-time parameter array for `make_force_particle` (in the run's float type)."""
    from .physics.boundaries import wall_force_defaults
    from .physics.diffusion import diffusion_coefficient
    from .physics.eos import tait_B
    from .physics.kernels import norms, make_kernel as _mk

    h = case.h
    p = case.physics
    dp = case.sph.dp
    wnorm, gnorm = norms(phys.kernel, phys.dim, h)
    c0 = case.c0
    g = list(case.gravity) + [0.0] * (3 - phys.dim)
    w_host = _mk(phys.kernel, float)[0]
    w0 = w_host(0.0)
    w_dp = w_host(dp / h)   # the shifting's tensile term is relative to W(dp)
    laminar = phys.viscosity in ("laminar", "sps")
    sps = phys.viscosity == "sps"
    wall_k, wall_r = 0.0, dp
    if phys.boundary in ("lennard_jones", "monaghan_kajtar"):
        gv = max(-case.gravity[case.vertical], 0.0) or math.sqrt(sum(x * x for x in case.gravity))
        wall_k, wall_r = wall_force_defaults(phys.boundary, gv, case.fluid_height, dp, phys.wall_mirror)
        if p.wall_strength != "auto":
            wall_k = p.wall_strength
        if p.wall_range != "auto":
            wall_r = p.wall_range
    lengths = [0.0, 0.0]
    for a, on in enumerate((phys.periodic_x, phys.periodic_y)):
        if on:
            lengths[a] = case.domain.hi[a] - case.domain.lo[a]
    values = dict(
        h=h, inv_h=1.0 / h, wnorm=wnorm, gnorm=gnorm, support2=(2.0 * h) ** 2, eps2=(1e-6 * h) ** 2,
        inv_rho0=1.0 / p.rho0, B=tait_B(p.rho0, c0, p.gamma), c0=c0,
        alpha=p.alpha if phys.viscosity == "artificial" else 0.0,
        beta=p.beta if phys.viscosity == "artificial" else 0.0,
        eta2=0.01 * h * h,
        delta_h_c0=diffusion_coefficient(phys.diffusion, p.delta, h, c0),
        gx=g[0], gy=g[1], gz=g[2], rho0=p.rho0, wself=wnorm * w0,
        two_mu=2.0 * p.rho0 * case.nu if laminar else 0.0,
        smag=(p.sps_smagorinsky * dp) ** 2 if sps else 0.0,
        blin=2.0 / 3.0 * p.sps_blin * dp * dp if sps else 0.0,
        hyd=p.rho0 / (c0 * c0), wall_k=wall_k, wall_r=wall_r,
        xsph_eps=p.xsph, lx=lengths[0], ly=lengths[1], plane_k=0.0, plane_r=dp,
        # the grid's entries: set_grid_params (the Simulation, once its grid is known)
        glo_x=0.0, glo_y=0.0, glo_z=0.0, gcell_y=0.0, gcell_z=0.0, ginv_x=0.0, trim_m=0.0,
        shift_ah=p.shifting * h, shift_inv_wdp=1.0 / w_dp,
        shift_fs=(p.shifting_surface if p.shifting_surface is not None else (1.85 if phys.dim == 2 else 2.8)),
    )
    planes = []
    if phys.planes:
        gv = max(-case.gravity[case.vertical], 0.0) or math.sqrt(sum(x * x for x in case.gravity))
        # D = 5 g H as GPUSPH; r0 = dp / 2: the fluid starts half a spacing in front of a plane
        values["plane_k"], values["plane_r"] = 5.0 * gv * case.fluid_height, 0.5 * dp
        if p.wall_strength != "auto":
            values["plane_k"] = p.wall_strength
        if p.wall_range != "auto":
            values["plane_r"] = p.wall_range
        for gm in case.geometry:
            if gm.fill == "analytic":
                n = np.asarray(gm.normal, float)
                n = n / np.linalg.norm(n)
                planes += list(gm.point) + [0.0] * (3 - phys.dim) + list(n) + [0.0] * (3 - phys.dim)
        planes += list(half_space_tables(phys.kernel, phys.dim, h).ravel())
        planes += list(ray_tables(phys.kernel, phys.dim, h).ravel())
    return np.array([values[k] for k in PARAM_NAMES] + planes, dtype=phys.float_type)

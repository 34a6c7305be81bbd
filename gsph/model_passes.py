"""The passes of the model menu beside the force pass, launched only where the scene's `Physics`
chose their model: the mDBC wall pass, the SPS strain-rate pass and the density-gradient pass
of Antuono's diffusion before every force pass, the
XSPH position shift and the particle shifting after every step, the Shepard or MLS density
re-initialisation every N steps (compiled when the run is set up, so that the step that first
runs it carries no compilation).
A scene without these models compiles and launches none of them; the per-particle `aux` array
is then a 1 x 1 dummy."""

from __future__ import annotations

import numpy as np

from . import pairs


class ModelPasses:
    def __init__(self, backend, phys, jit):
        self.backend = backend
        self.phys = phys
        self.F = phys.float_type
        self.layout = pairs.aux_layout(phys)
        self.sps = phys.viscosity == "sps"
        self.density_gradient = pairs.uses_density_gradient(phys)
        self.xsph = bool(phys.xsph)
        self.shifting = bool(phys.shifting)
        self.reinit = phys.density_reinit != "none"
        self.mdbc = phys.boundary == "mdbc"
        # a neighbour pass over every particle before each force pass (no split force pass)
        self.prepass = self.mdbc or self.sps or self.density_gradient
        self.compiled = []
        b = backend
        if self.mdbc:
            self.launch_mdbc = b.launcher(pairs.make_mdbc_wall(phys, jit))
            self.compiled.append("mdbc_walls")
        if self.sps:
            self.launch_strain = b.launcher(pairs.make_strain_particle(phys, jit))
            self.compiled.append("sps_strain")
        if self.density_gradient:
            self.launch_density_gradient = b.launcher(pairs.make_density_gradient_particle(phys, jit))
            self.compiled.append("density_gradient")
        if self.xsph:
            self.launch_xsph = b.launcher(pairs.make_aux_move(phys, "xsph", jit))
            self.compiled.append("xsph_shift")
        if self.shifting:
            self.launch_shift = b.launcher(pairs.make_shift_particle(phys, jit))
            self.launch_apply_shift = b.launcher(pairs.make_aux_move(phys, "shift", jit))
            self.compiled += ["shift_particle", "apply_shift"]
        if self.reinit:
            make = {"shepard": pairs.make_shepard_density, "mls": pairs.make_mls_density}[phys.density_reinit]
            self.launch_reinit = b.launcher(make(phys, jit))
            self.launch_set_density = b.launcher(pairs.make_set_density(phys, jit))
            self.compiled += [f"{phys.density_reinit}_density", "set_density"]

    def workspace(self, ws):
        b = self.backend
        width = self.layout["width"]
        # unused: one element, not a column per particle (4-8 bytes a particle less)
        ws.aux = b.zeros((ws.n, width) if width else (1, 1), self.F)
        ws.reinit_every = 1
        ws.reinit_count = 0   # re-initialisations run (the pass runs every reinit_every steps)
        ws.wgeo = b.zeros((1, 4), self.F)
        if self.reinit:
            ws.rho_buf = b.empty((ws.n,), self.F)

    def setup(self, ws, case, scene):
        """What the models take from the case: the re-initialisation interval and, for the
        no-slip laminar walls and mDBC, each wall particle's normal and depth (by particle id).
        The re-initialisation passes are compiled here for the workspace's arrays: launched
        only every N steps, they would otherwise compile inside the N-th step."""
        ws.reinit_every = int(case.physics.reinit_every)
        if pairs.uses_wall_geometry(self.phys):
            ws.wgeo = self.backend.to_device(scene_wall_geometry(case, scene).astype(self.F))
        if self.reinit:
            s = ws.state
            self.launch_reinit.warm(s.posm, s.velr, s.kind, ws.cellid, ws.offset, ws.gridn, ws.prm,
                                    ws.aux, ws.rho_buf)
            self.launch_set_density.warm(s.velr, ws.rho_buf)

    def force_arrays(self, ws):
        """The model arrays the force pass reads after `prm`: aux, particle ids, wall geometry."""
        return ws.aux, ws.state.pid, ws.wgeo

    def before_forces(self, ws, posm, velr):
        if self.mdbc:
            self.launch_mdbc(ws.n, posm, velr, ws.state.kind, ws.offset, ws.gridn, ws.gridf, ws.prm,
                             ws.state.pid, ws.wgeo, ws.aux)
        if self.sps:
            self.launch_strain(ws.n, posm, velr, ws.state.kind, ws.cellid, ws.offset, ws.gridn, ws.prm, ws.aux)
        if self.density_gradient:
            self.launch_density_gradient(ws.n, posm, velr, ws.state.kind, ws.cellid, ws.offset, ws.gridn, ws.prm,
                                         ws.aux)

    def after_step(self, ws, dt, step, refresh=None):
        """After step number `step` (1-based) of length dt; the cell lists of that step still
        hold (particles moved less than half the skin). refresh: under MPI, the halo refresh
        (gsph.decomp): the re-initialisation sums over neighbours, and a halo copy's end-of-step
        state is its owner's only once refreshed."""
        s = ws.state
        if self.xsph:
            self.launch_xsph(ws.n, s.posm, s.kind, ws.aux, self.F(dt))
        if self.shifting:
            # the shift reads the neighbours' end-of-step positions (halo copies refreshed),
            # all of them before any particle moves
            if refresh is not None:
                refresh((s.posm, s.velr))
            self.launch_shift(ws.n, s.posm, s.velr, s.kind, ws.cellid, ws.offset, ws.gridn, ws.prm, ws.aux,
                              self.F(dt))
            self.launch_apply_shift(ws.n, s.posm, s.kind, ws.aux, self.F(1.0))
        if self.reinit and step % ws.reinit_every == 0:
            if refresh is not None:
                refresh((s.posm, s.velr))
            self.launch_reinit(ws.n, s.posm, s.velr, s.kind, ws.cellid, ws.offset, ws.gridn, ws.prm,
                               ws.aux, ws.rho_buf)
            self.launch_set_density(ws.n, s.velr, ws.rho_buf)
            ws.reinit_count += 1


def scene_wall_geometry(case, scene) -> np.ndarray:
    """`wall_geometry` of the scene's initial particles, computed once per scene (the MPI halo
    width, gsph.decomp.halo.halo_width, reads it before the model setup does)."""
    cached = getattr(scene, "_wall_geometry", None)
    if cached is None:
        cached = wall_geometry(case, scene.state)
        scene._wall_geometry = cached
    return cached


def wall_geometry(case, state) -> np.ndarray:
    """(n, 4) by particle id: for each wall particle the unit normal of the wall surface nearest
    to it, pointing into the fluid, and its depth below that surface (the surface lies half a
    spacing outside the outer fluid layer). Tank walls lie outside the tank's inner box; a solid
    box's particles inside the box. Fluid rows are zero."""
    from .scene.lattice import rotation

    d = case.domain.dim
    n = state.posm.shape[0]
    out = np.zeros((n, 4))
    pos = state.posm[:, :d].astype(np.float64)
    walls = np.flatnonzero(state.kind != 0)
    done = np.zeros(n, bool)
    if case.tank is not None:
        lo, hi = np.asarray(case.tank.lo, float), np.asarray(case.tank.hi, float)
        for k in walls:
            x = pos[k]
            near = np.clip(x, lo, hi)
            v = near - x
            dist = np.linalg.norm(v)
            if dist > 0:
                out[k, :d] = v / dist
                out[k, 3] = dist
                done[k] = True
    fluid = pos[state.kind == 0]
    reach = 2.0 * case.h
    for solid in case.solids:
        R = rotation(d, solid.rotate_deg)
        center = np.asarray(solid.center, float)
        half = np.asarray(solid.size, float) / 2.0
        # faces with fluid within the support outside them (a plate's ends at a periodic face,
        # or faces against another solid, are not walls of the fluid)
        fl = (fluid - center) @ R
        exposed = []
        for a in range(d):
            others = np.all(np.abs(np.delete(fl, a, axis=1)) <= np.delete(half, a) + reach, axis=1)
            for sgn in (1.0, -1.0):
                outside = (sgn * fl[:, a] > half[a]) & (sgn * fl[:, a] <= half[a] + reach)
                if np.any(outside & others):
                    exposed.append((a, sgn))
        for k in walls:
            if done[k]:
                continue
            local = (pos[k] - center) @ R
            if not np.all(np.abs(local) <= half + 1e-9):
                continue
            done[k] = True
            if not exposed:
                continue
            gaps = [half[a] - sgn * local[a] for a, sgn in exposed]
            m = int(np.argmin(gaps))
            a, sgn = exposed[m]
            normal = np.zeros(d)
            normal[a] = sgn
            out[k, :d] = R @ normal
            out[k, 3] = gaps[m]
    order = np.asarray(state.pid, np.int64)
    res = np.zeros_like(out)
    res[order] = out
    return res

"""The passes of the model menu beside the force pass, launched only where the scene's `Physics`
chose their model: the SPS strain-rate pass before every force pass, the XSPH position shift
after every step, the Shepard density re-initialisation every N steps. A scene without these
models compiles and launches none of them; the per-particle `aux` array is then one dummy column."""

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
        self.xsph = bool(phys.xsph)
        self.reinit = phys.density_reinit == "shepard"
        self.compiled = []
        b = backend
        if self.sps:
            self.launch_strain = b.launcher(pairs.make_strain_particle(phys, jit))
            self.compiled.append("sps_strain")
        if self.xsph:
            self.launch_xsph = b.launcher(pairs.make_xsph_shift(phys, jit))
            self.compiled.append("xsph_shift")
        if self.reinit:
            self.launch_shepard = b.launcher(pairs.make_shepard_density(phys, jit))
            self.launch_set_density = b.launcher(pairs.make_set_density(phys, jit))
            self.compiled += ["shepard_density", "set_density"]

    def workspace(self, ws, reinit_every=1):
        b = self.backend
        ws.aux = b.zeros((ws.n, self.layout["width"]), self.F)
        ws.reinit_every = int(reinit_every)
        if self.reinit:
            ws.rho_buf = b.empty((ws.n,), self.F)

    def before_forces(self, ws, posm, velr):
        if self.sps:
            self.launch_strain(ws.n, posm, velr, ws.state.kind, ws.cellid, ws.offset, ws.gridn, ws.prm, ws.aux)

    def after_step(self, ws, dt, step):
        """After step number `step` (1-based) of length dt; the cell lists of that step still
        hold (particles moved less than half the skin)."""
        s = ws.state
        if self.xsph:
            self.launch_xsph(ws.n, s.posm, s.kind, ws.aux, self.F(dt))
        if self.reinit and step % ws.reinit_every == 0:
            self.launch_shepard(ws.n, s.posm, s.velr, s.kind, ws.cellid, ws.offset, ws.gridn, ws.prm,
                                ws.aux, ws.rho_buf)
            self.launch_set_density(ws.n, s.velr, ws.rho_buf)

"""Wave absorption: sponge layers that relax the fluid velocity towards zero.

In a zone from `start` (no damping) to `end` (full damping) along an axis, each step multiplies
the velocity of every fluid particle by 1 / (1 + dt sigma), sigma = strength s^2 with s the
position in the zone from 0 to 1 (held at 1 beyond `end`). Implicit in dt, so any strength is
stable; the quadratic profile keeps the reflection from the zone's start small. Written once as
a per-particle function for both backends, launched after each step.
"""

from __future__ import annotations

import numpy as np

FLUID = 0
NZ = 4   # numbers per zone: axis, start, 1 / (end - start), strength


def make_damp(F, jit=lambda f: f):
    """damp(i, posm, velr, kind, zones, nzones, dt)."""
    ZERO = F(0.0); ONE = F(1.0)
    U0 = np.uint32(0); U1 = np.uint32(1); U2 = np.uint32(2); U3 = np.uint32(3)
    FLUID_K = np.uint8(FLUID)

    def damp(i, posm, velr, kind, zones, nzones, dt):
        if kind[i] != FLUID_K:
            return
        sigma = ZERO
        z = np.uint32(0)
        while z < nzones:
            a = np.uint32(zones[z, U0])
            s = F(posm[i, a] - zones[z, U1]) * zones[z, U2]
            if s > ZERO:
                if s > ONE:
                    s = ONE
                sigma += zones[z, U3] * s * s
            z = np.uint32(z + np.uint32(1))
        if sigma > ZERO:
            f = ONE / (ONE + dt * sigma)
            velr[i, U0] *= f; velr[i, U1] *= f; velr[i, U2] *= f

    return jit(damp)


_COMPILED: dict = {}


class Damping:
    """Simulation callback applying the case's [[damping]] zones after each step."""

    def __init__(self, sim):
        F = sim.kernels.F
        zones = np.zeros((len(sim.case.damping), NZ), F)
        for k, z in enumerate(sim.case.damping):
            zones[k] = ("xyz".index(z.axis), z.start, 1.0 / (z.end - z.start), z.strength)
        b = sim.backend
        key = (repr(b), np.dtype(F).name)
        if key not in _COMPILED:
            _COMPILED[key] = b.launcher(make_damp(F, lambda f: b.jit(f, fastmath=False)))
        self.launch = _COMPILED[key]
        self.zones = b.to_device(zones)
        self.nzones = np.uint32(len(zones))
        self.F = F
        self.t_prev = 0.0

    def start(self, sim):
        self.t_prev = sim.t

    def after_step(self, sim):
        dt = sim.t - self.t_prev
        self.t_prev = sim.t
        if dt > 0:
            s = sim.ws.state
            self.launch(sim.ws.n, s.posm, s.velr, s.kind, self.zones, self.nzones, self.F(dt))

    def finish(self, sim):
        pass


def scene_callbacks(sim) -> list:
    """The callbacks a scene needs (moving bodies, sponge layers), to run before any writer."""
    out = []
    if sim.scene.bodies:
        from .motion import Motions

        out.append(Motions(sim))
    if sim.case.damping:
        out.append(Damping(sim))
    return out

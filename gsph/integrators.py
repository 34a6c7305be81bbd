"""Time integrators: the order of the passes, the same for every backend.

predictor_corrector (GPUSPH's scheme, two force passes a step): rates at t, a half step to
    t + dt/2, rates there, then the full step from t with the midpoint rates.
symplectic (kick-drift-kick leapfrog, one force pass a step): half kick with the rates at t,
    drift, rates at t + dt (kept for the next step's first kick), half kick.
Both rebuild the cell lists at the start of each step; the cells are larger than the support by
a skin, and the time step keeps every particle within half a skin of its cell during a step.
Force passes and reductions go through the simulation (sim.forces, sim.reduce_stats): under MPI they
refresh the halo copies first and reduce over all ranks.
"""

from __future__ import annotations


class PredictorCorrector:
    name = "predictor_corrector"
    force_passes = 2

    def start(self, sim):
        sim.check()

    def step(self, sim) -> float:
        k, ws = sim.kernels, sim.ws
        sim.sort()
        sim.forces(ws.state.posm, ws.state.velr, ws.state.acc)
        a2, v2 = sim.reduce_stats("rates at the start of the step")
        dt = sim.time_step(a2, v2)
        k.predict(ws, dt)
        sim.forces(ws.posm_p, ws.velr_p, ws.acc_p)
        k.correct(ws, dt)
        sim.check(acc=ws.acc_p)
        return dt


class Symplectic:
    name = "symplectic"
    force_passes = 1

    def start(self, sim):
        k, ws = sim.kernels, sim.ws
        sim.check()
        sim.sort()
        sim.forces(ws.state.posm, ws.state.velr, ws.state.acc)
        self.a2, self.v2 = sim.check()

    def step(self, sim) -> float:
        k, ws = sim.kernels, sim.ws
        sim.sort()
        dt = sim.time_step(self.a2, self.v2)
        k.kick_drift(ws, dt)
        sim.forces(ws.state.posm, ws.state.velr, ws.state.acc)
        k.kick(ws, dt)
        self.a2, self.v2 = sim.check()
        return dt


INTEGRATORS = {c.name: c for c in (PredictorCorrector, Symplectic)}


def make_integrator(name: str):
    try:
        return INTEGRATORS[name]()
    except KeyError:
        raise ValueError(f"time.integrator {name!r}: allowed {', '.join(INTEGRATORS)}") from None

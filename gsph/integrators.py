"""Time integrators: the order of the passes, the same for every backend.

predictor_corrector (GPUSPH's scheme, two force passes a step): rates at t, a half step to
    t + dt/2, rates there, then the full step from t with the midpoint rates.
symplectic (DualSPHysics' position Verlet, two force passes a step): the same half step, then
    the density by a rational update that keeps it positive.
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
        self.correct(sim, dt)
        sim.check(acc=ws.acc_p)
        return dt

    def correct(self, sim, dt):
        sim.kernels.correct(sim.ws, dt)


class Symplectic(PredictorCorrector):
    """DualSPHysics' symplectic position-Verlet scheme (two force passes a step): the same
    half step as the predictor-corrector, then positions from the mean velocity and the
    density by rho0 (2 - eps) / (2 + eps), which keeps it positive."""

    name = "symplectic"

    def correct(self, sim, dt):
        sim.kernels.correct_symplectic(sim.ws, dt)


INTEGRATORS = {c.name: c for c in (PredictorCorrector, Symplectic)}


def make_integrator(name: str):
    try:
        return INTEGRATORS[name]()
    except KeyError:
        raise ValueError(f"time.integrator {name!r}: allowed {', '.join(INTEGRATORS)}") from None

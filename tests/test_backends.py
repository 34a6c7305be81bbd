"""The CUDA kernels (in the simulator) give the CPU backend's state after a few steps."""

import numpy as np
import pytest

from gsph.backend import CPU, CUDA
from gsph.simulation import Simulation

from helpers import tank_case

TOL = {"double": 1e-12, "single": 1e-5}


def _case(dim, precision, integrator):
    # a small dam break: a column in one corner, one wall layer, a few hundred particles
    if dim == 2:
        return tank_case(dim=2, dp=0.02, width=0.3, depth=0.2, height=0.3, precision=precision,
                         fluid_hi=[0.12, 0.2], tank={"wall_layers": 2},
                         time={"t_end": 1.0, "max_steps": 5, "integrator": integrator},
                         physics={"precision": precision, "diffusion": "molteni", "shepard": True})
    return tank_case(dim=3, dp=0.025, width=0.125, depth=0.1, height=0.125, precision=precision,
                     fluid_hi=[0.05, 0.125, 0.1], tank={"wall_layers": 1},
                     time={"t_end": 1.0, "max_steps": 5, "integrator": integrator},
                     physics={"precision": precision, "diffusion": "molteni"})


def _run(case, backend):
    sim = Simulation(case, backend=backend, write_output=False, log=lambda m: None)
    sim.run(progress=False)
    return sim, sim.host_state().sorted_by_id()


@pytest.mark.parametrize("dim,precision,integrator", [
    (2, "double", "predictor_corrector"),
    (2, "double", "verlet"),
    (2, "single", "symplectic"),
    (3, "double", "symplectic"),
    (3, "single", "predictor_corrector"),
])
def test_cuda_simulator_matches_cpu(dim, precision, integrator):
    case = _case(dim, precision, integrator)
    cpu_sim, cpu = _run(case, CPU())
    gpu_sim, gpu = _run(case, CUDA())
    assert cpu_sim.step == gpu_sim.step == 5
    assert cpu_sim.t == pytest.approx(gpu_sim.t, rel=TOL[precision])
    assert 150 <= cpu.posm.shape[0] <= 700
    np.testing.assert_array_equal(cpu.pid, gpu.pid)
    np.testing.assert_array_equal(cpu.kind, gpu.kind)
    fluid = cpu.kind == 0
    # the flow must have started, or the comparison proves nothing
    assert np.abs(cpu.velr[fluid, :dim]).max() > 1e-3
    for name in ("posm", "velr"):
        a, b = getattr(cpu, name).astype(np.float64), getattr(gpu, name).astype(np.float64)
        for c in range(4):
            scale = max(np.abs(a[:, c]).max(), 1e-30)
            err = np.abs(a[:, c] - b[:, c]).max() / scale
            assert err <= TOL[precision], f"{name}[:, {c}] differs by {err:.2e} (relative)"

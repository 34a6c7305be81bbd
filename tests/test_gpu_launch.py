"""On a real GPU (GSPH_TEST_GPU=1): the prepared launches (gsph.cuda.launch) give bit for bit
the state of numba's own launches, over steps with sorts, the fused Verlet check and removals."""

import numpy as np
import pytest

from gsph.backend import CUDA
from gsph.bench import make_case
from gsph.simulation import Simulation

pytestmark = pytest.mark.gpu


def _run(mode, monkeypatch, integrator):
    import gsph.cuda.launch as launch

    monkeypatch.setattr(launch, "_MODE", mode)
    # a thin skin (0.02 of 2h: a rebuild after 0.8 mm of motion), so that the skin check asks for
    # sorts within the run (the first card run, skin 0.25 and 40 steps, sorted once only)
    case = make_case("dambreak3d", 0.03, "single", integrator,
                     ["time.max_steps=60", 'sph.cell_size="h"', "sph.cell_skin=0.02"])
    sim = Simulation(case, backend=CUDA(), write_output=False, log=lambda m: None)
    sim.run(progress=False)
    return sim, sim.host_state()


@pytest.mark.parametrize("integrator", ["verlet", "predictor_corrector"])
def test_prepared_launches_equal_numba_launches(monkeypatch, integrator):
    a_sim, a = _run("numba", monkeypatch, integrator)
    b_sim, b = _run("prepared", monkeypatch, integrator)
    assert a_sim.step == b_sim.step == 60 and a_sim.stats.sorts == b_sim.stats.sorts >= 3
    assert a_sim.t == b_sim.t
    for name in ("posm", "velr", "acc", "pid", "kind"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)
    assert np.abs(a.velr[a.kind == 0, :3]).max() > 1e-2   # the flow moved

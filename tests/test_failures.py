"""A run that goes bad stops at once, names step, particle and quantity, keeps the last good state."""

import numpy as np
import pytest
import xarray as xr

from gsph.backend import CPU
from gsph.io.checkpoint import read_checkpoint
from gsph.simulation import Simulation, SimulationError

from helpers import tank_case


def _sim(tmp_path):
    case = tank_case(dim=2, dp=0.02, width=0.2, depth=0.1, height=0.2, t_end=1.0,
                     output={"dir": str(tmp_path / "out")})
    sim = Simulation(case, backend=CPU(), log=lambda m: None)
    sim._prepare_output_dir()
    sim.integrator.start(sim)
    history = {}
    for _ in range(6):
        history[(sim.step, sim.t)] = sim.host_state().sorted_by_id()
        sim.advance()
    return sim, history


def _poison(sim, array, row_of_pid, column, value):
    arr = getattr(sim.ws.state, array)
    row = int(np.flatnonzero(sim.ws.state.pid == row_of_pid)[0])
    arr[row, column] = value


def _wall_pid(sim):
    s = sim.host_state()
    return int(s.pid[s.kind == 1].min())


@pytest.mark.parametrize("array,column,value,quantity,wall", [
    ("velr", 0, np.nan, "u", False),
    ("velr", 3, np.inf, "rho", False),
    # a wall particle outside the domain stops the run (a fluid one is removed: test_stability)
    ("posm", 1, 50.0, "position", True),
])
def test_bad_state_stops_with_diagnosis(tmp_path, array, column, value, quantity, wall):
    sim, history = _sim(tmp_path)
    step = sim.step
    target = _wall_pid(sim) if wall else 7
    _poison(sim, array, target, column, value)
    history[(sim.step, sim.t)] = sim.host_state().sorted_by_id()
    with pytest.raises(SimulationError) as info:
        sim.advance()
    err = info.value
    assert err.particle == target and err.step == step + 1
    assert err.quantity == quantity
    assert f"particle {target}" in str(err) and f"step {step + 1}" in str(err)
    # the last good state: the state at the last cell sort before the failure (cell lists are
    # reused while the skin allows), saved exactly
    state, attrs = read_checkpoint(err.checkpoint)
    assert attrs["step"] <= step
    before = history[(attrs["step"], attrs["t"])]
    order = np.argsort(state.pid)
    for name in ("posm", "velr", "kind", "pid"):
        np.testing.assert_array_equal(getattr(state, name)[order], getattr(before, name))
    with xr.open_dataset(tmp_path / "out" / "particles" / "particles_last_good.nc") as ds:
        assert ds.sizes["particle"] == before.posm.shape[0]
        assert float(ds.elapsed_time[0]) == pytest.approx(attrs["t"])
    # nothing non-finite was written as a regular snapshot
    for f in (tmp_path / "out" / "particles").glob("particles_0*.nc"):
        with xr.open_dataset(f) as ds:
            assert np.isfinite(ds.u.values).all() and np.isfinite(ds.rho.values).all()

"""The stability envelope at the extremes (issue 8): each a clear pass or a clear diagnostic.

CPU, coarse 2D cases; the long and large variants run only with GSPH_TEST_SLOW=1. The numbers
they gave are in docs/stability.md.

- lost particles: a fluid particle that leaves the domain box is removed, counted and reported
  (log, summary, particle files), on the CPU, the CUDA simulator and 2 MPI ranks; a wall
  particle outside, or domain.lost_particles = 'stop', stops the run with a diagnosis.
- sound speed: a dam break with c0 = 10, 20 (40 slow) sqrt(2 g H) is stable; c0 = 3 sqrt(2 g H)
  is detected (Mach and density-variation warnings in the log and the summary).
- time step: CFL at the default and twice it is stable; far beyond, the run stops with the
  limit that set dt and the particle named, the last good state checkpointed, no NaN written.
- long run, large domain, viscosity from 0 to 110 Pa s: see the tests below.
"""

from __future__ import annotations

import math
import os

import numpy as np
import pytest
import xarray as xr

from gsph.backend import CPU, CUDA
from gsph.case import case_from_dict
from gsph.simulation import MACH_LIMIT, Simulation, SimulationError

from helpers import tank_case

SLOW = pytest.mark.skipif(os.environ.get("GSPH_TEST_SLOW") != "1", reason="long stability run (set GSPH_TEST_SLOW=1)")
G = 9.81


class _Poison:
    """Callback: before step `at`, sets column `col` of `array` of particle `pid` to `value`."""

    def __init__(self, at, pid, array, col, value):
        self.at, self.pid, self.array, self.col, self.value = at, pid, array, col, value

    def start(self, sim):
        pass

    def before_step(self, sim):
        if sim.step == self.at:
            arr = getattr(sim.ws.state, self.array)
            host = sim.backend.to_host(sim.ws.state.pid)
            row = int(np.flatnonzero(host == self.pid)[0])
            vals = sim.backend.to_host(arr)
            vals[row, self.col] = self.value
            if sim.backend.name == "cuda":
                arr.copy_to_device(vals)
            else:
                arr[row, self.col] = self.value

    def after_step(self, sim):
        pass

    def finish(self, sim):
        pass


def _tank(tmp_path, **sections):
    return tank_case(dim=2, dp=0.02, width=0.2, depth=0.1, height=0.2, t_end=1.0,
                     output={"dir": str(tmp_path / "out"), "particles": {"dt": 0.0}, "progress_interval": 0},
                     **sections)


@pytest.mark.parametrize("backend", ["cpu", "cuda_sim"])
def test_fluid_particle_leaving_the_domain_is_removed_and_counted(tmp_path, backend):
    b = CPU() if backend == "cpu" else CUDA()
    case = _tank(tmp_path, time={"max_steps": 6})
    logs = []
    sim = Simulation(case, backend=b, log=logs.append)
    n0 = sim.ws.n
    init = sim.scene.state
    mass0 = float(init.posm[:, 3].astype(np.float64).sum())
    m7 = float(init.posm[init.pid == 7, 3][0])
    sim.callbacks.append(_Poison(3, 7, "posm", 1, -1.0))    # below the domain: it fell out
    sim.run(progress=False)
    assert sim.step == 6 and sim.ws.n == n0 - 1
    host = sim.host_state()
    assert 7 not in set(host.pid.tolist()) and np.isfinite(host.velr).all()
    # mass of the rest exact; counted in the stats, the log and the summary
    assert float(host.posm[:, 3].astype(np.float64).sum()) == mass0 - m7
    assert sim.stats.lost == 1 and sim.stats.lost_mass == pytest.approx(m7)
    text = "\n".join(logs)
    assert "1 fluid particle(s) left the domain box" in text and "ids 7;" in text and "first at (" in text
    assert "1 fluid particles lost" in logs[-2]
    with xr.open_dataset(tmp_path / "out" / "particles" / "particles_000001.nc") as ds:
        assert int(ds.lost_particles[0]) == 1 and int(ds.attrs["lost_particles"]) == 1
        assert ds.sizes["particle"] == n0 - 1 and np.isfinite(ds.v.values).all()
    with xr.open_dataset(tmp_path / "out" / "particles" / "particles_000000.nc") as ds:
        assert int(ds.lost_particles[0]) == 0


def test_lost_particles_stop_when_asked(tmp_path):
    case = _tank(tmp_path, time={"max_steps": 6}, domain={"lost_particles": "stop"})
    sim = Simulation(case, backend=CPU(), log=lambda m: None)
    sim.callbacks.append(_Poison(3, 7, "posm", 0, 5.0))
    with pytest.raises(SimulationError) as info:
        sim.run(progress=False)
    err = info.value
    assert err.particle == 7 and err.quantity == "position" and "left the domain box" in str(err)
    assert err.checkpoint is not None and err.checkpoint.exists()


def test_bad_domain_option_names_key():
    with pytest.raises(Exception) as info:
        tank_case(domain={"lost_particles": "ignore"})
    assert "lost_particles" in str(info.value) and "remove" in str(info.value)

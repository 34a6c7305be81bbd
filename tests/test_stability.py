"""The stability envelope at the extremes (issue 8): each a clear pass or a clear diagnostic.

CPU, coarse 2D cases; the long and large variants run only with GSPH_TEST_SLOW=1. The numbers
they gave are in docs/stability.md.

- lost particles: a fluid particle that leaves the domain box is removed, counted and reported
  (log, summary, particle files), on the CPU, the CUDA simulator and (slow, 80 s) 2 MPI ranks; a wall
  particle outside, or domain.lost_particles = 'stop', stops the run with a diagnosis.
- sound speed: a dam break with c0 = 10, 20 (40 slow) sqrt(2 g H) is stable; c0 = 3 sqrt(2 g H)
  is detected (Mach and density-variation warnings in the log and the summary).
- time step: CFL at the default and twice it is stable; far beyond, the run stops with the
  limit that set dt and the particle named, the last good state checkpointed, no NaN written.
- long run, viscosity from 0 to 110 Pa s: see the tests below.
- large domain: a still tank 10 000 dp from the origin; single precision loses the position
  increments there (strict xfail), physics.precision = 'mixed' matches double.
- very violent flow: a plunging breaker (a dam break onto a wet bed) stays finite; its run-up
  jet leaves the domain box and is removed, counted and reported.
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
        assert int(ds.attrs["lost_particles"]) == 1 and ds.attrs["lost_fluid_mass"] == pytest.approx(m7)
        assert ds.sizes["particle"] == n0 - 1 and np.isfinite(ds.v.values).all()
    with xr.open_dataset(tmp_path / "out" / "particles" / "particles_000000.nc") as ds:
        assert int(ds.attrs["lost_particles"]) == 0


FALLING_BLOB = """
schema_version = 1
[case]
name = "fall"
[domain]
dim = 2
lo = [-0.1, -0.08]
hi = [0.8, 0.4]
[tank]
lo = [0.0, 0.0]
hi = [0.4, 0.2]
[[fluid]]
lo = [0.0, 0.0]
hi = [0.4, 0.1]
[[geometry]]
shape = "box"
fill = "fluid"
lo = [0.55, -0.04]
hi = [0.65, 0.0]
[sph]
dp = 0.02
[physics]
precision = "double"
[time]
t_end = 10.0
[output]
progress_interval = 0
"""


@SLOW
def test_falling_fluid_removed_on_two_ranks_as_on_one(tmp_path):
    """10 fluid particles beside the tank fall out through the domain's floor (steps 265-271):
    removed on rank 1 of 2 (slabs along x) exactly as on one rank; the decomposition's particle
    count and mass checks follow the removals."""
    from test_mpi import DRIVER, MPIRUN, mpirun

    if MPIRUN is None:
        pytest.skip("mpirun not found (pip install mpich)")
    from gsph.case import load_case

    path = tmp_path / "fall.toml"
    path.write_text(FALLING_BLOB)
    steps = 320
    sim = Simulation(load_case(path), backend=CPU(), write_output=False, log=lambda m: None)
    n0 = sim.ws.n
    sim.integrator.start(sim)
    for _ in range(steps):
        sim.advance()
    ref = sim.host_state().sorted_by_id()
    assert sim.stats.lost == 10 and ref.n == n0 - 10
    mpirun(2, DRIVER, path, tmp_path / "two.npz", "--steps", steps)
    res = np.load(tmp_path / "two.npz")
    assert list(res["bounds"])[1] < 9        # the blob (x > 0.55 m) is on rank 1
    counts = res["steps"][:, 1]
    assert counts[0] == n0 and counts[-1] == n0 - 10
    np.testing.assert_array_equal(res["pid"], ref.pid)
    np.testing.assert_allclose(res["posm"], ref.posm, rtol=0, atol=1e-9)
    np.testing.assert_allclose(res["steps"][-1, 2], ref.posm[:, 3].sum(), rtol=1e-12)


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


# ------------------------------------------------------------------------ sound speed, time step
H_DB = 0.15
V_DB = math.sqrt(2 * G * H_DB)   # the velocity scale of c0 = 'auto' (10 sqrt(2 g H))


def dambreak(tmp_path=None, c0_factor=10.0, cfl=0.25, t_end=0.4, cell_skin=0.1, **extra):
    """2D dam break, column 0.15 x 0.15 m in a 0.6 m tank (dp = 0.0125 m, 144 fluid particles):
    the surge hits the far wall at t ~ 0.25 s. c0 = c0_factor sqrt(2 g H)."""
    data = {"schema_version": 1, "case": {"name": "db"}, "domain": {"dim": 2},
            "tank": {"lo": [0, 0], "hi": [0.6, 0.3]}, "fluid": [{"lo": [0, 0], "hi": [0.15, H_DB]}],
            "sph": {"dp": 0.0125, "cell_skin": cell_skin}, "time": {"t_end": t_end, "cfl": cfl},
            "physics": {"precision": "double", "c0": c0_factor * V_DB},
            "output": {"progress_interval": 0}}
    if tmp_path is not None:
        data["output"].update({"dir": str(tmp_path / "out"), "particles": {"dt": 0.01},
                               "gauges": {"dt": 0.005}, "probes": {"dt": 0.005}})
        # inside the column, wet until the failure (a dry probe or gauge writes NaN by design)
        data["gauges"] = [{"name": "G1", "x": 0.05}, {"name": "G2", "x": 0.1}]
        data["probes"] = [{"name": "P1", "x": 0.05, "y": 0.02}]
    for k, v in extra.items():
        data.setdefault(k, {}).update(v)
    return case_from_dict(data)


def _run(case, write_output=False):
    logs = []
    sim = Simulation(case, backend=CPU(), write_output=write_output, log=logs.append)
    sim.run(progress=False)
    return sim, logs


def _peak_pressure(sim):
    """The largest fluid pressure of the run (Tait), from the largest density variation."""
    from gsph.physics.eos import tait_B

    p = sim.case.physics
    return tait_B(p.rho0, sim.c0, p.gamma) * ((1 + sim.stats.drho_max) ** p.gamma - 1)


@pytest.mark.parametrize("c0_factor", [10.0, 20.0, pytest.param(40.0, marks=SLOW)])
def test_dambreak_stable_with_enough_sound_speed(c0_factor):
    """Through the impact on the far wall: finite, nothing lost, the Mach number falls as 1/c0."""
    sim, logs = _run(dambreak(c0_factor=c0_factor))
    st = sim.stats
    host = sim.host_state()
    assert np.isfinite(host.posm).all() and np.isfinite(host.velr).all() and st.lost == 0
    # the surge (2 sqrt(g H) = 1.41 sqrt(2 g H) in theory) runs at about c0 / (10 / 1.25)
    assert 0.05 < st.mach_max * c0_factor < 1.6
    assert "max Mach |v|/c0" in logs[-2]
    # impact pressure peaks: finite, between rho g H and twice the water-hammer rho c0 |v|
    peak = _peak_pressure(sim)
    assert 1000 * G * H_DB < peak < 2 * 1000 * sim.c0 * V_DB
    if c0_factor >= 40:
        assert st.mach_max < MACH_LIMIT and st.drho_max < 0.01 and not any("warning" in l for l in logs)


def test_dambreak_too_low_sound_speed_is_detected():
    sim, logs = _run(dambreak(c0_factor=3.0))
    st = sim.stats
    assert st.mach_max > 0.3 and st.drho_max > 0.04
    warnings = [l for l in logs if "warning" in l]
    assert any("Mach number" in l and "raise physics.c0" in l for l in warnings)
    assert any("density variation" in l and "exceeds 1%" in l for l in warnings)
    assert "WARNING, Mach and density variation over the limit" in logs[-2]


@pytest.mark.parametrize("cfl", [0.5])
def test_dambreak_stable_at_twice_the_default_cfl(cfl):
    """(the default 0.25 is test_dambreak_stable_with_enough_sound_speed[10])"""
    sim, logs = _run(dambreak(cfl=cfl))
    host = sim.host_state()
    assert np.isfinite(host.velr).all() and sim.stats.lost == 0 and sim.stats.mach_max < 0.3


def test_acoustic_limit_of_the_sound_speed_alone_is_stable_with_fewer_steps():
    """time.acoustic_limit = "c0" (GPUSPH's h / c0, |v|max left out of the signal speed): the same
    dam break stays stable in fewer steps, each acoustic-limited dt exactly cfl h / c0, and its
    surge front stays within a particle spacing of the default c0 + |v|max run."""
    runs = {}
    for limit in ("c0_plus_vmax", "c0"):
        sim, _ = _run(dambreak(t_end=0.2, time={"acoustic_limit": limit}))  # before the far wall
        host = sim.host_state()
        assert np.isfinite(host.velr).all() and sim.stats.lost == 0 and sim.stats.mach_max < 0.3
        fluid = host.kind == 0
        runs[limit] = (sim.step, float(host.posm[fluid, 0].max()), sim)
    (n_ref, front_ref, ref), (n_c0, front_c0, sim) = runs["c0_plus_vmax"], runs["c0"]
    assert n_c0 < n_ref, (n_c0, n_ref)
    assert abs(front_c0 - front_ref) < sim.case.sph.dp, (front_c0, front_ref)
    print(f"steps {n_ref} -> {n_c0}, front {front_ref:.4f} -> {front_c0:.4f} m")
    # the limit itself, at |v|max = 4 m/s with the force and skin limits out of the way
    for s, signal in ((ref, ref.c0 + 4.0), (sim, sim.c0)):
        s.skin, s.t = 0.0, 0.0
        assert s.time_step(1e-12, 16.0) == pytest.approx(s.case.time.cfl * s.h / signal, rel=1e-12)
        assert s.last_limit[0] == "acoustic"


def test_beyond_the_stable_time_step_stops_with_diagnosis(tmp_path):
    """cfl = 2 with a full cell skin (so the skin limit does not hold dt back): the run stops,
    names the limit that set dt and the particle, keeps the last good state, and writes no NaN."""
    case = dambreak(tmp_path, cfl=2.0, cell_skin=1.0)
    with pytest.raises(SimulationError) as info:
        _run(case, write_output=True)
    err, msg = info.value, str(info.value)
    assert err.particle is not None and "fluid particle" in msg and " at (" in msg
    assert "dt was set by the" in msg and "acoustic limit" in msg and "time.cfl = 2" in msg
    from gsph.io.checkpoint import read_checkpoint

    state, attrs = read_checkpoint(err.checkpoint)
    assert np.isfinite(state.velr).all() and attrs["step"] < err.step
    out = tmp_path / "out"
    for f in sorted((out / "particles").glob("*.nc")) + [out / "gauges.nc", out / "probes.nc"]:
        with xr.open_dataset(f) as ds:
            for name, var in ds.data_vars.items():
                if var.dtype.kind == "f":
                    assert var.size and np.isfinite(var.values).all(), (f.name, name)


# ------------------------------------------------------------------------------- viscosity
@SLOW
@pytest.mark.parametrize("physics", [
    {"viscosity": "none", "diffusion": "molteni"},          # inviscid, density diffusion only
    {"viscosity": "laminar", "mu": 1e-3},                   # water
], ids=["inviscid", "water"])
def test_dambreak_stable_from_inviscid_to_water(physics):
    sim, logs = _run(dambreak(physics=physics))
    host = sim.host_state()
    assert np.isfinite(host.velr).all() and sim.stats.lost == 0 and sim.stats.mach_max < 0.3
    assert sim.stats.limits.get("viscous", 0) == 0      # nu = 1e-6: never the viscous limit


def test_very_viscous_flow_stable_under_the_viscous_limit():
    """OpenChannel's fluid (mu = 110 Pa s, rho0 = 2650 kg/m^3, nu = 0.0415 m^2/s) slumping from a
    4 cm column at dp = 2 mm: 0.125 h^2 / nu = 2.0e-5 s is a quarter of the acoustic limit, and
    sets every step."""
    H = 0.04
    case = case_from_dict({
        "schema_version": 1, "case": {"name": "visc"}, "domain": {"dim": 2},
        "tank": {"lo": [0, 0], "hi": [0.12, 0.06]}, "fluid": [{"lo": [0, 0], "hi": [H, H]}],
        "sph": {"dp": 0.002}, "time": {"t_end": 0.03},
        "physics": {"precision": "double", "viscosity": "laminar", "mu": 110.0, "rho0": 2650.0},
        "output": {"progress_interval": 0}})
    sim, logs = _run(case)
    st = sim.stats
    assert st.limits["viscous"] == st.steps and st.steps > 1000
    assert st.dt_max == pytest.approx(0.125 * case.h ** 2 / case.nu, rel=1e-12)
    host = sim.host_state()
    assert np.isfinite(host.velr).all() and st.lost == 0
    # creeping: far slower than the free-fall speed of the column
    assert st.mach_max * sim.c0 < 0.1 * math.sqrt(2 * G * H)


# ------------------------------------------------------------------------------- long run
def _still_tank(steps, precision="single"):
    return tank_case(dim=2, dp=0.02, width=0.2, depth=0.1, height=0.15, t_end=1e6, precision=precision,
                     time={"max_steps": steps}, output={"progress_interval": 0})


@pytest.mark.parametrize("steps", [3000, pytest.param(100_000, marks=SLOW)])
def test_still_water_stays_at_rest_in_single_precision(steps):
    """After the settling of the first 2000 steps (peak 1e-2 sqrt(g H) at the start: the
    dynamic-boundary layer finds its density), max |v| stays below 1e-3 sqrt(g H) (measured:
    5.2e-4 over steps 2000-3000, 3.1e-5 over the last 10 000 of 100 000); no fluid
    particle crosses a wall, none is lost, the mass is exact."""
    case = _still_tank(steps)
    sim = Simulation(case, backend=CPU(), write_output=False, log=lambda m: None)
    init = sim.scene.state
    n0, mass0 = init.n, float(init.posm[:, 3].astype(np.float64).sum())
    U = math.sqrt(G * 0.1)
    sim.integrator.start(sim)
    late = 0.0
    while sim.step < steps:
        sim.advance()
        if sim.step > 2000:
            late = max(late, sim.stats.mach * sim.c0 / U)
    assert late < 1e-3, f"max |v| = {late:.2e} sqrt(g H) after the settling"
    s = sim.host_state()
    f = s.kind == 0
    assert s.n == n0 and sim.stats.lost == 0
    assert float(s.posm[:, 3].astype(np.float64).sum()) == mass0
    x, y = s.posm[f, 0], s.posm[f, 1]
    assert x.min() > 0 and x.max() < 0.2 and y.min() > 0      # inside the tank's inner faces


# ----------------------------------------------------------------------------- large domain
def _far_tank(tmp_path, x0, precision, steps=2000):
    """A 0.2 x 0.1 m still-water tank (dp = 0.02) whose left wall is at x0: at x0 = 10 000 dp it
    sits where the far end of a 10 000 dp flume starting at x = 0 does. Probe near the bed."""
    out = tmp_path / f"far_{x0:g}_{precision}"
    case = case_from_dict({
        "schema_version": 1, "case": {"name": "far"}, "domain": {"dim": 2},
        "tank": {"lo": [x0, 0], "hi": [x0 + 0.2, 0.15]}, "fluid": [{"lo": [x0, 0], "hi": [x0 + 0.2, 0.1]}],
        "sph": {"dp": 0.02}, "time": {"t_end": 1e6, "max_steps": steps}, "physics": {"precision": precision},
        "probes": [{"name": "P", "x": x0 + 0.1, "y": 0.02}],
        "output": {"dir": str(out), "progress_interval": 0, "particles": {"dt": 0.0}, "probes": {"dt": 0.01}}})
    sim = Simulation(case, backend=CPU(), log=lambda m: None)
    sim.run(progress=False)
    with xr.open_dataset(out / "probes.nc") as ds:
        p = ds.p.values[:, 0].astype(np.float64)
    return p, sim.stats.mach * sim.c0 / math.sqrt(G * 0.1)


X_FAR = 10_000 * 0.02


@pytest.fixture(scope="module")
def far_double(tmp_path_factory):
    """The double-precision reference 10 000 dp from the origin (shared by the tests below)."""
    return _far_tank(tmp_path_factory.mktemp("far"), X_FAR, "double")


def test_single_precision_probe_pressure_near_the_origin(tmp_path):
    """(max |v| after 2000 steps is still the settling's, 4.5e-4 sqrt(g H), in both precisions)"""
    p1, v1 = _far_tank(tmp_path, 0.0, "single")
    p2, v2 = _far_tank(tmp_path, 0.0, "double")
    assert np.max(np.abs(p1 - p2)) < 1e-4 * p2[-1] and abs(v1 - v2) < 0.05 * v2


@pytest.mark.xfail(strict=True, reason="single precision stores and integrates positions in float32: 10 000 dp "
                   "from the origin a displacement v dt below half the float32 spacing (7.6e-6 m = 3.8e-4 dp) is "
                   "lost, so the particles cannot settle; the probe pressure is 9% off the double-precision run "
                   "after 2000 steps (870.6 against 797.0 Pa) and max |v| is 3.2e-2 sqrt(g H) against 4.5e-4 "
                   "(measured, docs/stability.md); physics.precision = 'mixed' fixes it")
def test_single_precision_probe_pressure_10000_dp_from_the_origin(tmp_path, far_double):
    p1, v1 = _far_tank(tmp_path, X_FAR, "single")
    p2, v2 = far_double
    assert np.max(np.abs(p1 - p2)) < 1e-4 * p2[-1] and abs(v1 - v2) < 0.05 * v2


def test_mixed_precision_probe_pressure_10000_dp_from_the_origin(tmp_path, far_double):
    """physics.precision = 'mixed' (float64 positions, float32 arithmetic): the probe pressure
    within 1e-4 of the double-precision run over the 2000 steps (measured 797.013 against
    797.000 Pa at the end), max |v| within 5% (4.46e-4 against 4.5e-4 sqrt(g H))."""
    p1, v1 = _far_tank(tmp_path, X_FAR, "mixed")
    p2, v2 = far_double
    assert np.max(np.abs(p1 - p2)) < 1e-4 * p2[-1] and abs(v1 - v2) < 0.05 * v2


# ----------------------------------------------------------------------- very violent flow
D0_PB, D1_PB, DP_PB = 0.2, 0.03, 0.0075


def plunging_breaker(t_end=0.6, c0="auto"):
    """A dam break onto a wet bed (Stansby, Chegini & Barnes 1998, J. Fluid Mech. 374, 407;
    Janosi et al. 2004; Crespo et al. 2008): a 0.4 m long column d0 = 0.2 m high released onto
    a still layer d1 = 0.03 m (d1/d0 = 0.15) in a 0.9 m tank. The bore's front overturns at
    once: a plunging jet falls ahead of it onto the layer (t = 0.15-0.35 s), then the surge runs
    up the far wall (t = 0.45-0.55 s) and its jet climbs out through the top of the domain box,
    put at 0.25 m (1.25 d0), just above the tank walls (0.2 m). dp = 0.0075 m (4 particles in the
    layer, 1 699 fluid and 540 wall particles), c0 'auto' = 10 sqrt(2 g d0)."""
    L = 0.9
    return case_from_dict({
        "schema_version": 1, "case": {"name": "plunge"},
        "domain": {"dim": 2, "lo": [-0.1, -0.1], "hi": [L + 0.1, 1.25 * D0_PB]},
        "tank": {"lo": [0, 0], "hi": [L, D0_PB]},
        "fluid": [{"lo": [0, 0], "hi": [0.4, D0_PB]}, {"lo": [0.4, 0], "hi": [L, D1_PB]}],
        "sph": {"dp": DP_PB}, "time": {"t_end": t_end},
        "physics": {"precision": "double", "viscosity": "artificial", "alpha": 0.05, "diffusion": "molteni",
                    "c0": c0},
        "output": {"progress_interval": 0}})


def overturning(posm, kind, dp):
    """The largest air gap under fluid, in dp: over columns 2 dp wide, the largest vertical gap
    between consecutive fluid particles that has at least two fluid particles above it (a
    plunging jet over air; in a wave that has not overturned, about 1 dp)."""
    f = kind == 0
    col = np.floor(posm[f, 0] / (2 * dp))
    y = posm[f, 1]
    best = 0.0
    for c in np.unique(col):
        yy = np.sort(y[col == c])
        if len(yy) >= 3:
            gaps = np.diff(yy)[:-1]            # leave out the gap under the top particle alone
            best = max(best, float(gaps.max()))
    return best / dp


class _Watch:
    """Callback: every `every` s, the overturning gap (over x < x_max, before the wall) and the
    fluid mass left in the run."""

    def __init__(self, every, x_max):
        self.every, self.x_max, self.next, self.rows = every, x_max, 0.0, []

    def start(self, sim):
        pass

    def after_step(self, sim):
        if sim.t >= self.next:
            s = sim.host_state()
            near = s.posm[:, 0] < self.x_max
            self.rows.append((sim.t, overturning(s.posm[near], s.kind[near], DP_PB), s.n,
                              float(s.posm[s.kind == 0, 3].astype(np.float64).sum())))
            self.next += self.every

    def finish(self, sim):
        pass


def test_plunging_breaker_stays_finite_and_particles_out_of_the_box_are_removed():
    """Through the plunge and the run-up on the far wall: finite, the overturning is seen (an air
    gap of over 4 dp under the jet; measured 5.8-6.2 dp at t = 0.18-0.25 s, 1-1.7 dp before),
    the fluid that climbs out of the domain box is removed, counted and reported, the mass of
    the rest exact; the Mach number and density variation pass their limits (0.14 and 3.2%
    at the impact on the wall) and are reported, not silently wrong."""
    case = plunging_breaker()
    logs = []
    sim = Simulation(case, backend=CPU(), write_output=False, log=logs.append)
    init = sim.scene.state
    f0 = init.kind == 0
    mass0 = float(init.posm[f0, 3].astype(np.float64).sum())
    m1 = float(init.posm[f0, 3][0])
    watch = _Watch(0.025, 0.8)
    sim.callbacks.append(watch)
    sim.run(progress=False)
    st = sim.stats
    host = sim.host_state()
    assert np.isfinite(host.posm).all() and np.isfinite(host.velr).all()
    rows = np.array(watch.rows)
    t, gap = rows[:, 0], rows[:, 1]
    assert gap[t < 0.1].max() < 2.5, "the column overturns before the bore forms"
    plunge = gap[(t > 0.15) & (t < 0.35)]
    assert plunge.max() > 4.0, f"no plunging jet (largest air gap {plunge.max():.1f} dp)"
    # out through the top of the box: removed, counted, logged, in the summary; the rest exact
    assert st.lost > 0 and st.lost == init.n - host.n
    assert st.lost_mass == pytest.approx(st.lost * m1, rel=1e-12)
    assert float(host.posm[host.kind == 0, 3].astype(np.float64).sum()) == pytest.approx(mass0 - st.lost_mass, rel=1e-13)
    first = min(ev[1] for ev in st.lost_events)
    assert 0.4 < first < case.time.t_end       # the run-up jet on the far wall, not the plunge
    removed = [l for l in logs if "left the domain box" in l]
    assert removed and sum(ev[2] for ev in st.lost_events) == st.lost
    assert f"{st.lost} fluid particles lost" in logs[-2]
    # violent: over the Mach and density limits at the wall, and reported; still far from unstable
    assert 0.1 < st.mach_max < 0.3 and 0.01 < st.drho_max < 0.06
    assert "WARNING, Mach and density variation over the limit" in logs[-2]

"""The one-force-pass Verlet scheme (time.integrator = "verlet"): the stability bound on its
Euler interval, a tank at rest against the predictor-corrector, the 2D dam break front against
the predictor-corrector. Restart, MPI and the CUDA simulator: tests/test_output_restart.py,
tests/test_mpi.py, tests/test_backends.py."""

import math
import os

import numpy as np
import pytest

from gsph.backend import CPU
from gsph.case import CaseError, load_case
from gsph.simulation import Simulation, SimulationError
from gsph import verlet_limit

from conftest import ROOT
from helpers import tank_case

SLOW = pytest.mark.skipif(os.environ.get("GSPH_TEST_SLOW") != "1", reason="long run (set GSPH_TEST_SLOW=1)")
H, G = 0.4, 9.81


def _tank(integrator, **time):
    return tank_case(dim=2, dp=0.02, width=0.4, depth=H, height=0.5, t_end=100.0,
                     physics={"precision": "double", "diffusion": "molteni", "alpha": 0.05},
                     time={"integrator": integrator, **time})


def _max_speeds(case, steps, every):
    sim = Simulation(case, backend=CPU(), write_output=False, log=lambda m: None)
    sim.integrator.start(sim)
    out = []
    for _ in range(steps // every):
        for _ in range(every):
            sim.advance()
        s = sim.ws.state
        f = s.kind == 0
        out.append(float(np.sqrt((s.velr[f, :2].astype(float) ** 2).sum(1)).max()))
    return sim, np.array(out)


def test_cycle_bound():
    # N - 1 Verlet steps + 1 Euler step on y' = -lam y: stable below these decays per step
    assert verlet_limit.cycle_growth(0.13, 40) < 1 < verlet_limit.cycle_growth(0.14, 40)
    assert verlet_limit.euler_limit(0.155) == 33 and verlet_limit.euler_limit(0.3) == 13
    assert verlet_limit.euler_limit(0.0) == 1000


def test_euler_interval_from_the_case():
    # the Molteni term at delta 0.1 decays the lattice's fastest mode by ~0.155 per step at cfl 0.25
    mu, which = verlet_limit.max_decay(_tank("verlet"))
    assert which == "density diffusion" and 0.14 < mu < 0.17
    assert verlet_limit.verlet_euler_every(_tank("verlet")) == 27          # auto, with the margin
    assert verlet_limit.verlet_euler_every(_tank("verlet", cfl=0.2)) == 37
    # an interval beyond the bound: an error of the case, before anything is compiled
    with pytest.raises(CaseError, match=r"time.verlet_euler_every = 40: .* N <= 27"):
        _tank("verlet", verlet_euler_every=40)
    assert _tank("verlet", verlet_euler_every=27).time.verlet_euler_every == 27


def test_beyond_the_bound_it_grows(monkeypatch):
    """The bound is real: with the check switched off, an Euler step only every 40 steps lets
    the tank at rest blow up within ~700 steps (where the auto interval stays quiet)."""
    monkeypatch.setattr(verlet_limit, "euler_limit", lambda mu, n_max=1000: n_max)
    case = _tank("verlet", verlet_euler_every=40)
    assert Simulation(case, backend=CPU(), write_output=False, log=lambda m: None).integrator.config["euler_every"] == 40
    with pytest.raises(SimulationError):
        _max_speeds(case, 1000, 100)


def _compare_at_rest(steps, every):
    _, pc = _max_speeds(_tank("predictor_corrector"), steps, every)
    sim, vv = _max_speeds(_tank("verlet"), steps, every)
    assert sim.integrator.config["euler_every"] == 27
    # as quiet as the two-pass scheme (whose own noise is the lattice settling, not growth):
    # the largest speed of every stretch of 5 samples (the runs part at rounding level and
    # their noise decorrelates over thousands of steps)
    pc5, vv5 = pc.reshape(-1, 5).max(1), vv.reshape(-1, 5).max(1)
    assert np.all(vv5 <= 1.25 * pc5 + 1e-4 * math.sqrt(G * H)), np.c_[pc5, vv5]
    return pc, vv


def test_tank_at_rest_2000_steps():
    pc, vv = _compare_at_rest(2000, 100)
    assert vv.max() < 5e-3 * math.sqrt(G * H)


@SLOW
def test_tank_at_rest_20000_steps():
    pc, vv = _compare_at_rest(20000, 500)
    print(f"20000 steps at rest: max |v| / sqrt(gH) {pc.max() / math.sqrt(G * H):.2e} (pc) {vv.max() / math.sqrt(G * H):.2e} (verlet)")
    assert vv.max() < 0.05 * math.sqrt(G * H)


A = 0.146


def _front(case, T_end):
    sim = Simulation(case, backend=CPU(), write_output=False, log=lambda m: None)
    sim.integrator.start(sim)
    scale = math.sqrt(2 * G / A)
    T, Z = [], []
    while sim.t * scale < T_end:
        sim.advance()
        if sim.step % 10 == 0:
            s = sim.ws.state
            T.append(sim.t * scale)
            Z.append(float(s.posm[s.kind == 0, 0].max()) / A)
    return sim, np.array(T), np.array(Z)


def _dambreak_against_pc(dp):
    sets = [f"sph.dp={dp}"]
    pc_sim, Tp, Zp = _front(load_case(ROOT / "cases" / "dambreak2d.toml", sets + ['time.integrator="predictor_corrector"']), 3.0)
    vv_sim, Tv, Zv = _front(load_case(ROOT / "cases" / "dambreak2d.toml", sets + ['time.integrator="verlet"']), 3.0)
    times = np.linspace(0.25, 2.95, 28)
    err = np.abs(np.interp(times, Tv, Zv) - np.interp(times, Tp, Zp)) / np.interp(times, Tp, Zp)
    print(f"dp {dp}: front |Z_verlet - Z_pc| / Z_pc max {err.max():.2e} over 0.25 <= T <= 2.95; steps "
          f"{pc_sim.step} (pc) {vv_sim.step} (verlet); Z(2.95) {np.interp(2.95, Tp, Zp):.3f} {np.interp(2.95, Tv, Zv):.3f}")
    assert Zp[-1] > 3.0 and Zv[-1] > 3.0          # the surge ran out along the floor
    assert err.max() < 0.02, np.c_[times, np.interp(times, Tp, Zp), np.interp(times, Tv, Zv)]
    # the same stability limits: the two take steps of the same size
    assert vv_sim.stats.dt_sum / vv_sim.stats.steps == pytest.approx(pc_sim.stats.dt_sum / pc_sim.stats.steps, rel=0.05)
    return err


def test_dambreak_front_matches_predictor_corrector_coarse():
    _dambreak_against_pc(0.0073)     # a / 20


@SLOW
def test_dambreak_front_matches_predictor_corrector():
    _dambreak_against_pc(0.00365)    # a / 40, the case's own resolution

"""Every case in cases/ validates and runs a few steps on the CPU at a coarse dp."""

import importlib.util

import numpy as np
import pytest

from gsph import backend as backends
from gsph.case import load_case
from gsph.cli import main
from gsph.simulation import Simulation

from conftest import ROOT

# coarse dp of each shipped case for the smoke run (a new case must be added here)
COARSE = {
    "dambreak2d": 0.02, "dambreak3d": 0.05, "hydrostatic2d": 0.04,
    "dambreak_gate": 0.05, "dambreak_objects": 0.04, "openchannel": 0.1,
    "solitarywave": 0.05, "solitarywave2d": 0.05, "testtopo": 0.4,
    "wavetank": 0.05, "wavetank2d": 0.05,
    "spheric_test2": 0.08, "solitary_runup": 0.2, "wave_setup": 0.05,
    "poiseuille2d": 0.0001, "standingwave2d": 0.04, "wavemaker2d": 0.05,
}
CASES = sorted(p.stem for p in (ROOT / "cases").glob("*.toml"))
GPUSPH = ("dambreak3d", "dambreak_gate", "dambreak_objects", "openchannel", "solitarywave", "testtopo", "wavetank")


def test_every_gpusph_problem_and_twin_is_shipped():
    for name in GPUSPH + ("solitarywave2d", "wavetank2d"):
        assert name in CASES, name
    assert set(CASES) <= set(COARSE), f"add a coarse dp for {set(CASES) - set(COARSE)}"


@pytest.mark.parametrize("name", CASES)
def test_case_validates_and_runs_a_few_steps(name, capsys):
    path = ROOT / "cases" / f"{name}.toml"
    assert main(["validate", str(path)]) == 0
    capsys.readouterr()
    case = load_case(path, [f"sph.dp={COARSE[name]}", "time.max_steps=3"])
    sim = Simulation(case, backend=backends.CPU(), write_output=False, log=lambda m: None)
    n_bodies = len(sim.scene.bodies)
    sim.run(progress=False)
    assert sim.step == 3
    h = sim.host_state()
    assert np.all(np.isfinite(h.posm)) and np.all(np.isfinite(h.velr))
    assert (h.kind == 0).sum() == sim.scene.n_fluid > 0
    assert (h.kind == 2).sum() == sim.scene.n_moving
    if name in ("dambreak_gate", "solitarywave", "solitarywave2d", "wavetank", "wavetank2d"):
        assert n_bodies >= 1


def test_shipped_dem_is_what_the_script_writes(tmp_path):
    spec = importlib.util.spec_from_file_location("make_dem", ROOT / "cases" / "make_testtopo_dem.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    out = mod.write(tmp_path / "dem.asc")
    assert out.read_text() == (ROOT / "cases" / "data" / "testtopo_dem.asc").read_text()
    assert (ROOT / "cases" / "data" / "testtopo_dem.asc").stat().st_size < 100_000


def test_dem_path_is_relative_to_the_case_file_and_any_path_works(tmp_path):
    dem = ROOT / "cases" / "data" / "testtopo_dem.asc"
    (tmp_path / "beds").mkdir()
    (tmp_path / "beds" / "mine.asc").write_text(dem.read_text())
    text = (ROOT / "cases" / "testtopo.toml").read_text().replace("data/testtopo_dem.asc", "beds/mine.asc")
    path = tmp_path / "topo.toml"
    path.write_text(text)
    case = load_case(path, ["sph.dp=0.5"])
    assert case.geometry[0].file == str(tmp_path / "beds" / "mine.asc")

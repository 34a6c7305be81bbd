"""Analytic planes (GPUSPH's planes: [[geometry]] shape = "plane", fill = "analytic"): no
particles, a Lennard-Jones push along the normal within r0 of the plane. A 2D column in a box of
three planes stays inside them (GSPH_TEST_SLOW=1); the CUDA simulator gives the CPU's state; bad input is named;
the single-precision force kernel with planes holds no float64 (PTX in test_ptx.py)."""

import os

import numpy as np
import pytest

from gsph.backend import CPU, CUDA
from gsph.case import CaseError, case_from_dict
from gsph.simulation import Simulation

from test_backends import _run

W, H = 0.2, 0.3


def _planes_case(t_end, max_steps=None, precision="double", fluid_hi=(W, H)):
    return case_from_dict({
        "schema_version": 1, "case": {"name": "planes"},
        "domain": {"dim": 2, "lo": [-0.05, -0.05], "hi": [W + 0.05, 0.5]},
        "fluid": [{"lo": [0.0, 0.0], "hi": list(fluid_hi)}],
        "geometry": [{"shape": "plane", "fill": "analytic", "point": [0.0, 0.0], "normal": [0.0, 1.0]},
                     {"shape": "plane", "fill": "analytic", "point": [0.0, 0.0], "normal": [2.0, 0.0]},
                     {"shape": "plane", "fill": "analytic", "point": [W, 0.0], "normal": [-1.0, 0.0]}],
        "sph": {"dp": 0.02}, "time": {"t_end": t_end, "max_steps": max_steps},
        "physics": {"precision": precision, "diffusion": "molteni", "alpha": 0.1}})


@pytest.mark.skipif(os.environ.get("GSPH_TEST_SLOW") != "1", reason="long (set GSPH_TEST_SLOW=1)")
def test_three_analytic_planes_hold_a_column():
    case = _planes_case(0.5)
    sim = Simulation(case, backend=CPU(), write_output=False, log=lambda m: None)
    assert sim.scene.n_wall == 0 and sim.phys.planes == 3
    sim.integrator.start(sim)
    x_lo = y_lo = np.inf
    x_hi = -np.inf
    while sim.t < 0.5 * (1 - 1e-12):
        sim.advance()
        if sim.step % 25 == 0:
            s = sim.host_state()
            x_lo = min(x_lo, s.posm[:, 0].min()); x_hi = max(x_hi, s.posm[:, 0].max())
            y_lo = min(y_lo, s.posm[:, 1].min())
    s = sim.host_state()
    speed = np.linalg.norm(s.velr[:, :2], axis=1).max()
    print(f"analytic planes: lowest y {y_lo:.4f}, x in [{x_lo:.4f}, {x_hi:.4f}], max |v| {speed:.3g} m/s at t = {sim.t:.2f} s")
    # nobody crossed a plane (the fluid starts dp/2 = 0.01 in front of each)
    assert x_lo > 0.0 and x_hi < W and y_lo > 0.0
    assert speed < 0.1 * np.sqrt(9.81 * H)


def test_analytic_planes_cuda_simulator_matches_cpu():
    case = _planes_case(1.0, max_steps=4, fluid_hi=(0.1, 0.16))
    cpu_sim, cpu = _run(case, CPU())
    gpu_sim, gpu = _run(case, CUDA())
    assert cpu_sim.step == gpu_sim.step == 4
    # the planes push: the bottom row accelerates upwards against gravity
    assert np.abs(cpu.velr[:, :2]).max() > 1e-4
    for arr in ("posm", "velr"):
        a, b = getattr(cpu, arr), getattr(gpu, arr)
        for c in range(4):
            scale = max(np.abs(a[:, c]).max(), 1e-30)
            err = np.abs(a[:, c] - b[:, c]).max() / scale
            assert err <= 1e-10, f"{arr}[:, {c}] differs by {err:.2e} (relative)"


@pytest.mark.parametrize("change,words", [
    ({"shape": "box", "lo": [0.0, 0.0], "hi": [0.1, 0.1], "point": None, "normal": None}, "'analytic' is for shape 'plane' only"),
    ({"lo": [0.0, 0.0], "hi": [0.1, 0.1]}, "an analytic plane is infinite"),
])
def test_bad_analytic_plane_is_named(change, words):
    data = {"schema_version": 1, "case": {"name": "t"}, "domain": {"dim": 2, "lo": [-0.1, -0.1], "hi": [1.0, 1.0]},
            "fluid": [{"lo": [0.0, 0.0], "hi": [0.5, 0.5]}],
            "sph": {"dp": 0.05}, "time": {"t_end": 0.1}}
    g = {"shape": "plane", "fill": "analytic", "point": [0.0, 0.0], "normal": [0.0, 1.0]}
    g.update(change)
    data["geometry"] = [{k: v for k, v in g.items() if v is not None}]
    with pytest.raises(CaseError) as e:
        case_from_dict(data)
    text = str(e.value)
    assert "geometry.0" in text and words in text, text

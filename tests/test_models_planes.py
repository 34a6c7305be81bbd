"""Analytic planes (GPUSPH's planes: [[geometry]] shape = "plane", fill = "analytic"): no
particles, a Lennard-Jones push along the normal within r0 of the plane and, with the wall mirror
(physics.wall_mirror), the half-space behind the plane filling the kernel of the fluid within 2h
of it. A 2D column in a box of three planes holds for 2 s: nobody crosses a plane, max |v| stays
below 5% of sqrt(g H) after the start and the pressure is within 5% of hydrostatic (as the
particle walls, tests/test_models_walls.py); the half-space integrals match a lattice of wall
particles behind a plane; the CUDA simulator gives the CPU's state; bad input is named; the
single-precision force kernel with planes holds no float64 (PTX in test_ptx.py)."""

import os

import numpy as np
import pytest

from gsph.backend import CPU, CUDA
from gsph.case import CaseError, case_from_dict
from gsph.simulation import Simulation

from test_backends import _run
from test_models_walls import column_errors

W, H = 0.2, 0.3


def _planes_case(t_end, max_steps=None, precision="double", fluid_hi=(W, H), mirror=True):
    return case_from_dict({
        "schema_version": 1, "case": {"name": "planes"},
        "domain": {"dim": 2, "lo": [-0.05, -0.05], "hi": [W + 0.05, 0.5]},
        "fluid": [{"lo": [0.0, 0.0], "hi": list(fluid_hi)}],
        "geometry": [{"shape": "plane", "fill": "analytic", "point": [0.0, 0.0], "normal": [0.0, 1.0]},
                     {"shape": "plane", "fill": "analytic", "point": [0.0, 0.0], "normal": [2.0, 0.0]},
                     {"shape": "plane", "fill": "analytic", "point": [W, 0.0], "normal": [-1.0, 0.0]}],
        "sph": {"dp": 0.02}, "time": {"t_end": t_end, "max_steps": max_steps},
        "physics": {"precision": precision, "diffusion": "molteni", "alpha": 0.1, "wall_mirror": mirror}})


def test_three_analytic_planes_hold_a_column():
    from gsph.physics.eos import tait_B

    t_end = 2.0
    case = _planes_case(t_end)
    sim = Simulation(case, backend=CPU(), write_output=False, log=lambda m: None)
    assert sim.scene.n_wall == 0 and sim.phys.planes == 3 and sim.phys.wall_mirror
    sim.integrator.start(sim)
    x_lo = y_lo = np.inf
    x_hi = -np.inf
    v_max = 0.0
    while sim.t < t_end * (1 - 1e-12):
        sim.advance()
        if sim.step % 50 == 0:
            s = sim.host_state()
            x_lo = min(x_lo, s.posm[:, 0].min()); x_hi = max(x_hi, s.posm[:, 0].max())
            y_lo = min(y_lo, s.posm[:, 1].min())
            if sim.t > 0.5:
                v_max = max(v_max, np.linalg.norm(s.velr[:, :2], axis=1).max())
    s = sim.host_state()
    x, y, rho = s.posm[:, 0], s.posm[:, 1], s.velr[:, 3].astype(float)
    p = tait_B(1000.0, case.c0, 7.0) * ((rho / 1000.0) ** 7 - 1.0)
    worst, worst_floor, median, H_s = column_errors(x, y, p, case.h, case.sph.dp)
    print(f"analytic planes: lowest y {y_lo:.4f}, x in [{x_lo:.4f}, {x_hi:.4f}], max |v| after 0.5 s {v_max:.3g} m/s; "
          f"row pressure error max {100 * worst:.2f}% (rows within 2h of the floor {100 * worst_floor:.2f}%), "
          f"median {100 * median:.2f}%, free surface {H_s:.4f} m")
    # nobody crossed a plane (the fluid starts dp/2 = 0.01 in front of each)
    assert x_lo > 0.0 and x_hi < W and y_lo > 0.0
    assert v_max < 0.05 * np.sqrt(9.81 * H)
    assert worst < 0.05 and worst_floor < 0.05 and median < 0.05


def _box_of_planes_3d(t_end, max_steps=None, W3=0.1, H3=0.15, dp=0.0125):
    geo = [{"shape": "plane", "fill": "analytic", "point": [0.0, 0.0, 0.0], "normal": [0.0, 0.0, 1.0]}]
    for a in range(2):
        n = [0.0, 0.0, 0.0]; n[a] = 1.0
        geo.append({"shape": "plane", "fill": "analytic", "point": [0.0, 0.0, 0.0], "normal": n})
        n = [0.0, 0.0, 0.0]; n[a] = -1.0
        pt = [0.0, 0.0, 0.0]; pt[a] = W3
        geo.append({"shape": "plane", "fill": "analytic", "point": pt, "normal": n})
    return case_from_dict({
        "schema_version": 1, "case": {"name": "planes3d"},
        "domain": {"dim": 3, "lo": [-0.03, -0.03, -0.03], "hi": [W3 + 0.03, W3 + 0.03, H3 + 0.1]},
        "fluid": [{"lo": [0.0, 0.0, 0.0], "hi": [W3, W3, H3]}], "geometry": geo,
        "sph": {"dp": dp}, "time": {"t_end": t_end, "max_steps": max_steps},
        "physics": {"precision": "double", "diffusion": "molteni", "alpha": 0.1}})


def test_box_of_planes_3d_balances_a_resting_column():
    """3D, five planes (a box): the hydrostatic lattice at rest, one force pass. With the mirror
    the fluid deeper than 4h is balanced within 1.5 g everywhere (without it the wall rows are
    pushed by ~2 p / (rho h), 12 g here) and along the vertical edges, where two half-spaces
    overlap, the horizontal push is under 0.6 g (0.4 g measured; 1.7 g when the overlap is
    counted twice)."""
    case = _box_of_planes_3d(1.0, max_steps=1)
    sim = Simulation(case, backend=CPU(), write_output=False, log=lambda m: None)
    assert sim.phys.planes == 5
    sim.integrator.start(sim)
    ws = sim.ws
    sim.sort()
    sim.forces(ws.state.posm, ws.state.velr, ws.state.acc)
    f = np.asarray(ws.state.kind) == 0
    x = np.asarray(ws.state.posm)[f, :3]
    a = np.asarray(ws.state.acc)[f, :3]               # the net rate, gravity included
    deep = (0.15 - x[:, 2]) > 4 * case.h
    side = np.sort(np.stack([np.minimum(x[:, 0], 0.1 - x[:, 0]), np.minimum(x[:, 1], 0.1 - x[:, 1])], 1), 1)
    edge = deep & (side[:, 1] < case.h) & (x[:, 2] > 2 * case.h)
    net = np.linalg.norm(a[deep], axis=1).max()
    push = np.linalg.norm(a[edge, :2], axis=1).mean()
    print(f"3D box of planes at rest: max |net rate| {net:.2f} m/s^2 (deeper than 4h), "
          f"mean horizontal rate on the vertical edges {push:.2f} m/s^2 ({edge.sum()} particles)")
    assert edge.sum() >= 8
    assert net < 1.5 * 9.81
    assert push < 0.6 * 9.81


@pytest.mark.skipif(os.environ.get("GSPH_TEST_SLOW") != "1", reason="long (set GSPH_TEST_SLOW=1)")
def test_box_of_planes_3d_holds_a_column():
    from gsph.physics.eos import tait_B

    case = _box_of_planes_3d(1.0)
    sim = Simulation(case, backend=CPU(), write_output=False, log=lambda m: None)
    sim.integrator.start(sim)
    lo, v_max = np.inf, 0.0
    while sim.t < 1.0 * (1 - 1e-12):
        sim.advance()
        if sim.step % 50 == 0:
            s = sim.host_state()
            lo = min(lo, s.posm[:, :3].min())
            if sim.t > 0.3:
                v_max = max(v_max, np.linalg.norm(s.velr[:, :3], axis=1).max())
    s = sim.host_state()
    p = tait_B(1000.0, case.c0, 7.0) * ((s.velr[:, 3].astype(float) / 1000.0) ** 7 - 1.0)
    worst, worst_floor, median, H_s = column_errors(s.posm[:, 0], s.posm[:, 2], p, case.h, case.sph.dp)
    print(f"3D box of planes 1 s: rows {100 * worst:.2f}%, floor rows {100 * worst_floor:.2f}%, median {100 * median:.2f}%, "
          f"max |v| after 0.3 s {v_max:.3g} m/s, lowest coordinate {lo:.4f}")
    assert lo > 0.0 and s.posm[:, :2].max() < 0.1
    assert v_max < 0.05 * np.sqrt(9.81 * 0.15)
    assert worst < 0.05 and worst_floor < 0.05 and median < 0.05


@pytest.mark.parametrize("dim", [2, 3])
def test_half_space_tables_match_a_wall_lattice(dim):
    """The half-space integrals behind a plane (gamma, Gamma, m_nn) against the sums over a fine
    lattice of wall particles filling it, at a few distances d in front of it."""
    from gsph.physics.boundaries import HALF_SPACE_DQ, half_space_tables
    from gsph.physics.kernels import make_kernel, norms

    h = 1.0
    tab = half_space_tables("wendland_c2", dim, h)
    assert abs(tab[0, 0] - 0.5) < 2e-3 and abs(tab[2, 0] - 0.5) < 2e-3    # half of the kernel, half of I
    assert np.all(tab[:, -1] == 0.0)
    w, dw = make_kernel("wendland_c2", float)
    wn, gn = norms("wendland_c2", dim, h)
    a = 0.1 * h
    g = (np.arange(-22, 22) + 0.5) * a
    axes = [g] * (dim - 1) + [-(np.arange(22) + 0.5) * a]
    pts = np.stack([m.ravel() for m in np.meshgrid(*axes, indexing="ij")], axis=1)   # z = last axis < 0
    for k in (3, 10, 20):
        d = k * HALF_SPACE_DQ * h
        rel = pts.copy(); rel[:, -1] -= d               # x - x_i, the plane d below x_i
        r = np.linalg.norm(rel, axis=1)
        keep = r < 2 * h
        rel, r = rel[keep], r[keep]
        W_ = wn * np.array([w(q) for q in r / h])
        dW = gn * np.array([dw(q) for q in r / h])
        vol = a ** dim
        gam = np.sum(W_) * vol
        grad_n = np.sum(dW * (-rel[:, -1]) / r) * vol   # (grad_i W) . n summed: -Gamma
        mnn = np.sum(rel[:, -1] * dW * (-rel[:, -1]) / r) * vol
        for got, want in ((tab[0, k], gam), (tab[1, k], -grad_n), (tab[2, k], mnn)):
            assert abs(got - want) <= 0.02 * abs(want) + 1e-3, (dim, k, got, want)


@pytest.mark.parametrize("mirror", [True, False])
def test_analytic_planes_cuda_simulator_matches_cpu(mirror):
    case = _planes_case(1.0, max_steps=4, fluid_hi=(0.1, 0.16), mirror=mirror)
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


PTX_SCRIPT = r"""
import json
from gsph.physics.record import Physics
from gsph.cuda.ptx import force_kernel_ptx, count_f64, count_wraparound, registers
rows = []
for p in (Physics(dim=2, precision="single", planes=3, diffusion="molteni", shepard=True),
          Physics(dim=3, precision="single", planes=2, diffusion="ferrari", boundary="lennard_jones")):
    ptx = force_kernel_ptx(p)
    rows.append(dict(physics=p.describe(), f64=count_f64(ptx), selp=count_wraparound(ptx), registers=registers(ptx)))
print(json.dumps(rows))
"""


def test_mirror_force_kernel_ptx_is_single_precision():
    """The wall mirror's plane branches (Molteni, Ferrari, Shepard) and particle-wall branch in
    single precision: no float64, no signed-index wraparound (as tests/test_ptx.py)."""
    import json
    import subprocess
    import sys

    env = dict(os.environ, NUMBA_ENABLE_CUDASIM="0")
    proc = subprocess.run([sys.executable, "-c", PTX_SCRIPT], capture_output=True, text=True, env=env, timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    for r in json.loads(proc.stdout.strip().splitlines()[-1]):
        print(f"force kernel PTX: {r['physics']}: {r['registers']} registers, {r['f64']} f64, {r['selp']} selp.b64")
        assert r["f64"] == 0 and r["selp"] == 0, r

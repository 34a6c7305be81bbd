"""physics.precision = 'mixed' (issue 8): positions stored and integrated in float64, the pair
differences x_i - x_j formed in float64 and rounded to float32, everything else float32.

Far from the origin a float32 position cannot take a displacement v dt below half its spacing
(7.6e-6 m at 200 m); mixed keeps it. The accuracy test (a still tank 10 000 dp from the origin
against double precision) is in test_stability.py; here: the arrays' types, the increments
kept (the same tank at 200 m and at 0 m moves alike), the CUDA kernels in the simulator, the
particle files and the restart, the PTX (float64 only in the loads, the differences and their
rounding), and (slow) two MPI ranks against one."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest
import xarray as xr

from gsph.backend import CPU, CUDA
from gsph.case import case_from_dict
from gsph.simulation import Simulation

SLOW = pytest.mark.skipif(os.environ.get("GSPH_TEST_SLOW") != "1", reason="MPI run (set GSPH_TEST_SLOW=1)")
X0 = 200.0     # 10 000 dp


def _tank(x0, precision, steps, out=None, **extra):
    """A 2D dam break: a 0.1 x 0.1 m column in a 0.2 x 0.15 m tank (dp = 0.02) at x = x0."""
    data = {"schema_version": 1, "case": {"name": "mixed"}, "domain": {"dim": 2},
            "tank": {"lo": [x0, 0], "hi": [x0 + 0.2, 0.15]}, "fluid": [{"lo": [x0, 0], "hi": [x0 + 0.1, 0.1]}],
            "sph": {"dp": 0.02}, "time": {"t_end": 1e6, "max_steps": steps},
            "physics": {"precision": precision, "diffusion": "molteni"},
            "output": {"progress_interval": 0}}
    if out is not None:
        data["output"].update({"dir": str(out), "particles": {"dt": 0.0}})
        data["checkpoint"] = {"every_steps": steps}
    for k, v in extra.items():
        data.setdefault(k, {}).update(v)
    return case_from_dict(data)


def _run(case, backend=None, write_output=False):
    sim = Simulation(case, backend=backend or CPU(), write_output=write_output, log=lambda m: None)
    sim.initial = sim.host_state().sorted_by_id()
    sim.run(progress=False)
    return sim, sim.host_state().sorted_by_id()


def test_mixed_keeps_the_increments_far_from_the_origin():
    """posm (and the integrator's posm_p) float64, velr and acc float32; 60 steps of a dam break
    at 200 m move the particles as the same dam break at 0 m does (to 1e-9 m: only the
    rounding of the pair differences to float32 differs). In single precision the two differ
    by the float32 spacing at 200 m (the increments are lost)."""
    sims = {}
    for x0 in (0.0, X0):
        sims[x0] = _run(_tank(x0, "mixed", 60))
    sim, far = sims[X0]
    ws = sim.ws
    assert ws.state.posm.dtype == np.float64 and ws.posm_p.dtype == np.float64
    assert ws.state.velr.dtype == np.float32 and ws.state.acc.dtype == np.float32 and ws.velr_p.dtype == np.float32
    near = sims[0.0][1]
    f = near.kind == 0
    moved = np.abs(near.posm[f, :2] - sims[0.0][0].initial.posm[f, :2]).max()
    assert moved > 1e-4                                   # the column has started to fall
    dx = np.abs((far.posm[:, 0] - X0) - near.posm[:, 0]).max()
    dy = np.abs(far.posm[:, 1] - near.posm[:, 1]).max()
    assert dx < 1e-9 and dy < 1e-9, (dx, dy)
    _, far1 = _run(_tank(X0, "single", 60))
    _, near1 = _run(_tank(0.0, "single", 60))
    assert np.abs((far1.posm[:, 0].astype(np.float64) - X0) - near1.posm[:, 0]).max() > 3e-6


def test_mixed_cuda_simulator_matches_cpu():
    """The CUDA kernels (numba's simulator) in mixed precision at 200 m: the CPU's state after
    5 steps, positions in float64."""
    case = _tank(X0, "mixed", 5)
    cpu_sim, a = _run(case, CPU())
    gpu_sim, b = _run(case, CUDA())
    assert b.posm.dtype == np.float64 and b.velr.dtype == np.float32
    assert np.array_equal(a.pid, b.pid)
    assert np.abs(a.posm[:, :2] - b.posm[:, :2]).max() < 1e-9
    vmax = np.abs(a.velr[:, :2]).max()
    assert np.abs(a.velr[:, :2] - b.velr[:, :2]).max() < 1e-5 * vmax
    assert np.abs(a.velr[:, 3] - b.velr[:, 3]).max() < 1e-5 * 1000.0


def test_mixed_particle_files_in_float64_and_restart(tmp_path):
    """The particle files carry float64 positions (float32 rounds them to 1.5e-5 m at 200 m);
    a restart from the checkpoint keeps them float64 and goes on as the run without it."""
    steps = 8
    sim, ref = _run(_tank(X0, "mixed", 2 * steps), write_output=False)
    out = tmp_path / "out"
    first, _ = _run(_tank(X0, "mixed", steps, out=out), write_output=True)
    last = sorted((out / "particles").glob("particles_*.nc"))[-1]
    host = first.host_state().sorted_by_id()
    with xr.open_dataset(last) as ds:
        assert ds.x.dtype == np.float64 and ds.y.dtype == np.float64 and ds.u.dtype == np.float32
        np.testing.assert_array_equal(ds.x.values[0], host.posm[:, 0])
    ckpt = sorted((out / "checkpoint").glob("*.h5"))
    assert ckpt, list(out.iterdir())
    again = Simulation(_tank(X0, "mixed", 2 * steps), backend=CPU(), write_output=False, log=lambda m: None)
    again.restore(ckpt[-1])
    assert again.ws.state.posm.dtype == np.float64 and again.step == steps
    np.testing.assert_array_equal(again.host_state().sorted_by_id().posm, host.posm)
    again.run(progress=False)
    res = again.host_state().sorted_by_id()
    # the restart sorts again (a different summation order): rounding only
    assert np.abs(res.posm[:, :2] - ref.posm[:, :2]).max() < 1e-7


PTX = r"""
import collections, json, re
from gsph.physics.record import Physics
from gsph.cuda.ptx import force_kernel_ptx, model_pass_ptx
rows = []
for name, p in (("forces", Physics(dim=3, precision="mixed", diffusion="molteni")),
                ("forces", Physics(dim=2, precision="mixed", viscosity="sps", periodic_x=True, planes=1, xsph=True)),
                ("mdbc", Physics(dim=3, precision="mixed", boundary="mdbc")),
                ("mls", Physics(dim=2, precision="mixed", density_reinit="mls"))):
    ptx = force_kernel_ptx(p) if name == "forces" else model_pass_ptx(name, p)
    ops = collections.Counter(t for t in re.findall(r"\b[a-z]+(?:\.[a-z0-9]+)+", ptx) if ".f64" in t)
    rows.append(dict(name=name + ": " + p.describe(), ops=dict(ops)))
print(json.dumps(rows))
"""


def test_mixed_ptx_has_float64_only_in_the_position_differences():
    """The force kernel and the mDBC and MLS passes in mixed precision, compiled to PTX (no GPU):
    float64 loads of posm, float64 subtractions (x_i - x_j, x_i - a plane's point) and their
    conversion to float32; no float64 multiply, add, fma, division or square root. The mDBC
    pass also forms its ghost node x_i + 2 d n and finds its cell in float64 (once a wall
    particle: an add and a multiply per axis, as the cell sort does)."""
    env = dict(os.environ, NUMBA_ENABLE_CUDASIM="0")
    proc = subprocess.run([sys.executable, "-c", PTX], capture_output=True, text=True, env=env, timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    # loads, differences, their rounding to float32 (and float32 parameters widened for them)
    allowed = {"ld.global.f64", "ld.global.nc.f64", "sub.f64", "sub.rn.f64", "cvt.rn.f32.f64", "cvt.rn.ftz.f32.f64",
               "cvt.f64.f32", "cvt.ftz.f64.f32"}
    ghost = {"add.f64", "mul.f64", "setp.ltu.f64", "setp.lt.f64", "setp.ge.f64", "setp.geu.f64",
             "cvt.rzi.s32.f64"}
    for r in json.loads(proc.stdout.strip().splitlines()[-1]):
        print(r)
        ops = r["ops"]
        assert ops.get("sub.f64", 0) + ops.get("sub.rn.f64", 0) >= 2, r
        if r["name"].startswith("mdbc"):
            assert set(ops) <= allowed | ghost and ops.get("mul.f64", 0) <= 3 and ops.get("add.f64", 0) <= 3, r
        else:
            assert set(ops) <= allowed, r


@SLOW
def test_mixed_two_ranks_match_one_rank(tmp_path):
    """Two MPI slabs (halos, migration) in mixed precision at 200 m: the one-rank state."""
    from test_mpi import DRIVER, MPIRUN, assert_same, mpirun, one_rank

    if MPIRUN is None:
        pytest.skip("mpirun not found (pip install mpich)")
    text = f"""
schema_version = 1
[case]
name = "mixedmpi"
[domain]
dim = 2
[tank]
lo = [{X0}, 0.0]
hi = [{X0 + 0.6}, 0.4]
[[fluid]]
lo = [{X0}, 0.0]
hi = [{X0 + 0.2}, 0.3]
[sph]
dp = 0.02
[physics]
precision = "mixed"
[time]
t_end = 10.0
[output]
progress_interval = 0
"""
    path = tmp_path / "case.toml"
    path.write_text(text)
    steps = 40
    ref, rows, _ = one_rank(path, [], steps)
    assert ref.posm.dtype == np.float64
    mpirun(2, DRIVER, path, tmp_path / "two.npz", "--steps", steps)
    res = np.load(tmp_path / "two.npz")
    assert res["posm"].dtype == np.float64
    assert_same(ref, res, 1e-4 * 0.02)

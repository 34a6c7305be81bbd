"""MPI halos wider than one cell column (gsph.decomp.halo.halo_width): cells of h (the search
reaches two columns) and mDBC (a halo wall particle's density comes from the fluid around its
ghost node, beyond the plain halo); 2 ranks against 1 rank to 1e-10 in double, CPU backend.
With the one-column halo of before, the first and the last of these fail (checked: 4e-3 m and
1.5e-3 m off)."""

from __future__ import annotations

import numpy as np
import pytest

from test_mpi import DAMBREAK, DRIVER, PERIODIC_X, assert_same, mpirun, needs_mpirun, one_rank

CELLS_OF_H = 'sph.cell_size="h"'


def _sets(*overrides):
    return sum((["--set", o] for o in overrides), [])


@needs_mpirun
def test_cells_of_h_dambreak_two_ranks_match_one_rank(tmp_path):
    case = tmp_path / "dambreak.toml"
    case.write_text(DAMBREAK)
    out = tmp_path / "h.npz"
    sets = [CELLS_OF_H, "physics.c0=10", "decomp.balance_every=5"]
    mpirun(2, DRIVER, case, out, "--steps", 200, *_sets(*sets))
    res = np.load(out)
    assert res["steps"][-1, 4] > 20 and res["steps"][-1, 5] >= 1   # migrations and a rebalance
    assert (np.diff(res["bounds"]) >= 2).all()                       # slabs at least the halo wide
    ref, rows, _ = one_rank(case, sets, 200)
    assert np.array_equal(res["steps"][:, 1], rows[:, 1])
    assert_same(ref, res, 1e-10)


@needs_mpirun
def test_cells_of_h_periodic_ring_two_ranks_match_one_rank(tmp_path):
    """Two ghost columns at either end of the ring; the images shifted by the period land where
    the receiver sorts them (lattice particles on cell edges round either way)."""
    case = tmp_path / "periodic.toml"
    case.write_text(PERIODIC_X)
    out = tmp_path / "p.npz"
    mpirun(2, DRIVER, case, out, "--steps", 200, *_sets(CELLS_OF_H))
    res = np.load(out)
    ref, rows, _ = one_rank(case, [CELLS_OF_H], 200)
    assert np.array_equal(res["steps"][:, 1], rows[:, 1])
    assert_same(ref, res, 1e-10)


# A dam break with mDBC walls and an obstacle that the slab face crosses (bounds [0, 5, 14]:
# the face at x = 0.185 m, the obstacle 0.18 .. 0.22 m)
MDBC = DAMBREAK.replace("hi = [0.2, 0.3]", "hi = [0.3, 0.2]").replace("[physics]", """[[solids]]
center = [0.2, 0.05]
size = [0.04, 0.1]
[physics]
boundary = "mdbc\"""")


@needs_mpirun
def test_mdbc_slab_face_across_a_wall_two_ranks_match_one_rank(tmp_path):
    case = tmp_path / "mdbc.toml"
    case.write_text(MDBC)
    out = tmp_path / "m.npz"
    sets = ["physics.c0=10", "decomp.balance_every=0"]
    mpirun(2, DRIVER, case, out, "--steps", 150, *_sets(*sets))
    res = np.load(out)
    assert list(res["bounds"]) == [0, 5, 14]
    ref, _, _ = one_rank(case, sets, 150)
    assert_same(ref, res, 1e-10)


def test_halo_width_follows_the_reach_and_the_models():
    from gsph.backend import CPU
    from gsph.case import load_case
    from gsph.decomp.halo import halo_width, mdbc_ghost_reach
    from gsph.simulation import Simulation
    import tempfile
    from pathlib import Path

    with tempfile.TemporaryDirectory() as d:
        p = Path(d) / "c.toml"
        p.write_text(MDBC)

        def sim(*o):
            return Simulation(load_case(p, list(o)), backend=CPU(), write_output=False, log=lambda m: None)

        dyn = sim('physics.boundary="dynamic"')
        assert halo_width(dyn) == 1
        assert halo_width(sim('physics.boundary="dynamic"', CELLS_OF_H)) == 2
        assert halo_width(sim('physics.boundary="dynamic"', 'physics.viscosity="sps"')) == 2
        assert halo_width(sim('physics.boundary="dynamic"', 'physics.diffusion="antuono"')) == 2
        m = sim()
        # the tank's side walls: three layers, the deepest 2.5 dp below the surface, normal along x
        assert mdbc_ghost_reach(m) == pytest.approx(5 * 0.02)
        assert halo_width(m) == 2 + int(np.ceil(0.1 / m.grid.cell[0]))


# ------------------------------------------------------------------------------ overlap
def _overlap_pair(tmp_path, text, steps, sets, backend="cpu", ranks=2):
    """The case on `ranks` ranks with decomp.overlap off and on: (off, on) results."""
    import os
    import subprocess
    import sys

    from test_mpi import MPIRUN, ROOT, mpi_env

    case = tmp_path / "case.toml"
    case.write_text(text)
    env = mpi_env()
    if backend == "cuda":
        env["NUMBA_ENABLE_CUDASIM"] = "1"
    res = []
    for on in ("false", "true"):
        out = tmp_path / f"o_{on}.npz"
        cmd = [MPIRUN, "-n", str(ranks), sys.executable, str(DRIVER), str(case), str(out), "--steps", str(steps),
               "--backend", backend, *_sets(*sets, f"decomp.overlap={on}")]
        proc = subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True, timeout=400)
        assert proc.returncode == 0, proc.stderr[-3000:]
        res.append(np.load(out))
    return res


def _assert_identical(off, on):
    for k in ("posm", "velr", "pid", "t", "steps"):
        assert np.array_equal(off[k], on[k]), f"{k} differs with decomp.overlap"
    sent, skipped, overlapped, _ = on["refreshes"]
    steps = int(on["steps"][-1, 0])
    assert overlapped > 0 and sent == 0, on["refreshes"]        # every refreshed pass split
    assert skipped == int(on["sorts"])                           # the first pass after a sort needs none
    assert skipped + overlapped == 2 * steps                     # the predictor-corrector's two a step
    assert off["refreshes"][2] == 0 and off["refreshes"][0] == overlapped
    inner, rest = on["split"]
    assert inner > 0 and rest > 0, on["split"]


@needs_mpirun
def test_overlap_is_bit_identical_cpu(tmp_path):
    """The predictor-corrector's second force pass split around the halo refresh (interior
    particles first, then the face and halo rows) gives the same bits, with migrations, a
    rebalance and cells of h (reach 2); and equals one rank."""
    sets = [CELLS_OF_H, "physics.c0=10", "decomp.balance_every=5"]
    off, on = _overlap_pair(tmp_path, DAMBREAK, 200, sets)
    _assert_identical(off, on)
    assert on["steps"][-1, 4] > 20 and on["steps"][-1, 5] >= 1
    ref, _, _ = one_rank(tmp_path / "case.toml", sets, 200)
    assert_same(ref, on, 1e-10)


@needs_mpirun
def test_overlap_is_bit_identical_cuda_simulator(tmp_path):
    """The same on the CUDA path (the rows launcher, the ordered split by a scan), numba's
    simulator, single precision, the tiny dam break (bounds [0, 3, 8])."""
    from test_mpi import TINY

    off, on = _overlap_pair(tmp_path, TINY, 3, [], backend="cuda")
    _assert_identical(off, on)


@needs_mpirun
def test_density_reinit_two_ranks_match_one_rank(tmp_path):
    """The Shepard re-initialisation after a step sums over neighbours: the halo copies are
    refreshed with their owners' end-of-step state first (without: 1.6e-6 m off after 100
    steps)."""
    case = tmp_path / "dambreak.toml"
    case.write_text(DAMBREAK)
    out = tmp_path / "r.npz"
    sets = ["physics.c0=10", 'physics.density_reinit="shepard"', "physics.reinit_every=5"]
    mpirun(2, DRIVER, case, out, "--steps", 100, *_sets(*sets))
    res = np.load(out)
    ref, _, _ = one_rank(case, sets, 100)
    assert_same(ref, res, 1e-10)


@needs_mpirun
def test_sps_two_ranks_match_one_rank(tmp_path):
    """SPS and Antuono's diffusion: the force pass reads the neighbours' stress from the strain
    pass and their density gradient from the gradient pass, so a halo copy needs its own
    neighbours too (halos of 2R columns; SPS with R: 7e-8 m off after 150 steps). Both models in
    one run (one compiled variant); halo_width's test checks each on its own."""
    case = tmp_path / "dambreak.toml"
    case.write_text(DAMBREAK)
    out = tmp_path / "s.npz"
    sets = ["physics.c0=10", 'physics.viscosity="sps"', "physics.nu=1e-4", 'physics.diffusion="antuono"',
            "decomp.balance_every=5"]
    mpirun(2, DRIVER, case, out, "--steps", 150, *_sets(*sets))
    res = np.load(out)
    assert res["steps"][-1, 4] > 0
    ref, _, _ = one_rank(case, sets, 150)
    assert_same(ref, res, 1e-10)


# A floating box in still water, cut by the slab face (particle quantiles put it at x ~ 0.4 m,
# the box's centre): its force and torque are sums over both ranks' body particles, each next to
# the other rank's fluid.
FLOATING = """
schema_version = 1
[case]
name = "float_mpi"
[domain]
dim = 2
[tank]
lo = [0.0, 0.0]
hi = [0.8, 0.4]
[[fluid]]
lo = [0.0, 0.0]
hi = [0.8, 0.2]
[[geometry]]
name = "box"
shape = "box"
fill = "solid"
center = [0.53, 0.19]
size = [0.16, 0.08]
rotation = { angle_deg = 8.0 }
floating = { density = 400.0 }
[sph]
dp = 0.02
[physics]
precision = "double"
boundary = "mdbc"
c0 = 10.0
diffusion = "molteni"
[time]
t_end = 10.0
[output]
progress_interval = 0
"""


@needs_mpirun
@pytest.mark.parametrize("boundary", ["dynamic", "mdbc"])
def test_floating_body_across_the_slab_face_two_ranks_match_one_rank(tmp_path, boundary):
    """The body's sums come after the step, when each rank's halo copies were integrated from a
    partial neighbourhood: they are refreshed first, so the force, the body's motion and every
    particle match one rank (without it, dynamic walls: 2.7e-10 m and 4.9e-8 of |v|max off)."""
    case = tmp_path / "float.toml"
    case.write_text(FLOATING)
    out = tmp_path / "f.npz"
    sets = ["decomp.balance_every=0", f'physics.boundary="{boundary}"']
    mpirun(2, DRIVER, case, out, "--steps", 120, *_sets(*sets))
    res = np.load(out)
    assert list(res["bounds"]) == [0, 9, 17]    # the face at x = 0.53 m, the box 0.45 .. 0.61 m
    ref, _, _ = one_rank(case, sets, 120)
    body = ref.kind == 2
    assert np.ptp(ref.posm[body, 1]) > 0 and res["posm"][body, 1].mean() > 0.19 + 0.002   # it rose
    assert_same(ref, res, 1e-10)

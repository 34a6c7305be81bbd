"""Gauges and probes on 2 ranks equal 1 rank (each rank sums the particles it owns, then an
allreduce; rank 0 writes)."""

import numpy as np
import pytest
import xarray as xr

from test_mpi import MPIRUN, mpirun, needs_mpirun

CASE = """
schema_version = 1
[case]
name = "mpigauges"
[domain]
dim = 2
[tank]
lo = [0.0, 0.0]
hi = [0.6, 0.4]
[[fluid]]
lo = [0.0, 0.0]
hi = [0.2, 0.3]
[sph]
dp = 0.02
reuse_cells = false
[physics]
precision = "double"
[time]
t_end = 0.08
[output]
dir = "OUT"
progress_interval = 0
particles = { dt = 0 }
energy = { dt = 0.01 }
[output.gauges]
dt = 0.01
[output.probes]
dt = 0.01
[[gauges]]
name = "G1"
x = 0.1
[[gauges]]
name = "G2"
x = 0.45
[[probes]]
name = "P1"
x = 0.15
y = 0.05
"""


def _one_and_two_ranks(tmp_path, text, read):
    """`gsph` on the case text (output.dir = "OUT") under mpirun -n 1 and -n 2: read(out dir) of each."""
    results = []
    for n in (1, 2):
        out = tmp_path / f"r{n}"
        case = tmp_path / f"case{n}.toml"
        case.write_text(text.replace("OUT", str(out)))
        mpirun(n, "-m", "gsph", case, "--backend", "cpu", "--quiet", timeout=400)
        results.append(read(out))
    return results


@needs_mpirun
@pytest.mark.parametrize("reuse", ["false", "true"])
def test_gauges_and_probes_two_ranks_equal_one_rank(tmp_path, reuse):
    """Sorting every step, and reusing the cell lists (a particle owned by one rank may then
    drift past the slab face until the next sort: the neighbour's halo copy of it is counted)."""
    def read(out):
        with xr.open_dataset(out / "gauges.nc") as g, xr.open_dataset(out / "probes.nc") as p, \
                xr.open_dataset(out / "energy.nc") as e:
            energy = np.stack([e[v].values for v in ("kinetic_energy", "potential_energy", "compressible_energy",
                                                     "boundary_compressible_energy", "fluid_particles")])
            return g.eta.values.copy(), p.p.values.copy(), p.u.values.copy(), energy

    text = CASE.replace("reuse_cells = false", f"reuse_cells = {reuse}")
    (e1, p1, u1, en1), (e2, p2, u2, en2) = _one_and_two_ranks(tmp_path, text, read)
    # energy.nc: the particles each rank owns, summed over the ranks (the surge crosses the slab face)
    assert en1.shape == en2.shape and en1[0].max() > 1.0 and np.all(en1[4] == en1[4, 0])
    np.testing.assert_allclose(en2, en1, rtol=1e-9, atol=1e-9)
    assert e1.shape == e2.shape and e1.shape[0] >= 8
    assert np.isfinite(e1).all()
    # the surge has reached the second gauge's slab and the column is falling at the first
    assert np.nanmax(np.abs(np.diff(e1[:, 0]))) > 1e-3
    np.testing.assert_allclose(e2, e1, atol=1e-9)
    np.testing.assert_allclose(p2, p1, rtol=1e-9, atol=1e-6)
    np.testing.assert_allclose(u2, u1, rtol=1e-9, atol=1e-12)


@needs_mpirun
def test_forces_of_a_body_across_the_slab_face_two_ranks_equal_one_rank(tmp_path):
    """forces.nc on 2 ranks (each sums the piece's particles it owns, after the step, with its
    halo copies refreshed) equals 1 rank: a bore from a raised column at the left end runs over a
    fixed box whose left face lies next to the slab face (x = 0.41 m, bounds [0, 7, 17])."""
    from test_mpi_halo import FLOATING

    text = FLOATING.replace("floating = { density = 400.0 }\n", "").replace("center = [0.53, 0.19]", "center = [0.5, 0.1]")
    text = text.replace('boundary = "mdbc"', 'boundary = "dynamic"')   # halos of one column
    # a raised column at the left end: its bore runs over the box and through the face
    text = text.replace("[[geometry]]", "[[fluid]]\nlo = [0.0, 0.2]\nhi = [0.2, 0.32]\n[[geometry]]", 1)
    text = text.replace("t_end = 10.0", "t_end = 0.05").replace("progress_interval = 0", """progress_interval = 0
dir = "OUT"
particles = { dt = 0 }
forces = { dt = 0.005, bodies = ["box"] }""").replace("[sph]", "[decomp]\nbalance_every = 0\n[sph]\nreuse_cells = true")
    def read(out):
        with xr.open_dataset(out / "forces.nc") as ds:
            return np.stack([ds["fx"].values[:, 0], ds["fy"].values[:, 0]])

    res = dict(zip((1, 2), _one_and_two_ranks(tmp_path, text, read)))
    assert res[1].shape == res[2].shape and res[1].shape[1] >= 8
    assert np.isfinite(res[1]).all() and np.abs(res[1][1]).max() > 10.0   # the water on the box
    np.testing.assert_allclose(res[2], res[1], rtol=1e-9, atol=1e-9)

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


@needs_mpirun
def test_gauges_and_probes_two_ranks_equal_one_rank(tmp_path):
    results = {}
    for n in (1, 2):
        out = tmp_path / f"r{n}"
        case = tmp_path / f"case{n}.toml"
        case.write_text(CASE.replace("OUT", str(out)))
        mpirun(n, "-m", "gsph", case, "--backend", "cpu", "--quiet", timeout=400)
        with xr.open_dataset(out / "gauges.nc") as g, xr.open_dataset(out / "probes.nc") as p:
            results[n] = (g.eta.values.copy(), p.p.values.copy(), p.u.values.copy())
    (e1, p1, u1), (e2, p2, u2) = results[1], results[2]
    assert e1.shape == e2.shape and e1.shape[0] >= 8
    assert np.isfinite(e1).all()
    # the surge has reached the second gauge's slab and the column is falling at the first
    assert np.nanmax(np.abs(np.diff(e1[:, 0]))) > 1e-3
    np.testing.assert_allclose(e2, e1, atol=1e-9)
    np.testing.assert_allclose(p2, p1, rtol=1e-9, atol=1e-6)
    np.testing.assert_allclose(u2, u1, rtol=1e-9, atol=1e-12)

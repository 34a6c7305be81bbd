"""Wave gauges and probes: still water level in a tank at rest, the CUDA kernel (simulator)
against the CPU, rank-split sums, the crossing search, and bad gauge input."""

import numpy as np
import pytest
import xarray as xr

from gsph.backend import CPU, CUDA
from gsph.case import CaseError
from gsph.io import sampling
from gsph.io.series import Lines
from gsph.simulation import Simulation

from helpers import pythonpath
from output_cases import output_case, output_case_dict


@pytest.mark.parametrize("dim", [2, 3])
def test_still_water_level_within_quarter_dp(tmp_path, dim):
    if dim == 2:
        dp, depth = 0.02, 0.2
        case = output_case(tmp_path / "still", dp=dp, depth=depth, t_end=0.1, every_output=False,
                           gauges=[{"name": f"G{k}", "x": x} for k, x in enumerate((0.05, 0.2, 0.33))],
                           output={"gauges": {"dt": 0.01}})
    else:  # threshold 0.5 in 3D
        dp, depth = 0.025, 0.1
        case = output_case(tmp_path / "still", dim=3, dp=dp, width=0.15, depth=depth, height=0.15, t_end=0.05,
                           every_output=False, output={"gauges": {"dt": 0.005}},
                           gauges=[{"name": "G1", "x": 0.075, "y": 0.075}, {"name": "G2", "x": 0.03, "y": 0.1}])
    sim = Simulation(case, backend=CPU(), log=lambda m: None)
    sim.run(progress=False)
    g = xr.open_dataset(tmp_path / "still" / "gauges.nc")
    assert g.sizes["time"] == 11
    assert float(g.swl) == pytest.approx(depth)
    err = np.abs(g.eta.values)
    assert err.max() < dp / 4, err.max()
    assert (g.eta_quality.values == 0).all()


@pytest.fixture(scope="module")
def tank_sims():
    # a small 2D dam break: a column in one corner, a few hundred particles
    case = output_case("unused", dp=0.02, width=0.3, depth=0.2, height=0.3, every_output=False,
                       fluid=[{"lo": [0.0, 0.0], "hi": [0.12, 0.2]}], tank={"wall_layers": 2},
                       time={"t_end": 1.0, "max_steps": 3})
    sims = {}
    for name, backend in (("cpu", CPU()), ("cuda", CUDA())):
        sim = Simulation(case, backend=backend, write_output=False, log=lambda m: None)
        sim.run(progress=False)
        sims[name] = sim
    return case, sims


def _lines(sim):
    xs = (0.02, 0.06, 0.1, 0.14, 0.25)
    return Lines(sim, [(x,) for x in xs], [(0.0, 0.3)] * len(xs))


def test_gauge_kernel_cuda_simulator_matches_cpu(tank_sims):
    case, sims = tank_sims
    phi = {}
    for name, sim in sims.items():
        lines = _lines(sim)
        phi[name] = lines.sampler.sums(sim)[:, 0]
        assert lines.sampler.n > 100
    assert phi["cpu"].max() > 0.9
    np.testing.assert_allclose(phi["cuda"], phi["cpu"], rtol=1e-10, atol=1e-12)
    zc, qc, _ = _lines(sims["cpu"]).surface(sims["cpu"])
    zg, qg, _ = _lines(sims["cuda"]).surface(sims["cuda"])
    np.testing.assert_allclose(zg, zc, atol=1e-10)
    np.testing.assert_array_equal(qg, qc)
    # the column is about 0.2 m high, the far gauge is dry
    assert abs(zc[0] - 0.2) < 0.02 and qc[-1] == sampling.QUALITY_DRY
    pts = np.array([[0.05, 0.1], [0.2, 0.01], [0.05, 0.29]])
    full = {name: sampling.PointSampler(sim, pts, full=True).sums(sim) for name, sim in sims.items()}
    np.testing.assert_allclose(full["cuda"], full["cpu"], rtol=1e-10, atol=1e-9)


def test_rank_split_sums_equal_one_rank(tank_sims):
    """With MPI each rank sums the particles of its slab, then allreduce: emulated here with two
    ownership ranges on one process."""
    case, sims = tank_sims
    sim = sims["cpu"]
    whole = _lines(sim).sampler.sums(sim)
    parts = []
    for own in ((-np.inf, 0.07), (0.07, np.inf)):
        sim.owned_x_range = own
        parts.append(_lines(sim).sampler.sums(sim))
    del sim.owned_x_range
    assert parts[0][:, 0].max() > 0.1 and parts[1][:, 0].max() > 0.1
    np.testing.assert_allclose(parts[0] + parts[1], whole, rtol=1e-12, atol=1e-14)


def test_surface_crossing():
    z = np.arange(0, 1.0001, 0.1)
    phi = np.array([0.3, 0.9, 1.0, 1.0, 0.8, 0.2, 0.0, 0.0, 0.0, 0.0, 0.0])
    zs, q, bottom = sampling.surface_crossing(phi, z, 0.5)
    assert zs == pytest.approx(0.4 + 0.1 * 0.3 / 0.6) and q == sampling.QUALITY_OK and bottom == pytest.approx(0.1)
    splash = phi.copy(); splash[8] = 0.7
    assert sampling.surface_crossing(splash, z, 0.5)[1] == sampling.QUALITY_SEVERAL
    assert sampling.surface_crossing(splash, z, 0.5)[0] == pytest.approx(zs)
    assert sampling.surface_crossing(np.zeros(11), z, 0.5)[:2] == (0.0, sampling.QUALITY_DRY)
    assert sampling.surface_crossing(np.ones(11), z, 0.5)[:2] == (1.0, sampling.QUALITY_SUBMERGED)


BAD = {
    "gauge outside": ({"gauges": [{"name": "G", "x": 0.9}]}, ["gauges.0.x", "0.9", "outside the domain"]),
    "y in 2D": ({"gauges": [{"name": "G", "x": 0.1, "y": 0.1}]}, ["gauges.0.y", "2D"]),
    "duplicate": ({"gauges": [{"name": "G", "x": 0.1}, {"name": "G", "x": 0.2}]}, ["gauges.1.name", "twice"]),
    "bad z range": ({"gauges": [{"name": "G", "x": 0.1, "z": [0.3, 0.1]}]}, ["gauges.0.z", "[0.3, 0.1]"]),
    "threshold": ({"output": {"gauges": {"threshold": 1.5}}}, ["output.gauges.threshold", "1.5"]),
    "probe w in 2D": ({"probes": [{"name": "P", "x": 0.1, "y": 0.1, "quantities": ["w"]}]}, ["probes.0.quantities", "'w'"]),
    "probe typo": ({"probes": [{"name": "P", "x": 0.1, "y": 0.1, "quantity": ["p"]}]}, ["probes.0.quantity", "unknown key"]),
    "fields axis": ({"output": {"fields": {"dt": 0.1, "x": [0.0, 0.4, 0.05]}}}, ["output.fields.y", "required"]),
    "spin-up": ({"gauges": [{"name": "G", "x": 0.1}], "output": {"mean": {"spin_up": 5.0}}}, ["output.mean.spin_up", "t_end"]),
    "bad name": ({"gauges": [{"name": "a b", "x": 0.1}]}, ["gauges.0.name", "'a b'"]),
}


@pytest.mark.parametrize("name", list(BAD))
def test_bad_output_input(tmp_path, name):
    from gsph.case import case_from_dict

    extra, expected = BAD[name]
    data = output_case_dict(tmp_path / "bad", every_output=False)
    for k, v in extra.items():
        if isinstance(v, dict):
            for kk, vv in v.items():
                data[k].setdefault(kk, {}).update(vv) if isinstance(vv, dict) else data[k].__setitem__(kk, vv)
        else:
            data[k] = v
    with pytest.raises(CaseError) as err:
        case_from_dict(data)
    text = str(err.value)
    for piece in expected:
        assert piece in text, text


def test_3d_needs_y():
    from gsph.case import case_from_dict

    data = output_case_dict("x", dim=3, every_output=False, gauges=[{"name": "G", "x": 0.1}],
                            probes=[{"name": "P", "x": 0.1, "y": 0.1}])
    with pytest.raises(CaseError) as err:
        case_from_dict(data)
    assert "gauges.0.y: required in a 3D case" in str(err.value)
    assert "probes.0.z: required in a 3D case" in str(err.value)


PTX_SCRIPT = r"""
import json
from gsph.physics.record import Physics
from gsph.io.sampling import point_sums_ptx
from gsph.cuda.ptx import count_f64, count_wraparound
rows = []
for p in (Physics(dim=3, precision="single"), Physics(dim=2, precision="single", kernel="cubic_spline")):
    ptx = point_sums_ptx(p, full=True)
    rows.append(dict(f64=count_f64(ptx), selp=count_wraparound(ptx)))
print(json.dumps(rows))
"""


def test_point_kernel_ptx_is_single_precision(root):
    import json
    import os
    import subprocess
    import sys

    env = dict(os.environ, NUMBA_ENABLE_CUDASIM="0", PYTHONPATH=pythonpath(root))
    proc = subprocess.run([sys.executable, "-c", PTX_SCRIPT], capture_output=True, text=True, env=env,
                          timeout=600, cwd=root)
    assert proc.returncode == 0, proc.stderr[-3000:]
    for row in json.loads(proc.stdout.strip().splitlines()[-1]):
        assert row == {"f64": 0, "selp": 0}, row

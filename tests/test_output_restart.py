"""Restart continues exactly: 100 steps straight against 50 + checkpoint + restart + 50 (double
precision, CPU): the same state and the same gauge files; the series are trimmed on restart."""

import json

import numpy as np
import pytest
import xarray as xr

from gsph.backend import CPU
from gsph.io.checkpoint import resolve_restart
from gsph.simulation import Simulation

from output_cases import output_case

DATA = ("eta", "eta_quality")


def _case(out, steps, integrator):
    return output_case(out, dp=0.02, width=0.3, depth=0.2, height=0.3, t_end=1.0, every_output=False,
                       fluid=[{"lo": [0.0, 0.0], "hi": [0.12, 0.2]}],
                       gauges=[{"name": "G1", "x": 0.05}, {"name": "G2", "x": 0.2}],
                       probes=[{"name": "P1", "x": 0.1, "y": 0.05}],
                       overtopping_sections=[{"name": "S", "x": 0.15}],
                       time={"t_end": 1.0, "max_steps": steps, "integrator": integrator},
                       output={"gauges": {"dt": 0.001}, "probes": {"dt": 0.0015}, "mean": {"spin_up": 0.002},
                               "particles": {"dt": 0.005}},
                       physics={"precision": "double", "diffusion": "molteni"})


def _run(case, restart=None):
    sim = Simulation(case, backend=CPU(), log=lambda m: None)
    if restart is not None:
        sim.restore(restart)
    sim.run(progress=False)
    return sim


@pytest.mark.parametrize("integrator", ["predictor_corrector", "symplectic", "verlet"])
def test_restart_is_exact(tmp_path, integrator):
    a = _run(_case(tmp_path / "straight", 100, integrator))
    b1 = _run(_case(tmp_path / "split", 50, integrator))
    assert b1.step == 50
    ckpt, manifest = resolve_restart("auto", tmp_path / "split")
    assert manifest["step"] == 50 and ckpt.exists()
    b = _run(_case(tmp_path / "split", 100, integrator), restart=ckpt)
    assert a.step == b.step == 100
    assert a.t == b.t
    sa, sb = a.host_state().sorted_by_id(), b.host_state().sorted_by_id()
    for name in ("posm", "velr"):
        np.testing.assert_allclose(getattr(sb, name), getattr(sa, name), rtol=0, atol=1e-12)
    for name in ("gauges.nc", "probes.nc", "overtopping.nc", "mean.nc"):
        da = xr.open_dataset(tmp_path / "straight" / name)
        db = xr.open_dataset(tmp_path / "split" / name)
        assert da.sizes == db.sizes, name
        for v in da.data_vars:
            np.testing.assert_array_equal(da[v].values, db[v].values, err_msg=f"{name}:{v}")
        np.testing.assert_array_equal(da.time.values, db.time.values)
    ga = (tmp_path / "straight" / "gauges.csv").read_text()
    gb = (tmp_path / "split" / "gauges.csv").read_text()
    assert ga == gb


def test_restart_trims_series_written_after_the_checkpoint(tmp_path):
    out = tmp_path / "run"
    case = _case(out, 40, "predictor_corrector")
    sim = _run(case)
    ckpts = sorted((out / "checkpoint").glob("ckpt_*.json"))
    assert len(ckpts) == 1
    t_ckpt = json.loads(ckpts[0].read_text())["t"]
    # run on past the checkpoint, without a new one: the files get records after t_ckpt
    _run(_case(out, 60, "predictor_corrector").model_copy(
        update={"checkpoint": case.checkpoint.model_copy(update={"at_end": False})}),
        restart=resolve_restart("auto", out)[0])
    assert float(xr.open_dataset(out / "gauges.nc").elapsed_time.max()) > t_ckpt
    # a restart from the checkpoint trims them back to t <= t_ckpt before going on
    sim = Simulation(case, backend=CPU(), log=lambda m: None)
    sim.restore(resolve_restart(str(ckpts[0]), out)[0])
    from gsph.io.series import Gauges

    g = next(cb for cb in sim.callbacks if isinstance(cb, Gauges))
    g.restore(sim, json.loads(__import__("h5py").File(resolve_restart("auto", out)[0]).attrs["callbacks"])["gauges"])
    t = xr.open_dataset(out / "gauges.nc").elapsed_time.values
    assert t.max() <= t_ckpt + 1e-12 and len(t) > 5
    rows = (out / "gauges.csv").read_text().splitlines()
    assert len(rows) == len(t) + 1


def test_checkpoints_are_pruned(tmp_path):
    out = tmp_path / "run"
    case = _case(out, 30, "predictor_corrector")
    case = case.model_copy(update={"checkpoint": case.checkpoint.model_copy(update={"every_steps": 10, "keep": 2})})
    _run(case)
    manifests = sorted(p.name for p in (out / "checkpoint").glob("ckpt_*.json"))
    assert manifests == ["ckpt_000000020.json", "ckpt_000000030.json"]
    assert len(list((out / "checkpoint").glob("ckpt_*.h5"))) == 2

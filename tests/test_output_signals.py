"""Signals on a running `python -m gsph` (subprocess, CPU): SIGINT and SIGTERM finish the step,
checkpoint, flush and exit (130, 85); SIGKILL leaves readable time-series files; the wall-time
limit exits 85 with a checkpoint, and --restart auto continues from it."""

import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import tomli_w
import xarray as xr

from output_cases import output_case, output_case_dict

ROOT = Path(__file__).resolve().parents[1]
pytestmark = pytest.mark.skipif(not hasattr(signal, "SIGUSR1"), reason="POSIX signals")


def _write_case(tmp_path, t_end=50.0, **kw):
    out = tmp_path / "out"
    data = output_case_dict(out, every_output=False, t_end=t_end,
                            gauges=[{"name": "G1", "x": 0.1}], probes=[{"name": "P1", "x": 0.2, "y": 0.1}],
                            output={"progress_interval": 0.5, "gauges": {"dt": 0.002}, "probes": {"dt": 0.002}}, **kw)
    path = tmp_path / "case.toml"
    path.write_text(tomli_w.dumps(data))
    return path, out


def _start(path, *extra):
    env = dict(os.environ, NUMBA_ENABLE_CUDASIM="0", PYTHONUNBUFFERED="1")
    return subprocess.Popen([sys.executable, "-m", "gsph", str(path), "--backend", "cpu", *extra], cwd=ROOT,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=env)


def _wait_for_records(out, proc, n=3, timeout=240):
    t0 = time.time()
    while time.time() - t0 < timeout:
        assert proc.poll() is None, proc.communicate()[0]
        try:
            with xr.open_dataset(out / "gauges.nc") as ds:
                if ds.sizes["time"] >= n:
                    return ds.sizes["time"]
        except (OSError, ValueError, KeyError):
            pass
        time.sleep(0.2)
    proc.kill()
    raise AssertionError("no gauge records appeared")


def _all_readable(out):
    files = list(out.glob("*.nc")) + list((out / "particles").glob("*.nc"))
    assert files
    for f in files:
        with xr.open_dataset(f) as ds:
            ds.load()
    return files


@pytest.mark.parametrize("sig,code", [(signal.SIGINT, 130), (signal.SIGTERM, 85)])
def test_signal_checkpoints_and_exits(tmp_path, sig, code):
    path, out = _write_case(tmp_path)
    proc = _start(path)
    _wait_for_records(out, proc)
    t_sig = time.time()
    proc.send_signal(sig)
    log, _ = proc.communicate(timeout=120)
    assert proc.returncode == code, log
    assert time.time() - t_sig < 60, "did not stop within a step"
    assert f"stopped by {signal.Signals(sig).name}" in log, log
    assert "timing over" in log and "neighbours" in log and "forces" in log
    # the phases again without the first step (its compilation): one step fewer, less wall
    total = re.search(r"timing over (\d+) steps, wall ([\d.]+) s", log)
    later = re.search(r"timing after the first step \((\d+) steps\), wall ([\d.]+) s: neighbours ([\d.]+) s", log)
    assert total and later, log[-2000:]
    assert int(later.group(1)) == int(total.group(1)) - 1
    assert 0 < float(later.group(2)) < float(total.group(2))
    manifest = json.loads((out / "checkpoint" / "latest.json").read_text())
    assert (out / "checkpoint" / manifest["files"][0]).exists()
    _all_readable(out)
    with xr.open_dataset(out / "gauges.nc") as g:
        # everything up to the checkpoint was flushed
        assert float(g.elapsed_time.max()) <= manifest["t"] + 1e-12
        assert float(g.elapsed_time.max()) >= manifest["t"] - 0.002 - 1e-9
    if sig == signal.SIGTERM:
        # the requeued job: --restart auto goes on from the checkpoint (20 more steps here)
        proc = _start(path, "--restart", "auto", "--quiet", "--set", f"time.max_steps={manifest['step'] + 20}")
        log, _ = proc.communicate(timeout=240)
        assert proc.returncode == 0, log
        assert f"at step {manifest['step']}" in log
        with xr.open_dataset(out / "gauges.nc") as g:
            t = g.elapsed_time.values
            assert t[-1] > manifest["t"] and (t[1:] > t[:-1]).all()


def test_sigkill_leaves_readable_series(tmp_path):
    path, out = _write_case(tmp_path)
    proc = _start(path)
    n = _wait_for_records(out, proc, n=5)
    proc.send_signal(signal.SIGKILL)
    proc.communicate(timeout=60)
    for name in ("gauges.nc", "probes.nc"):
        with xr.open_dataset(out / name) as ds:
            assert ds.sizes["time"] >= n if name == "gauges.nc" else ds.sizes["time"] >= 1
            ds.load()


def test_wall_time_limit_checkpoints_then_restart(tmp_path):
    from gsph.backend import CPU
    from gsph.io.checkpoint import resolve_restart
    from gsph.io.control import exit_code
    from gsph.simulation import Simulation

    out = tmp_path / "out"
    case = output_case(out, every_output=False, t_end=0.03, gauges=[{"name": "G1", "x": 0.1}],
                       run={"wall_time_limit": 1e-3})
    sim = Simulation(case, backend=CPU(), log=lambda m: None)
    sim.run(progress=False)
    assert sim.stop_reason == "wall_time_limit" and exit_code(sim.stop_reason) == 85
    assert sim.step >= 1 and sim.t < 0.03
    step = sim.step
    again = Simulation(case.model_copy(update={"run": case.run.model_copy(update={"wall_time_limit": None})}),
                       backend=CPU(), log=lambda m: None)
    again.restore(resolve_restart("auto", out)[0])
    assert again.step == step
    again.run(progress=False)
    assert again.stop_reason is None and again.t == pytest.approx(0.03)
    with xr.open_dataset(out / "gauges.nc") as g:
        t = g.elapsed_time.values
        assert (t[1:] > t[:-1]).all() and abs(t[-1] - 0.03) < 0.0021

"""The sweep table: one row per run, as CF NetCDF (sweep.nc, one dimension `run`) and CSV."""

from __future__ import annotations

import csv
import datetime as _dt
import json
import math
import os
import re
from pathlib import Path

import numpy as np

# (record key, NetCDF name, units, long name)
COST = [
    ("n_particles", "n_particles", "1", "particles (fluid and boundary)"),
    ("n_fluid", "n_fluid", "1", "fluid particles"),
    ("steps", "steps", "1", "time steps"),
    ("t_reached", "t_reached", "s", "simulated time reached"),
    ("wall_s", "wall_time", "s", "wall-clock time of the run (setup, compilation, output included)"),
    ("setup_s", "setup_time", "s", "wall-clock time of the setup (workspace, compilation of the kernels)"),
    ("first_step_s", "first_step_time", "s", "wall-clock time of the first step (includes compilation)"),
    ("compute_s", "compute_time", "s", "wall-clock time of the steps after the first"),
    ("particle_steps", "particle_steps", "1", "particles times steps"),
    ("particle_steps_per_s", "particle_steps_per_second", "s-1", "particle-steps per second (first step left out)"),
    ("steps_per_s", "steps_per_second", "s-1", "steps per second (first step left out)"),
    ("dt_mean", "dt_mean", "s", "mean time step"),
    ("c0", "c0", "m s-1", "reference speed of sound"),
    ("host_peak_bytes", "host_peak_memory", "byte", "peak resident host memory (see host_memory_scope)"),
    ("device_bytes", "device_memory", "byte", "device memory taken by the run (used at the end minus used before)"),
]
CASE = [
    ("dim", "dimensions", "1", "space dimensions"),
    ("dp", "dp", "m", "initial particle spacing"),
    ("h_over_dp", "h_over_dp", "1", "smoothing length over particle spacing"),
]
TEXT = [
    ("run_dir", "run_dir", "output directory of the run (relative to the sweep directory)"),
    ("status", "status", "ok, unstable, stopped, failed, no_reference or missing"),
    ("message", "message", "diagnosis of a run that did not finish"),
    ("precision", "precision", "floating-point precision"),
    ("backend", "backend", "compute backend"),
    ("card", "card", "device or CPU the run used"),
    ("host_memory_scope", "host_memory_scope", "what host_peak_memory covers"),
]


def nc_name(key: str) -> str:
    return re.sub(r"[^A-Za-z0-9_]", "_", key)


def _num(x):
    if x is None:
        return math.nan
    try:
        return float(x)
    except (TypeError, ValueError):
        return math.nan


def _columns(records, plan):
    metrics = []
    for r in records:
        for k in r.get("metrics", {}):
            if k not in metrics:
                metrics.append(k)
    return [v.key for v in plan.varies], metrics


def write_table(records, plan, out_root: Path, reference) -> dict[str, Path]:
    out_root.mkdir(parents=True, exist_ok=True)
    keys, metrics = _columns(records, plan)
    paths = {"csv": _write_csv(records, keys, metrics, out_root / "sweep.csv"),
             "netcdf": _write_nc(records, plan, keys, metrics, out_root / "sweep.nc", reference)}
    return paths


def _write_csv(records, keys, metrics, path):
    cols = (["run"] + keys + [k for k, *_ in CASE] + [k for k, *_ in COST]
            + [f"error_{m}" if m != "error" else "error" for m in metrics] + [k for k, *_ in TEXT])
    tmp = path.with_suffix(".csv.tmp")
    with open(tmp, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(cols)
        for r in records:
            row = [r["index"]] + [json.dumps(r["settings"].get(k)) if isinstance(r["settings"].get(k), (list, dict))
                                  else r["settings"].get(k) for k in keys]
            row += [r.get(k) for k, *_ in CASE] + [r.get(k) for k, *_ in COST]
            row += [r.get("metrics", {}).get(m) for m in metrics]
            row += [r.get(k, "") for k, *_ in TEXT]
            w.writerow(["" if v is None else v for v in row])
    os.replace(tmp, path)
    return path


def _write_nc(records, plan, keys, metrics, path, reference):
    import netCDF4

    from .. import __version__
    from .references import REFERENCES

    n = len(records)
    tmp = path.with_suffix(".nc.tmp")
    now = _dt.datetime.now(_dt.timezone.utc).replace(microsecond=0).isoformat()
    with netCDF4.Dataset(tmp, "w", format="NETCDF4") as ds:
        ds.setncatts({
            "Conventions": "CF-1.11, ACDD-1.3",
            "title": f"gsph sweep of {plan.case_path.name}",
            "summary": ("Cost and error of each run of a gsph parameter sweep: settings varied "
                        + ", ".join(keys) + (f"; error against the reference {reference!r}" if reference else "")),
            "source": f"gsph {__version__}",
            "history": f"{now} created by gsph sweep",
            "date_created": now,
            "creator_name": "gsph",
            "institution": "gsph",
            "keywords": "SPH, WCSPH, convergence, cost, accuracy",
            "processing_level": "model output and its evaluation",
            "case_file": str(plan.case_path),
            "varied_keys": " ".join(keys),
            "common_overrides": " ".join(plan.base),
            "reference": reference or "",
            "reference_description": REFERENCES[reference].description if reference in REFERENCES else "",
        })
        ds.createDimension("run", n)
        rv = ds.createVariable("run", "i4", ("run",))
        rv.setncatts({"long_name": "run index (run_NNN directory)", "units": "1"})
        rv[:] = [r["index"] for r in records]
        for k in keys:
            vals = [r["settings"].get(k) for r in records]
            name = nc_name(k)
            if all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in vals):
                var = ds.createVariable(name, "f8", ("run",))
                var[:] = np.array(vals, float)
                var.units = "1"
            else:
                var = ds.createVariable(name, str, ("run",))
                for i, v in enumerate(vals):
                    var[i] = v if isinstance(v, str) else json.dumps(v)
            var.long_name = f"case key {k} (varied)"
            var.case_key = k
        for key, name, units, long in CASE + COST:
            var = ds.createVariable(name, "f8", ("run",), fill_value=np.nan)
            var.setncatts({"long_name": long, "units": units})
            var[:] = np.array([_num(r.get(key)) for r in records])
        for m in metrics:
            name = "error" if m == "error" else f"error_{nc_name(m)}"
            var = ds.createVariable(name, "f8", ("run",), fill_value=np.nan)
            desc = REFERENCES[reference].metrics.get(m, m) if reference in REFERENCES else m
            var.setncatts({"long_name": desc, "units": REFERENCES[reference].units.get(m, "1") if reference in REFERENCES else "1"})
            var[:] = np.array([_num(r.get("metrics", {}).get(m)) for r in records])
        for key, name, long in TEXT:
            var = ds.createVariable(name, str, ("run",))
            var.long_name = long
            for i, r in enumerate(records):
                var[i] = str(r.get(key, "") or "")
        for v in ds.variables.values():
            v.coverage_content_type = "coordinate" if v.name == "run" else (
                "auxiliaryInformation" if v.dtype is str else "modelResult")
    os.replace(tmp, path)
    return path

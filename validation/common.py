"""Shared pieces of the validation scripts: the command line, one run of a case with its cost
recorded in run.json (wall time, steps, particle-steps, the machine), and where the data are.

Every script runs from the repository root or anywhere else: it puts the repository on sys.path.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))
CASES = ROOT / "cases"

from gsph.sweep.references import data_dir  # noqa: E402  (one lookup for sweeps and validation)


def parser(description: str, default_out: str) -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(description=description)
    p.add_argument("--backend", choices=("cpu", "cuda", "auto"), default="cpu",
                   help="compute backend (default cpu)")
    p.add_argument("--out", default=default_out, help=f"output directory (default {default_out})")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="extra case overrides, as for gsph --set")
    p.add_argument("--quiet", action="store_true", help="no progress lines")
    p.add_argument("--restart", action="store_true",
                   help="continue each run from the newest checkpoint in its output directory (a run stopped by "
                        "a deadline or wall-time limit); its run.json adds up the segments' cost")
    return p


def machine(backend_description: str) -> str:
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    if backend_description.startswith("cuda ("):
        return backend_description[len("cuda ("):].split(",")[0]
    return f"{cpu}, {os.cpu_count()} cores"


def git_commit() -> str:
    """The tree's commit: GSPH_COMMIT where set (a copy of the tree whose .git is stale or
    absent, as on the device machine), else git's HEAD."""
    if os.environ.get("GSPH_COMMIT"):
        return os.environ["GSPH_COMMIT"]
    try:
        return subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--short", "HEAD"], capture_output=True,
                              text=True, timeout=10).stdout.strip() or "unknown"
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def run_case(case_path, overrides, backend: str, out_dir, label: str, quiet: bool = False, extra: dict | None = None,
             restart: bool = False):
    """Run one case (gsph's own time loop and output writers) into out_dir and write
    out_dir/run.json with its cost; returns the Simulation. With `restart`, a run that a
    deadline stopped (its checkpoint in out_dir/checkpoint, run.json's "stopped") continues from
    where it stopped, and run.json counts the steps and wall time of every segment; a finished
    run starts again."""
    from gsph import backend as backends
    from gsph.case import load_case
    from gsph.io.checkpoint import resolve_restart
    from gsph.simulation import Simulation

    out_dir = Path(out_dir)
    case = load_case(case_path, list(overrides) + [f"run.backend={json.dumps(backend)}",
                                                    f"output.dir={json.dumps(str(out_dir))}"])
    prev = json.loads((out_dir / "run.json").read_text()) if restart and (out_dir / "run.json").exists() else {}
    # a run that finished starts again; one that stopped (or left no run.json) continues
    found = resolve_restart("auto", out_dir) if restart and prev.get("stopped", True) else None
    be = backends.select(case.run.backend)
    t0 = time.perf_counter()
    sim = Simulation(case, backend=be, log=(lambda m: None) if quiet else None)
    if found:
        sim.restore(found[0])
    sim.run(progress=not quiet)
    wall = time.perf_counter() - t0
    n = sim.n_particles
    st = sim.stats
    desc = be.describe()
    info = {
        "label": label, "case": str(Path(case_path).resolve().relative_to(ROOT)) if Path(case_path).resolve().is_relative_to(ROOT) else str(case_path),
        "overrides": list(overrides), "dp": case.sph.dp, "dim": case.domain.dim,
        "n_fluid": int(sim.scene.n_fluid), "n_wall": int(sim.scene.n_wall), "n_particles": int(n),
        "t_end": float(sim.t), "steps": int(st.steps), "particle_steps": float(n) * st.steps,
        "wall_s": wall, "loop_wall_s": float(st.wall), "first_step_wall_s": float(st.first_step_wall),
        "particle_steps_per_s": st.steps_per_second() * n, "backend": desc, "machine": machine(desc),
        "precision": case.physics.precision, "c0": float(sim.c0), "commit": git_commit(),
        "date": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
    }
    info["stopped"] = sim.stop_reason is not None
    if found:   # the whole run's cost: this segment and the ones before it
        info["segments"] = int(prev.get("segments", 1)) + 1
        for k in ("steps", "particle_steps", "wall_s", "loop_wall_s"):
            info[k] = type(info[k])(info[k] + prev.get(k, 0))
    info.update(extra or {})
    (out_dir / "run.json").write_text(json.dumps(info, indent=1) + "\n")
    return sim


def read_run(out_dir) -> dict:
    return json.loads((Path(out_dir) / "run.json").read_text())


def resolved_case(out_dir) -> dict:
    """The settings a run used: its case.resolved.toml (written by the run), else the case.toml
    written for it before the run."""
    import tomllib

    d = Path(out_dir)
    path = d / "case.resolved.toml"
    return tomllib.loads((path if path.exists() else d / "case.toml").read_text())


def viscosity_of(run_dir: Path) -> str:
    """The viscosity a run used (common.resolved_case), e.g. 'artificial, alpha = 0.01' or
    'laminar, nu = 1e-06 m2/s'."""
    try:
        ph = resolved_case(run_dir).get("physics", {})
    except FileNotFoundError:
        return "not recorded"
    v = ph.get("viscosity", "artificial")
    if v == "artificial":
        return f"artificial, alpha = {ph.get('alpha', 0.05):g}"
    if v in ("laminar", "sps"):
        return f"{v}, nu = {ph.get('nu') or 1e-6:g} m2/s"
    return v


def find_runs(outputs, case: str, marker: str = "run.json") -> list[Path]:
    """The run directories OUT/<case>/<label>/ holding `marker`, over one or more OUT."""
    if isinstance(outputs, (str, Path)):
        outputs = [outputs]
    return [d for out in outputs for d in sorted((Path(out) / case).glob("*")) if (d / marker).exists()]


# ------------------------------------------------------------------ targets at a glance
# Each section's report() records here the verdict of every issue-9 target it measures, so that
# validation/report.py can put them in one table above the sections (reset before each build).
VERDICTS: list[tuple[str, str, str, str]] = []


def verdict(case: str, target: str, result: str, passed: bool | None):
    """Record one target's result; passed None: a comparison the issue sets no number for."""
    VERDICTS.append((case, target, result, "-" if passed is None else ("pass" if passed else "FAIL")))

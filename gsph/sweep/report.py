"""docs/accuracy.md from sweep outputs: `python -m gsph.sweep.report [SWEEPS_DIR] [--doc PATH]`.

SWEEPS_DIR holds one directory per `gsph sweep` (each with sweep_command.json and its
run_NNN/sweep_run.json records; benchmarks/accuracy/cpu_sweeps.sh makes them). For each sweep:
the table of its runs and the error-cost plot with the Pareto front; then, wherever a key was
varied: the observed convergence order in dp, the cost and gain of double precision, of each
density-diffusion model, of each boundary model (with the slot of mDBC, filled once
physics.boundary = "mdbc" exists in the case schema and a sweep has run it) and of h/dp; the
rows that need a GPU with their commands; recommendations computed from the numbers.
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import numpy as np

from .plots import label, pareto, plot_error_cost
from .references import REFERENCES

ROOT = Path(__file__).resolve().parents[2]

GPU_ROWS = [
    ("SPHERIC test 2, H1-H4 (3D; the CPU row is dp = 0.04)", "spheric2_heights",
     "gsph sweep cases/spheric_test2.toml --backend cuda --vary sph.dp=0.02,0.01 --vary physics.precision=single,double "
     "--out out/accuracy/spheric2_dp_precision"),
    ("2D dam break, a/160 (the CPU rows stop at a/80)", "dambreak2d_front",
     "gsph sweep cases/dambreak2d.toml --backend cuda --set time.t_end=0.23 --set output.particles.dt=0.01 "
     "--vary sph.dp=0.0073,0.00365,0.001825,0.0009125 --vary physics.precision=single,double "
     "--out out/accuracy/dambreak2d_dp_gpu"),
    ("Standing wave, dp convergence with both diffusion models (the CPU row: Molteni)", "standing_wave",
     "gsph sweep cases/standingwave2d.toml --backend cuda --vary sph.dp=0.02,0.01,0.005 --vary physics.diffusion=molteni,fourtakas "
     "--out out/accuracy/standingwave2d_dp_gpu"),
    ("Wavemaker height against Biesel, dp = 0.0075 (the CPU rows stop at 0.015)", "wavemaker_biesel",
     "gsph sweep cases/wavemaker2d.toml --backend cuda --vary sph.dp=0.03,0.015,0.0075 --out out/accuracy/wavemaker2d_dp_gpu"),
]


def load_sweeps(root: Path) -> list[dict]:
    sweeps = []
    for d in sorted(p for p in root.iterdir() if (p / "sweep_command.json").is_file()):
        cmd = json.loads((d / "sweep_command.json").read_text())
        recs = [json.loads(p.read_text()) for p in sorted(d.glob("run_*/sweep_run.json"))]
        if recs:
            sweeps.append({"name": d.name, "dir": d, "command": cmd, "records": recs,
                           "varied": [v.split("=", 1)[0] for v in cmd["vary"]]})
    return sweeps


def _f(x, fmt="{:.3g}"):
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "-"
    return fmt.format(x)


def _err(r, k="error"):
    v = r.get("metrics", {}).get(k)
    return math.nan if v is None else float(v)


def observed_order(dp, values):
    """(order p, limit) of values = limit + C dp^p through three (dp, value) points (any
    ratios; solved for p by bisection); None when the differences change sign (not monotone),
    "none" when they do not but no order p >= 0.05 fits (no convergence visible)."""
    dp, v = np.asarray(dp, float), np.asarray(values, float)
    o = np.argsort(dp)[::-1]
    dp, v = dp[o], v[o]
    if len(dp) < 3:
        return "few"
    if not np.all(np.isfinite(v[:3])):
        return None
    (h1, h2, h3), (f1, f2, f3) = dp[:3], v[:3]
    d1, d2 = f1 - f2, f2 - f3
    if d1 == 0 or d2 == 0 or np.sign(d1) != np.sign(d2):
        return None     # not monotone
    target = d1 / d2

    def g(p):
        return (h1**p - h2**p) / (h2**p - h3**p) - target

    lo, hi = 0.05, 8.0
    if g(lo) * g(hi) > 0:
        return "none"   # monotone, but no order above 0.05 fits: no convergence visible yet
    for _ in range(100):
        mid = 0.5 * (lo + hi)
        if g(lo) * g(mid) <= 0:
            hi = mid
        else:
            lo = mid
    p = 0.5 * (lo + hi)
    C = d2 / (h2**p - h3**p)
    return p, f3 - C * h3**p


def _order_text(oo):
    if oo == "few":
        return "needs 3 dp | -"
    if oo is None:
        return "not monotone | -"
    if oo == "none":
        return "no convergence yet (p < 0.05) | -"
    if oo[0] < 0.5:
        return f"{oo[0]:.2f} | ({oo[1]:.4g}: p < 0.5, an extrapolation far beyond the data)"
    return f"{oo[0]:.2f} | {oo[1]:.4g}"


def slope(dp, err):
    dp, err = np.asarray(dp, float), np.asarray(err, float)
    ok = np.isfinite(err) & (err > 0)
    if ok.sum() < 2:
        return math.nan
    return float(np.polyfit(np.log(dp[ok]), np.log(err[ok]), 1)[0])


def groups(records, key):
    """Records grouped by the settings other than `key`: {other settings: {value: record}}."""
    out = {}
    for r in records:
        if key not in r["settings"]:
            continue
        other = tuple(sorted((k, json.dumps(v)) for k, v in r["settings"].items() if k != key))
        out.setdefault(other, {})[json.dumps(r["settings"][key])] = r
    return out


def _other_text(other):
    return ", ".join(f"{k} = {json.loads(v)}" for k, v in other) or "-"


def boundary_models() -> list[str]:
    """The values physics.boundary allows, read from the case schema."""
    from ..case import json_schema

    prop = json_schema().get("$defs", {}).get("Physics", {}).get("properties", {}).get("boundary", {})
    out = list(prop.get("enum", []))
    for alt in prop.get("anyOf", []) + prop.get("oneOf", []):
        out += alt.get("enum", []) + ([alt["const"]] if "const" in alt else [])
    return out


def schema_has_mdbc() -> bool:
    return "mdbc" in boundary_models()


def build(root: Path, doc: Path, figdir: Path) -> str:
    sweeps = load_sweeps(root)
    figdir.mkdir(parents=True, exist_ok=True)
    L = ["# Accuracy and cost: what each setting buys", "",
         "Generated by `python -m gsph.sweep.report` from the `gsph sweep` outputs under "
         f"`{root.relative_to(ROOT) if root.is_relative_to(ROOT) else root}` (made by "
         "`benchmarks/accuracy/cpu_sweeps.sh`); do not edit by hand. Errors are against the built-in references "
         "of `gsph sweep --list-references`; cost is the compute wall time after the first step (the first step "
         "carries the compilation), particle-steps and particle-steps/s.", ""]
    cards = sorted({r.get("card", "") for s in sweeps for r in s["records"] if r.get("card")})
    L += ["Machines: " + "; ".join(cards) + ". The CPU rows ran on a 2-core machine shared with other jobs: "
          "their absolute times are noisy (compare within a sweep; the runs of one sweep ran back to back)."
          + (" The GPU rows ran beside other sweeps and validation runs sharing the card (benchmarks/"
             "gpu_session6.sh, step `shared`): small 2D cases are launch-bound there, so their times say "
             "little about the card; compare them within a sweep only." if any("cuda" in c for c in cards) else ""),
          ""]
    # ---------------------------------------------------------------- per sweep
    L += ["## The sweeps", ""]
    for s in sweeps:
        recs = s["records"]
        ref = s["command"].get("reference")
        cmd = "gsph sweep " + s["command"]["case"] + "".join(f" --set {x}" for x in s["command"]["set"]) + \
              "".join(f" --vary {v}" for v in s["command"]["vary"])
        L += [f"### {s['name']} ({ref or 'no reference'})", "", f"`{cmd}`", ""]
        if ref in REFERENCES:
            L += [REFERENCES[ref].description + ".", ""]
        metrics = [m for m in recs[0].get("metrics", {}) if m != "error"]
        cost = [r.get("compute_s", math.nan) for r in recs]
        front = pareto(cost, [_err(r) for r in recs])
        L += ["| run | settings | particles | steps | compute s | particle-steps/s | error | "
              + " | ".join(metrics) + (" | " if metrics else "") + "Pareto | status |",
              "|---|---|---|---|---|---|---|" + "---|" * len(metrics) + "---|---|"]
        for r, fr in zip(recs, front):
            L.append(f"| {r['index']} | {label(r)} | {r.get('n_particles', '-')} | {r.get('steps', '-')} | "
                     f"{_f(r.get('compute_s'), '{:.1f}')} | {_f(r.get('particle_steps_per_s'), '{:.3g}')} | "
                     f"{_f(_err(r), '{:.4g}')} | " + "".join(f"{_f(_err(r, m), '{:.4g}')} | " for m in metrics)
                     + ("yes" if fr else "") + f" | {r['status']} |")
        png = plot_error_cost(recs, figdir / f"{s['name']}.png", ref, title=f"{s['name']}: error against cost")
        if png is not None:
            L += ["", f"![{s['name']}](accuracy/{png.name})"]
        L.append("")
    # ---------------------------------------------------------------- per reference
    by_ref = {}
    for s in sweeps:
        by_ref.setdefault(s["command"].get("reference"), []).append(s)
    L += ["## Error against cost per reference (all its sweeps)", ""]
    for ref, ss in by_ref.items():
        if not ref:
            continue
        recs = [dict(r, index=f"{s['name'].split('_', 1)[-1]}:{r['index']}",
                     settings={"sweep": s["name"].split("_", 1)[-1], **r["settings"]}) for s in ss for r in s["records"]]
        front = pareto([r.get("compute_s", math.nan) for r in recs], [_err(r) for r in recs])
        png = plot_error_cost(recs, figdir / f"reference_{ref}.png", ref, title=f"{ref}: every run")
        best = [f"{label(r)} ({_f(r.get('compute_s'), '{:.1f}')} s, error {_f(_err(r), '{:.3g}')})"
                for r, fr in sorted(zip(recs, front), key=lambda x: x[0].get("compute_s", 0)) if fr]
        L += [f"### {ref}", "", "Pareto front (cheapest first): " + ("; ".join(best) or "-") + "."]
        if png is not None:
            L += ["", f"![{ref}](accuracy/{png.name})"]
        L.append("")
    # ---------------------------------------------------------------- analyses
    findings = {}
    L += ["## Convergence in dp", "",
          "Observed order p from three resolutions (value = limit + C dp^p, solved exactly), for the headline "
          "error and for each metric; and the log-log slope of the error against dp. Against experiments the "
          "error need not vanish: the limit is the model's own difference from the measurement.", ""]
    rows = []
    for s in sweeps:
        if "sph.dp" not in s["varied"]:
            continue
        for other, by in groups(s["records"], "sph.dp").items():
            rs = sorted(by.values(), key=lambda r: -r["settings"]["sph.dp"])
            dps = [r["settings"]["sph.dp"] for r in rs]
            for m in ["error"] + [k for k in rs[0].get("metrics", {}) if k != "error"]:
                vals = [_err(r, m) for r in rs]
                oo = observed_order(dps, vals)
                rows.append(f"| {s['name']} | {_other_text(other)} | {m} | "
                            + ", ".join(f"{d:.4g}" for d in dps) + " | " + ", ".join(_f(v, '{:.4g}') for v in vals)
                            + f" | {_f(slope(dps, vals), '{:.2f}')} | " + _order_text(oo) + " |")
                if m == "error":
                    findings.setdefault("dp", []).append((s["name"], other, dps, vals, oo))
    L += ["| sweep | other settings | metric | dp | value | slope d ln(err)/d ln(dp) | order p | limit |",
          "|---|---|---|---|---|---|---|---|", *rows, ""] if rows else ["No dp sweep yet.", ""]
    L += _pairs(sweeps, "physics.precision", "double", "Precision against double (single, mixed)",
                "cost ratio = compute time of the precision / double; change = error(it) - error(double).", findings)
    L += _pairs(sweeps, "physics.diffusion", "molteni", "Density diffusion models (against molteni)",
                "cost ratio = compute time of the model / molteni (the default of the shipped cases).", findings)
    L += _pairs(sweeps, "physics.boundary", "dynamic", "Boundary models (against dynamic, DBC)",
                "cost ratio = compute time of the model / DBC.", findings)
    L += _mdbc(sweeps)
    L += _pairs(sweeps, "sph.h_over_dp", 1.3, "Smoothing length h/dp (against 1.3)",
                "cost ratio = compute time / that at h/dp = 1.3 (the neighbour count grows as (h/dp)^dim).", findings)
    # ---------------------------------------------------------------- GPU
    L += ["## Finer rows for a GPU", "",
          "Beyond the CPU rows above (finer dp, 3D at the validation resolution). Run on a GPU machine, then "
          "`python -m gsph.sweep.report` again with the sweep directories beside the CPU ones "
          "(or one per SLURM array task: `sbatch --array=0-(N-1) slurm/sweep.sbatch CASE ...`, N from `--count`):", ""]
    for title, ref, cmd in GPU_ROWS:
        have = [s for s in sweeps if cmd.split("--out ")[-1].endswith(s["name"])]
        # the combinations of the command's --vary lists, against the runs recorded
        wanted = math.prod(len(part.split()[0].split("=", 1)[1].split(",")) for part in cmd.split("--vary ")[1:])
        done = ""
        if have:
            got = sum(len(s["records"]) for s in have)
            names = ", ".join(s["name"] for s in have)
            done = (f" -- done: {names}" if got >= wanted
                    else f" -- partly done ({got} of {wanted} runs recorded): {names}")
        L += [f"- {title} (`{ref}`){done}:", f"  `{cmd}`"]
    L.append("")
    L += _recommend(findings, sweeps)
    text = "\n".join(L) + "\n"
    doc.parent.mkdir(parents=True, exist_ok=True)
    doc.write_text(text)
    return text


def _pairs(sweeps, key, base, title, note, findings):
    rows = []
    for s in sweeps:
        if key not in s["varied"]:
            continue
        for other, by in groups(s["records"], key).items():
            b = by.get(json.dumps(base))
            if b is None:
                continue
            for val, r in by.items():
                if r is b:
                    continue
                cr = r.get("compute_s", math.nan) / b.get("compute_s", math.nan) if b.get("compute_s") else math.nan
                de = _err(r) - _err(b)
                rows.append(f"| {s['name']} | {_other_text(other)} | {json.loads(val)} | {_f(cr, '{:.2f}')} | "
                            f"{_f(_err(b), '{:.4g}')} | {_f(_err(r), '{:.4g}')} | {_f(de, '{:+.3g}')} | {r['status']} |")
                findings.setdefault(key, []).append((s["name"], other, json.loads(val), cr, _err(b), _err(r), r["status"]))
    if not rows:
        return [f"## {title}", "", f"No sweep varies {key} yet.", ""]
    return [f"## {title}", "", note, "",
            f"| sweep | other settings | {key} | cost ratio | error at {base} | error | change | status |",
            "|---|---|---|---|---|---|---|---|", *rows, ""]


def _mdbc(sweeps):
    L = ["### mDBC (modified dynamic boundary conditions)", ""]
    ran = [s for s in sweeps for r in s["records"] if r["settings"].get("physics.boundary") == "mdbc"]
    if ran:
        L += [f"mDBC rows: see the boundary table above ({', '.join(sorted({s['name'] for s in ran}))}).", ""]
    elif schema_has_mdbc():
        L += ["physics.boundary = \"mdbc\" is in the case schema but no sweep has run it yet: run",
              "`gsph sweep cases/dambreak2d.toml --in-process --set time.t_end=0.23 --set output.particles.dt=0.01 "
              "--set sph.dp=0.0048666667 --vary physics.boundary=dynamic,mdbc --out out/accuracy/dambreak2d_mdbc` "
              "and the same on cases/hydrostatic2d.toml (`--set time.t_end=0.5 --vary physics.boundary=dynamic,mdbc`), "
              "then regenerate this page.", ""]
    else:
        L += ["SLOT (filled automatically): physics.boundary = \"mdbc\" is not in the case schema yet (another "
              "branch builds it). Once it is, the commands above with `--vary physics.boundary=dynamic,mdbc` fill "
              "this section; no numbers are given until then.", ""]
    return L


def _recommend(findings, sweeps):
    L = ["## Recommendations (from the numbers above)", ""]
    by_ref = {}
    for s in sweeps:
        for r in s["records"]:
            if math.isfinite(_err(r)) and math.isfinite(r.get("compute_s", math.nan)):
                by_ref.setdefault(s["command"].get("reference"), []).append((s["name"], r))
    for ref, rs in by_ref.items():
        best = min(_err(r) for _, r in rs)
        ok = [(n, r) for n, r in rs if _err(r) <= 1.1 * best]
        n, r = min(ok, key=lambda x: x[1]["compute_s"])
        L.append(f"- {ref}: the cheapest run within 10 % of the lowest error ({best:.3g}) is {n}: {label(r)} "
                 f"({r['compute_s']:.1f} s, {r.get('n_particles', '?')} particles, error {_err(r):.3g}).")
    for key, what in (("physics.diffusion", "density diffusion"), ("physics.boundary", "boundary model"),
                      ("sph.h_over_dp", "h/dp")):
        for s in sweeps:
            if key not in s["varied"]:
                continue
            rs = [r for r in s["records"] if math.isfinite(_err(r))]
            if len(rs) > 1:
                b = min(rs, key=_err)
                others = ", ".join("{} {:.3g}".format(r["settings"][key], _err(r)) for r in rs if r is not b)
                L.append(f"- {what} on {s['name']}: lowest error with {key} = {b['settings'][key]} ({_err(b):.3g}; "
                         f"the others {others}).")
    prec = [f for f in findings.get("physics.precision", []) if math.isfinite(f[3])]
    if prec:
        crs = [f[3] for f in prec]
        des = [abs(f[5] - f[4]) for f in prec if math.isfinite(f[5] - f[4])]
        L.append(f"- Precision: on these CPU runs (2-core machine, shared: the times are noisy) single takes "
                 f"{min(crs):.2f}-{max(crs):.2f} x the time of double and changes the headline error by at most "
                 f"{max(des):.2g} (absolute). Use single for production on the GPU, where it is the fast path: "
                 "on an H200, dambreak3d at 1.5M particles (Verlet), mixed takes 1.135 x and "
                 "double 2.52 x the time of single per step, with 1.26 x and 1.90 x its device memory "
                 "(benchmarks/RESULTS.md, 2026-12-13 15:18 UTC). Keep mixed for very long domains and double for "
                 "long still-water runs (the stability-envelope tests measure those).")
    dpf = findings.get("dp", [])
    for name, other, dps, vals, oo in dpf:
        if oo == "few":
            n = ("one resolution", "two resolutions")[min(len(dps), 2) - 1]
            L.append(f"- {name} ({_other_text(other)}): {n} only (dp = {', '.join(f'{d:.4g}' for d in dps)}): "
                     f"error {', '.join(_f(v, '{:.3g}') for v in vals)}"
                     + (f", slope {slope(dps, vals):.2f}." if len(dps) > 1 else "; no order without more resolutions."))
        elif oo is None or oo == "none":
            what = "not monotone" if oo is None else "still growing or flat (no order >= 0.05)"
            L.append(f"- {name} ({_other_text(other)}): the error against the reference is {what} over dp = "
                     f"{', '.join(f'{d:.4g}' for d in dps)}: {', '.join(_f(v, '{:.3g}') for v in vals)}; "
                     "see the self-convergence of the metrics above and refine further on the GPU.")
        else:
            L.append(f"- {name} ({_other_text(other)}): observed order {oo[0]:.2f} with limit {oo[1]:.3g}; "
                     f"at dp = {min(dps):.4g} the error is {vals[int(np.argmin(dps))]:.3g}.")
    diff = findings.get("physics.diffusion", [])
    if diff:
        for name, other, val, cr, eb, er, st in diff:
            L.append(f"- Diffusion {val} against molteni ({name}): cost x{_f(cr, '{:.2f}')}, error {_f(eb, '{:.3g}')} -> "
                     f"{_f(er, '{:.3g}')} ({st}).")
    bnd = findings.get("physics.boundary", [])
    for name, other, val, cr, eb, er, st in bnd:
        L.append(f"- Boundary {val} against DBC ({name}): cost x{_f(cr, '{:.2f}')}, error {_f(eb, '{:.3g}')} -> "
                 f"{_f(er, '{:.3g}')} ({st}).")
    hh = findings.get("sph.h_over_dp", [])
    for name, other, val, cr, eb, er, st in hh:
        L.append(f"- h/dp = {val} against 1.3 ({name}): cost x{_f(cr, '{:.2f}')}, error {_f(eb, '{:.3g}')} -> "
                 f"{_f(er, '{:.3g}')} ({st}).")
    L += ["", "Caveats: the dam-break front measures the speed of the surge, not the pressure; a model that lowers "
          "the front error (less wall friction, less dissipation) must also pass the hydrostatic and impact-pressure "
          "rows before it becomes a default. CPU cost ratios come from a shared 2-core machine (noise of ~20 %); "
          "the GPU ratios are in benchmarks/RESULTS.md.", ""]
    return L


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m gsph.sweep.report", description=__doc__.splitlines()[0])
    ap.add_argument("sweeps", nargs="?", default=str(ROOT / "out" / "accuracy"), help="directory of the sweep directories")
    ap.add_argument("--doc", default=str(ROOT / "docs" / "accuracy.md"), help="the Markdown page to write")
    ap.add_argument("--reevaluate", action="store_true",
                    help="first compute every sweep's reference errors again from its runs' output and rewrite its table")
    a = ap.parse_args(argv)
    doc = Path(a.doc)
    if a.reevaluate:
        from .runner import collect
        from .spec import plan

        for d in sorted(p for p in Path(a.sweeps).iterdir() if (p / "sweep_command.json").is_file()):
            cmd = json.loads((d / "sweep_command.json").read_text())
            collect(plan(cmd["case"], cmd["vary"], cmd["set"]), d, cmd["reference"], reevaluate=True)
            print(f"re-evaluated {d}")
    build(Path(a.sweeps).resolve(), doc, doc.parent / "accuracy")
    print(f"wrote {doc}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

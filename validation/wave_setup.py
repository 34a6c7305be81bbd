"""Wave setup on a plane beach (regular waves breaking): mean.nc eta_mean against radiation-stress theory.

    python validation/wave_setup.py [--backend cuda] [--dp 0.015625] [--t-end 30] [--out out/validation]

runs cases/wave_setup.toml into OUT/wave_setup/dp<dp>/ (transect.nc, mean.nc over whole periods
after the spin-up, gauges.nc, run.json). `validation/report.py OUT` takes the wave height
H(x) = 2 sqrt(2 eta_var) and the mean level eta_mean(x) from mean.nc, finds the break point (the
highest wave) and the breaker index gamma = H_b / (h_b + eta_b), and compares:
  set-down seaward of the break point with -H^2 k / (8 sinh 2kh) (H the computed heights);
  the setup slope in the surf zone with -K dh/dx, K = (3 gamma^2/8)/(1 + 3 gamma^2/8);
  the shoreline setup (the surf-zone fit extrapolated to h + eta = 0) with (eta_b + K h_b)/(1 - K).
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import common  # noqa: E402

DEPTH = 0.45
X_TOE = 2.0
COT = 13.5
PERIOD = 1.2
BREAKER_MIN = 0.4   # a breaker index this low is a wave that has not broken (plane beaches: ~0.6-1.2)


def still_depth(x):
    """Still-water depth of the flume: 0.45 m, then the 1:13.5 beach from x = 2 m."""
    x = np.asarray(x, float)
    return DEPTH - np.maximum(0.0, x - X_TOE) / COT


def main(argv=None):
    p = common.parser(__doc__.splitlines()[0], "out/validation")
    p.add_argument("--dp", type=float, default=0.015625, help="particle spacing, m (default 1/64)")
    p.add_argument("--t-end", type=float, default=30.0, help="simulated time, s (default 30; the mean starts at 12 s)")
    p.add_argument("--deadline", type=float, default=None,
                   help="Unix time by which the run must have stopped (its output flushed)")
    args = p.parse_args(argv)
    extra = [f"sph.dp={args.dp!r}", f"time.t_end={args.t_end!r}", *args.overrides]
    if args.deadline is not None:
        extra.append(f"run.wall_time_limit={max(30.0, args.deadline - 10.0 - time.time())!r}")
    label = f"dp{args.dp:g}"
    out = Path(args.out) / "wave_setup" / label
    sim = common.run_case(common.CASES / "wave_setup.toml", extra, args.backend, out, label, args.quiet,
                          {"t_target": args.t_end})
    print(f"wave_setup: {label} done (t = {sim.t:.3g} s): {out}", flush=True)
    return 0


# ------------------------------------------------------------------------------ comparison
def analyse(x, eta_mean, eta_var, dp, period=PERIOD):
    """Measured and theoretical numbers of one mean profile (see the module docstring)."""
    from gsph.analysis.validation import height_from_variance, linear_slope, setup_theory

    x = np.asarray(x, float)
    h = still_depth(x)
    H = height_from_variance(eta_var)
    wet = (h > 2.0 * dp) & np.isfinite(H) & np.isfinite(eta_mean)   # no swash (intermittently dry) columns
    th = setup_theory(x[wet], h[wet], H[wet], period)
    xb, hb, K = th["x_b"], th["h_b"], th["K"]
    pre = wet & (x <= xb) & (x >= X_TOE - 1.0)
    surf = wet & (x > xb)
    eta_b = float(np.interp(xb, x[wet], eta_mean[wet]))
    out = {"x": x, "h": h, "H": H, "wet": wet, "theory_x": x[wet], "theory_eta": th["eta"], **th}
    out["gamma_measured"] = th["H_b"] / (hb + eta_b)
    # the highest wave on the beach and steep for its depth: a break point; else the wave decayed
    # along the flume faster than it shoaled, and the comparison is not one of a breaking wave
    out["breaks_on_beach"] = bool(xb > X_TOE and out["gamma_measured"] >= BREAKER_MIN)
    out["setdown_min"] = float(np.nanmin(eta_mean[pre])) if pre.any() else np.nan
    out["setdown_theory_min"] = float(np.nanmin(th["eta"][x[wet] <= xb]))
    out["setdown_hb_gamma_16"] = -th["H_b"] * out["gamma_measured"] / 16.0
    if surf.sum() >= 2:
        slope = linear_slope(x[surf], eta_mean[surf])
        icpt = float(np.mean(eta_mean[surf]) - slope * np.mean(x[surf]))
        # the fitted mean level meets the beach (h + eta = 0): h = DEPTH - (x - X_TOE)/COT
        xs = (DEPTH + X_TOE / COT + icpt) / (1.0 / COT - slope)
        out["slope"], out["shoreline_x"], out["shoreline_setup_measured"] = slope, xs, icpt + slope * xs
    else:
        out["slope"] = out["shoreline_x"] = out["shoreline_setup_measured"] = np.nan
    out["slope_theory"] = K / COT
    return out


def report(outputs: list[Path], figdir: Path) -> str:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import xarray as xr

    runs = sorted(common.find_runs(outputs, "wave_setup", "mean.nc"),
                  key=lambda d: -common.read_run(d)["dp"])
    if not runs:
        return ""
    lines = ["## Wave setup on a 1:13.5 plane beach (radiation-stress theory)", "",
             "`cases/wave_setup.toml`: piston waves H = 0.06 m, T = 1.2 s in d = 0.45 m (kh = 1.35), 1:13.5 beach from "
             "x = 2 m; h = 1.7 dp, artificial viscosity alpha = 0.01, Fourtakas density diffusion delta = 0.1, c0 = 20 m/s (runs before 2026-12-13 12:00 UTC: h = 1.3 dp, alpha = 0.05, Molteni; each run's settings are in its case.resolved.toml). eta_mean and "
             "H = 2 sqrt(2 eta_var) from mean.nc (transect every 0.025 m, whole periods after 12 s); columns with a "
             "still-water depth under 2 dp (the swash) are left out. Theory: set-down -H^2 k / (8 sinh 2kh) with the "
             "computed H before the break point (highest wave), then d(eta)/dx = -K dh/dx with "
             "K = (3 gamma^2/8)/(1 + 3 gamma^2/8). Command: `python validation/wave_setup.py --backend cuda`.", ""]
    table = ["| run | dp (m) | particles | simulated (s) | averaged (s) | steps | wall (s) | particle-steps | machine | "
             "x_b (m) | H_b (m) | gamma_b | max set-down gsph / theory / -H_b gamma/16 (mm) | setup slope gsph / theory | "
             "shoreline setup gsph / theory (mm) |", "|" + "---|" * 15]
    fig, (ax, ax2) = plt.subplots(2, 1, figsize=(11, 7.5), sharex=True)
    breaking = []   # (dp, label, analysis) of the runs whose wave breaks on the beach
    for k, d in enumerate(runs):
        info = common.read_run(d)
        with xr.open_dataset(d / "mean.nc") as m:
            x = m["x"].values
            em = np.asarray(m["eta_mean"].values[0], float)
            ev = np.asarray(m["eta_var"].values[0], float)
            tb = m["time_bnds"].values[0]
            avg = float((tb[1] - tb[0]) / np.timedelta64(1, "s")) if np.issubdtype(tb.dtype, np.datetime64) else float(tb[1] - tb[0])
        if not (np.isfinite(em).any() and np.isfinite(ev).any()):
            # stopped (deadline) before the mean's first whole period after 12 s: nothing to compare
            table.append(f"| {info['label']} | {info['dp']:g} | {info['n_particles']} | {info['t_end']:.3g} | 0 | {info['steps']} | "
                         f"{info['wall_s']:.0f} | {info['particle_steps']:.3g} | {info['machine']} | "
                         + " | ".join(["stopped before the mean's start (12 s): no mean"] + [""] * 5) + " |")
            continue
        a = analyse(x, em, ev, info["dp"])
        if a["breaks_on_beach"]:
            breaking.append((info["dp"], info["label"], a))
        table.append(f"| {info['label']} | {info['dp']:g} | {info['n_particles']} | {info['t_end']:.3g} | {avg:.3g} | {info['steps']} | "
                     f"{info['wall_s']:.0f} | {info['particle_steps']:.3g} | {info['machine']} | {a['x_b']:.2f}"
                     f"{'' if a['breaks_on_beach'] else ' (no break on the beach)'} | {a['H_b']:.4f} | "
                     f"{a['gamma_measured']:.2f} | {1e3 * a['setdown_min']:.1f} / {1e3 * a['setdown_theory_min']:.1f} / "
                     f"{1e3 * a['setdown_hb_gamma_16']:.1f} | {a['slope']:.4f} / {a['slope_theory']:.4f} | "
                     f"{1e3 * a['shoreline_setup_measured']:.1f} / {1e3 * a['shoreline_setup']:.1f} |")
        c = f"C{k}"
        ax.plot(x, 1e3 * em, "-", color=c, label=f"gsph {info['label']} eta_mean")
        ax.plot(a["theory_x"], 1e3 * a["theory_eta"], "--", color=c, label=f"theory (gamma_b = {a['gamma']:.2f})")
        ax2.plot(x, a["H"], "-", color=c, label=f"gsph {info['label']} H = 2 sqrt(2 var)")
        ax.axvline(a["x_b"], color=c, ls=":", lw=0.8)
        ax2.axvline(a["x_b"], color=c, ls=":", lw=0.8)
    shore = X_TOE + DEPTH * COT
    for a_ in (ax, ax2):
        a_.axvline(shore, color="k", lw=0.6)
        a_.grid(alpha=0.3)
        a_.legend(fontsize=7)
    ax.set_ylabel("mean water level (mm)")
    ax.set_ylim(-15, 30)
    ax.set_title("wave set-down and setup (dotted: break point; black: still-water shoreline)")
    ax2.set_ylabel("wave height H (m)")
    ax2.set_xlabel("x (m)")
    fig.tight_layout()
    figdir.mkdir(parents=True, exist_ok=True)
    fig.savefig(figdir / "wave_setup.png", dpi=110)
    plt.close(fig)
    if breaking:
        dp, lbl, a = min(breaking, key=lambda b: b[0])
        result = (f"{lbl}: gamma_b {a['gamma_measured']:.2f}, setup slope {a['slope']:.4f} against {a['slope_theory']:.4f}, "
                  f"shoreline setup {1e3 * a['shoreline_setup_measured']:.1f} against {1e3 * a['shoreline_setup']:.1f} mm")
    else:
        result = f"no run's wave breaks on the beach (finest dp {min(common.read_run(d)['dp'] for d in runs):g} m)"
    common.verdict("wave setup", "set-down and surf-zone setup against radiation-stress theory, the break point",
                   result, None)
    lines += ["![setup](validation/wave_setup.png)", "", *table, "",
              f"No break on the beach: the highest wave stands before the toe (x = {X_TOE:g} m) or its breaker index "
              f"is under {BREAKER_MIN:g} (breaking waves on plane beaches: about 0.6-1.2). The wave then lost height along "
              "the flume faster than it shoaled, which it does at a few particles per wave height (H/dp = 3 at "
              "dp = 0.02, 3.8 at 1/64: docs/scenes.md, 'Wave generation accuracy'), and the row compares no breaking "
              "wave with the theory: its set-down, setup and shoreline numbers are not a validation. The next test is "
              "a finer run, dp = 0.01 (H/dp = 6; `DO=long bash benchmarks/gpu_session6.sh`).", ""]
    return "\n".join(lines)


if __name__ == "__main__":
    sys.exit(main())

"""Wave setup on a plane beach (regular waves breaking): mean.nc eta_mean against radiation-stress theory.

    python validation/wave_setup.py [--backend cuda] [--dp 0.015625] [--t-end 30] [--tag TAG]
                                     [--out out/validation]

runs cases/wave_setup.toml into OUT/wave_setup/dp<dp>[_<tag>]/ (transect.nc, mean.nc over whole periods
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
import warnings
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import common  # noqa: E402

DEPTH = 0.45
X_TOE = 2.0
COT = 13.5
PERIOD = 1.2
H_PADDLE = 0.06     # the piston's nominal wave height (cases/wave_setup.toml)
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
    p.add_argument("--tag", default="", help="appended to the run's label (e.g. sps with --set physics.viscosity=...)")
    args = p.parse_args(argv)
    extra = [f"sph.dp={args.dp!r}", f"time.t_end={args.t_end!r}", *args.overrides]
    if args.deadline is not None:
        extra.append(f"run.wall_time_limit={max(30.0, args.deadline - 10.0 - time.time())!r}")
    label = f"dp{args.dp:g}" + (f"_{args.tag}" if args.tag else "")
    out = Path(args.out) / "wave_setup" / label
    sim = common.run_case(common.CASES / "wave_setup.toml", extra, args.backend, out, label, args.quiet,
                          {"t_target": args.t_end}, restart=args.restart)
    print(f"wave_setup: {label} done (t = {sim.t:.3g} s): {out}", flush=True)
    return 0


# ------------------------------------------------------------------------------ comparison
def read_mean(d):
    """x, eta_mean, eta_var, wet_fraction, rest bias and averaged seconds of one run.

    The means are over the wet samples (runs from 2026-12-14: mean.nc's wet_fraction); for older
    runs they are recomputed from transect.nc so, since their mean.nc counted a dry column's
    reading (the tank floor) as a water level. rest: the median at-rest reading (t = 0) of the
    transect over the columns wet at rest, the bias of the surface detection (phi threshold)."""
    import xarray as xr

    from gsph.io.sampling import QUALITY_DRY
    from gsph.io.series import wet_only

    with xr.open_dataset(d / "mean.nc") as m:
        x = m["x"].values
        em = np.asarray(m["eta_mean"].values[0], float)
        ev = np.asarray(m["eta_var"].values[0], float)
        wf = np.asarray(m["wet_fraction"].values[0], float) if "wet_fraction" in m else None
        tb = m["time_bnds"].values[0]
    rest = 0.0
    tr = d / "transect.nc"
    if tr.exists():
        with xr.open_dataset(tr) as t:
            e0 = np.asarray(t["eta"].isel(time=0).values, float)
            wet0 = t["eta_quality"].isel(time=0).values != QUALITY_DRY
            rest = float(np.median(e0[wet0])) if wet0.any() else 0.0
            if wf is None:   # a run before mean.nc's wet means: the window's samples again, dry ones left out
                window = t.sel(time=slice(tb[0], tb[1]))
                if window.sizes["time"]:
                    q = window["eta_quality"].values
                    ew = wet_only(np.asarray(window["eta"].values, float), q)
                    wf = np.mean(q != QUALITY_DRY, axis=0)
                    with warnings.catch_warnings():   # the columns never wet: NaN, as in mean.nc
                        warnings.simplefilter("ignore", RuntimeWarning)
                        em, ev = np.nanmean(ew, axis=0), np.nanvar(ew, axis=0)
    avg = float((tb[1] - tb[0]) / np.timedelta64(1, "s")) if np.issubdtype(tb.dtype, np.datetime64) else float(tb[1] - tb[0])
    return x, em, ev, wf, rest, avg


def analyse(x, eta_mean, eta_var, dp, period=PERIOD, wet_fraction=None, rest=0.0):
    """Measured and theoretical numbers of one mean profile (see the module docstring).

    eta_mean is taken relative to the at-rest reading `rest`. The columns compared are wet at
    every sample (wet_fraction 1: the swash is left out) and deeper than 2 dp. The break point
    is the highest wave when it stands on the beach with a breaker index of at least
    BREAKER_MIN; otherwise (a wave that lost height on its way and never shoaled to a highest
    wave on the beach) the first point on the beach where H reaches 0.78 (h + eta), the start
    of its surf zone ("limit"). The surf zone's breaker index gamma_s (H = gamma_s (h + eta),
    least squares) sets K of the setup slope."""
    from gsph.analysis.validation import (MCCOWAN, breaker_point, breaking_limit_point, height_from_variance,
                                          linear_slope, setup_theory, surf_zone_index)

    x = np.asarray(x, float)
    h = still_depth(x)
    H = height_from_variance(eta_var)
    eta = np.asarray(eta_mean, float) - rest
    wet = (h > 2.0 * dp) & np.isfinite(H) & np.isfinite(eta)
    if wet_fraction is not None:
        wet &= np.asarray(wet_fraction, float) >= 0.999
    xw, hw, Hw, ew = x[wet], h[wet], H[wet], eta[wet]
    j, xb, Hb = breaker_point(xw, Hw)
    gamma_high = Hb / (hw[j] + ew[j])
    out = {"x": x, "h": h, "H": H, "eta_rel": eta, "wet": wet, "rest": rest, "x_highest": xb}
    out["breaks_on_beach"] = bool(xb > X_TOE and gamma_high >= BREAKER_MIN)
    out["break_rule"] = "highest wave"
    lim = None
    if not out["breaks_on_beach"]:
        lim = breaking_limit_point(xw, hw, Hw, ew, MCCOWAN, x_min=X_TOE)
        if lim is not None:
            j = lim[0]
            out["break_rule"] = f"H = {MCCOWAN:g} (h + eta)"
    out["breaks"] = out["breaks_on_beach"] or lim is not None
    surf_idx = np.arange(len(xw)) > j
    gamma_s = surf_zone_index(Hw[surf_idx], hw[surf_idx] + ew[surf_idx]) if surf_idx.sum() >= 3 else np.nan
    th = setup_theory(xw, hw, Hw, period, j_break=j, gamma=gamma_s)
    xb, hb, K = th["x_b"], th["h_b"], th["K"]
    out.update({"theory_x": xw, "theory_eta": th["eta"], **{k: v for k, v in th.items() if k != "eta"},
                "gamma_surf": gamma_s})
    eta_b = float(ew[j])
    out["eta_b_measured"] = eta_b
    out["gamma_measured"] = th["H_b"] / (hb + eta_b)
    pre = wet & (x <= xb) & (x >= X_TOE - 1.0)
    surf = wet & (x > xb)
    out["setdown_min"] = float(np.nanmin(eta[pre])) if pre.any() else np.nan
    out["setdown_theory_min"] = float(np.nanmin(th["eta"][xw <= xb]))
    out["setdown_hb_gamma_16"] = -th["H_b"] * out["gamma_measured"] / 16.0
    if surf.sum() >= 2:
        slope = linear_slope(x[surf], eta[surf])
        icpt = float(np.mean(eta[surf]) - slope * np.mean(x[surf]))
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
             "x = 2 m; h = 1.7 dp, the laminar + SPS viscosity of Dalrymple & Rogers 2006 (since 2026-12-21; alpha = 0.01 "
             "before: each run's viscosity is in the table), Fourtakas density diffusion delta = 0.1, c0 = 20 m/s (each "
             "run's settings are in its case.resolved.toml). eta_mean and H = 2 sqrt(2 eta_var) from mean.nc "
             "(transect every 0.025 m, whole periods after 12 s, over the wet samples), less the transect's at-rest "
             "reading (the surface detection's bias, 'rest'); the columns compared are wet at every sample (the swash "
             "is left out) and deeper than 2 dp. Break point: the highest wave if it stands on the beach with "
             f"gamma >= {BREAKER_MIN:g}; else the first point on the beach where H reaches 0.78 (h + eta) (the start of "
             "the surf zone of a wave that lost height on its way: rule 'limit'). Theory: set-down -H^2 k / (8 sinh 2kh) "
             "with the computed H before the break point, then d(eta)/dx = -K dh/dx with K = (3 gamma^2/8)/(1 + 3 gamma^2/8), "
             "gamma_s the surf zone's measured breaker index (H = gamma_s (h + eta), least squares). "
             "Command: `python validation/wave_setup.py --backend cuda --dp 0.01`.", ""]
    table = ["| run | dp (m) | viscosity | particles | simulated (s) | averaged (s) | steps | wall (s) | particle-steps | machine | rest (mm) | "
             "x_b (m), rule | h_b (m) | H_b (m) | gamma_b | gamma_s | max set-down gsph / theory / -H_b gamma_b/16 (mm) | "
             "mean level at x_b gsph / theory (mm) | "
             "setup slope gsph / theory | shoreline setup gsph / theory (mm) |", "|" + "---|" * 20]
    fig, (ax, ax2) = plt.subplots(2, 1, figsize=(11, 7.5), sharex=True)
    breaking = []   # (dp, label, analysis) of the runs whose wave breaks on the beach
    for k, d in enumerate(runs):
        info = common.read_run(d)
        x, em, ev, wf, rest, avg = read_mean(d)
        if not (np.isfinite(em).any() and np.isfinite(ev).any()):
            # stopped (deadline) before the mean's first whole period after 12 s: nothing to compare
            table.append(f"| {info['label']} | {info['dp']:g} | {common.viscosity_of(d)} | {info['n_particles']} | {info['t_end']:.3g} | 0 | {info['steps']} | "
                         f"{info['wall_s']:.0f} | {info['particle_steps']:.3g} | {info['machine']} | "
                         + " | ".join(["stopped before the mean's start (12 s): no mean"] + [""] * 9) + " |")
            continue
        a = analyse(x, em, ev, info["dp"], wet_fraction=wf, rest=rest)
        if a["breaks"]:
            breaking.append((info["dp"], info["label"], a))
        rule = ("highest wave" if a["breaks_on_beach"] else
                f"limit (highest wave at x = {a['x_highest']:.2f} m)" if a["breaks"] else "no break on the beach")
        table.append(f"| {info['label']} | {info['dp']:g} | {common.viscosity_of(d)} | {info['n_particles']} | {info['t_end']:.3g} | {avg:.3g} | {info['steps']} | "
                     f"{info['wall_s']:.0f} | {info['particle_steps']:.3g} | {info['machine']} | {1e3 * rest:.1f} | "
                     f"{a['x_b']:.2f}, {rule} | {a['h_b']:.3f} | {a['H_b']:.4f} | {a['gamma_measured']:.2f} | {a['gamma_surf']:.2f} | "
                     f"{1e3 * a['setdown_min']:.1f} / {1e3 * a['setdown_theory_min']:.1f} / "
                     f"{1e3 * a['setdown_hb_gamma_16']:.1f} | {1e3 * a['eta_b_measured']:.1f} / {1e3 * a['eta_b']:.1f} | "
                     f"{a['slope']:.4f} / {a['slope_theory']:.4f} | "
                     f"{1e3 * a['shoreline_setup_measured']:.1f} / {1e3 * a['shoreline_setup']:.1f} |")
        c = f"C{k}"
        ax.plot(x[a["wet"]], 1e3 * a["eta_rel"][a["wet"]], "-", color=c, label=f"gsph {info['label']} eta_mean - rest")
        ax.plot(a["theory_x"], 1e3 * a["theory_eta"], "--", color=c, label=f"theory (gamma_s = {a['gamma']:.2f})")
        ax2.plot(x[a["wet"]], a["H"][a["wet"]], "-", color=c, label=f"gsph {info['label']} H = 2 sqrt(2 var)")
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
    findings = ""
    if breaking:
        runs_txt = "; ".join(
            f"{lb}: H_b = {b['H_b']:.3f} m ({100 * b['H_b'] / H_PADDLE:.0f} % of the paddle's {H_PADDLE:g} m), "
            f"surf zone {float(b['x'][b['wet']].max()) - b['x_b']:.2f} m wide "
            f"({int(np.sum(b['wet'] & (b['x'] > b['x_b'])))} columns), setup slope {b['slope']:.4f} against "
            f"{b['slope_theory']:.4f}" for _, lb, b in sorted(breaking, key=lambda r: -r[0]))
        findings += (f" The waves that break: {runs_txt}. Linear shoaling would raise the paddle's wave by about 20 % "
                   "before it breaks; gsph's loses height along the flume and the beach instead, so it breaks late, in "
                   "shallow water, and its surf zone is narrow: the setup slope rests on a few columns.")
        # the finest run, the case's own settings before a tagged variant at the same dp
        dp, lbl, a = min(breaking, key=lambda b: (b[0], b[1] != f"dp{b[0]:g}"))
        off = a["wet"] & (a["x"] >= 1.0) & (a["x"] <= X_TOE)
        if off.any():
            findings += (f" The flume is closed: the setup's water comes from offshore, where the mean level of {lbl} stands "
                      f"{-1e3 * float(np.mean(a['eta_rel'][off])):.1f} mm below the still level (1 m <= x <= {X_TOE:g} m). "
                      "The open-sea theory (eta -> 0 far offshore) has no such offset; gsph's 'max set-down' includes it, "
                      "and 'mean level at x_b' is the set-down at the break point itself.")
        result = (f"{lbl}: break point x_b {a['x_b']:.2f} m ({'highest wave' if a['breaks_on_beach'] else 'limit rule'}), "
                  f"gamma_s {a['gamma_surf']:.2f}, setup slope {a['slope']:.4f} against {a['slope_theory']:.4f}, "
                  f"shoreline setup {1e3 * a['shoreline_setup_measured']:.1f} against {1e3 * a['shoreline_setup']:.1f} mm")
    else:
        result = f"no run's wave breaks on the beach (finest dp {min(common.read_run(d)['dp'] for d in runs):g} m)"
    common.verdict("wave setup", "set-down and surf-zone setup against radiation-stress theory, the break point",
                   result, None)
    lines += ["![setup](validation/wave_setup.png)", "", *table, "",
              "Rule 'limit': the wave lost height along the flume instead of shoaling, so its highest wave stands near the "
              f"paddle (x = {X_TOE:g} m is the toe), and the break point is where it first reaches the breaking limit "
              "on the beach. 'no break on the beach': neither (breaking waves on plane beaches: gamma about 0.6-1.2). "
              "At dp = 0.02 and 1/64 (runs of 2026-12-13, H/dp = 3-4) the waves decayed from the paddle and reached "
              "no breaking limit before the swash; the analysis of those runs counted the swash's dry readings "
              "in the mean (mean.nc now averages the wet samples only and gives their wet_fraction)." + findings, ""]
    return "\n".join(lines)


if __name__ == "__main__":
    sys.exit(main())

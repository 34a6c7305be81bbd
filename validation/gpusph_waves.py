"""The GPUSPH WaveTank and SolitaryWave cases run for statistics: heights along the flume, setup, run-up.

    python validation/gpusph_waves.py --case wavetank [--dim 3|2] [--dp 0.02] [--t-end 30] [--backend cuda] [--out OUT]
    python validation/gpusph_waves.py --case solitarywave [--dim 3|2] [--dp 0.01] [--t-end 8] ...

runs cases/wavetank.toml or cases/solitarywave.toml (their 2D twins with --dim 2) with GPUSPH's
physics settings unchanged into OUT/gpusph_waves/<case><dim>d_dp<dp>/ (gauges.nc, runup.nc; the
wave tank also transect.nc and mean.nc; run.json). The comparison (`validation/report.py OUT`):

WaveTank (flap, stroke S = 0.2 m at the surface, T = 0.8 s, d = 0.45 m, 4.24-degree beach from
x = 0.75 m): at every gauge the mean zero-down-crossing height H over the whole waves after the
wave train has arrived (linear group velocity from the paddle, plus the two-period ramp and one
period), against the paddle's linear wavemaker height H0 = S (H/S)_Biesel shoaled to the gauge's
depth by linear energy flux, H0 sqrt(cg0 / cg(h)), and against the steepness limit (Miche) H/L =
0.142 tanh(kh) that caps it; the mean level eta_mean(x) and the height 2 sqrt(2 var) along the
transect from mean.nc against the radiation-stress theory from those heights (as
validation/wave_setup.py); the run-up line: the mean shoreline level (setup at the shoreline),
R2% and the largest run-up.

SolitaryWave (Goring piston, A = 0.2 m, A/d = 0.44, 1:13.5 beach from x = 0.5 m): the crest height
(largest eta) at every gauge against the nominal A and Green's law A (d/h)^(1/4); the largest
run-up R/d against Synolakis' (1987) non-breaking law 2.831 sqrt(cot beta) (A/d)^(5/4) (an upper
bound here: the wave breaks, A/d is far above 0.818 (cot beta)^(-10/9)).
"""

from __future__ import annotations

import math
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import common  # noqa: E402

G = 9.81
NAME = "gpusph_waves"


def main(argv=None):
    p = common.parser(__doc__.splitlines()[0], "out/validation")
    p.add_argument("--case", choices=("wavetank", "solitarywave"), required=True)
    p.add_argument("--dim", type=int, choices=(2, 3), default=3, help="3: the GPUSPH case; 2: its 2D twin")
    p.add_argument("--dp", type=float, default=None, help="particle spacing, m (default: the case's)")
    p.add_argument("--t-end", type=float, default=None, help="simulated time, s (default: the case's)")
    p.add_argument("--deadline", type=float, default=None,
                   help="Unix time by which the run must have stopped (its output flushed)")
    p.add_argument("--tag", default="", help="appended to the run's label (variants with --set)")
    args = p.parse_args(argv)
    path = common.CASES / (args.case + ("2d" if args.dim == 2 else "") + ".toml")
    extra = [f"sph.dp={args.dp!r}"] if args.dp else []
    if args.t_end:
        extra.append(f"time.t_end={args.t_end!r}")
    extra += list(args.overrides)
    if args.deadline is not None:
        extra.append(f"run.wall_time_limit={max(30.0, args.deadline - 10.0 - time.time())!r}")
    from gsph.case import load_case

    case = load_case(path, extra)
    label = f"{args.case}{args.dim}d_dp{case.sph.dp:g}" + (f"_{args.tag}" if args.tag else "")
    out = Path(args.out) / NAME / label
    sim = common.run_case(path, extra, args.backend, out, label, args.quiet,
                          {"t_target": case.time.t_end, "scene": args.case}, restart=args.restart)
    print(f"{NAME}: {label} done (t = {sim.t:.3g} s): {out}", flush=True)
    return 0


# ------------------------------------------------------------------------------ theory
def bed_from_case(resolved: dict):
    """(x_toe, slope) of the beach plane of a resolved case (its 'beach' plane geometry)."""
    for g in resolved.get("geometry", []):
        if g.get("name") == "beach" and g.get("shape") == "plane":
            n = g["normal"]
            return float(g["point"][0]), float(-n[0] / n[-1])
    raise ValueError("the case has no plane geometry named 'beach'")


def still_depth(x, depth, x_toe, slope):
    return depth - np.maximum(0.0, np.asarray(x, float) - x_toe) * slope


def group_velocity(omega, h):
    from gsph.analysis.validation import wavenumber

    h = np.maximum(np.asarray(h, float), 1e-6)
    k = wavenumber(omega, h)
    c = omega / k
    return k, 0.5 * c * (1.0 + 2.0 * k * h / np.sinh(2.0 * k * h))


def linear_heights(x, H0, period, depth, x_toe, slope):
    """Linear shoaling of H0 (at depth `depth`) to the still-water depth at x, and the Miche limit there."""
    omega = 2.0 * math.pi / period
    h = still_depth(x, depth, x_toe, slope)
    wet = h > 0
    k0, cg0 = group_velocity(omega, depth)
    H = np.full(np.shape(h), np.nan)
    Hmax = np.full(np.shape(h), np.nan)
    k, cg = group_velocity(omega, h[wet])
    H[wet] = H0 * np.sqrt(cg0 / cg)
    Hmax[wet] = 0.142 * np.tanh(k * h[wet]) * 2.0 * math.pi / k
    return H, Hmax


def arrival_time(x, x0, period, depth, x_toe, slope, n=400):
    """Time for the front of a wave group to go from x0 to x at the linear group velocity."""
    omega = 2.0 * math.pi / period
    xs = np.linspace(x0, x, n)
    h = np.maximum(still_depth(xs, depth, x_toe, slope), 0.02)
    _, cg = group_velocity(omega, h)
    return float(np.trapezoid(1.0 / cg, xs))


# ------------------------------------------------------------------------------ analysis
def _series(d, name, var):
    import xarray as xr

    from gsph.analysis.waves import seconds

    with xr.open_dataset(d / name) as ds:
        t = seconds(ds[var])
        names = [str(s) for s in ds["station_name"].values]
        xs = np.asarray(ds["x"].values, float)
        vals = np.asarray(ds[var].values, float)
    return t, names, xs, vals


def analyse_wavetank(d):
    """Numbers of one WaveTank run: per gauge H against linear theory, the mean profile, run-up."""
    import xarray as xr

    from gsph.analysis.validation import height_from_variance, setup_theory, wavenumber
    from gsph.analysis.waves import runup_r2, zero_crossing
    from gsph.scene.motion import biesel_flap

    rc = common.resolved_case(d)
    paddle = next(g for g in rc["geometry"] if g.get("name") == "paddle")
    m = paddle["motion"]
    S, T, depth = float(m["stroke"]), float(m["period"]), float(m["depth"])
    x_paddle = float(m["hinge"][0])
    x_toe, slope = bed_from_case(rc)
    kh = float(wavenumber(2 * math.pi / T, depth)) * depth
    H0 = S * biesel_flap(kh)
    t, names, xs, eta = _series(d, "gauges.nc", "eta")
    H_lin, H_max = linear_heights(xs, H0, T, depth, x_toe, slope)
    t_end = float(np.nanmax(t))
    gauges = []
    for k, (name, x) in enumerate(zip(names, xs)):
        t0 = float(m.get("t_start", 0.0)) + float(m.get("ramp", 0.0)) + T + arrival_time(x, x_paddle, T, depth, x_toe, slope)
        sel = (t >= t0) & np.isfinite(eta[:, k])
        if sel.sum() > 4:
            da = xr.DataArray(eta[sel, k], dims="time", coords={"time": t[sel]})
            Hs = np.asarray(zero_crossing(da)["H"].values)
        else:
            Hs = np.zeros(0)
        gauges.append({"name": name, "x": float(x), "h": float(still_depth(x, depth, x_toe, slope)), "t0": t0,
                       "n_waves": int(len(Hs)), "H_mean": float(Hs.mean()) if len(Hs) >= 2 else float("nan"),
                       "H_lin": float(H_lin[k]), "H_max": float(H_max[k])})
    out = {"S": S, "T": T, "depth": depth, "kh": kh, "H0": H0, "t_end": t_end, "gauges": gauges,
           "x_toe": x_toe, "slope": slope}
    mean = d / "mean.nc"
    if mean.exists():
        with xr.open_dataset(mean) as ds:
            if ds.sizes.get("time", 0) > 0:
                x = np.asarray(ds["x"].values, float)
                em = np.asarray(ds["eta_mean"].values[-1], float)
                ev = np.asarray(ds["eta_var"].values[-1], float)
                b = ds["time_bnds"].values[-1]
                avg = float((b[1] - b[0]) / np.timedelta64(1, "s"))
                h = still_depth(x, depth, x_toe, slope)
                dp = float(rc["sph"]["dp"])
                keep = (h >= 2 * dp) & np.isfinite(em) & np.isfinite(ev)
                if "wet_fraction" in ds:
                    # the swash left out, as in validation/wave_setup.py: columns wet at every sample
                    keep &= np.asarray(ds["wet_fraction"].values[-1], float) >= 1.0 - 1e-9
                Hx = height_from_variance(ev)
                th = setup_theory(x[keep], h[keep], Hx[keep], T) if keep.sum() > 3 else None
                out["mean"] = {"x": x, "eta_mean": em, "H": Hx, "h": h, "keep": keep, "averaged_s": avg,
                               "theory": th}
    ru = d / "runup.nc"
    if ru.exists():
        tr, _, _, r = _series(d, "runup.nc", "runup")
        spin = float(rc.get("output", {}).get("mean", {}).get("spin_up") or 0.0)
        sel = (tr >= spin) & np.isfinite(r[:, 0])
        if sel.sum() > 10:
            da = xr.DataArray(r[sel, 0], dims="time", coords={"time": tr[sel]})
            out["runup"] = {"mean": float(np.mean(r[sel, 0])), "r2": float(runup_r2(da)), "max": float(np.max(r[sel, 0])),
                            "from_s": spin}
    return out


def analyse_solitary(d):
    from gsph.analysis.validation import synolakis_breaking, synolakis_runup

    rc = common.resolved_case(d)
    m = next(g for g in rc["geometry"] if g.get("name") == "piston")["motion"]
    A, depth = float(m["amplitude"]), float(m["depth"])
    x_toe, slope = bed_from_case(rc)
    t, names, xs, eta = _series(d, "gauges.nc", "eta")
    gauges = []
    for k, (name, x) in enumerate(zip(names, xs)):
        h = float(still_depth(x, depth, x_toe, slope))
        crest = float(np.nanmax(eta[:, k])) if np.isfinite(eta[:, k]).any() else float("nan")
        gauges.append({"name": name, "x": float(x), "h": h, "crest": crest,
                       "green": A * (depth / h) ** 0.25 if h > 0 else float("nan")})
    out = {"A": A, "depth": depth, "x_toe": x_toe, "slope": slope, "t_end": float(np.nanmax(t)), "gauges": gauges,
           "law": float(synolakis_runup(A / depth, 1.0 / slope)) * depth, "breaking": synolakis_breaking(1.0 / slope)}
    if (d / "runup.nc").exists():
        tr, _, _, r = _series(d, "runup.nc", "runup")
        if np.isfinite(r[:, 0]).any():
            out["runup_max"] = float(np.nanmax(r[:, 0]))
            out["runup_t"] = float(tr[int(np.nanargmax(r[:, 0]))])
    return out


# ------------------------------------------------------------------------------ report
def report(outputs: list[Path], figdir: Path) -> str:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    runs = common.find_runs(outputs, NAME, "run.json")
    if not runs:
        return ""
    lines = ["## GPUSPH WaveTank and SolitaryWave: heights along the flume, setup, run-up", "",
             "`cases/wavetank.toml` and `cases/solitarywave.toml` (2D twins `*2d.toml`) with GPUSPH's physics settings "
             "(h = 1.3 dp, Molteni diffusion; WaveTank alpha = 0.2 standing in for SPS, SolitaryWave alpha = 0.05). "
             "WaveTank: mean zero-crossing height H at every gauge over the waves after the train has arrived, against "
             "the flap's linear height H0 = S (H/S)_Biesel shoaled by linear energy flux (H_lin) and the Miche steepness "
             "limit 0.142 L tanh(kh) (H_max); the mean level and 2 sqrt(2 var) from mean.nc against radiation-stress "
             "theory; the run-up line's mean level, R2% and largest run-up. SolitaryWave: crest height at every gauge "
             "against the nominal A and Green's law A (d/h)^(1/4); the largest run-up against Synolakis' non-breaking "
             "law (an upper bound: the wave breaks). Command: `python validation/gpusph_waves.py --case wavetank` "
             "(and `--case solitarywave`). The WaveTank paddle (S = 0.2 m at T = 0.8 s) asks for a linear height almost twice "
             "the steepness limit, so its waves break at the paddle; the radiation-stress theory then takes the paddle's "
             "highest wave as the break point. A variant with the wave settings of docs/scenes.md (h = 1.7 dp, alpha = "
             "0.01, Fourtakas: `--tag wave_settings --set sph.h_over_dp=1.7 --set 'physics.diffusion=\"fourtakas\"' "
             "--set physics.alpha=0.01`) separates the numerical damping from the breaking.", ""]
    figdir.mkdir(parents=True, exist_ok=True)
    for d in runs:
        info = common.read_run(d)
        stopped = info.get("t_target") and info["t_end"] < 0.999 * info["t_target"]
        ph = common.resolved_case(d)
        settings = (f"h = {ph['sph']['h_over_dp']:g} dp, alpha = {ph['physics']['alpha']:g}, "
                    f"{ph['physics']['diffusion']} diffusion")
        head = (f"**{info['label']}**{' (stopped at t = %.3g s of %.3g)' % (info['t_end'], info['t_target']) if stopped else ''} "
                f"({settings}): "
                f"{info['n_particles']} particles, {info['steps']} steps, {info['wall_s']:.0f} s wall, "
                f"{info['particle_steps']:.3g} particle-steps, {info['machine']}, commit {info['commit']}.")
        lines += [head, ""]
        if info.get("scene", "").startswith("wavetank") or info["label"].startswith("wavetank"):
            a = analyse_wavetank(d)
            lines += [f"Paddle: S = {a['S']} m, T = {a['T']} s, kh = {a['kh']:.2f}: H0 (Biesel) = {a['H0']:.3f} m, "
                      f"H0/L = {a['H0'] * a['kh'] / (2 * math.pi * a['depth']):.3f} against the Miche limit "
                      f"{0.142 * math.tanh(a['kh']):.3f}: the linear height cannot be reached; the waves break at the paddle "
                      "and H is bounded by the steepness limit.", "",
                      "| gauge | x (m) | h (m) | waves from t (s) | n waves | H (m) | H_lin (m) | H_max (m) | H / min(H_lin, H_max) |",
                      "|---|---|---|---|---|---|---|---|---|"]
            for g in a["gauges"]:
                ref = min(g["H_lin"], g["H_max"]) if np.isfinite(g["H_lin"]) else float("nan")
                lines.append(f"| {g['name']} | {g['x']:.2f} | {g['h']:.3f} | {g['t0']:.1f} | {g['n_waves']} | {g['H_mean']:.3f} | "
                             f"{g['H_lin']:.3f} | {g['H_max']:.3f} | {g['H_mean'] / ref:.2f} |")
            lines.append("")
            fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(10, 7), sharex=True)
            xg = np.array([g["x"] for g in a["gauges"]])
            ax1.plot(xg, [g["H_mean"] for g in a["gauges"]], "ro", label="gsph gauges: mean zero-crossing H")
            xx = np.linspace(0.3, a["x_toe"] + a["depth"] / a["slope"] - 0.05, 200)
            Hl, Hm = linear_heights(xx, a["H0"], a["T"], a["depth"], a["x_toe"], a["slope"])
            ax1.plot(xx, Hl, "k--", label="linear: Biesel H0 shoaled")
            ax1.plot(xx, Hm, "k:", label="Miche limit 0.142 L tanh kh")
            if "mean" in a:
                mm = a["mean"]
                ax1.plot(mm["x"][mm["keep"]], mm["H"][mm["keep"]], "r-", lw=0.8, label="gsph 2 sqrt(2 var) (mean.nc)")
                ax2.plot(mm["x"][mm["keep"]], 1000 * mm["eta_mean"][mm["keep"]], "r-", label="gsph eta_mean (mean.nc)")
                if mm["theory"] is not None:
                    ax2.plot(mm["x"][mm["keep"]], 1000 * mm["theory"]["eta"], "k--", label="radiation-stress theory")
                    th = mm["theory"]
                    lines += [f"Mean level (mean.nc, {mm['averaged_s']:.3g} s averaged): break point x_b = {th['x_b']:.2f} m, "
                              f"H_b = {th['H_b']:.3f} m, gamma_b = {th['gamma']:.2f}; largest set-down gsph "
                              f"{1000 * np.nanmin(mm['eta_mean'][mm['keep']]):.1f} mm, theory {1000 * th['eta_b']:.1f} mm at x_b; "
                              f"shoreline setup theory {1000 * th['shoreline_setup']:.1f} mm.", ""]
            if "runup" in a:
                r = a["runup"]
                lines += [f"Run-up line (from t = {r['from_s']:.3g} s): mean shoreline level {1000 * r['mean']:.1f} mm "
                          f"(the setup at the shoreline), R2% = {1000 * r['r2']:.0f} mm, largest {1000 * r['max']:.0f} mm.", ""]
            ax1.set_ylabel("H (m)")
            ax1.legend(fontsize=7)
            ax1.grid(alpha=0.3)
            ax2.set_ylabel("eta_mean (mm)")
            ax2.set_xlabel("x (m)")
            ax2.legend(fontsize=7)
            ax2.grid(alpha=0.3)
            ax1.set_title(info["label"])
        else:
            a = analyse_solitary(d)
            lines += [f"Nominal A = {a['A']} m (A/d = {a['A'] / a['depth']:.2f}); breaking above A/d = {a['breaking']:.3f}.", "",
                      "| gauge | x (m) | h (m) | crest (m) | crest / A | Green's law (m) |", "|---|---|---|---|---|---|"]
            for g in a["gauges"]:
                lines.append(f"| {g['name']} | {g['x']:.2f} | {g['h']:.3f} | {g['crest']:.3f} | {g['crest'] / a['A']:.2f} | {g['green']:.3f} |")
            if "runup_max" in a:
                lines += ["", f"Largest run-up R = {a['runup_max']:.3f} m (R/d = {a['runup_max'] / a['depth']:.2f}) at "
                          f"t = {a['runup_t']:.2f} s; Synolakis' non-breaking law {a['law']:.3f} m (R/d = {a['law'] / a['depth']:.2f}), "
                          "an upper bound for this breaking wave."]
            lines.append("")
            fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(10, 6))
            xg = np.array([g["x"] for g in a["gauges"]])
            ax1.plot(xg, [g["crest"] for g in a["gauges"]], "ro", label="gsph crest height")
            ax1.plot(xg, [g["green"] for g in a["gauges"]], "k--", label="Green's law from the nominal A")
            ax1.set_xlabel("x (m)")
            ax1.set_ylabel("crest (m)")
            ax1.legend(fontsize=7)
            ax1.grid(alpha=0.3)
            ax1.set_title(info["label"])
            if (d / "runup.nc").exists():
                tr, _, _, r = _series(d, "runup.nc", "runup")
                ax2.plot(tr, r[:, 0], "r-", label="gsph run-up")
                ax2.axhline(a["law"], color="k", ls="--", label="Synolakis (non-breaking)")
                ax2.set_xlabel("t (s)")
                ax2.set_ylabel("run-up (m)")
                ax2.legend(fontsize=7)
                ax2.grid(alpha=0.3)
        fig.tight_layout()
        fig.savefig(figdir / f"gpusph_waves_{info['label']}.png", dpi=100)
        plt.close(fig)
        lines += [f"![{info['label']}](validation/gpusph_waves_{info['label']}.png)", ""]
    return "\n".join(lines)


if __name__ == "__main__":
    sys.exit(main())

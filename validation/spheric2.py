"""SPHERIC test 2 (Kleefsman et al. 2005): 3D dam break against a box, heights and pressures.

    python validation/spheric2.py --backend cuda --dp 0.01 [--out out/validation] [--t-end 6]

runs cases/spheric_test2.toml into OUT/spheric2/dpXXX/ (gauges.nc H1-H4, probes.nc P1-P8,
run.json). The pressure probes are put one dp into the fluid, normal to the box face they
belong to (a probe on the wall itself reads half a kernel of fluid: dry). The comparison
(`validation/report.py OUT`): H2 and H4 RMS error over 0-6 s (target <= 0.05 m), P1 onset
time (first rise through 10 % of the measured impact peak; target within 0.02 s) and the P1
impact peak (the largest value in 0.3-0.6 s; target within 25 %).
A CPU smoke test: --dp 0.05 --t-end 0.01.
"""

from __future__ import annotations

import re
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import common  # noqa: E402

DATA = "spheric_test2_kleefsman2005_dambreak3d_obstacle_exp.csv"
FACE_X = 0.8245     # P1-P4 on the box face towards the water
TOP_Z = 0.161       # P5-P8 on the box top
H_RMS_TARGET = 0.05
ONSET_TARGET = 0.02
PEAK_TARGET = 0.25
PEAK_WINDOW = (0.3, 0.6)
IMPACT_WINDOW = 0.03   # s after the onset: the impact's mean load and its ringing (explaining rows)


SENSOR_RATE = 1000.0  # Hz: the experiment's samples (the data file: ~1 ms apart, 0-7.39 s)
PROBE_MIN_FRACTION = 0.02
TIME_ORIGIN_GAUGE, TIME_ORIGIN_WINDOW = "H4", (0.1, 1.0)
ARRIVAL_LEVELS = (0.01, 0.05)


def overrides(dp: float, t_end: float, extra=()):
    # the pressure probes measure as the experiment's sensors were sampled: each record the mean
    # over its 1 ms sample interval (output.probes.average), not an instantaneous value every 1 ms
    # that aliases the weakly compressible fluid's acoustic ringing; reported from the first
    # fluid in the kernel (fluid fraction 0.02) so that the onset is not set by the dry threshold
    out = [f"sph.dp={dp!r}", f"time.t_end={t_end!r}", f"output.probes.dt={1.0 / SENSOR_RATE!r}",
           "output.probes.average=true", f"output.probes.min_fluid_fraction={PROBE_MIN_FRACTION!r}"]
    for k in range(4):                       # P1-P4: face x = 0.8245, one dp towards +x
        out.append(f"probes.{k}.x={FACE_X + dp!r}")
    for k in range(4, 8):                    # P5-P8: top z = 0.161, one dp up
        out.append(f"probes.{k}.z={TOP_Z + dp!r}")
    return out + list(extra)


def main(argv=None):
    p = common.parser(__doc__.splitlines()[0], "out/validation")
    p.add_argument("--dp", type=float, default=0.01, help="particle spacing, m (default 0.01: the H100 run)")
    p.add_argument("--t-end", type=float, default=6.0, help="simulated time, s (default 6)")
    p.add_argument("--wall-time-limit", type=float, default=None,
                   help="stop (with the output flushed) after this many wall-clock seconds")
    p.add_argument("--tag", default="", help="appended to the run's label (e.g. free_slip with --set physics.wall_slip=...)")
    args = p.parse_args(argv)
    label = f"dp{args.dp:g}" + (f"_t{args.t_end:g}" if args.t_end < 6.0 else "") + (f"_{args.tag}" if args.tag else "")
    out = Path(args.out) / "spheric2" / label
    extra = list(args.overrides)
    if args.wall_time_limit:
        extra.append(f"run.wall_time_limit={args.wall_time_limit!r}")
    common.run_case(common.CASES / "spheric_test2.toml", overrides(args.dp, args.t_end, extra), args.backend,
                    out, label, args.quiet, restart=args.restart)
    print(f"spheric2: {label} done: {out}", flush=True)
    return 0


# ------------------------------------------------------------------------------ comparison
def load_data():
    from gsph.analysis.validation import read_data_csv

    _, names, arr = read_data_csv(common.data_dir() / DATA)
    cols = {n.split("_")[0]: arr[:, k] for k, n in enumerate(names)}
    return cols


def time_offset(t_h, H, data, gauge=TIME_ORIGIN_GAUGE, window=TIME_ORIGIN_WINDOW, step=0.0025):
    """The delay s (s) that best maps gsph's gauge onto the experiment's, H_gsph(t + s) ~ H_exp(t),
    over the window: at H4 (in the reservoir, 0.65 m from the column's front) the draining
    column, before any surge or impact, so s compares the two clocks' origins (the release)."""
    te, he = data["t"], data[gauge]
    sel = (te >= window[0]) & (te <= window[1])
    shifts = np.arange(-0.1, 0.1 + step / 2, step)
    rms = [np.sqrt(np.nanmean((np.interp(te[sel] + s, t_h, H[gauge]) - he[sel]) ** 2)) for s in shifts]
    k = int(np.nanargmin(rms))
    return float(shifts[k]), float(rms[k]), float(rms[int(np.argmin(np.abs(shifts)))])


def sensor_series(t_p, p):
    """The gsph pressure as the sensor reads it: a dry probe (NaN) reads 0 gauge pressure."""
    return np.asarray(t_p, float), np.where(np.isnan(p), 0.0, np.asarray(p, float))


def impact_stats(t, p, onset):
    """(mean, standard deviation) of the pressure p(t) over the IMPACT_WINDOW s from onset."""
    t, p = np.asarray(t, float), np.asarray(p, float)
    sel = p[(t >= onset) & (t < onset + IMPACT_WINDOW) & np.isfinite(p)]
    return (float(sel.mean()), float(sel.std())) if sel.size else (float("nan"), float("nan"))


def pulse_width(t, p, t_peak, p_peak):
    """Width (s) of the pulse around t_peak at half its height p_peak / 2 (interpolated)."""
    t, p = np.asarray(t, float), np.asarray(p, float)
    k = int(np.argmin(np.abs(t - t_peak)))
    half = 0.5 * p_peak
    lo = k
    while lo > 0 and p[lo - 1] >= half:
        lo -= 1
    hi = k
    while hi < len(p) - 1 and p[hi + 1] >= half:
        hi += 1
    t_lo = t[lo] if lo == 0 else t[lo - 1] + (t[lo] - t[lo - 1]) * (half - p[lo - 1]) / (p[lo] - p[lo - 1])
    t_hi = t[hi] if hi == len(p) - 1 else t[hi] + (t[hi + 1] - t[hi]) * (p[hi] - half) / (p[hi] - p[hi + 1])
    return float(t_hi - t_lo)


FINE_SAMPLES = 2.5e-4   # s: probe intervals this short resolve the impact pulse (its width row)
LOAD_WINDOW = 0.01      # s: the running mean that leaves the load without the artificial acoustic band


def running_mean(t, p, width=LOAD_WINDOW):
    """(t, the mean of p over the `width` s centred on each sample; a dry NaN reads 0)."""
    t, p = np.asarray(t, float), np.nan_to_num(np.asarray(p, float))
    if len(t) < 2:
        return t, p
    k = max(1, int(round(width / float(np.median(np.diff(t))))))
    return t, np.convolve(p, np.ones(k) / k, mode="same")


def running_peak(t, p, window=PEAK_WINDOW, width=LOAD_WINDOW):
    """The largest running mean of p(t) over `width` s inside the window: the impact load at time
    scales longer than the weakly compressible water's acoustic ones (same for c0 and 2 c0)."""
    t, m = running_mean(t, p, width)
    sel = (t >= window[0]) & (t <= window[1])
    return float(m[sel].max()) if sel.any() else float("nan")


def metrics(t_h, H, t_p, P, data, phi=None):
    """The test's metrics: dict name -> (gsph, experiment or target, error, target, pass).
    Onset: the same definition on both series (first rise through 10 % of the measured peak, a
    dry gsph probe reading 0). Target rows have a target; the rest (target None) explain them."""
    from gsph.analysis.validation import onset_time, peak, series_rms

    out = {}
    t_end = min(float(np.nanmax(t_h)), 6.0)
    for g in ("H2", "H4"):
        rms = series_rms(data["t"], data[g], t_h, H[g], (0.0, t_end))
        out[f"{g} RMS error (0-{t_end:.2g} s)"] = (rms, None, rms, H_RMS_TARGET, rms <= H_RMS_TARGET)
    p_peak_exp, t_peak_exp = peak(data["t"], data["P1"], PEAK_WINDOW)
    level = 0.1 * p_peak_exp
    on_exp = onset_time(data["t"], data["P1"], level)
    ts, ps = sensor_series(t_p, P["P1"])
    on_sim = onset_time(ts, ps, level)
    out[f"P1 onset (first rise through {level:.0f} Pa), s"] = (on_sim, on_exp, on_sim - on_exp, ONSET_TARGET,
                                                              abs(on_sim - on_exp) <= ONSET_TARGET)
    p_peak_sim, t_peak_sim = peak(ts, ps, PEAK_WINDOW)
    rel = (p_peak_sim - p_peak_exp) / p_peak_exp
    out[f"P1 peak in {PEAK_WINDOW[0]}-{PEAK_WINDOW[1]} s, Pa"] = (p_peak_sim, p_peak_exp, rel, PEAK_TARGET,
                                                                 abs(rel) <= PEAK_TARGET)
    if len(ts) > 1 and np.median(np.diff(ts)) <= FINE_SAMPLES:
        # samples this fine resolve the impact pulse: its width against c0 tells acoustics from load
        w = pulse_width(ts, ps, t_peak_sim, p_peak_sim)
        out["P1 impact pulse: width at half its peak, s"] = (w, None, w, None, None)
    r_sim, r_exp = running_peak(ts, ps), running_peak(data["t"], data["P1"])
    out[f"P1 peak of the {1000 * LOAD_WINDOW:.0f} ms running mean, Pa"] = (r_sim, r_exp, (r_sim - r_exp) / r_exp, None, None)
    # the impact's mean load and its ringing: each series over the IMPACT_WINDOW s after its own onset
    (m_sim, s_sim), (m_exp, s_exp) = impact_stats(ts, ps, on_sim), impact_stats(data["t"], data["P1"], on_exp)
    w = f"{1000 * IMPACT_WINDOW:.0f} ms after each series' onset"
    out[f"P1 mean over the {w}, Pa"] = (m_sim, m_exp, (m_sim - m_exp) / m_exp, None, None)
    out[f"P1 standard deviation over the {w} (the ringing), Pa"] = (s_sim, s_exp, None, None, None)
    # why: the first fluid in P1's kernel (the earliest any onset definition could put it), and
    # the clocks' offset from the draining reservoir
    if phi is not None:
        wet = np.nonzero(np.nan_to_num(np.asarray(phi, float)) > 1e-3)[0]
        t_wet = float(ts[wet[0]]) if len(wet) else float("nan")
        out["P1 first fluid in the probe's kernel (phi > 0.001), s"] = (t_wet, on_exp, t_wet - on_exp, None, None)
    for g in ("H3", "H2"):                  # the surge's arrival, thin tongue and bulk
        for lev in ARRIVAL_LEVELS:
            a_exp = onset_time(data["t"], data[g], lev)
            a_sim = onset_time(t_h, np.nan_to_num(H[g]), lev)
            out[f"{g} arrival (first water height >= {lev:g} m), s"] = (a_sim, a_exp, a_sim - a_exp, None, None)
    shift, rms_s, rms_0 = time_offset(t_h, H, data)
    out[f"clock offset: delay of gsph's {TIME_ORIGIN_GAUGE} fit to the experiment's, "
        f"{TIME_ORIGIN_WINDOW[0]}-{TIME_ORIGIN_WINDOW[1]} s (RMS {1000 * rms_0:.1f} -> {1000 * rms_s:.1f} mm), s"] = (
        shift, None, shift, None, None)
    on_shift = onset_time(ts - shift, ps, level)
    out["P1 onset with gsph's clock moved by that offset, s"] = (on_shift, on_exp, on_shift - on_exp, None, None)
    return out


def read_run(d):
    import xarray as xr

    from gsph.analysis.waves import seconds

    with xr.open_dataset(d / "gauges.nc") as g:
        names = [str(s) for s in g["station_name"].values]
        swl = float(g["swl"].values)
        t_h = seconds(g["eta"])
        H = {n: np.asarray(g["eta"].values[:, k], float) + swl for k, n in enumerate(names)}
    with xr.open_dataset(d / "probes.nc") as pr:
        names = [str(s) for s in pr["station_name"].values]
        t_p = seconds(pr["p"])
        P = {n: np.asarray(pr["p"].values[:, k], float) for k, n in enumerate(names)}
        P["phi"] = {n: np.asarray(pr["fluid_fraction"].values[:, k], float) for k, n in enumerate(names)}
        P["averaged"] = bool(int(pr.attrs.get("probe_average_over_interval", 0)))
    P["interval"] = float(np.median(np.diff(t_p))) if len(t_p) > 1 else float("nan")
    return t_h, H, t_p, P


def probe_kind(P) -> str:
    """How the probe series was sampled, e.g. '1 ms averages' or 'instantaneous every 1 ms'."""
    ms = f"{1000 * P['interval']:.2g} ms"
    return f"{ms} averages" if P["averaged"] else f"instantaneous every {ms}"


def report(outputs: list[Path], figdir: Path) -> str:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    runs = sorted(common.find_runs(outputs, "spheric2", "run.json"),
                  key=lambda d: -common.read_run(d)["dp"])
    if not runs:
        return ""
    data = load_data()
    lines = ["## SPHERIC test 2: 3D dam break against a box (Kleefsman et al. 2005)", "",
             "`cases/spheric_test2.toml`: tank 3.22 x 1 x 1 m, water column 1.228 x 1 x 0.55 m, box 0.161 x 0.403 x 0.161 m; "
             "Wendland C2, artificial viscosity alpha = 0.05, Molteni delta = 0.1, c0 = 32.8 m/s, single precision. "
             "Heights H = eta + 0.55 m from the fluid-fraction gauges (phi = 0.5); pressures are kernel averages one dp "
             "into the fluid from the box. Command: `python validation/spheric2.py --backend cuda --dp 0.01`.", "",
             "Pressure measurement model (P1-P8): the experiment's series are samples about 1 ms apart (1 kHz, the data "
             "file's header; the sensor's face size and filter are not in the sources available here). gsph's probes now "
             "record, every 1 ms, the mean of the kernel sums over that 1 ms interval taken after every time step "
             "(`output.probes.average`), i.e. the pressure integrated over the sample interval, instead of one "
             "instantaneous value every 1 ms: at c0 = 32.8 m/s the impact rings at periods of a few time steps, which an "
             "instantaneous 1 kHz sample aliases into single-sample spikes (the 78 kPa 'peak' of the first run). The "
             "kernel (radius 2h = 2.6 dp, 33 mm at dp = 0.0125) already averages over an area larger than a pressure "
             "sensor's face. A dry probe reads 0 Pa (gauge), as a dry sensor does, and is reported from a fluid fraction "
             "of 0.02. The onset has one definition for both series: the first rise through 10 % of the measured peak. "
             "Rows without a target explain the onset: the first fluid in P1's kernel (no onset definition can come "
             "earlier), and the delay that best fits gsph's H4 (the draining reservoir, before any surge) to the "
             "experiment's: the offset of the two clocks' origins; and the surge's arrival at H3 and H2 (the first 1 cm "
             "of water, the thin leading tongue, and the first 5 cm, the bore). In the 6 s run at dp = 0.0125 (commit "
             "1f669f2) gsph's reservoir drains 40 ms behind the experiment, yet its 5 cm bore reaches H3 and H2 within "
             "6 ms of the experiment's: the computed surge is faster from a later start, as in the 2D dam break. Its "
             "thin tongue arrives 24-48 ms late, and P1 (z = 0.021 m, 1.7 dp above the bed) first gets water from that "
             "tongue: the first fluid in its kernel is already 22 ms after the measured onset, so the onset lag is the "
             "tongue's arrival, not the onset definition. The tongue is one or two particles thick at that dp; the "
             "runs to 1 s at dp = 0.008 and with free-slip walls (validation/gpu_session4.sh) test resolution and bed "
             "friction. The peak is not aliasing: the run to 1 s with the 1 ms averaged probes (H200, commit 03b7305) "
             "peaks at 76 kPa as the instantaneous one did (78 kPa), and its averages ring (+76, +30, -33, +34, +21, "
             "-25 kPa, 1 ms apart, after the impact at 0.423 s), which the experiment's sensor does not show (a smooth "
             "rise to a 10 kPa plateau). It is the weakly compressible water's acoustic response in the first dp at "
             "the face. Sampled at every time step (0.11 ms averages, row dp0.0125_t0.6_fast, H100, commit 38c4d62), "
             "the impact is a pulse 1.8 ms wide (at half height) to 84 kPa, then a ringing between -41 and +62 kPa "
             "with a period of about 3.3 ms; at c0 = 65.6 m/s (row *_fast_c0_65.6) the pulse is 1.4 ms wide, peaks at "
             "105 kPa, and the ringing's period is about 1.8 ms, half as long, as an acoustic mode's is. (The earlier "
             "c0 test with 1 ms averages, rows dp0.0125_t0.6_c0_*, could not see that: a pulse shorter than the sample "
             "keeps its 1 ms mean when it is taller and shorter.) With the probe 2 dp from the face (row *_probe2dp) "
             "the peak halves, to 43 kPa, and so does the ringing (s.d. 11.7 kPa against 21), while the mean over the "
             "first 30 ms stays at 13.0 kPa. The peak of 1 ms samples therefore measures the model's artificial "
             "acoustics at the wall, which neither the boundary model (mDBC, row *_mdbc: 72 kPa) nor free-slip walls "
             "(90 kPa) remove; Fourtakas' density diffusion lowers it to 52 kPa. The load at time scales longer than "
             "that acoustics (row 'P1 peak of the 10 ms running mean') is the same within 10 % at c0 and 2 c0, at 1 and "
             "2 dp from the face, and at dp = 0.0125 and 0.008 (17.7-19.4 kPa), and 75-90 % above the experiment's "
             "10.1 kPa; mDBC and free-slip walls raise it (27 and 28 kPa), Fourtakas' diffusion lowers it (16 kPa). "
             "That excess of the impact's load at P1 (z = 0.021 m, in the tongue next to the bed), not the spike, is "
             "what stands between gsph and the peak target. Resolution moves the onset: at dp = 0.008 (2.06 M "
             "particles, H100) the onset lag falls from 26 to 21 ms (the first fluid in the kernel from 22 to 20 ms); "
             "mDBC delays it to 33 ms, free-slip walls bring it to 24 ms. The rows 'P1 mean' and 'P1 standard "
             "deviation' over the first 30 ms after each series' onset separate the impact's mean load from the "
             "ringing.", ""]
    table = ["| run | dp (m) | particles | simulated (s) | steps | wall (s) | particle-steps | machine | metric | gsph | experiment | error | target | |",
             "|" + "---|" * 14]
    # the 0-6 s plots: the finest run that covers (nearly) the whole 6 s, else the finest
    finest = max(runs, key=lambda d: (common.read_run(d)["t_end"] >= 5.5, -common.read_run(d)["dp"]))
    series = {d: read_run(d) for d in runs}   # each run's files read once (table and plots)
    at_a_glance = {}   # target -> (dp, label, metric name, row, probe kind) of the finest default run (no tag)
    for d in runs:
        info = common.read_run(d)
        t_h, H, t_p, P = series[d]
        probe = probe_kind(P)
        rows = metrics(t_h, H, t_p, P, data, P["phi"]["P1"])
        default = re.fullmatch(r"dp[0-9.]+(_t[0-9.]+)?", info["label"]) is not None
        for name, row in rows.items():
            # the heights over the whole 6 s (the longest default run), P1 at the finest default run
            if default and row[3] is not None and (name.startswith("P1") or info["t_end"] >= 5.5):
                key = re.match(r"(H\d RMS error|P1 onset|P1 peak)", name).group(1)
                if key not in at_a_glance or info["dp"] < at_a_glance[key][0]:
                    at_a_glance[key] = (info["dp"], info["label"], name, row, probe)
        for name, (val, ref, err, target, ok) in rows.items():
            tgt = "" if target is None else target
            if name.startswith("H") and "RMS" in name:
                cells = f"{val:.4f} m | - | {err:.4f} m | <= {tgt} m"
            elif ref is None:
                cells = f"{val:+.4f} | - | - | -"
            elif name.endswith(", s"):
                cells = f"{val:.4f} | {ref:.4f} | {err:+.4f} s | " + (f"+-{tgt} s" if target is not None else "-")
            elif target is None:   # the impact's mean and ringing (Pa, no target)
                cells = f"{val:.0f} | {ref:.0f} | " + ("-" if err is None else f"{100 * err:+.1f} %") + " | -"
            else:
                cells = f"{val:.0f} | {ref:.0f} | {100 * err:+.1f} % | +-{100 * target:.0f} %"
            verdict = "" if ok is None else ("pass" if ok else "FAIL")
            if name.startswith("P1"):
                name = f"{name} [probe: {probe}]"
            table.append(f"| {info['label']} | {info['dp']:g} | {info['n_particles']} | {info['t_end']:.3g} | {info['steps']} | "
                         f"{info['wall_s']:.0f} | {info['particle_steps']:.3g} | {info['machine']} | {name} | {cells} | "
                         f"{verdict} |")
    for key, (dp, label, name, (val, ref, err, target, ok), probe) in at_a_glance.items():
        if name.startswith("H"):
            result, tgt = f"{val:.4f} m", f"{key} <= {target} m"
        elif name.endswith(", s"):
            result, tgt = f"{err:+.4f} s", f"{key} within {target} s"
        else:
            result, tgt = f"{val / 1000:.1f} kPa against {ref / 1000:.1f} ({100 * err:+.0f} %)", f"{key} within {100 * target:.0f} %"
        where = re.search(r"\((.*)\)", name).group(1) if name.startswith("H") else f"probe: {probe}"
        common.verdict("SPHERIC test 2", tgt, f"{label} ({where}): {result}", ok)
    t_h, H, t_p, P = series[finest]
    label = common.read_run(finest)["label"]
    fig, axes = plt.subplots(2, 2, figsize=(12, 6.5), sharex=True)
    for ax, g in zip(axes.ravel(), ("H1", "H2", "H3", "H4")):
        ax.plot(data["t"], data[g], "k-", lw=0.8, label="experiment")
        ax.plot(t_h, H[g], "r-", lw=1.0, label=f"gsph {label}")
        ax.set_title(g)
        ax.set_ylabel("water height (m)")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    for ax in axes[-1]:
        ax.set_xlabel("t (s)")
        ax.set_xlim(0, 6)
    fig.tight_layout()
    figdir.mkdir(parents=True, exist_ok=True)
    fig.savefig(figdir / "spheric2_heights.png", dpi=100)
    plt.close(fig)
    fig, axes = plt.subplots(4, 2, figsize=(12, 10), sharex=True)
    for ax, g in zip(axes.T.ravel(), [f"P{k}" for k in range(1, 9)]):
        ax.plot(data["t"], data[g], "k-", lw=0.6, label="experiment")
        ax.plot(*sensor_series(t_p, P[g]), "r-", lw=0.6, alpha=0.8, label=f"gsph {label}")
        ax.set_title(g, fontsize=9)
        ax.set_ylabel("p (Pa)")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    for ax in axes[-1]:
        ax.set_xlabel("t (s)")
        ax.set_xlim(0, 6)
    fig.tight_layout()
    fig.savefig(figdir / "spheric2_pressures.png", dpi=100)
    plt.close(fig)
    fig, axes = plt.subplots(2, 1, figsize=(10, 7.5), sharex=True)
    for ax, smooth in zip(axes, (False, True)):
        te, pe = running_mean(data["t"], data["P1"]) if smooth else (data["t"], data["P1"])
        ax.plot(te, pe, "k-", lw=1.2, label="experiment")
        for d in runs:
            _, _, t_p1, P1 = series[d]
            ts1, ps1 = sensor_series(t_p1, P1["P1"])
            ax.plot(*(running_mean(ts1, ps1) if smooth else (ts1, ps1)), lw=0.8,
                    label=f"gsph {common.read_run(d)['label']} ({probe_kind(P1)})")
        ax.set_ylim(-5000, 30000 if smooth else 25000)
        ax.set_ylabel("P1 (Pa)")
        ax.set_title(f"{1000 * LOAD_WINDOW:.0f} ms running mean" if smooth else "as sampled", fontsize=9)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=6, ncol=2)
    axes[1].set_xlim(0.3, 0.8)
    axes[1].set_xlabel("t (s)")
    fig.tight_layout()
    fig.savefig(figdir / "spheric2_p1.png", dpi=100)
    plt.close(fig)
    lines += ["![heights](validation/spheric2_heights.png)", "", "![pressures](validation/spheric2_pressures.png)", "",
              "![P1 at the impact](validation/spheric2_p1.png)", "",
              *table, ""]
    return "\n".join(lines)


if __name__ == "__main__":
    sys.exit(main())

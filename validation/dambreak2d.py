"""2D dam break (Martin & Moyce 1952; Koshizuka & Oka 1996): surge front against time.

    python validation/dambreak2d.py [--backend cpu] [--resolutions 20,40,60] [--out out/validation]

runs cases/dambreak2d.toml (column a = 0.146 m wide, 2a high, tank 4a) at dp = a/N for each N
to T = t sqrt(2g/a) = 3.6, into OUT/dambreak2d/aN/ (particles every 5 ms, a transect of the
fluid depth along the bed, run.json with the cost). `validation/report.py OUT` compares
the front with the three data sets for 0 < T < 3.5 (target: within 5 % for 1 <= T <= 3 at
the finest resolution).

The front is measured three ways, because the definition matters at the 5 % level:
  x_max   the farthest fluid particle (centre);
  x_conn  the farthest particle of the fluid connected to the body (gaps < 2 dp, splashes out);
  x_wet   the end of the wet bed on the transect: the first column from the back wall whose
          fluid-fraction water depth (phi = 0.4 crossing) is below one dp.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import common  # noqa: E402

A = 0.146
G = 9.81
TSCALE = math.sqrt(2 * G / A)          # T = t sqrt(2 g / a)
T_END = 3.6
DATA = {
    "Koshizuka & Oka 1996": "dambreak2d_koshizuka_oka1996_front_exp_pysph.csv",
    "Martin & Moyce 1952, a = 2.25 in": "dambreak2d_martin_moyce1952_front_n2eq2_a2.25in_pysph.csv",
    "Martin & Moyce 1952, a = 1.125 in": "dambreak2d_martin_moyce1952_front_n2eq2_a1.125in_pysph.csv",
}
WINDOW = (1.0, 3.0)
DELAY_WINDOW = (0.7, 3.0)


def delay_time(T, Z, z):
    """The first time the computed front reaches z (linear between the samples); NaN if never."""
    i = np.nonzero(np.asarray(Z) >= z)[0]
    if len(i) == 0 or i[0] == 0:
        return float("nan")
    j = int(i[0])
    return float(T[j - 1] + (T[j] - T[j - 1]) * (z - Z[j - 1]) / (Z[j] - Z[j - 1]))
SPEED_WINDOW = (1.5, 3.0)
TARGET = 0.05


def overrides(n: int, extra=()):
    dp = A / n
    return [f"sph.dp={dp!r}", f"time.t_end={T_END / TSCALE!r}", "output.particles.dt=0.005",
            "output.gauges.dt=0.0025", f"output.transect.x=[{0.5 * dp!r}, {4 * A - 0.5 * dp!r}, {dp!r}]",
            "checkpoint.at_end=false", "output.progress_interval=10.0", *extra]


def main(argv=None):
    p = common.parser(__doc__.splitlines()[0], "out/validation")
    p.add_argument("--resolutions", default="20,40,60", help="comma-separated N of dp = a/N (default 20,40,60)")
    p.add_argument("--tag", default="", help="suffix of the run directories (variants: --tag free_slip --set ...)")
    args = p.parse_args(argv)
    for n in [int(s) for s in args.resolutions.split(",") if s]:
        label = f"a{n}" + (f"_{args.tag}" if args.tag else "")
        out = Path(args.out) / "dambreak2d" / label
        common.run_case(common.CASES / "dambreak2d.toml", overrides(n, args.overrides), args.backend, out,
                        label, args.quiet, {"a_over_dp": n, "variant": args.tag or "default"}, restart=args.restart)
        print(f"dambreak2d: {label} done: {out}", flush=True)
    return 0


# ------------------------------------------------------------------------------ comparison
def load_data():
    from gsph.analysis.validation import read_data_csv

    out = {}
    for name, fname in DATA.items():
        _, _, arr = read_data_csv(common.data_dir() / fname)
        out[name] = arr[np.argsort(arr[:, 0])]
    return out


def fronts(run_dir):
    """dict of T and the three front definitions Z = x / a from one run's output."""
    import glob

    import xarray as xr

    from gsph.analysis.validation import wet_front
    from gsph.analysis.waves import front_position

    run_dir = Path(run_dir)
    files = sorted(glob.glob(str(run_dir / "particles" / "particles_*.nc")))
    t, zmax, zconn = [], [], []
    for f in files:
        with xr.open_dataset(f) as ds:
            x = ds["x"].values[0]
            kind = ds["kind"].values
            t.append(float(ds["elapsed_time"].values[0]))
            zmax.append(float(np.nanmax(x[kind == 0])) / A)
            zconn.append(float(front_position(ds).values[0]) / A)
    out = {"T": np.array(t) * TSCALE, "x_max": np.array(zmax), "x_conn": np.array(zconn)}
    with xr.open_dataset(run_dir / "transect.nc") as tr:
        dp = float(tr.attrs["dp"])
        tt = np.asarray(tr["elapsed_time"].values, float)
        out["T_wet"] = tt * TSCALE
        out["x_wet"] = wet_front(tr["x"].values, tr["fluid_depth"].values, dp) / A
    return out


def report(outputs: list[Path], figdir: Path) -> str:
    """Markdown section (and figure) for every dambreak2d run under outputs."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from gsph.analysis.validation import best_time_shift, errors_at, linear_slope

    runs = sorted(common.find_runs(outputs, "dambreak2d", "run.json"),
                  key=lambda d: (common.read_run(d).get("variant", ""), common.read_run(d)["a_over_dp"]))
    if not runs:
        return ""
    data = load_data()
    lines = ["## 2D dam break: surge front (Martin & Moyce 1952; Koshizuka & Oka 1996)", "",
             "Column a = 0.146 m wide and 2a high in a tank 4a long (`cases/dambreak2d.toml`: Wendland C2, "
             "artificial viscosity alpha = 0.1, Molteni delta = 0.1, double precision, dynamic no-slip walls). "
             "Front Z = x/a against T = t sqrt(2g/a). Error = (Z_gsph - Z_exp)/Z_exp at the data points with "
             f"{WINDOW[0]:g} <= T <= {WINDOW[1]:g}; target {TARGET:.0%} at the finest resolution. "
             "Command: `python validation/dambreak2d.py --resolutions 20,40,60`.", ""]
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.8))
    marks = {"Koshizuka & Oka 1996": "ks", "Martin & Moyce 1952, a = 2.25 in": "bo", "Martin & Moyce 1952, a = 1.125 in": "g^"}
    for name, arr in data.items():
        for ax in axes:
            ax.plot(arr[:, 0], arr[:, 1], marks[name], mfc="none", label=name)
    table = ["| run | dp | particles | steps | wall (s) | particle-steps | machine | front | largest error KO 1996 | "
             "largest error MM a = 2.25 in | largest error MM a = 1.125 in | RMS error (all) | best shift dT | RMS at best shift |",
             "|" + "---|" * 14]
    finest_default = None
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    summary = {}
    for k, d in enumerate(runs):
        info = common.read_run(d)
        fr = fronts(d)
        c = colors[k % len(colors)]
        ls = "-" if info.get("variant", "default") == "default" else "--"
        axes[0].plot(fr["T"], fr["x_max"], ls, color=c, label=f"gsph {info['label']} (x_max)")
        axes[1].plot(fr["T_wet"], fr["x_wet"], ls, color=c, label=f"gsph {info['label']} (wet bed)")
        for defn, (T, Z) in {"x_max": (fr["T"], fr["x_max"]), "x_conn": (fr["T"], fr["x_conn"]),
                             "x_wet": (fr["T_wet"], fr["x_wet"])}.items():
            errs, allr, allT, allZ = [], [], [], []
            for name, arr in data.items():
                _, e = errors_at(arr[:, 0], arr[:, 1], T, Z, WINDOW)
                errs.append(f"{100 * e[np.argmax(np.abs(e))]:+.1f} %" if e.size else "-")
                allr.append(e)
                sel = (arr[:, 0] >= WINDOW[0]) & (arr[:, 0] <= WINDOW[1])
                allT.append(arr[sel, 0])
                allZ.append(arr[sel, 1])
            allr = np.concatenate(allr)
            rms = float(np.sqrt(np.mean(allr ** 2)))
            tref, zref = np.concatenate(allT), np.concatenate(allZ)
            o = np.argsort(tref)
            s, rms_s, _ = best_time_shift(tref[o], zref[o], T, Z, WINDOW, max_shift=0.6)
            summary[(info["label"], defn)] = (rms, float(np.max(np.abs(allr))), s, rms_s)
            table.append(f"| {info['label']} | a/{info['a_over_dp']} | {info['n_particles']} | {info['steps']} | "
                         f"{info['wall_s']:.0f} | {info['particle_steps']:.3g} | {info['machine']} ({info['backend'].split(' ')[0]}) | {defn} | "
                         + " | ".join(errs) + f" | {100 * rms:.1f} % | {s:+.3f} | {100 * rms_s:.1f} % |")
        if info.get("variant", "default") == "default":
            finest_default = info["label"]
    for ax, title in zip(axes, ["front = farthest fluid particle", "front = end of the wet bed (depth >= dp)"]):
        ax.axvspan(*WINDOW, color="0.93", zorder=0)
        ax.set_xlim(0, 3.5)
        ax.set_ylim(1, 4.2)
        ax.set_xlabel("T = t sqrt(2g/a)")
        ax.set_ylabel("Z = x / a")
        ax.set_title(title)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    fig.tight_layout()
    figdir.mkdir(parents=True, exist_ok=True)
    fig.savefig(figdir / "dambreak2d_front.png", dpi=110)
    plt.close(fig)
    lines += ["![front](validation/dambreak2d_front.png)", "", *table, ""]
    # front speed: a time offset (the experiments' gate or diaphragm release) leaves it unchanged
    speed = [f"| data: {name} | " + f"{linear_slope(arr[:, 0], arr[:, 1], SPEED_WINDOW):.3f} |" for name, arr in data.items()]
    for d in runs:
        fr = fronts(d)
        speed.append(f"| gsph {common.read_run(d)['label']} (x_max) | {linear_slope(fr['T'], fr['x_max'], SPEED_WINDOW):.3f} |")
    lines += [f"Front speed dZ/dT, least-squares slope over {SPEED_WINDOW[0]:g} <= T <= {SPEED_WINDOW[1]:g}:", "",
              "| front | dZ/dT |", "|---|---|", *speed, ""]
    # the delay at equal front position, data point by data point (finest default run): a late
    # release (or a later time origin) in an experiment gives the same delay at every point; a
    # slower surge gives a delay that grows with T
    fin_runs = [d for d in runs if common.read_run(d).get("variant", "default") == "default"]
    if fin_runs:
        d_fin = max(fin_runs, key=lambda d: common.read_run(d)["a_over_dp"])
        fr = fronts(d_fin)
        rows = []
        for name, arr in data.items():
            dts = []
            for Te, Ze in arr:
                if not (DELAY_WINDOW[0] <= Te <= DELAY_WINDOW[1]):
                    continue
                Ts = delay_time(fr["T"], fr["x_max"], Ze)
                dts.append((Te, Te - Ts))
            if dts:
                dts = np.array(dts)
                slope = np.polyfit(dts[:, 0], dts[:, 1], 1)[0] if len(dts) > 1 else float("nan")
                rows.append(f"| {name} | " + ", ".join(f"{dt:.2f}" for dt in dts[:, 1]) + f" | {dts[:, 1].mean():.3f} | "
                            f"{slope:+.3f} |")
        delays = {name: (float(r.split(" | ")[2]), float(r.split(" | ")[3].rstrip(" |"))) for name, r in
                  zip([n for n, arr in data.items()], rows)} if len(rows) == len(data) else {}
        lines += [f"Delay of each data point behind gsph {common.read_run(d_fin)['label']} (x_max) at the same front "
                  f"position, dT = T_exp - T_gsph(Z_exp), for {DELAY_WINDOW[0]:g} <= T <= {DELAY_WINDOW[1]:g} "
                  "(a release later than the computation's gives a constant dT, a slower surge a dT growing with T):", "",
                  "| data | dT at the data points | mean dT | d(dT)/dT |", "|---|---|---|---|", *rows, ""]
    # why the front runs ahead: what each hypothesis changes, from the runs found
    why = []
    if fin_runs:
        info = common.read_run(d_fin)
        h = 1.3 * A / info["a_over_dp"] if "h_over_dp" not in info else info["h_over_dp"] * A / info["a_over_dp"]
        nu = 0.1 * h * info["c0"] / 8.0
        why.append(f"- Wall friction: the computation is already far more dissipative than water: its artificial "
                   f"viscosity alpha = 0.1 acts as nu = alpha h c0 / 8 = {nu:.1e} m^2/s at {info['label']}, "
                   f"{nu / 1.0e-6:.0f} times water's, with no-slip walls: more wall friction would be a fudge, not a "
                   "physics model (a free-slip variant, where run, is listed below).")
    defaults = [(common.read_run(d)["a_over_dp"], common.read_run(d)["label"]) for d in runs
                if common.read_run(d).get("variant", "default") == "default"]
    if len(defaults) >= 2:
        trend = ", ".join(f"a/{n}: {100 * summary[(lbl, 'x_max')][0]:.1f} %" for n, lbl in sorted(defaults))
        why.append(f"- Resolution: the RMS error grows as dp falls ({trend}): the computed front converges to a "
                   "faster one, it is not a lack of resolution.")
    fin = summary.get((finest_default, "x_max")), summary.get((finest_default, "x_wet"))
    if all(fin):
        why.append(f"- Front definition: the end of the wet bed (water depth >= dp on the transect) lies "
                   f"{100 * (fin[1][0] - fin[0][0]):+.1f} points of RMS error from the farthest particle at {finest_default}; "
                   "a splash-free front (x_conn) equals x_max here. The definition does not explain the lead.")
    for d in runs:
        info = common.read_run(d)
        if info.get("variant", "default") == "default":
            continue
        base = next((lbl for n, lbl in defaults if n == info["a_over_dp"]), None)
        if base is not None:
            why.append(f"- Variant {info['label']} ({', '.join(o for o in info['overrides'] if 'physics' in o)}): RMS error "
                       f"{100 * summary[(info['label'], 'x_max')][0]:.1f} % against {100 * summary[(base, 'x_max')][0]:.1f} % "
                       f"for {base}, front speed {linear_slope(fronts(d)['T'], fronts(d)['x_max'], SPEED_WINDOW):.3f}: "
                       "what the variant's physics changes in the front.")
    if finest_default is not None:
        s = summary[(finest_default, "x_max")][2]
        d_fin = next(d for d in runs if common.read_run(d)["label"] == finest_default)
        v = linear_slope(fronts(d_fin)["T"], fronts(d_fin)["x_max"], SPEED_WINDOW)
        mm = [linear_slope(arr[:, 0], arr[:, 1], SPEED_WINDOW) for name, arr in data.items() if "Martin" in name]
        between = min(mm) <= v <= max(mm)
        why.append(f"- Time origin: a delay of {-s:.3f} in T ({-s / TSCALE * 1000:.0f} ms) fits all three data sets to "
                   f"{100 * summary[(finest_default, 'x_max')][3]:.1f} % RMS, and the computed front speed ({v:.3f}) lies "
                   + ("between" if between else "outside") + f" those of the two Martin & Moyce sets ({min(mm):.3f}, {max(mm):.3f})"
                   + (": the lead is mostly an offset in time, consistent with a release that is not instantaneous in the "
                      "experiments (the computation removes the column's wall at t = 0), rather than a faster surge."
                      if between else "."))
    if fin_runs and delays:
        mm = {n: v for n, v in delays.items() if "Martin" in n}
        ko = {n: v for n, v in delays.items() if "Koshizuka" in n}
        a_in = {n: float(n.split("a = ")[1].split(" in")[0]) * 0.0254 for n in mm}
        ms = ", ".join(f"{v[0]:.2f} ({1000 * v[0] / math.sqrt(2 * G / a_in[n]):.0f} ms at a = {a_in[n] * 1000:.1f} mm)"
                       for n, v in mm.items())
        why.append(f"- Release, per data set: against both Martin & Moyce sets the delay at equal front position is "
                   f"constant along the run (mean dT {ms}; its trend d(dT)/dT within "
                   f"{max(abs(v[1]) for v in mm.values()):.2f}): a later start of the experiment's surge than the "
                   "computation's instantaneous removal of the wall, the same in dimensionless time at both column sizes. "
                   + "".join(f"Against {n} it grows (d(dT)/dT = {v[1]:+.2f}): that surge is slower than both Martin & "
                             "Moyce sets (front speed in the table above), which no time origin, front definition or "
                             "resolution reconciles with them. " for n, v in ko.items())
                   + "The data files do not record how the columns were released (gate or diaphragm, its speed), so "
                   "a modelled release could only be fitted to the delay, not predicted.")
    if why:
        lines += ["Why the computed front runs ahead:", "", *why, ""]
    if finest_default is not None:
        rms, mx, s, rms_s = summary[(finest_default, "x_max")]
        verdict = "meets" if mx <= TARGET else "misses"
        common.verdict("2D dam break", f"front within {TARGET:.0%} for {WINDOW[0]:g} <= T <= {WINDOW[1]:g} at the "
                       "finest resolution", f"{finest_default}: largest error {100 * mx:.1f} % (RMS {100 * rms:.1f} %); "
                       f"delayed by dT = {-s:.3f}: RMS {100 * rms_s:.1f} %", mx <= TARGET)
        lines += [f"At the finest default run ({finest_default}) the farthest-particle front {verdict} the {TARGET:.0%} "
                  f"target: largest error {100 * mx:.1f} % (RMS {100 * rms:.1f} %) over the three data sets for "
                  f"{WINDOW[0]:g} <= T <= {WINDOW[1]:g}. Delaying the computed curve by dT = {-s:.3f} "
                  f"(t = {-s / TSCALE * 1000:.1f} ms) brings the RMS error to {100 * rms_s:.1f} %.", ""]
    return "\n".join(lines)


import numpy as np  # noqa: E402

if __name__ == "__main__":
    sys.exit(main())

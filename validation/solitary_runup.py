"""Solitary wave run-up on a 1:19.85 plane beach (Synolakis 1987), 2D: maximum run-up R/d against H/d.

    python validation/solitary_runup.py [--backend cpu] [--H 0.3,0.1] [--dp 0.1] [--out out/validation]

runs cases/solitary_runup.toml (d = 1 m) for each H/d into OUT/solitary_runup/H<H>_dp<dp>/, one
process for all of them (the kernels compile once), each long enough for the run-up maximum
(the wave's generation, its travel to the toe at sqrt(g (d + H)), the shoaling over the slope at
the linear long-wave speed, and the run-up itself). `validation/report.py OUT` compares the
largest run-up of the two run-up lines (wet at a water thickness of 1 dp and 2 dp) with the
non-breaking law R/d = 2.831 sqrt(cot beta) (H/d)^1.25, which Synolakis found to hold for
H/d < 0.818 (cot beta)^(-10/9) (= 0.030 here) and to overpredict breaking waves; the wave
height is also measured at the toe (the generated H/d).
--deadline EPOCH: skip the runs that would start too late, and stop the last one (with its
output flushed) at EPOCH - 10 s: how validation/gpu_session.sh keeps to its wall-time budget.
"""

from __future__ import annotations

import math
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import common  # noqa: E402

D = 1.0
COT = 19.85
X_TOE = 12.0
G = 9.81
T_START = 0.2


def t_end_for(H: float) -> float:
    """Simulated time that covers the run-up maximum of a wave of height H (d = 1)."""
    k = math.sqrt(3.0 * H / (4.0 * D ** 3))
    c = math.sqrt(G * (D + H))
    t_gen = 2.0 / (k * c) * (3.8 + H / D)           # Goring's duration of the paddle motion
    t_slope = 2.0 * math.sqrt(COT * COT * D / G)    # toe -> shoreline at sqrt(g h), h = x / cot
    # a CPU run at H/d = 0.3 (dp = d/10) reached its largest run-up 9 s after the crest passed
    # the toe, 0.72 t_slope: higher waves are faster; then the crest's half-duration to spare
    return T_START + 0.5 * t_gen + X_TOE / c + t_slope * (1.0 - H / D) + 3.0 + 0.25 * t_gen


def overrides(H: float, dp: float, extra=(), t_end: float | None = None):
    return [f"geometry.0.motion.amplitude={H * D!r}", f"time.t_end={t_end or t_end_for(H)!r}", f"sph.dp={dp * D!r}",
            f"runup_gauges.0.depth_threshold={dp * D!r}", f"runup_gauges.1.depth_threshold={2 * dp * D!r}",
            *extra]


def main(argv=None):
    p = common.parser(__doc__.splitlines()[0], "out/validation")
    p.add_argument("--H", default="0.3", help="comma-separated wave heights H/d (default 0.3)")
    p.add_argument("--dp", type=float, default=0.1, help="particle spacing in units of d (default 0.1)")
    p.add_argument("--deadline", type=float, default=None, help="Unix time by which every run must have stopped")
    p.add_argument("--t-end", type=float, default=None,
                   help="simulated time, s (default: from H, to cover the run-up maximum: t_end_for)")
    p.add_argument("--tag", default="", help="appended to each run's name (e.g. free_slip with --set physics.wall_slip=...)")
    args = p.parse_args(argv)
    for H in [float(s) for s in args.H.split(",") if s]:
        extra = list(args.overrides)
        if args.deadline is not None:
            left = args.deadline - 10.0 - time.time()
            if left < 30.0:
                print(f"solitary_runup: H/d = {H:g} skipped: {left:.0f} s left before the deadline", flush=True)
                continue
            extra.append(f"run.wall_time_limit={left!r}")
        label = f"H{H:g}_dp{args.dp:g}" + (f"_{args.tag}" if args.tag else "")
        out = Path(args.out) / "solitary_runup" / label
        t_end = args.t_end or t_end_for(H)
        sim = common.run_case(common.CASES / "solitary_runup.toml", overrides(H, args.dp, extra, t_end), args.backend, out,
                              label, args.quiet, {"H_over_d": H, "dp_over_d": args.dp, "t_target": t_end},
                              restart=args.restart)
        print(f"solitary_runup: {label} done (t = {sim.t:.3g} s of {t_end:.3g}): {out}", flush=True)
    return 0


# ------------------------------------------------------------------------------ comparison
def wall_slip(d) -> str:
    """The run's wall condition, from its resolved case (however the override was spelt)."""
    return str(common.resolved_case(d).get("physics", {}).get("wall_slip", "no_slip"))


def gauge_eta(d) -> dict:
    """Each gauge's elevation series (gauges.nc), by station name."""
    import xarray as xr

    with xr.open_dataset(d / "gauges.nc") as g:
        names = [str(s) for s in g["station_name"].values]
        return {n: np.asarray(g["eta"].values[:, k], float) for k, n in enumerate(names)}


def read_run(d):
    """(generated H/d at the toe, dict line -> max R/d, t, runup series dict, t_target reached)."""
    import xarray as xr

    from gsph.analysis.waves import seconds

    eta = gauge_eta(d)
    with xr.open_dataset(d / "runup.nc") as r:
        names = [str(s) for s in r["station_name"].values]
        t = seconds(r["runup"])
        ru = {n: np.asarray(r["runup"].values[:, k], float) / D for k, n in enumerate(names)}
    H_toe = float(np.nanmax(eta["G_toe"])) / D
    return H_toe, {n: float(np.nanmax(v)) for n, v in ru.items()}, t, ru


def shoaling(d) -> float:
    """The wave's largest elevation at G_slope (still depth 0.3 d) over that at the toe: a
    non-breaking wave grows by Green's law (h_toe / h)^(1/4) = 1.35 there, a damped one less."""
    eta = gauge_eta(d)
    return float(np.nanmax(eta["G_slope"]) / np.nanmax(eta["G_toe"]))


GREEN_SLOPE = (1.0 / 0.3) ** 0.25   # Green's law from the toe (depth d) to G_slope (0.3 d)


def report(outputs: list[Path], figdir: Path) -> str:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from gsph.analysis.validation import synolakis_breaking, synolakis_runup

    runs = sorted(common.find_runs(outputs, "solitary_runup", "run.json"),
                  key=lambda d: (common.read_run(d)["dp_over_d"], common.read_run(d)["H_over_d"]))
    if not runs:
        return ""
    hb = synolakis_breaking(COT)
    lines = ["## Solitary wave run-up on a 1:19.85 beach (Synolakis 1987)", "",
             "`cases/solitary_runup.toml`: d = 1 m, flat bed 12 d, then the 1:19.85 plane beach; Goring piston; "
             "viscosity: water's with the SPS eddy viscosity (artificial alpha = 0.05 until 2026-12-21; each "
             "run's in the table), Molteni delta = 0.1, double precision, dynamic no-slip walls. "
             "R = the largest run-up (shoreline elevation above the still water) of the run-up line wet at a water "
             "thickness of 1 dp (and of 2 dp); H/d nominal (the paddle's) and as measured at the toe. Synolakis' law "
             f"R/d = 2.831 sqrt(cot beta) (H/d)^1.25 holds for non-breaking waves, H/d < {hb:.3f} here; above, it "
             "overpredicts (the waves break). Command: `python validation/solitary_runup.py --H 0.3,0.1`.", ""]
    table = ["| run | dp/d | viscosity | particles | simulated (s) | steps | wall (s) | particle-steps | machine | H/d nominal | "
             f"H/d at toe | H at 0.3 d / H at toe (Green {GREEN_SLOPE:.2f}) | "
             "R/d (1 dp) | R/d (2 dp) | R/d at rest (1 dp) | law R/d | (R - law)/law (1 dp) |", "|" + "---|" * 17]
    nonbreaking = []   # the runs below the breaking limit: Synolakis' law is their reference
    fig, (ax, ax2) = plt.subplots(1, 2, figsize=(12, 4.8))
    hh = np.logspace(-2.2, np.log10(0.5), 100)
    ax.loglog(hh, synolakis_runup(hh, COT), "k-", label="2.831 sqrt(cot b) (H/d)^1.25 (non-breaking)")
    ax.axvline(hb, color="0.5", ls=":", label=f"breaking on run-up, H/d = {hb:.3f}")
    markers, reached_runs = {}, []   # (H/d, dp/d, label, R/d) of the runs that reached their end
    for d in runs:
        info = common.read_run(d)
        H_toe, rmax, t, ru = read_run(d)
        Hn = info["H_over_d"]
        rest = float(np.nanmedian(ru["R_1dp"][t < X_TOE / math.sqrt(G * D)]))   # before the wave arrives
        law = float(synolakis_runup(Hn, COT))
        reached = info["t_end"] >= info.get("t_target", info["t_end"]) - 1e-6
        note = "" if reached else f" (stopped at t = {info['t_end']:.3g} s of {info['t_target']:.3g})"
        if wall_slip(d) == "free_slip":
            note += " (free-slip walls)"
        grow = shoaling(d)
        table.append(f"| {info['label']}{note} | {info['dp_over_d']:g} | {common.viscosity_of(d)} | {info['n_particles']} | "
                     f"{info['t_end']:.3g} | {info['steps']} | {info['wall_s']:.0f} | {info['particle_steps']:.3g} | "
                     f"{info['machine']} | {Hn:g} | {H_toe:.3f} | {grow:.2f} | {rmax['R_1dp']:.3f} | {rmax['R_2dp']:.3f} | "
                     f"{rest:.3f} | {law:.3f} | {100 * (rmax['R_1dp'] - law) / law:+.0f} % |")
        if Hn < hb and reached:
            nonbreaking.append(f"{info['label']}{note} ({common.viscosity_of(d)}): R/d {rmax['R_1dp']:.3f} = "
                               f"{rmax['R_1dp'] / law:.2f} of the law's {law:.3f}, shoaling to 0.3 d {grow:.2f} "
                               f"of Green's {GREEN_SLOPE:.2f}")
        if reached:
            reached_runs.append((Hn, info["dp_over_d"], info["label"] + note, rmax["R_1dp"]))
        key = info["dp_over_d"]
        if key not in markers:
            markers[key] = "os^vD"[len(markers) % 5]
        # the maximum only of the runs that reached their end (a stopped one may not have met the beach)
        free = "free-slip" in note
        lbl = f"gsph dp = d/{1 / key:.0f}" + (" free-slip" if free else "")
        if reached:
            ax.loglog([Hn], [rmax["R_1dp"]], markers[key], color="C2" if free else "C0", mfc="none",
                      label=lbl if lbl not in ax.get_legend_handles_labels()[1] else None)
            ax.loglog([H_toe], [rmax["R_1dp"]], markers[key], color="C3" if free else "C1", ms=4,
                      label=(lbl + ", H at toe") if (lbl + ", H at toe") not in ax.get_legend_handles_labels()[1] else None)
        ax2.plot(t, ru["R_1dp"], label=f"{info['label']}{' free-slip' if free and 'free_slip' not in info['label'] else ''} (1 dp)")
    ax.set_xlabel("H/d")
    ax.set_ylabel("R/d")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=7)
    ax.set_title("maximum run-up (runs that reached their end)")
    ax2.set_xlabel("t (s)")
    ax2.set_ylabel("run-up / d")
    ax2.grid(alpha=0.3)
    ax2.legend(fontsize=7)
    ax2.set_title("run-up against time")
    fig.tight_layout()
    figdir.mkdir(parents=True, exist_ok=True)
    fig.savefig(figdir / "solitary_runup.png", dpi=110)
    plt.close(fig)
    heights = sorted({r[0] for r in reached_runs})
    finest = {Hn: min(r[1] for r in reached_runs if r[0] == Hn) for Hn in heights}   # every run at that dp
    common.verdict("solitary run-up", "R/d against H/d, 0.01-0.3, with the non-breaking law and the breaking regime",
                   "; ".join(f"H/d {Hn:g}: " + ", ".join(f"{lbl} R/d {r:.3f}" for h, dp, lbl, r in reached_runs
                                                          if h == Hn and dp == finest[Hn])
                             + f" (law {float(synolakis_runup(Hn, COT)):.3f})" for Hn in heights), None)
    if nonbreaking:
        table += ["", f"Non-breaking waves (H/d < {hb:.3f}, where the law is the reference): " + "; ".join(nonbreaking)
                  + ". A wave that reaches 0.3 d without growing as Green's law says has lost energy on the slope "
                  "before its run-up; the rest of the deficit is the tongue's last few dp (R/dp = "
                  + ", ".join(sorted({f"{float(synolakis_runup(h, COT)) / dp:.1f}" for h, dp, _, _ in reached_runs
                                      if h < hb})) + " at the law's run-up)."]
    lines += ["![run-up](validation/solitary_runup.png)", "", *table, "",
              "R/d at rest: what the run-up line reads on the still water before the wave arrives (the bias of the "
              "wet-column threshold at this dp). At dp = d/10 the wave loses height on its way (see H/d at the toe) and "
              "the thin run-up tongue is thinner than the threshold, so the coarse CPU run underestimates R. The walls' friction matters as much: at H/d = 0.1 "
              "and d/10 the same run with free-slip walls (`--set physics.wall_slip=\"free_slip\" --tag free_slip`: "
              "no viscous force between the fluid and the beach) runs up to R/d = 0.142 against 0.077 with the "
              "default no-slip walls (1 dp threshold; 0.128 against 0.116 at 2 dp), and at H/d = 0.3 to 0.324 "
              "against 0.234 (2 dp: 0.285 against 0.191). The no-slip beach brakes the thin tongue over its whole "
              "length. With free-slip walls the run-up at H/d = 0.3 grows with resolution, R/d = 0.324, 0.417 and "
              "0.509 at d/10, d/15 and d/25 (CPU, 2026-12-14; the H100 run at d/25 gives 0.493), and at H/d = 0.1 it "
              "settles, 0.142, 0.143 and 0.151. No-slip at d/15 gives 0.094 and 0.274, and at d/25 (GPU runs of "
              "2026-12-13, in the report of commit 10b0041) 0.094 and 0.304 (the latter stopped at t = 14.7 s, after "
              "its maximum): the free-slip run-up is 1.5 times the no-slip one at both heights. The 2 dp threshold "
              "reads much less at d/25 (0.21-0.22 and 0.105): the tongue at the maximum is one or two particles "
              "thick, so R/d at 1 dp is the run-up of that tongue. The viscosity matters more than the walls: "
              "alpha = 0.05 (the case's until 2026-12-21) acts as nu = alpha h c0 / 8, 0.018 m^2/s at d/10 and "
              "7.2e-3 at d/50, whose boundary layer over a 5 s wave, sqrt(nu t) = 0.19-0.3 m, fills the shoaling "
              "column. At H/d = 0.3 and d/10 water's viscosity runs up to R/d = 0.443 and SPS (the case's now) to "
              "0.473, against 0.234 with alpha (CPU, 2026-12-21); at H/d = 0.03 and d/50 (H200) water's viscosity "
              "runs up to 0.060 against 0.007, and the wave grows on the slope to 0.94 of Green's law against "
              "0.78. What remains short of the non-breaking law is resolution: at d/50 the waves of H/d 0.0185-0.03 "
              "are 0.9-1.5 dp high and their run-up 4-8 dp, where the regular waves needed H/dp >= 8 to stop "
              "losing height.", ""]
    return "\n".join(lines)


if __name__ == "__main__":
    sys.exit(main())

"""Time to solution of the reference scene (issue 7): wall seconds for 1 s of GPUSPH's
DamBreak3D, and the surge front against a reference run of the same scene.

    python benchmarks/time_to_solution.py --dp 0.004 --integrator verlet --backend cuda --json out.json
    python benchmarks/time_to_solution.py --dp 0.0125 --integrator predictor_corrector \
        --backend cpu --precision double --json ref.json
    python benchmarks/time_to_solution.py --compare run.json ref.json

Runs from t = 0 to --t-end (compilation included in the wall time, and also reported apart),
sampling the front (largest x of the fluid connected to the column, gaps < 2 dp) every --sample
s; --compare prints the largest front difference (m and in dp) between two runs' series.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from gsph.analysis.waves import front_of  # noqa: E402
from gsph.backend import CPU, select  # noqa: E402
from gsph.bench import PhaseTimer, device_free_bytes, make_case, workspace_bytes  # noqa: E402
from gsph.case_output import ForceOutput  # noqa: E402
from gsph.io.forces import BodyForces  # noqa: E402
from gsph.simulation import Simulation  # noqa: E402


def run(args) -> dict:
    case = make_case("dambreak3d", args.dp, args.precision, args.integrator, [f"time.t_end={args.t_end}", *args.set])
    backend = CPU() if args.backend == "cpu" else select(args.backend)
    free0 = device_free_bytes(backend)
    wall0 = time.perf_counter()
    sim = Simulation(case, backend=backend, write_output=False, log=lambda m: None)
    free1 = device_free_bytes(backend)   # (the kernels load at their first launch, after this)
    mem = {"device_bytes_per_particle": None if free0 is None else (free0 - free1) / sim.ws.n,
           "workspace_bytes_per_particle": workspace_bytes(sim.ws) / sim.ws.n}
    sim.integrator.start(sim)
    times, fronts, walls = [], [], []   # walls: wall seconds since the set-up began, at each sample
    sample_wall = [0.0]

    to_host = backend.to_host
    # the obstacle's force (gsph.io.forces, as forces.nc records it), every --force-sample s
    recorder = BodyForces(case.model_copy(update={"output": case.output.model_copy(
        update={"forces": ForceOutput(dt=args.force_sample, bodies=["obstacle"])})}))
    recorder.build(sim)
    f_times, forces = [], []

    def sample():
        # only what the front needs (posm, kind: 17 of the 53 bytes a particle of the state)
        t0 = time.perf_counter()
        posm, kind = to_host(sim.ws.state.posm), to_host(sim.ws.state.kind)
        times.append(sim.t)
        walls.append(time.perf_counter() - wall0)
        fronts.append(front_of(posm[kind == 0, 0], 2.0 * case.sph.dp))
        sample_wall[0] += time.perf_counter() - t0

    def sample_force():
        t0 = time.perf_counter()
        f_times.append(sim.t)
        forces.append(recorder.totals(sim)[0][0].tolist())
        sample_wall[0] += time.perf_counter() - t0

    sample()
    sample_force()
    next_t, next_f = args.sample, args.force_sample
    first = None
    timer = None
    while sim.t < args.t_end - 1e-12:
        sim.advance()
        if first is None:
            backend.synchronize()
            first = time.perf_counter() - wall0
            if args.phases:
                timer = PhaseTimer(sim)   # CUDA events around every pass of the rest of the run
        if sim.t >= next_t - 1e-12:
            sample()
            next_t += args.sample
        if sim.t >= next_f - 1e-12:
            sample_force()
            next_f += args.force_sample
    backend.synchronize()
    wall = time.perf_counter() - wall0
    n = sim.n_particles
    phases = {}
    if timer is not None:
        # seconds of device time per phase over steps 2..end; 'host' is what the events do not
        # cover: launch overhead and device idle time at the syncs, and the front samples
        steps = sim.step - 1
        phases = {k: v * steps / 1e3 for k, v in timer.ms_per_step(steps).items()}
        timer.remove()
        phases["host_and_idle"] = (wall - first) - sum(phases.values())
    out = {"case": "dambreak3d", "dp": args.dp, "particles": int(n), "integrator": args.integrator,
           "precision": args.precision, "backend": backend.describe(), "t_end": sim.t, "steps": sim.step,
           "wall_s": wall, "setup_and_first_step_s": first, "wall_per_sim_s": wall / sim.t,
           "steps_wall_per_sim_s": (wall - first) / sim.t, "dt_mean": sim.t / sim.step,
           "ms_per_step": 1e3 * (wall - first) / max(sim.step - 1, 1),
           "particle_steps_per_s": n * (sim.step - 1) / max(wall - first, 1e-12),
           "sorts": sim.stats.sorts, "dt_limits": dict(sim.stats.limits), "sample_wall_s": sample_wall[0],
           "phase_s": phases, "cfl": case.time.cfl, **mem,
           "euler_every": getattr(sim.integrator, "config", {}).get("euler_every"),
           "time": times, "front": fronts, "wall_at": walls, "force_time": f_times, "obstacle_force": forces}
    print(f"dambreak3d dp={args.dp} ({n} particles) {args.integrator} {args.precision} on {backend.describe()}: "
          f"t = {sim.t:.4f} s in {sim.step} steps, wall {wall:.1f} s ({first:.1f} s set-up and first step): "
          f"{out['wall_per_sim_s']:.1f} s per simulated s ({out['steps_wall_per_sim_s']:.1f} without set-up), "
          f"{out['ms_per_step']:.3f} ms/step, front at t_end {fronts[-1]:.4f} m; {sim.stats.sorts} sorts, "
          f"dt limits {out['dt_limits']}, front samples {sample_wall[0]:.1f} s; memory "
          f"{mem['device_bytes_per_particle'] or 0:.1f} B/particle on the device, "
          f"{mem['workspace_bytes_per_particle']:.1f} in the workspace arrays")
    if phases:
        print("    seconds by phase: " + ", ".join(f"{k} {v:.2f}" for k, v in phases.items()))
    return out


def compare(a_path, b_path):
    a, b = (json.loads(Path(p).read_text()) for p in (a_path, b_path))
    tb = np.asarray(b["time"])
    fb = np.asarray(b["front"])
    ta = np.asarray(a["time"])
    fa = np.interp(tb, ta, np.asarray(a["front"]))
    ok = tb <= min(ta[-1], tb[-1])
    d = np.abs(fa[ok] - fb[ok])
    dp = max(a["dp"], b["dp"])
    k = int(np.argmax(d))
    print(f"front of {a_path} ({a['integrator']}, {a['precision']}, dp {a['dp']}) against {b_path} "
          f"({b['integrator']}, {b['precision']}, dp {b['dp']}): max |dx| = {d[k]:.4f} m = {d[k] / dp:.2f} dp "
          f"at t = {tb[ok][k]:.3f} s, mean {d.mean():.4f} m over {ok.sum()} samples")
    if "obstacle_force" in a and "obstacle_force" in b:
        # the obstacle's force along x, both smoothed over 0.02 s (the impact's acoustic spikes are
        # not what a plot compares), against the reference's peak
        def smooth(t, f):
            t, f = np.asarray(t), np.asarray(f)[:, 0]
            w = max(1, int(round(0.02 / np.median(np.diff(t)))))
            return t, np.convolve(f, np.ones(w) / w, mode="same")

        tb, fb = smooth(b["force_time"], b["obstacle_force"])
        ta, fa = smooth(a["force_time"], a["obstacle_force"])
        fa = np.interp(tb, ta, fa)
        ok = tb <= min(ta[-1], tb[-1])
        peak = np.abs(fb[ok]).max()
        df = np.abs(fa[ok] - fb[ok])
        print(f"obstacle force F_x (0.02 s mean): reference peak {peak:.3f} N, max |dF| = {df.max():.3f} N "
              f"({100 * df.max() / peak:.1f} % of the peak) at t = {tb[ok][int(np.argmax(df))]:.3f} s, "
              f"RMS {np.sqrt(np.mean(df ** 2)):.3f} N ({100 * np.sqrt(np.mean(df ** 2)) / peak:.1f} %)")
    return float(d[k])


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--dp", type=float, default=0.004)
    ap.add_argument("--integrator", default="verlet")
    ap.add_argument("--precision", default="single")
    ap.add_argument("--backend", default="cuda")
    ap.add_argument("--t-end", type=float, default=1.0)
    ap.add_argument("--sample", type=float, default=0.02)
    ap.add_argument("--force-sample", type=float, default=0.002, help="interval of the obstacle force samples, s")
    ap.add_argument("--set", action="append", default=[], help="extra case overrides key=value")
    ap.add_argument("--phases", action="store_true", help="time every pass with CUDA events (steps 2..end)")
    ap.add_argument("--json")
    ap.add_argument("--compare", nargs=2, metavar=("RUN", "REFERENCE"))
    args = ap.parse_args(argv)
    if args.compare:
        compare(*args.compare)
        return 0
    out = run(args)
    if args.json:
        Path(args.json).write_text(json.dumps(out, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())

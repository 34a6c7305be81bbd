"""Throughput of a full step on dambreak3d, and a correctness check against the CPU in double.

    python benchmarks/bench_dambreak3d.py --dp 0.005 0.004 --steps 1000
    python benchmarks/bench_dambreak3d.py --compare-dp 0.0125 --compare-steps 100
    python benchmarks/bench_dambreak3d.py --dp 0.004 --steps 1000 --integrator verlet --phases

Prints particle-steps/s (walls counted, as GPUSPH's MIPPS) for each resolution and integrator,
and the difference of positions after N steps between the GPU and the CPU backend (double), in
units of dp. A JSON file with every number is written with --json. No timing is asserted.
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

from gsph.backend import CPU, select  # noqa: E402
from gsph import bench  # noqa: E402  (the scenes and the phase timer live in gsph.bench)
from gsph.bench import PhaseTimer  # noqa: E402
from gsph.simulation import Simulation  # noqa: E402


def make_case(dp, precision, integrator, extra=()):
    return bench.make_case("dambreak3d", dp, precision, integrator, extra)


def throughput(backend, dp, steps, precision, integrator, warmup=10, phases=False):
    case = make_case(dp, precision, integrator)
    t0 = time.perf_counter()
    sim = Simulation(case, backend=backend, write_output=False, log=lambda m: None)
    sim.integrator.start(sim)
    for _ in range(warmup):
        sim.advance()
    backend.synchronize()
    setup = time.perf_counter() - t0
    t1 = time.perf_counter()
    for _ in range(steps):
        sim.advance()
    backend.synchronize()
    wall = time.perf_counter() - t1
    n = sim.ws.n
    phase_ms = {}
    if phases:
        # a second, instrumented pass: events cost a little, so the totals above stay clean
        timer = PhaseTimer(sim)
        for _ in range(min(steps, 200)):
            sim.advance()
        phase_ms = timer.ms_per_step(min(steps, 200))
    return dict(dp=dp, particles=n, fluid=sim.scene.n_fluid, precision=precision, integrator=integrator,
                steps=steps, wall_s=wall, ms_per_step=1e3 * wall / steps,
                particle_steps_per_s=n * steps / wall, dt_mean=sim.stats.dt_sum / sim.stats.steps,
                sim_time=sim.t, setup_and_compile_s=setup, phase_ms=phase_ms,
                euler_every=getattr(sim.integrator, "config", {}).get("euler_every"),
                force_passes=sim.integrator.force_passes,
                wall_per_sim_second=wall / max(sim.t - sim.stats.dt_sum * warmup / sim.stats.steps, 1e-30))


def compare(backend, dp, steps, precision, integrator="predictor_corrector"):
    """Positions after `steps` steps: backend (precision) against the CPU in double."""
    out = {}
    for name, be, prec in (("ref", CPU(), "double"), ("test", backend, precision)):
        case = make_case(dp, prec, integrator, [f"time.max_steps={steps}"])
        sim = Simulation(case, backend=be, write_output=False, log=lambda m: None)
        t0 = time.perf_counter()
        sim.run(progress=False)
        out[name] = (sim.host_state().sorted_by_id(), sim.t, time.perf_counter() - t0)
    a, b = out["ref"][0], out["test"][0]
    fluid = a.kind == 0
    dpos = np.linalg.norm(a.posm[:, :3].astype(float) - b.posm[:, :3].astype(float), axis=1)
    dvel = np.linalg.norm(a.velr[:, :3].astype(float) - b.velr[:, :3].astype(float), axis=1)
    vmax = np.linalg.norm(a.velr[fluid, :3].astype(float), axis=1).max()
    return dict(dp=dp, steps=steps, precision=precision, integrator=integrator, particles=int(a.posm.shape[0]),
                t_ref=out["ref"][1], t_test=out["test"][1], cpu_wall_s=out["ref"][2], test_wall_s=out["test"][2],
                max_dpos_over_dp=float(dpos.max() / dp), max_dvel_over_vmax=float(dvel.max() / vmax),
                rel_drho=float(np.abs(a.velr[:, 3].astype(float) - b.velr[:, 3]).max() / 1000.0))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--backend", default="auto")
    ap.add_argument("--dp", type=float, nargs="*", default=[0.005])
    ap.add_argument("--steps", type=int, default=1000)
    ap.add_argument("--precision", nargs="*", default=["single"])
    ap.add_argument("--integrator", nargs="*", default=["predictor_corrector", "symplectic"])
    ap.add_argument("--compare-dp", type=float, nargs="*", default=[])
    ap.add_argument("--compare-steps", type=int, default=100)
    ap.add_argument("--compare-integrator", default="predictor_corrector")
    ap.add_argument("--json", default=None)
    ap.add_argument("--phases", action="store_true", help="also time each phase (CUDA events)")
    args = ap.parse_args()
    backend = select(args.backend)
    print(f"backend: {backend.describe()}", flush=True)
    rows, checks = [], []
    for dp in args.dp:
        for prec in args.precision:
            for integ in args.integrator:
                r = throughput(backend, dp, args.steps, prec, integ, phases=args.phases)
                rows.append(r)
                euler = f" (Euler every {r['euler_every']})" if r["euler_every"] else ""
                print(f"dp={dp:g} N={r['particles']:,} ({r['fluid']:,} fluid) {prec} {integ}{euler}: "
                      f"{r['ms_per_step']:.3f} ms/step, {r['particle_steps_per_s']:.3e} particle-steps/s, "
                      f"dt {r['dt_mean']:.2e} s, {r['wall_per_sim_second']:.1f} s wall per simulated s "
                      f"(setup+compile {r['setup_and_compile_s']:.1f} s)", flush=True)
                if r["phase_ms"]:
                    print("    ms/step by phase: " + ", ".join(f"{k} {v:.3f}" for k, v in r["phase_ms"].items()), flush=True)
    for dp in args.compare_dp:
        for prec in ("double", "single"):
            c = compare(backend, dp, args.compare_steps, prec, args.compare_integrator)
            checks.append(c)
            print(f"check dp={dp:g} N={c['particles']:,} {args.compare_steps} {c['integrator']} steps, {backend.name} {prec} vs cpu double: "
                  f"max |dx|/dp = {c['max_dpos_over_dp']:.2e}, max |dv|/|v|max = {c['max_dvel_over_vmax']:.2e}, "
                  f"max |drho|/rho0 = {c['rel_drho']:.2e} (cpu {c['cpu_wall_s']:.1f} s, {backend.name} {c['test_wall_s']:.1f} s)",
                  flush=True)
    if args.json:
        Path(args.json).write_text(json.dumps(dict(backend=backend.describe(), throughput=rows, checks=checks), indent=2))


if __name__ == "__main__":
    main()

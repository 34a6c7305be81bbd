"""Cost per step of each model choice, relative to the plain Wendland C2 + artificial viscosity
+ dynamic boundaries step, on dambreak3d (cases/dambreak3d.toml).

    python benchmarks/bench_models.py --dp 0.005 --steps 300          # GPU, >= 1M particles
    python benchmarks/bench_models.py --backend cpu --dp 0.05 --steps 5 # any machine, tiny

Each variant changes one choice of the baseline (plus what the choice needs: nu for the
laminar models); the baseline is re-run between variants, and each variant's ratio is taken
against the mean of the baseline runs on either side of it. Prints one table and writes every
number with --json (the rows for benchmarks/RESULTS.md: card, N, neighbours, ms per step).
No timing is asserted.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from gsph.backend import select  # noqa: E402
from gsph.case import load_case  # noqa: E402
from gsph.simulation import Simulation  # noqa: E402

BASELINE = ['sph.kernel="wendland_c2"', 'physics.viscosity="artificial"', 'physics.diffusion="none"',
            'physics.boundary="dynamic"', "physics.shepard=false"]

VARIANTS = {
    "kernel cubic_spline": ['sph.kernel="cubic_spline"'],
    "kernel quadratic": ['sph.kernel="quadratic"'],
    "kernel gaussian": ['sph.kernel="gaussian"'],
    "viscosity none": ['physics.viscosity="none"'],
    "viscosity laminar": ['physics.viscosity="laminar"', "physics.nu=1e-6"],
    "viscosity sps": ['physics.viscosity="sps"', "physics.nu=1e-6"],
    "diffusion molteni": ['physics.diffusion="molteni"'],
    "diffusion ferrari": ['physics.diffusion="ferrari"'],
    "diffusion fourtakas": ['physics.diffusion="fourtakas"'],
    "diffusion antuono": ['physics.diffusion="antuono"'],
    "shepard factor": ["physics.shepard=true"],
    "density re-init shepard /30": ['physics.density_reinit="shepard"', "physics.reinit_every=30"],
    "density re-init mls /30": ['physics.density_reinit="mls"', "physics.reinit_every=30"],
    "xsph 0.5": ["physics.xsph=0.5"],
    "boundary lennard_jones": ['physics.boundary="lennard_jones"'],
    "boundary monaghan_kajtar": ['physics.boundary="monaghan_kajtar"'],
    "boundary mdbc": ['physics.boundary="mdbc"'],
    "boundary mdbc free slip": ['physics.boundary="mdbc"', 'physics.wall_slip="free_slip"'],
    "free slip": ['physics.wall_slip="free_slip"'],
}


def make_case(dp, precision, extra):
    return load_case(ROOT / "cases" / "dambreak3d.toml",
                     [f"sph.dp={dp}", f'physics.precision="{precision}"', "time.t_end=100.0",
                      *BASELINE, *extra])


def time_steps(backend, dp, precision, extra, steps, warmup):
    """ms per step after `warmup` steps (the first carries the compilation)."""
    case = make_case(dp, precision, extra)
    sim = Simulation(case, backend=backend, write_output=False, log=lambda m: None)
    sim.integrator.start(sim)
    for _ in range(warmup):
        sim.advance()
    backend.synchronize()
    t0 = time.perf_counter()
    for _ in range(steps):
        sim.advance()
    backend.synchronize()
    wall = time.perf_counter() - t0
    return dict(particles=sim.ws.n, fluid=sim.scene.n_fluid, ms_per_step=1e3 * wall / steps,
                particle_steps_per_s=sim.ws.n * steps / wall, physics=sim.phys.describe(),
                dt_mean=sim.stats.dt_sum / sim.stats.steps)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--backend", default="auto")
    ap.add_argument("--dp", type=float, default=0.005, help="0.005 gives ~1.5M particles")
    ap.add_argument("--steps", type=int, default=300)
    ap.add_argument("--warmup", type=int, default=10)
    ap.add_argument("--precision", default="single")
    ap.add_argument("--only", nargs="*", help="variant names to run (default: all)")
    ap.add_argument("--json", type=Path)
    args = ap.parse_args()
    backend = select(args.backend)
    names = args.only or list(VARIANTS)
    run = lambda extra: time_steps(backend, args.dp, args.precision, extra, args.steps, args.warmup)  # noqa: E731
    base = [run([])]
    rows = []
    for name in names:
        v = run(VARIANTS[name])
        base.append(run([]))
        ref = 0.5 * (base[-2]["ms_per_step"] + base[-1]["ms_per_step"])
        rows.append(dict(variant=name, **v, baseline_ms=ref, ratio=v["ms_per_step"] / ref))
    out = dict(backend=backend.describe(), dp=args.dp, precision=args.precision, steps=args.steps,
               particles=base[0]["particles"], baseline=base, variants=rows)
    print(f"# {out['backend']}, dambreak3d dp = {args.dp} ({out['particles']} particles), {args.precision}, "
          f"{args.steps} steps; baseline: wendland_c2 + artificial + dynamic")
    print(f"{'variant':32s} {'ms/step':>10s} {'baseline':>10s} {'ratio':>7s}")
    for r in rows:
        print(f"{r['variant']:32s} {r['ms_per_step']:10.3f} {r['baseline_ms']:10.3f} {r['ratio']:7.3f}")
    if args.json:
        args.json.write_text(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()

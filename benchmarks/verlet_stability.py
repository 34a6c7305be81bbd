"""The 2D tank at rest of benchmarks/RESULTS.md ("The one-force-pass Verlet scheme"): max |v| of
the fluid every `--every` steps, for one integrator and Euler interval (CPU, double).

    python benchmarks/verlet_stability.py --integrator verlet --steps 2000
    python benchmarks/verlet_stability.py --integrator verlet --euler-every 40 --unchecked
    python benchmarks/verlet_stability.py --integrator predictor_corrector --steps 20000

--unchecked switches the stability bound of gsph/verlet_limit.py off, to see what an Euler
interval beyond it does."""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests"))

from gsph import verlet_limit  # noqa: E402
from gsph.backend import CPU  # noqa: E402
from gsph.simulation import Simulation, SimulationError  # noqa: E402
from helpers import tank_case  # noqa: E402


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--integrator", default="verlet")
    ap.add_argument("--steps", type=int, default=2000)
    ap.add_argument("--every", type=int, default=100)
    ap.add_argument("--euler-every", default="auto")
    ap.add_argument("--unchecked", action="store_true")
    ap.add_argument("--diffusion", default="molteni")
    ap.add_argument("--delta", type=float, default=0.1)
    ap.add_argument("--alpha", type=float, default=0.05)
    ap.add_argument("--cfl", type=float, default=0.25)
    ap.add_argument("--precision", default="double")
    args = ap.parse_args()
    if args.unchecked:
        verlet_limit.euler_limit = lambda mu, n_max=1000: n_max
    H, g = 0.4, 9.81
    every = args.euler_every if args.euler_every == "auto" else int(args.euler_every)
    case = tank_case(dim=2, dp=0.02, width=0.4, depth=H, height=0.5, t_end=100.0, precision=args.precision,
                     physics={"precision": args.precision, "diffusion": args.diffusion, "delta": args.delta,
                              "alpha": args.alpha},
                     time={"integrator": args.integrator, "cfl": args.cfl, "verlet_euler_every": every})
    mu, which = verlet_limit.max_decay(case)
    sim = Simulation(case, backend=CPU(), write_output=False, log=lambda m: None)
    euler = getattr(sim.integrator, "config", {}).get("euler_every")
    print(f"{args.integrator}, Euler every {euler}; largest decay per step mu = {mu:.3f} ({which}), "
          f"stable Euler interval <= {verlet_limit.euler_limit(mu)}", flush=True)
    sim.integrator.start(sim)
    t0 = time.perf_counter()
    for _ in range(args.steps // args.every):
        try:
            for _ in range(args.every):
                sim.advance()
        except SimulationError as e:
            print(f"failed: {str(e)[:160]}")
            return 1
        s = sim.ws.state
        f = s.kind == 0
        v = float(np.sqrt((s.velr[f, :2].astype(float) ** 2).sum(1)).max())
        print(f"step {sim.step} t = {sim.t:.4f} s  max |v| = {v:.3e} m/s ({v / math.sqrt(g * H):.2e} sqrt(gH))  "
              f"wall {time.perf_counter() - t0:.1f} s", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())

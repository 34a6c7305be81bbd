"""Run a case for the MPI tests, under mpirun or alone (the same script, the same steps).

    python tests/mpi/driver.py CASE.toml OUT.npz --steps N [--set key=value ...]
        runs N steps on the CPU backend and writes, on rank 0, the final particles of all ranks
        (sorted by global id, float64) and per step: global particle count, total mass, the
        particles per rank and the migrations so far.
    python tests/mpi/driver.py --cli-fault {raise,nan} --fault-rank R --fault-step S CASE.toml ...
        `gsph` itself (gsph.cli.main) with a deliberate fault on one rank: an exception, or a
        NaN velocity in one of its particles.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))


def run_steps(args):
    from gsph.backend import CPU, CUDA
    from gsph.case import load_case
    from gsph.decomp import world
    from gsph.simulation import Simulation

    comm = world()
    case = load_case(args.case, args.overrides)
    backend = CUDA(0) if args.backend == "cuda" else CPU()
    sim = Simulation(case, backend=backend, write_output=False, log=lambda m: None, comm=comm)
    rows = []

    def record():
        if sim.decomp is not None:
            d = sim.decomp
            owned = d.owned_host(["posm"])["posm"]
            counts = np.array(comm.allgather(len(owned)))
            mass = sim.allreduce(float(owned[:, 3].astype(np.float64).sum()), "sum")
            rows.append([sim.step, counts.sum(), mass, counts.max() / counts.mean(), sim.allreduce(d.migrated, "sum"), d.rebalances,
                         getattr(d, "resizes", 0)])
        else:
            s = sim.host_state()
            rows.append([sim.step, s.n, float(s.posm[:, 3].astype(np.float64).sum()), 1.0, 0, 0, 0])

    def save(path):
        s = sim.host_state()
        if s is None:
            return
        s = s.sorted_by_id()
        d = sim.decomp
        np.savez(path, posm=s.posm.astype(np.float64), velr=s.velr.astype(np.float64), pid=s.pid,
                 kind=s.kind, t=sim.t, steps=np.array(rows), bounds=(d.bounds if d else [0]),
                 # rank 0's halo refreshes: sent whole, skipped (right after a sort), split
                 # around the force pass (decomp.overlap), and its last split (interior, rest)
                 refreshes=[d.refreshes[k] for k in ("sent", "skipped", "overlapped", "device")] if d else [0, 0, 0, 0],
                 split=[d.rows[1], d.rows[3]] if d and d.rows else [0, 0], sorts=sim.stats.sorts)

    sim.integrator.start(sim)
    # the scene's callbacks (moving and floating bodies, sponges) as Simulation.run calls them
    for cb in sim.callbacks:
        cb.start(sim)
    record()
    for _ in range(args.steps):
        sim.step_with_callbacks()
        record()
        if sim.step in args.save_at:
            save(str(args.out).replace(".npz", f"_{sim.step}.npz"))
    save(args.out)
    return 0


def cli_fault(args):
    from gsph import cli
    from gsph.decomp import world
    from gsph.simulation import Simulation

    comm = world()
    rank = comm.Get_rank() if comm is not None else 0
    advance = Simulation.advance

    def faulty(self):
        if rank == args.fault_rank and self.step == args.fault_step:
            if args.cli_fault == "raise":
                raise RuntimeError(f"deliberate fault on rank {rank} at step {self.step}")
            # a NaN velocity in the first owned fluid particle of this rank
            d = self.decomp
            host = d.owned_host(["pid", "kind"])
            pid = int(host["pid"][host["kind"] == 0][0])
            pids = self.backend.to_host(self.ws.state.pid)
            row = int(np.flatnonzero(pids == pid)[0])
            self.ws.state.velr[row, 0] = np.nan
            print(f"driver: poisoned particle {pid} on rank {rank}", file=sys.stderr, flush=True)
        return advance(self)

    Simulation.advance = faulty
    return cli.main([args.case, "--backend", "cpu", "--quiet", *sum((["--set", o] for o in args.overrides), [])])


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("case")
    ap.add_argument("out", nargs="?")
    ap.add_argument("--steps", type=int, default=10)
    ap.add_argument("--save-at", type=int, action="append", default=[])
    ap.add_argument("--backend", choices=("cpu", "cuda"), default="cpu")
    ap.add_argument("--set", dest="overrides", action="append", default=[])
    ap.add_argument("--cli-fault", choices=("raise", "nan"))
    ap.add_argument("--fault-rank", type=int, default=1)
    ap.add_argument("--fault-step", type=int, default=5)
    args = ap.parse_args()
    return cli_fault(args) if args.cli_fault else run_steps(args)


if __name__ == "__main__":
    sys.exit(main())

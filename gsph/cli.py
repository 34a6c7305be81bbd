"""`gsph CASE.toml` (= `gsph run CASE.toml`), `gsph validate`, `gsph schema`, `gsph info`, `gsph plot`,
`gsph bench` (gsph.bench), `gsph sweep` (gsph.sweep).

Exit codes: 0 done, 2 bad input (nothing compiled or written), 3 the run became unstable (the
last good state was saved), 85 checkpointed but not finished (SIGTERM, SIGUSR1 or the wall-time
limit: requeue and run again with --restart auto), 130 interrupted (SIGINT; checkpointed).
"""

from __future__ import annotations

import argparse
import json
import sys

from .case import CaseError, json_schema, load_case, reference_markdown, resolved_toml

COMMANDS = ("run", "validate", "schema", "info", "plot", "bench", "sweep")


def _case_args(p):
    p.add_argument("case", help="case file (TOML)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override a case key, e.g. --set sph.dp=0.01 (repeatable)")


def parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="gsph", description="GPU weakly-compressible SPH for coastal engineering")
    sub = ap.add_subparsers(dest="command")
    run = sub.add_parser("run", help="run a case (the default command)")
    _case_args(run)
    run.add_argument("--backend", choices=("auto", "cpu", "cuda"), default=None,
                     help="override run.backend (auto: CUDA when a GPU is present)")
    run.add_argument("--device", type=int, default=0, help="GPU index for the cuda backend")
    run.add_argument("--out", default=None, help="output directory (overrides output.dir)")
    run.add_argument("--quiet", action="store_true", help="no progress lines")
    run.add_argument("--restart", default=None, metavar="auto|PATH",
                     help="continue from a checkpoint: 'auto' (the newest in the output directory, if any) or a path")
    run.add_argument("--wall-time-limit", type=float, default=None, metavar="SECONDS",
                     help="override run.wall_time_limit: checkpoint and exit 85 past this wall time")
    val = sub.add_parser("validate", help="check a case file and print it with every default filled in")
    _case_args(val)
    sch = sub.add_parser("schema", help="print the case JSON Schema (or the Markdown reference)")
    sch.add_argument("--markdown", action="store_true", help="the key reference as Markdown")
    sub.add_parser("info", help="versions and the backends this machine offers")
    b = sub.add_parser("bench", help="particle-steps/s, phases, memory and neighbours per particle, force-kernel "
                                     "bandwidth and FLOP rate at a list of particle counts (gsph.bench)")
    b.add_argument("--backend", choices=("auto", "cpu", "cuda"), default="auto")
    b.add_argument("--device", type=int, default=0)
    b.add_argument("--scenes", nargs="+", default=["dambreak3d", "stillwater3d"], metavar="SCENE",
                   help="dambreak3d and/or stillwater3d")
    b.add_argument("--n", nargs="+", default=["1M", "4M", "16M", "64M"], metavar="COUNT",
                   help="target particle counts (dp is chosen from each; sizes that cannot fit are skipped)")
    b.add_argument("--dp", type=float, nargs="+", default=None, help="particle spacings instead of --n")
    b.add_argument("--steps", type=int, default=50, help="timed steps per row (after the warm-up)")
    b.add_argument("--warmup", type=int, default=10, help="steps before timing (compilation, first sort)")
    b.add_argument("--integrator", choices=("predictor_corrector", "symplectic", "verlet"),
                   default="predictor_corrector", help="time integrator of the timed steps")
    b.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="a case override for every scene, e.g. --set sph.cell_size='\"h\"'")
    b.add_argument("--no-phases", action="store_true", help="skip the instrumented run of the per-phase times")
    b.add_argument("--no-cpu", action="store_true", help="skip the CPU row (njit, 2D dam break)")
    b.add_argument("--cpu-dp", type=float, default=40.0, metavar="A_OVER_DP",
                   help="CPU row resolution: dp = a / A_OVER_DP of the 2D dam break")
    b.add_argument("--cpu-steps", type=int, default=200)
    b.add_argument("--json", default=None, help="write every number to this JSON file")
    from .analysis.plot import add_parser as _plot_parser

    _plot_parser(sub)
    from .sweep.cli import add_parser as _sweep_parser

    _sweep_parser(sub)
    return ap


def main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv and argv[0] not in COMMANDS and not argv[0].startswith("-"):
        argv.insert(0, "run")
    args = parser().parse_args(argv)
    if args.command is None:
        parser().print_help()
        return 2
    if args.command == "schema":
        print(reference_markdown() if args.markdown else json.dumps(json_schema(), indent=2) + "\n", end="")
        return 0
    if args.command == "info":
        return _info()
    if args.command == "bench":
        return _bench(args)
    if args.command == "plot":
        from .analysis.plot import main as plot_main

        return plot_main(args)
    if args.command == "sweep":
        from .sweep.cli import main as sweep_main

        return sweep_main(args)
    # Under mpirun/srun (several ranks), rank 0 reads and validates the case and broadcasts it:
    # a bad case gives its messages once, before any GPU or decomposition work.
    comm = None
    if args.command == "run":
        from .decomp.comm import MPILaunchError, world

        try:
            comm = world()
        except MPILaunchError as err:
            print(f"gsph: error: {err}", file=sys.stderr)
            return 2
    case = errors = None
    if comm is None or comm.Get_rank() == 0:
        try:
            overrides = list(args.overrides)
            if args.command == "run" and args.backend is not None:
                overrides.append(f"run.backend={args.backend}")
            if args.command == "run" and args.out is not None:
                overrides.append(f"output.dir={json.dumps(args.out)}")
            if args.command == "run" and args.wall_time_limit is not None:
                overrides.append(f"run.wall_time_limit={float(args.wall_time_limit)!r}")
            case = load_case(args.case, overrides)
        except CaseError as err:
            errors = [f"gsph: error: {err.source}: {m}" for m in err.messages]
    if comm is not None:
        case, errors = comm.bcast((case, errors), root=0)
    if errors:
        if comm is None or comm.Get_rank() == 0:
            for line in errors:
                print(line, file=sys.stderr)
        return 2
    if args.command == "validate":
        print(resolved_toml(case), end="")
        print(f"gsph: {args.case}: valid", file=sys.stderr)
        return 0
    return _run(case, args, comm)


def _run(case, args, comm=None) -> int:
    from . import backend as backends
    from .decomp import DecompositionError
    from .simulation import SimulationError, Simulation

    root = comm is None or comm.Get_rank() == 0
    device = args.device
    if comm is not None:
        from .decomp.comm import device_for_rank

        device = device_for_rank(comm)     # node-local rank % GPUs (shared/design/OUTPUT.md 5.1)
    problem = None
    try:
        be = backends.select(case.run.backend, device)
    except Exception as exc:  # no GPU, no driver: say so before anything is written
        problem = f"gsph: error: run.backend = {case.run.backend!r}: {exc}"
    if comm is not None:  # every rank stops if one has no backend
        problems = comm.allgather(problem)
        problem = next((f"{p} (rank {r})" for r, p in enumerate(problems) if p), None)
    if problem:
        if root:
            print(problem, file=sys.stderr)
        return 2
    from .io.checkpoint import resolve_restart
    from .io.control import exit_code

    try:
        sim = Simulation(case, backend=be, comm=comm)
        if args.restart is not None:
            try:
                found = resolve_restart(args.restart, sim.out_dir, 0 if sim.comm is None else sim.comm.Get_rank())
            except (OSError, ValueError) as exc:
                if root:
                    print(f"gsph: error: {exc}", file=sys.stderr)
                return 2
            if found is not None:
                sim.restore(found[0])
        sim.run(progress=not args.quiet, signals=True)
    except (SimulationError, DecompositionError) as err:
        # raised on every rank at the same step with the same message
        if root:
            print(f"gsph: error: {err}", file=sys.stderr)
        return 3
    except KeyboardInterrupt:
        print("gsph: interrupted", file=sys.stderr)
        if comm is not None:
            comm.Abort(130)
        return 130
    except Exception as exc:
        if comm is None:
            raise
        from .decomp.comm import abort

        abort(comm, exc)  # one rank's error stops every rank (no rank left waiting)
    if root:
        print(f"gsph: output in {sim.out_dir}")
    return exit_code(sim.stop_reason)


def _bench(args) -> int:
    from . import backend as backends
    from .bench import SCENES, parse_count, run_bench

    try:
        for s in args.scenes:
            if s not in SCENES:
                raise ValueError(f"bench --scenes {s!r}: allowed {', '.join(SCENES)}")
        counts = [parse_count(x) for x in args.n]
        for name, v in (("--steps", args.steps), ("--cpu-steps", args.cpu_steps)):
            if v < 1:
                raise ValueError(f"bench {name} {v}: must be at least 1")
        if args.warmup < 0:
            raise ValueError(f"bench --warmup {args.warmup}: must be >= 0")
        if args.dp is not None and any(not d > 0 for d in args.dp):
            raise ValueError(f"bench --dp {args.dp}: every spacing must be > 0")
        from .bench import make_case

        for s in args.scenes:   # the --set overrides checked before anything compiles
            make_case(s, 0.02, integrator=args.integrator, overrides=args.set)
        be = backends.select(args.backend, args.device)
    except Exception as exc:
        print(f"gsph: error: {exc}", file=sys.stderr)
        return 2
    run_bench(be, scenes=args.scenes, counts=counts, dps=args.dp, steps=args.steps, warmup=args.warmup,
              phases=not args.no_phases, cpu=not args.no_cpu, cpu_dp_over_a=args.cpu_dp, cpu_steps=args.cpu_steps,
              json_path=args.json, integrator=args.integrator, overrides=args.set)
    return 0


def _info() -> int:
    from . import __version__
    from . import backend as backends

    import numba
    import numpy

    print(f"gsph {__version__}; numba {numba.__version__}; numpy {numpy.__version__}")
    print(f"cuda GPU available: {backends.gpu_available()}")
    try:
        from mpi4py import MPI

        print("MPI:", MPI.Get_library_version().splitlines()[0])
    except Exception as exc:
        print(f"MPI: not available ({exc})")
    return 0

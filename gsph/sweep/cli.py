"""`gsph sweep CASE.toml --vary KEY=V1,V2 ... [--reference NAME] [--out DIR] [--array-index I]`.

Exit codes: 0 the table is written (runs that went unstable are rows of it, status 'unstable'),
2 bad input (nothing run), and for one array task its run's code (0, 3 unstable, 85 stopped).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path


def add_parser(sub):
    p = sub.add_parser("sweep", help="run combinations of case settings; table of cost and error",
                       description="Run every combination of the --vary values (serially, or one per SLURM array "
                                   "task with --array-index), then write DIR/sweep.nc, DIR/sweep.csv and "
                                   "DIR/sweep_error_cost.png: each run's settings, cost and error against a reference.")
    p.add_argument("case", help="case file (TOML)")
    p.add_argument("--vary", action="append", default=[], metavar="KEY=V1,V2,...",
                   help="a case key and its values (TOML, comma-separated), e.g. sph.dp=0.02,0.01 (repeatable: all combinations)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override a case key in every run (as for gsph run)")
    p.add_argument("--reference", default="auto",
                   help="built-in reference for the error column; 'auto': the one made for the case (by case name), "
                        "'none': no error column. Names: see --list-references")
    p.add_argument("--out", default=None, help="sweep directory (default out/sweep_<case name>)")
    p.add_argument("--backend", choices=("auto", "cpu", "cuda"), default=None, help="override run.backend")
    p.add_argument("--array-index", type=int, default=None, metavar="I",
                   help="run only combination I (a SLURM array task; default $SLURM_ARRAY_TASK_ID with --array); "
                        "the table is written once every combination has its record")
    p.add_argument("--array", action="store_true", help="take the combination from $SLURM_ARRAY_TASK_ID")
    p.add_argument("--collect", action="store_true", help="run nothing: write the table and plots from the records under --out")
    p.add_argument("--reevaluate", action="store_true", help="with --collect: compute the reference's errors again from the runs' output")
    p.add_argument("--count", action="store_true", help="print the number of combinations and exit (for sbatch --array=0-(N-1))")
    p.add_argument("--list", action="store_true", help="print the combinations (index and overrides) and exit")
    p.add_argument("--in-process", action="store_true",
                   help="run the combinations in this process (kernels compiled once per physics; host memory is the "
                        "process's peak) instead of one subprocess each")
    p.add_argument("--progress", action="store_true", help="show each run's progress lines")
    p.add_argument("--keep-done", action="store_true",
                   help="keep the combinations already recorded under --out as finished with the same settings "
                        "(ok or unstable) instead of running them again: extend a sweep by more values")
    p.add_argument("--list-references", action="store_true", help="print the built-in references and exit")


def main(args) -> int:
    import os

    from ..case import CaseError
    from .references import REFERENCES, auto_reference
    from .spec import plan as make_plan

    if args.list_references:
        for r in REFERENCES.values():
            print(f"{r.name} (case {r.case}): {r.description}")
        return 0
    try:
        if not args.vary:
            raise CaseError(["--vary: give at least one KEY=V1,V2,... (e.g. --vary sph.dp=0.02,0.01)"], "command line")
        base = list(args.overrides)
        if args.backend is not None:
            base.append(f"run.backend={args.backend}")
        plan = make_plan(args.case, args.vary, base)
        ref = args.reference
        if ref == "auto":
            ref = auto_reference(plan.cases[0])
        elif ref == "none":
            ref = None
        elif ref not in REFERENCES:
            raise CaseError([f"--reference {ref!r}: unknown; allowed: auto, none, {', '.join(sorted(REFERENCES))}"],
                            "command line")
        index = args.array_index
        if args.array and index is None:
            task = os.environ.get("SLURM_ARRAY_TASK_ID")
            if task is None or not task.isdigit():
                raise CaseError([f"--array: SLURM_ARRAY_TASK_ID is {task!r}, expected a task number"], "command line")
            index = int(task)
        if index is not None and not 0 <= index < len(plan):
            raise CaseError([f"--array-index {index}: the sweep has {len(plan)} combinations (0..{len(plan) - 1})"],
                            "command line")
    except CaseError as err:
        for m in err.messages:
            print(f"gsph: error: {err.source}: {m}", file=sys.stderr)
        return 2
    if args.count:
        print(len(plan))
        return 0
    if args.list:
        for i in range(len(plan)):
            print(i, " ".join(plan.overrides(i)[len(plan.base):]))
        return 0
    out = Path(args.out) if args.out is not None else Path("out") / f"sweep_{plan.cases[0].case.name}"
    from .runner import collect, read_record, run_one, run_serial

    if args.collect:
        paths = collect(plan, out, ref, reevaluate=args.reevaluate)
        print(f"gsph sweep: table {paths['netcdf']} and {paths['csv']}")
        return 0
    if index is not None:
        from ..decomp.comm import world

        comm = world()
        rec = run_one(plan, index, out, ref, comm=comm, progress=args.progress)
        root = comm is None or comm.Get_rank() == 0
        if root:
            print(f"gsph sweep: run {index}: {rec['status']} ({rec.get('message') or 'done'})")
            if all(read_record(out, i) is not None for i in range(len(plan))):
                paths = collect(plan, out, ref)
                print(f"gsph sweep: every run recorded: table {paths['netcdf']} and {paths['csv']}")
        return {"ok": 0, "no_reference": 0, "unstable": 3, "stopped": 85}.get(rec["status"], 1)

    def argv_for_index(i):
        argv = [sys.executable, "-m", "gsph", "sweep", str(args.case), "--out", str(out), "--array-index", str(i),
                "--reference", ref or "none"]
        for v in args.vary:
            argv += ["--vary", v]
        for s in base:
            argv += ["--set", s]
        if args.progress:
            argv.append("--progress")
        return argv

    print(f"gsph sweep: {len(plan)} runs of {args.case} -> {out} (reference: {ref or 'none'})")
    out.mkdir(parents=True, exist_ok=True)
    (out / "sweep_command.json").write_text(json.dumps({"case": str(args.case), "vary": args.vary, "set": base,
                                                        "reference": ref}, indent=1) + "\n")
    run_serial(plan, out, ref, in_process=args.in_process, progress=args.progress, argv_for_index=argv_for_index,
               keep_done=args.keep_done)
    paths = collect(plan, out, ref)
    print(f"gsph sweep: table {paths['netcdf']} and {paths['csv']}" + (f", plot {paths['plot']}" if "plot" in paths else ""))
    return 0

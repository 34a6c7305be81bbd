"""Write docs/validation.md (and its plots in docs/validation/) from the output of the validation runs.

    python validation/report.py OUT [OUT2 ...] [--doc docs/validation.md] [--keep docs/validation.md]
                                [--extend "SPHERIC test 2,wave setup" --extend-tag 2026-12-21]

OUT: directories the case scripts wrote into (their --out; e.g. out/validation for the CPU runs
and the fetched $OUT of validation/gpu_session.sh). Each case's section lists every run found
under OUT*/<case>/; a case without runs is listed as not run, or, with --keep OLD, its section
and its rows of the targets table are copied from the earlier report OLD (run outputs live in
out/, which a fresh checkout does not have: --keep rebuilds only the cases that were rerun).
With --extend CASES (names of the targets table, comma-separated) the kept section of each such
case stays whole and the section built from the new runs follows it as a subsection headed with
--extend-tag, its plots saved beside the kept ones under names ending in the tag; the targets
table then lists the kept rows and the new ones (new runs that add to kept ones which a fresh
checkout can no longer rebuild).
"""

from __future__ import annotations

import argparse
import re
import shlex
import shutil
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import common  # noqa: E402
import dambreak2d  # noqa: E402
import gpusph_waves  # noqa: E402
import solitary_runup  # noqa: E402
import spheric2  # noqa: E402
import wave_setup  # noqa: E402
import wavemaker  # noqa: E402

# (title, module, command, the section's heading starts with, its case in the targets table)
SECTIONS = [("2D dam break", dambreak2d, "python validation/dambreak2d.py --resolutions 20,40,60",
             "## 2D dam break", "2D dam break"),
            ("SPHERIC test 2", spheric2, "bash validation/gpu_session.sh (GPU)", "## SPHERIC test 2", "SPHERIC test 2"),
            ("solitary wave run-up", solitary_runup, "python validation/solitary_runup.py --H 0.3",
             "## Solitary wave run-up", "solitary run-up"),
            ("wave setup", wave_setup, "bash validation/gpu_session.sh (GPU)", "## Wave setup", "wave setup"),
            ("regular waves from a piston and a flap", wavemaker, "python validation/wavemaker.py --quick",
             "## Regular waves", "regular waves"),
            ("GPUSPH WaveTank and SolitaryWave statistics", gpusph_waves, "bash validation/gpu_session4.sh (GPU)",
             "## GPUSPH WaveTank", None)]
GLANCE = "## Targets at a glance"


def earlier_report(path: Path) -> tuple[dict, list]:
    """The sections of an earlier docs/validation.md by heading, and its targets-table rows
    (case, target, result, verdict)."""
    sections, current = {}, None
    for line in path.read_text().splitlines():
        if line.startswith("## "):
            current = line
            sections[current] = []
        if current is not None:
            sections[current].append(line)
    rows = []
    for line in sections.get(next((h for h in sections if h.startswith(GLANCE)), ""), []):
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) == 4 and cells[0] not in ("case", "---"):
            rows.append(tuple(cells))
    return {h: "\n".join(body).rstrip() + "\n" for h, body in sections.items()}, rows


def extension(mod, outputs: list[Path], figdir: Path, tag: str, kept: str = "") -> str:
    """The case's section from the new runs as a subsection headed with `tag`, its plots
    copied into figdir as NAME_TAG.png (the kept section's plots stay as they are); its prose
    paragraphs that the kept section already has word for word are left out."""
    with tempfile.TemporaryDirectory() as tmp:
        text = mod.report(outputs, Path(tmp))
        if not text:
            return ""
        slug = re.sub(r"[^A-Za-z0-9]+", "_", tag).strip("_")
        figdir.mkdir(parents=True, exist_ok=True)
        for png in Path(tmp).glob("*.png"):
            shutil.copy(png, figdir / f"{png.stem}_{slug}.png")
            text = text.replace(f"({figdir.name}/{png.name})", f"({figdir.name}/{png.stem}_{slug}.png)")
    head, _, body = text.partition("\n")
    # the case's description is the kept section's: start at the first plot or table
    lines = body.splitlines()
    first = next((k for k, line in enumerate(lines) if line.startswith(("![", "|"))), 0)
    said = {line for line in kept.splitlines() if line.strip() and not line.startswith(("|", "!", "#"))}
    body = [line for line in lines[first:] if line not in said]
    body = [line for k, line in enumerate(body) if line.strip() or (k > 0 and body[k - 1].strip())]   # no blank runs
    return "\n".join([f"#{head} -- runs of {tag}", "", "The case and the analysis described above; each run's settings are in its case.resolved.toml.", "",
                      *body]) + "\n"


def build(outputs: list[Path], doc: Path, note: str = "", keep: Path | None = None,
          extend: tuple[str, ...] = (), extend_tag: str = "") -> str:
    figdir = doc.parent / doc.stem
    old_sections, old_rows = earlier_report(keep) if keep is not None and keep.exists() else ({}, [])
    missing, sections, kept, glance, extended = [], [], [], [], []
    common.VERDICTS.clear()
    for title, mod, cmd, heading, case in SECTIONS:
        n0 = len(common.VERDICTS)
        old = next((h for h in old_sections if h.startswith(heading)), None)
        if case in extend and old is not None:
            more = extension(mod, outputs, figdir, extend_tag, old_sections[old])
            sections.append(old_sections[old] + ("\n" + more if more else ""))
            glance += [r for r in old_rows if r[0] == case] + common.VERDICTS[n0:]
            (extended if more else kept).append(title)
            continue
        text = mod.report(outputs, figdir)
        if text:
            sections.append(text)
            glance += common.VERDICTS[n0:]
        elif old is not None:
            sections.append(old_sections[old])
            glance += [r for r in old_rows if r[0] == case]
            kept.append(title)
        else:
            missing.append(f"- {title}: no run found (`{cmd}`)")
    cases = ",".join(extend)
    ext_cmd = f' --extend "{cases}" --extend-tag {shlex.quote(extend_tag)}' if extended else ""
    parts = ["# Validation against experiments and theory", "",
             f"Generated by `python validation/report.py {' '.join(str(o) for o in outputs)}"
             f"{f' --keep {keep}' if kept or extended else ''}"
             f"{ext_cmd}` on "
             f"{time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())} from the runs' output files (commit of each run in its "
             "run.json). Every case has one command (validation/README.md); wall time is the whole run including "
             "compilation and output, particle-steps = particles x steps. Targets are the ones of issue 9.", ""]
    if kept:
        parts += [f"Kept from the earlier report ({keep}; their runs' outputs were not given): "
                  + ", ".join(kept) + ".", ""]
    if extended:
        parts += [f"Kept from the earlier report and extended with the runs of {extend_tag} (their own subsection "
                  "at the end of the section): " + ", ".join(extended) + ".", ""]
    if note:
        parts += [note, ""]
    if glance:
        parts += [GLANCE, "",
                  "Each target of issue 9 at the finest run that measures it (the sections below give every run):", "",
                  "| case | target | result | |", "|---|---|---|---|",
                  *(f"| {c} | {t} | {r} | {v} |" for c, t, r, v in glance), ""]
    parts += sections
    if missing:
        parts += ["## Not run yet", "", *missing, ""]
    text = "\n".join(parts)
    doc.parent.mkdir(parents=True, exist_ok=True)
    doc.write_text(text)
    return text


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("outputs", nargs="+", help="output directories of the validation runs")
    p.add_argument("--doc", default=str(common.ROOT / "docs" / "validation.md"), help="the Markdown file to write")
    p.add_argument("--note", default="", help="a paragraph put under the header (e.g. how loaded the machine was)")
    p.add_argument("--keep", default=None,
                   help="an earlier report: the sections of the cases with no run in OUT are copied from it")
    p.add_argument("--extend", default="",
                   help="cases of the targets table (comma-separated, e.g. 'SPHERIC test 2,wave setup') whose kept "
                        "section stays and gets the new runs as a subsection")
    p.add_argument("--extend-tag", default="", help="the subsection's label and the plots' suffix (e.g. a date)")
    args = p.parse_args(argv)
    extend = tuple(c.strip() for c in args.extend.split(",") if c.strip())
    cases = [c for *_, c in SECTIONS if c]
    bad = [c for c in extend if c not in cases]
    if bad:
        print(f"report: --extend {bad[0]!r}: not a case of the targets table (allowed: {', '.join(cases)})",
              file=sys.stderr)
        return 2
    if extend and (not args.keep or not args.extend_tag):
        print("report: --extend needs --keep (the earlier report) and --extend-tag", file=sys.stderr)
        return 2
    outs = [Path(o) for o in args.outputs]
    for o in outs:
        if not o.is_dir():
            print(f"report: {o}: not a directory", file=sys.stderr)
            return 2
    keep = Path(args.keep) if args.keep else None
    if keep is not None and not keep.is_file():
        print(f"report: --keep {keep}: not a file", file=sys.stderr)
        return 2
    build(outs, Path(args.doc), args.note, keep, extend, args.extend_tag)
    print(f"report: wrote {args.doc}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

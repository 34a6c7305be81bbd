"""The sweep's combinations: `--vary KEY=V1,V2,...` parsed with the `--set` machinery of
gsph.case and every combination validated against the case schema before anything runs."""

from __future__ import annotations

import itertools
import json
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..case import Case, CaseError, load_case

# keys the sweep sets itself (each run gets its own output directory)
RESERVED = ("output.dir",)


@dataclass(frozen=True)
class Vary:
    key: str
    values: tuple[Any, ...]
    texts: tuple[str, ...]   # each value as given (TOML text: what --set receives)


def split_values(text: str) -> list[str]:
    """`0.02,0.01` -> ['0.02', '0.01']; commas inside [...] or quotes do not split
    (`physics.gravity=[0.0,-9.81],[0.0,-1.0]`)."""
    out, depth, quote, cur = [], 0, None, []
    for ch in text:
        if quote:
            cur.append(ch)
            if ch == quote:
                quote = None
            continue
        if ch in "\"'":
            quote = ch
        elif ch in "[{":
            depth += 1
        elif ch in "]}":
            depth -= 1
        elif ch == "," and depth == 0:
            out.append("".join(cur).strip())
            cur = []
            continue
        cur.append(ch)
    out.append("".join(cur).strip())
    return out


def _value(text: str) -> Any:
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text  # a bare word stays a string, as for --set


def parse_vary(items: list[str]) -> list[Vary]:
    """Parse every --vary item; raises CaseError listing every malformed one."""
    problems, out, seen = [], [], set()
    for item in items:
        if "=" not in item:
            problems.append(f"--vary {item!r}: expected KEY=V1,V2,..., e.g. sph.dp=0.02,0.01")
            continue
        key, text = item.split("=", 1)
        key = key.strip()
        texts = split_values(text)
        if not key:
            problems.append(f"--vary {item!r}: empty key")
            continue
        if key in RESERVED:
            problems.append(f"--vary {key}: set by the sweep itself (each run writes under --out); allowed: any other case key")
            continue
        if key in seen:
            problems.append(f"--vary {key}: given twice; list all its values in one --vary {key}=V1,V2")
            continue
        if any(t == "" for t in texts):
            problems.append(f"--vary {item!r}: empty value in the list {text!r}")
            continue
        vals = [_value(t) for t in texts]
        dup = {json.dumps(v) for v in vals}
        if len(dup) != len(vals):
            problems.append(f"--vary {key}: a value is repeated in {text!r}")
            continue
        seen.add(key)
        out.append(Vary(key, tuple(vals), tuple(texts)))
    if problems:
        raise CaseError(problems, "command line")
    return out


def overrides_of(varies: list[Vary], combo: tuple[int, ...]) -> list[str]:
    return [f"{v.key}={v.texts[i]}" for v, i in zip(varies, combo)]


def combinations(varies: list[Vary]) -> list[tuple[int, ...]]:
    """Value indices of every run, the last --vary changing fastest."""
    return list(itertools.product(*[range(len(v.values)) for v in varies]))


@dataclass(frozen=True)
class Plan:
    case_path: Path
    base: list[str]            # --set overrides common to every run
    varies: list[Vary]
    combos: list[tuple[int, ...]]
    cases: list[Case]

    def overrides(self, index: int) -> list[str]:
        return list(self.base) + overrides_of(self.varies, self.combos[index])

    def settings(self, index: int) -> dict[str, Any]:
        return {v.key: v.values[i] for v, i in zip(self.varies, self.combos[index])}

    def __len__(self):
        return len(self.combos)


def plan(case_path, vary: list[str], base: list[str] | None = None) -> Plan:
    """Parse --vary, then validate each value on its own (the messages name the key and the
    value) and every combination (values that clash only together); CaseError lists all."""
    case_path = Path(case_path)
    base = list(base or [])
    varies = parse_vary(vary)
    load_case(case_path, base)  # the case itself (with --set) must be valid
    problems = []
    for v in varies:
        for text in v.texts:
            try:
                load_case(case_path, base + [f"{v.key}={text}"])
            except CaseError as err:
                problems.extend(f"--vary {v.key}={text}: {m}" for m in err.messages)
    if problems:
        raise CaseError(problems, "command line")
    combos = combinations(varies)
    cases = []
    for combo in combos:
        ov = base + overrides_of(varies, combo)
        try:
            cases.append(load_case(case_path, ov))
        except CaseError as err:
            problems.extend(f"combination {' '.join(overrides_of(varies, combo))}: {m}" for m in err.messages)
    if problems:
        raise CaseError(problems, "command line")
    return Plan(case_path, base, varies, combos, cases)

"""The command line: bad input gives its message and a non-zero exit, and writes nothing."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

from gsph.case import json_schema, reference_markdown
from gsph.cli import main

GOOD = """
schema_version = 1
[case]
name = "clitest"
[domain]
dim = 2
[tank]
lo = [0.0, 0.0]
hi = [0.2, 0.2]
[[fluid]]
lo = [0.0, 0.0]
hi = [0.1, 0.1]
[sph]
dp = 0.02
[time]
t_end = 0.002
[output]
dir = "OUT"
"""


def _write(tmp_path, text):
    out = tmp_path / "out"
    p = tmp_path / "case.toml"
    p.write_text(text.replace("OUT", str(out).replace("\\", "/")))
    return p, out


BAD = {
    "syntax error": (GOOD.replace("dp = 0.02", "dp = [0.02"), ["TOML syntax error"]),
    "unknown key": (GOOD.replace("dp = 0.02", "dp = 0.02\ndpp = 0.01"), ["sph.dpp: unknown key", "allowed keys:", "dp"]),
    "wrong type": (GOOD.replace("t_end = 0.002", 't_end = "soon"'), ["time.t_end", "'soon'"]),
    "negative dp": (GOOD.replace("dp = 0.02", "dp = -0.02"), ["sph.dp", "greater than 0", "-0.02"]),
    "water outside the tank": (GOOD.replace("hi = [0.1, 0.1]", "hi = [0.3, 0.1]"), ["fluid.0", "outside the tank"]),
    "wrong dimension": (GOOD.replace("lo = [0.0, 0.0]\nhi = [0.1, 0.1]", "lo = [0.0, 0.0, 0.0]\nhi = [0.1, 0.1]"), ["fluid.0.lo", "expected 2 components"]),
    "bad choice": (GOOD.replace("dp = 0.02", 'dp = 0.02\nkernel = "gauss"'), ["sph.kernel", "'gauss'", "wendland_c2"]),
}


@pytest.mark.parametrize("name", list(BAD))
def test_bad_input_is_reported_and_nothing_is_written(tmp_path, capsys, name):
    text, expected = BAD[name]
    path, out = _write(tmp_path, text)
    rc = main([str(path)])
    err = capsys.readouterr().err
    assert rc == 2
    for piece in expected:
        assert piece in err, err
    assert str(path) in err
    assert not out.exists()


def test_all_errors_are_reported_at_once(tmp_path, capsys):
    text = GOOD.replace("dp = 0.02", "dp = -1.0\nfoo = 3").replace("t_end = 0.002", 't_end = "x"')
    path, out = _write(tmp_path, text)
    assert main(["validate", str(path)]) == 2
    err = capsys.readouterr().err
    assert "sph.dp" in err and "sph.foo" in err and "time.t_end" in err


def test_bad_override(tmp_path, capsys):
    path, out = _write(tmp_path, GOOD)
    assert main([str(path), "--set", "sph.dp=-3"]) == 2
    assert "sph.dp" in capsys.readouterr().err
    assert not out.exists()


def test_validate_prints_resolved_case(tmp_path, capsys):
    path, out = _write(tmp_path, GOOD)
    assert main(["validate", str(path), "--set", "sph.h_over_dp=1.5"]) == 0
    text = capsys.readouterr().out
    assert "h_over_dp = 1.5" in text and "cfl = 0.25" in text
    assert not out.exists()


def test_run_writes_output_with_progress(tmp_path):
    path, out = _write(tmp_path, GOOD)
    proc = subprocess.run([sys.executable, "-m", "gsph", str(path), "--backend", "cpu"],
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    assert "particle-steps/s" in proc.stdout
    assert (out / "case.resolved.toml").exists()
    snaps = sorted((out / "particles").glob("particles_*.nc"))
    assert len(snaps) == 2  # the first and the last


def test_schema_and_reference_are_in_sync(root):
    assert json.loads((root / "schemas" / "case.schema.json").read_text()) == json_schema(), \
        "regenerate: gsph schema > schemas/case.schema.json"
    assert (root / "docs" / "case-reference.md").read_text() == reference_markdown(), \
        "regenerate: gsph schema --markdown > docs/case-reference.md"


def test_shipped_cases_validate(root):
    cases = sorted((root / "cases").glob("*.toml"))
    assert len(cases) >= 3
    for c in cases:
        assert main(["validate", str(c)]) == 0, c

"""slurm/*.sbatch: valid bash, and each runs here with its srun line replaced by mpirun."""

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from test_mpi import DAMBREAK, MPIRUN, ROOT, mpi_env

SCRIPTS = sorted((ROOT / "slurm").glob("*.sbatch"))


def test_scripts_exist():
    assert {p.name for p in SCRIPTS} >= {"gsph.sbatch", "multinode.sbatch", "sweep.sbatch"}


@pytest.mark.parametrize("script", SCRIPTS, ids=lambda p: p.name)
def test_bash_syntax_and_conventions(script):
    subprocess.run(["bash", "-n", str(script)], check=True)
    text = script.read_text()
    assert "#SBATCH --signal=USR1@600" in text and "#SBATCH --requeue" in text
    assert "#SBATCH --gpus-per-node=4" in text and "#SBATCH --ntasks-per-node=4" in text
    assert "--gpus-per-task" not in text.replace("no --gpus-per-task", "")
    assert '"$rc" -eq 85' in text and "scontrol requeue" in text


def _local(script, case, env_extra, tmp_path):
    env = mpi_env()
    env.update({"GSPH_LAUNCH": f"{MPIRUN} -n 2", "GSPH_CMD": f"{sys.executable} -m gsph",
                "GSPH_VENV": str(tmp_path / "no-venv"), **env_extra})
    return subprocess.run(["bash", str(ROOT / "slurm" / script), str(case), "--backend", "cpu", "--quiet"],
                          cwd=tmp_path, env=env, capture_output=True, text=True, timeout=180)


@pytest.mark.skipif(MPIRUN is None, reason="mpirun not found")
def test_gsph_sbatch_runs_locally(tmp_path):
    case = tmp_path / "case.toml"
    case.write_text(DAMBREAK.replace("t_end = 10.0", "t_end = 0.002")
                    .replace("[output]", f'[output]\ndir = "{tmp_path / "run"}"'))
    proc = _local("gsph.sbatch", case, {}, tmp_path)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "MPI: 2 ranks" in proc.stdout
    assert sorted(p.name for p in (tmp_path / "run" / "particles").glob("*.nc"))[:1] == ["particles_000000.nc"]


@pytest.mark.skipif(MPIRUN is None, reason="mpirun not found")
def test_sweep_sbatch_task_runs_locally(tmp_path):
    """One array task = one combination of `gsph sweep --vary` (here task 1 of dp x alpha, on
    2 ranks); GSPH_DP adds a dp --vary; the record and the run's resolved case are written."""
    case = tmp_path / "tank.toml"
    case.write_text(DAMBREAK.replace("t_end = 10.0", "t_end = 0.002"))
    env = mpi_env()
    env.update({"GSPH_LAUNCH": f"{MPIRUN} -n 2", "GSPH_CMD": f"{sys.executable} -m gsph",
                "GSPH_VENV": str(tmp_path / "no-venv"), "SLURM_ARRAY_TASK_ID": "1", "GSPH_DP": "0.04 0.03",
                "GSPH_OUT_ROOT": str(tmp_path / "out")})
    cmd = ["bash", str(ROOT / "slurm" / "sweep.sbatch"), str(case), "--vary", "physics.alpha=0.05,0.1",
           "--backend", "cpu", "--reference", "none"]
    proc = subprocess.run(cmd, cwd=tmp_path, env=env, capture_output=True, text=True, timeout=240)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "task 1 of 4: physics.alpha=0.05 sph.dp=0.03" in proc.stdout
    run = tmp_path / "out" / "sweep_tank" / "run_001"
    rec = json.loads((run / "sweep_run.json").read_text())
    assert rec["status"] == "ok" and rec["settings"] == {"physics.alpha": 0.05, "sph.dp": 0.03}
    assert "dp = 0.03" in (run / "case.resolved.toml").read_text()
    bad = subprocess.run(cmd[:3] + ["--vary", "physics.alpha=0.05,oops"], cwd=tmp_path, env=env,
                         capture_output=True, text=True, timeout=120)
    assert bad.returncode == 2 and "--vary physics.alpha=oops" in bad.stderr
    env["SLURM_ARRAY_TASK_ID"] = "4"
    past = subprocess.run(cmd, cwd=tmp_path, env=env, capture_output=True, text=True, timeout=120)
    assert past.returncode == 2 and "only 4 combinations" in past.stderr

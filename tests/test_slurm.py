"""slurm/*.sbatch: valid bash, and each runs here with its srun line replaced by mpirun."""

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
    case = tmp_path / "tank.toml"
    case.write_text(DAMBREAK.replace("t_end = 10.0", "t_end = 0.002"))
    proc = _local("sweep.sbatch", case, {"SLURM_ARRAY_TASK_ID": "1", "GSPH_DP": "0.04 0.03",
                                         "GSPH_OUT_ROOT": str(tmp_path / "out")}, tmp_path)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    resolved = tmp_path / "out" / "tank_dp0.03" / "case.resolved.toml"
    assert resolved.exists() and "dp = 0.03" in resolved.read_text()
    assert "sph.dp" not in proc.stderr

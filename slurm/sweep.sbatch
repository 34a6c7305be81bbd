#!/bin/bash
# A resolution sweep as a job array: one task per particle spacing, each on one node with
# 4 GPUs (one rank per GPU), its own output directory.
#   sbatch slurm/sweep.sbatch cases/wavetank.toml            # DP below
#   GSPH_DP="0.02 0.01" sbatch --array=0-1 slurm/sweep.sbatch cases/wavetank.toml
# Every array task gets the same resources; submit the finest runs separately if they need
# more GPUs or time (OUTPUT.md 5.4).
#SBATCH --job-name=gsph-sweep
#SBATCH --array=0-3%2
#SBATCH --nodes=1
#SBATCH --ntasks-per-node=4
#SBATCH --gpus-per-node=4
#SBATCH --cpus-per-task=8
#SBATCH --time=12:00:00
#SBATCH --signal=USR1@600
#SBATCH --requeue
#SBATCH --open-mode=append
#SBATCH --output=logs/%x-%A_%a.out
set -uo pipefail

CASE=${1:?usage: sbatch slurm/sweep.sbatch CASE.toml [gsph options]}
shift
read -r -a DP <<< "${GSPH_DP:-0.02 0.01 0.005 0.0025}"
TASK=${SLURM_ARRAY_TASK_ID:-0}
if [ "$TASK" -ge "${#DP[@]}" ]; then
    echo "sweep.sbatch: array task $TASK but only ${#DP[@]} spacings (${DP[*]})" >&2
    exit 2
fi
dp=${DP[$TASK]}
NAME=$(basename "$CASE" .toml)
OUTDIR=${GSPH_OUT_ROOT:-out}/${NAME}_dp${dp}

if command -v module >/dev/null 2>&1; then module load ${GSPH_MODULES:-cuda openmpi python} || true; fi
if [ -f "${GSPH_VENV:-.venv}/bin/activate" ]; then source "${GSPH_VENV:-.venv}/bin/activate"; fi
mkdir -p logs

export OMP_NUM_THREADS=1
export NUMBA_NUM_THREADS=${SLURM_CPUS_PER_TASK:-1}
LAUNCH=${GSPH_LAUNCH:-srun --mpi=pmix --cpu-bind=cores}
GSPH=${GSPH_CMD:-gsph}

echo "sweep.sbatch: task $TASK: dp = $dp -> $OUTDIR"
rc=0
$LAUNCH $GSPH "$CASE" --set "sph.dp=$dp" --set "output.dir=\"$OUTDIR\"" ${GSPH_RESTART_ARGS:-} "$@" || rc=$?
if [ "$rc" -eq 85 ] && [ -n "${SLURM_JOB_ID:-}" ]; then
    echo "sweep.sbatch: checkpointed before the walltime; requeueing job $SLURM_JOB_ID"
    scontrol requeue "$SLURM_JOB_ID"
fi
exit "$rc"

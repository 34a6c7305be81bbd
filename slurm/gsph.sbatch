#!/bin/bash
# One node, 4 GPUs, one MPI rank per GPU (slabs along x), walltime-safe:
#   sbatch slurm/gsph.sbatch cases/wavetank.toml [gsph options, e.g. --set sph.dp=0.01]
# Slurm sends SIGUSR1 to every rank 10 min before the walltime (up to 60 s earlier than
# asked); gsph checkpoints at the same step on all ranks and exits 85 = "checkpointed, not
# finished", and this script requeues the job. Conventions: shared/design/OUTPUT.md section 5.
# Every rank sees all 4 GPUs (no --gpus-per-task / --gpu-bind: CUDA IPC between ranks fails
# with per-task cgroups); gsph picks GPU (node-local rank % GPUs) itself.
#SBATCH --job-name=gsph
#SBATCH --nodes=1
#SBATCH --ntasks-per-node=4
#SBATCH --gpus-per-node=4
#SBATCH --cpus-per-task=8
#SBATCH --time=12:00:00
#SBATCH --signal=USR1@600
#SBATCH --requeue
#SBATCH --open-mode=append
#SBATCH --output=logs/%x-%j.out
set -uo pipefail

CASE=${1:?usage: sbatch slurm/gsph.sbatch CASE.toml [gsph options]}
shift

# Site set-up (names and versions are site-specific); skipped where there are no modules.
if command -v module >/dev/null 2>&1; then module load ${GSPH_MODULES:-cuda openmpi python} || true; fi
if [ -f "${GSPH_VENV:-.venv}/bin/activate" ]; then source "${GSPH_VENV:-.venv}/bin/activate"; fi
mkdir -p logs

export OMP_NUM_THREADS=1
export NUMBA_NUM_THREADS=${SLURM_CPUS_PER_TASK:-1}

# The launcher and the gsph command can be replaced (a local test runs "mpirun -n 2").
LAUNCH=${GSPH_LAUNCH:-srun --mpi=pmix --cpu-bind=cores}
GSPH=${GSPH_CMD:-gsph}

echo "gsph.sbatch: job ${SLURM_JOB_ID:-local} (restart ${SLURM_RESTART_COUNT:-0}) on $(hostname): $LAUNCH $GSPH $CASE $*"
rc=0
$LAUNCH $GSPH "$CASE" ${GSPH_RESTART_ARGS:-} "$@" || rc=$?
if [ "$rc" -eq 85 ] && [ -n "${SLURM_JOB_ID:-}" ]; then
    echo "gsph.sbatch: checkpointed before the walltime; requeueing job $SLURM_JOB_ID"
    scontrol requeue "$SLURM_JOB_ID"
fi
exit "$rc"

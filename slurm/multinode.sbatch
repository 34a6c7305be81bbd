#!/bin/bash
# Several nodes, 4 GPUs each, one MPI rank per GPU: slabs along x over all ranks.
#   sbatch --nodes=4 slurm/multinode.sbatch cases/wavetank.toml [gsph options]
# Same conventions as gsph.sbatch (USR1 -> checkpoint at one step on all ranks -> exit 85 ->
# requeue). Neighbouring slabs are neighbouring ranks, and srun places consecutive ranks on
# one node (block distribution), so most halo traffic stays inside a node.
#SBATCH --job-name=gsph-multi
#SBATCH --nodes=2
#SBATCH --ntasks-per-node=4
#SBATCH --gpus-per-node=4
#SBATCH --cpus-per-task=8
#SBATCH --time=12:00:00
#SBATCH --signal=USR1@600
#SBATCH --requeue
#SBATCH --open-mode=append
#SBATCH --distribution=block:block
#SBATCH --output=logs/%x-%j.out
set -uo pipefail

CASE=${1:?usage: sbatch --nodes=N slurm/multinode.sbatch CASE.toml [gsph options]}
shift
if command -v module >/dev/null 2>&1; then module load ${GSPH_MODULES:-cuda openmpi python} || true; fi
if [ -f "${GSPH_VENV:-.venv}/bin/activate" ]; then source "${GSPH_VENV:-.venv}/bin/activate"; fi
mkdir -p logs

export OMP_NUM_THREADS=1
export NUMBA_NUM_THREADS=${SLURM_CPUS_PER_TASK:-1}
# halos go through the host unless the MPI is CUDA-aware: then add --set decomp.cuda_aware=true
LAUNCH=${GSPH_LAUNCH:-srun --mpi=pmix --cpu-bind=cores}
GSPH=${GSPH_CMD:-gsph}

echo "multinode.sbatch: job ${SLURM_JOB_ID:-local} on ${SLURM_JOB_NUM_NODES:-1} node(s) ${SLURM_JOB_NODELIST:-$(hostname)}: $LAUNCH $GSPH $CASE $*"
rc=0
$LAUNCH $GSPH "$CASE" ${GSPH_RESTART_ARGS:-} "$@" || rc=$?
if [ "$rc" -eq 85 ] && [ -n "${SLURM_JOB_ID:-}" ]; then
    echo "multinode.sbatch: checkpointed before the walltime; requeueing job $SLURM_JOB_ID"
    scontrol requeue "$SLURM_JOB_ID"
fi
exit "$rc"

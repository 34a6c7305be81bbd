#!/bin/bash
# A parameter sweep as a job array: one task per combination of the --vary values (gsph sweep
# --array-index), each on one node with 4 GPUs (one rank per GPU), writing DIR/run_NNN/; the
# task that finds every combination recorded writes the table DIR/sweep.nc, DIR/sweep.csv and
# the plot (or run `gsph sweep ... --collect` afterwards).
#   N=$(gsph sweep cases/wavetank.toml --vary sph.dp=0.02,0.01 --vary physics.precision=single,double --count)
#   sbatch --array=0-$((N - 1)) slurm/sweep.sbatch cases/wavetank.toml \
#       --vary sph.dp=0.02,0.01 --vary physics.precision=single,double --out out/sweep_wavetank
#   GSPH_DP="0.02 0.01" sbatch --array=0-1 slurm/sweep.sbatch cases/wavetank.toml   # a dp sweep alone
# Every array task gets the same resources; submit the finest runs separately if they need
# more GPUs or time (OUTPUT.md 5.4). A task stopped at the wall time (exit 85) is requeued and
# continues its combination from the newest checkpoint (its record then adds up the segments' cost).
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

CASE=${1:?usage: sbatch --array=0-(N-1) slurm/sweep.sbatch CASE.toml --vary KEY=V1,V2 ... [--out DIR] [gsph sweep options]}
shift
ARGS=("$@")
if [ -n "${GSPH_DP:-}" ]; then
    read -r -a DP <<< "$GSPH_DP"
    ARGS+=(--vary "sph.dp=$(IFS=,; echo "${DP[*]}")")
fi
NAME=$(basename "$CASE" .toml)
if [ -n "${GSPH_OUT_ROOT:-}" ]; then ARGS+=(--out "$GSPH_OUT_ROOT/sweep_$NAME"); fi
TASK=${SLURM_ARRAY_TASK_ID:-0}

if command -v module >/dev/null 2>&1; then module load ${GSPH_MODULES:-cuda openmpi python} || true; fi
if [ -f "${GSPH_VENV:-.venv}/bin/activate" ]; then source "${GSPH_VENV:-.venv}/bin/activate"; fi
mkdir -p logs

export OMP_NUM_THREADS=1
export NUMBA_NUM_THREADS=${SLURM_CPUS_PER_TASK:-1}
LAUNCH=${GSPH_LAUNCH:-srun --mpi=pmix --cpu-bind=cores}
GSPH=${GSPH_CMD:-gsph}

# the combinations are validated here, once, before any rank starts
N=$($GSPH sweep "$CASE" "${ARGS[@]}" --count) || exit 2
if [ "$TASK" -ge "$N" ]; then
    echo "sweep.sbatch: array task $TASK but the sweep has only $N combinations (0..$((N - 1)))" >&2
    exit 2
fi
echo "sweep.sbatch: task $TASK of $N: $($GSPH sweep "$CASE" "${ARGS[@]}" --list | sed -n "$((TASK + 1))s/^[0-9]* //p")"
rc=0
$LAUNCH $GSPH sweep "$CASE" "${ARGS[@]}" --array-index "$TASK" ${GSPH_RESTART_ARGS:-} || rc=$?
if [ "$rc" -eq 85 ] && [ -n "${SLURM_JOB_ID:-}" ]; then
    echo "sweep.sbatch: checkpointed before the walltime; requeueing job $SLURM_JOB_ID"
    scontrol requeue "$SLURM_JOB_ID"
fi
exit "$rc"

#!/usr/bin/env bash
# One GPU call for the measurements that wait on a card (run from the repository root after the
# device tool's wheel install): the numba / CUDA C ratio, the one-pass Verlet scheme against the
# predictor-corrector, the time to solution of the reference scene and its front against a
# double-precision reference, then the validation runs (validation/gpu_session.sh) in what is
# left of TOTAL_S. Everything under ${OUT:-out/gpu_final}.
set -u
OUT=${OUT:-out/gpu_final}; mkdir -p "$OUT"
export PYTHONUNBUFFERED=1 OMP_WAIT_POLICY=passive
START=$(date +%s); END=$(( START + ${TOTAL_S:-570} ))
left() { local l=$(( END - $(date +%s) )); [ "$l" -gt "$1" ] && echo "$1" || echo "$l"; }
nvidia-smi --query-gpu=name,driver_version,memory.total,clocks.max.sm --format=csv,noheader | tee "$OUT/card.txt"
q() { grep -v -i warn; }
echo "== verlet vs predictor-corrector"; timeout $(left 120) python3 benchmarks/bench_dambreak3d.py --dp 0.004 --steps 1000 \
  --integrator predictor_corrector verlet --phases --json "$OUT/bench_verlet.json" 2>&1 | q | tail -30 | tee "$OUT/bench_verlet.log"
echo "== CUDA C reference"; timeout $(left 110) python3 benchmarks/bench_force_reference.py --dp 0.004 --warm-steps 100 \
  --json "$OUT/reference.json" 2>&1 | q | tail -30 | tee "$OUT/reference.log"
echo "== time to solution"; timeout $(left 110) python3 benchmarks/time_to_solution.py --dp 0.004 --integrator verlet \
  --backend cuda --json "$OUT/tts_0.004_verlet.json" 2>&1 | q | tail -3 | tee "$OUT/tts.log"
for run in "verlet single" "predictor_corrector double"; do set -- $run
  timeout $(left 60) python3 benchmarks/time_to_solution.py --dp 0.0125 --integrator $1 --precision $2 --backend cuda \
    --json "$OUT/tts_0.0125_$1_$2.json" 2>&1 | q | tail -2 | tee -a "$OUT/tts.log"
done
python3 benchmarks/time_to_solution.py --compare "$OUT/tts_0.0125_verlet_single.json" \
  "$OUT/tts_0.0125_predictor_corrector_double.json" 2>&1 | tee -a "$OUT/tts.log"
[ "$(left 999)" -gt 120 ] && echo "== model costs (mDBC, MLS, Shepard re-init)" && timeout $(left 90) python3 benchmarks/bench_models.py --dp 0.005 --steps 150 \
  --only "boundary mdbc" "density re-init shepard /30" "density re-init mls /30" --json "$OUT/models.json" 2>&1 | q | tail -8 | tee "$OUT/models.log"
B=$(( END - $(date +%s) - 20 )); echo "== validation ($B s)"
[ "$B" -gt 60 ] && OUT="$OUT/validation" BUDGET=$B SPHERIC_DP=${SPHERIC_DP:-0.0125} bash validation/gpu_session.sh 2>&1 | tail -20
echo "== done after $(( $(date +%s) - START )) s"

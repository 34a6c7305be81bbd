#!/usr/bin/env bash
# One ~9.5 min GPU call (session 4): every GPUSPH case for 1 s with pictures (gpusph_cases.sh),
# the cost of mDBC and of density re-initialisation, the front of the reference scene against a
# double-precision predictor-corrector run (dp = 0.0125), then the validation runs in what is
# left. Two tarballs come back: $OUT/cases/gpusph_cases.tar.gz and $OUT/rest.tar.gz.
set -u
OUT=${OUT:-out/gpu_session3}; mkdir -p "$OUT/rest"
export PYTHONUNBUFFERED=1 OMP_WAIT_POLICY=passive
START=$(date +%s); END=$(( START + ${TOTAL_S:-560} ))
left() { local l=$(( END - $(date +%s) )); [ "$l" -gt "$1" ] && echo "$1" || echo "$l"; }
q() { grep -v -i warn; }
TOTAL_S=$(left ${CASES_S:-250}) OUT="$OUT/cases" bash benchmarks/gpusph_cases.sh
R="$OUT/rest"
echo "== model costs"; timeout $(left 100) python3 benchmarks/bench_models.py --dp 0.005 --steps 150 \
  --only "boundary mdbc" "density re-init shepard /30" "density re-init mls /30" --json "$R/models.json" 2>&1 | q | tail -8 | tee "$R/models.log"
for run in "verlet single" "predictor_corrector double"; do set -- $run
  timeout $(left 70) python3 benchmarks/time_to_solution.py --dp 0.0125 --integrator $1 --precision $2 --backend cuda \
    --json "$R/tts_0.0125_$1_$2.json" 2>&1 | q | tail -2 | tee -a "$R/tts.log"
done
python3 benchmarks/time_to_solution.py --compare "$R/tts_0.0125_verlet_single.json" \
  "$R/tts_0.0125_predictor_corrector_double.json" 2>&1 | tee -a "$R/tts.log"
B=$(( END - $(date +%s) - 25 )); echo "== validation ($B s)"
[ "$B" -gt 60 ] && OUT="$R/validation" BUDGET=$B SPHERIC_DP=${SPHERIC_DP:-0.0125} bash validation/gpu_session.sh 2>&1 | tail -20
tar czf "$OUT/rest.tar.gz" -C "$R" . && rm -rf "$R"
ls -la "$OUT" "$OUT/cases"; echo "== done after $(( $(date +%s) - START )) s"

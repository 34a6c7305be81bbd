#!/usr/bin/env bash
# Every GPU validation run in one call of at most 9 minutes wall on a fresh one-GPU machine (H100),
# run from the repository root once gsph's dependencies are installed (as for
# benchmarks/gpu_session.sh). Writes under ${OUT:-out/validation_gpu}; then, here:
#     python validation/report.py out/validation <the fetched OUT>
# Three processes share the card (the 2D runs are launch-bound and leave it mostly idle):
#   SPHERIC test 2 at dp = 0.01 (1.17 M particles, 6 s: ~61 000 steps, ~4 min at 4e8 particle-steps/s);
#   solitary run-up at dp = d/25 for H/d = 0.3, 0.1, 0.05, 0.2, 0.02 (one process, run one after another);
#   wave setup at dp = 1/64 to t = 30 s.
# Every run gets a wall-clock limit from one deadline (BUDGET s after the start, default 500):
# a run that reaches it stops with its time series and mean.nc flushed, and the report says how
# far it got. The large particle snapshots of the 3D run are deleted before the outputs return.
set -u
OUT=${OUT:-out/validation_gpu}; mkdir -p "$OUT"
export PYTHONUNBUFFERED=1 OMP_WAIT_POLICY=passive
START=$(date +%s)
DEADLINE=$(( START + ${BUDGET:-500} ))
nvidia-smi --query-gpu=name,driver_version,memory.total --format=csv,noheader > "$OUT/card.txt" 2>&1
cat "$OUT/card.txt"
PY=${PYTHON:-python3}
$PY validation/spheric2.py --backend cuda --dp "${SPHERIC_DP:-0.01}" --out "$OUT" --quiet \
  --wall-time-limit $(( DEADLINE - 15 - $(date +%s) )) > "$OUT/spheric2.log" 2>&1 &
P1=$!
$PY validation/solitary_runup.py --backend cuda --dp "${RUNUP_DP:-0.04}" --H "${RUNUP_H:-0.3,0.1,0.05,0.2,0.02}" \
  --deadline "$DEADLINE" --out "$OUT" --quiet > "$OUT/solitary_runup.log" 2>&1 &
P2=$!
$PY validation/wave_setup.py --backend cuda --dp "${SETUP_DP:-0.015625}" --t-end "${SETUP_T:-30}" \
  --deadline "$DEADLINE" --out "$OUT" --quiet > "$OUT/wave_setup.log" 2>&1 &
P3=$!
while kill -0 $P1 2>/dev/null || kill -0 $P2 2>/dev/null || kill -0 $P3 2>/dev/null; do
  sleep 30; echo "t+$(( $(date +%s) - START )) s: $(ls "$OUT"/*/*/run.json 2>/dev/null | wc -l) runs finished"
done
wait $P1; R1=$?; wait $P2; R2=$?; wait $P3; R3=$?
rm -rf "$OUT"/spheric2/*/particles "$OUT"/*/*/checkpoint
for f in spheric2 solitary_runup wave_setup; do echo "== $f"; grep -v -i warn "$OUT/$f.log" | grep -E "done|error|Error|stopped|Traceback" | tail -8; done
echo "exit codes: spheric2 $R1, solitary_runup $R2, wave_setup $R3; wall $(( $(date +%s) - START )) s"

#!/usr/bin/env bash
# The performance issue's GPU measurements (run from the repository root on a GPU machine; the
# device tool's wheels are installed first). Logs and JSON go to ${OUT:-out/gpu_perf}.
#   ref     the CUDA C reference of the force kernel against numba (bench_force_reference.py)
#   sweep   gsph bench at 1M, 4M, 16M particles (both scenes)
#   cpu     the CPU row (njit, 2D dam break, the machine's cores)
#   big     gsph bench at 64M particles (dambreak3d)
# PARTS picks them (default all, in that order); TOTAL_S bounds the whole script: each part runs
# under min(its own limit, the time left).
set -u
OUT=${OUT:-out/gpu_perf}; mkdir -p "$OUT"
export PYTHONUNBUFFERED=1 OMP_WAIT_POLICY=passive
PARTS=${PARTS:-"ref sweep cpu big"}
END=$(( $(date +%s) + ${TOTAL_S:-3000} ))
left() { local l=$(( END - $(date +%s) )); [ "$l" -gt "$1" ] && echo "$1" || echo "$l"; }
nvidia-smi --query-gpu=name,driver_version,memory.total,clocks.max.sm --format=csv,noheader | tee "$OUT/card.txt"
for p in $PARTS; do
  t=$(left ${LIMIT_S:-600}); [ "$t" -le 5 ] && { echo "== $p: no time left"; continue; }
  case $p in
    ref) echo "== CUDA C reference ($t s)"; timeout $(left ${REF_S:-150}) python3 benchmarks/bench_force_reference.py \
           --dp ${REF_DP:-0.004 0.0025} --warm-steps 100 --json "$OUT/reference.json" 2>&1 | grep -v -i warn | tee "$OUT/reference.log" ;;
    sweep) echo "== gsph bench 1M 4M 16M"; timeout $(left ${SWEEP_S:-300}) python3 -m gsph bench --backend cuda --n ${SWEEP_N:-1M 4M 16M} --scenes ${SCENES:-dambreak3d stillwater3d} \
           --steps ${SWEEP_STEPS:-50} --warmup 10 --no-cpu --json "$OUT/bench.json" 2>&1 | grep -v -i warn | tee "$OUT/bench.log" ;;
    cpu) echo "== CPU row"; timeout $(left ${CPU_S:-120}) python3 -c "
import json, sys; from gsph.bench import cpu_row
json.dump(cpu_row(40.0, 200), open(sys.argv[1], 'w'), indent=2)" "$OUT/cpu.json" 2>&1 | grep -v -i warn | tee "$OUT/cpu.log" ;;
    big) echo "== gsph bench 64M"; timeout $(left ${BIG_S:-300}) python3 -m gsph bench --backend cuda --scenes dambreak3d --n 64M \
           --steps 20 --warmup 5 --no-cpu --json "$OUT/bench64.json" 2>&1 | grep -v -i warn | tee "$OUT/bench64.log" ;;
  esac
done
echo "== done"

#!/usr/bin/env bash
# The performance issue's GPU measurements (run from the repository root on a GPU machine; the
# device tool's wheels are installed first). Logs and JSON go to ${OUT:-out/gpu_perf}.
#   PART=ref     the CUDA C reference of the force kernel against numba (bench_force_reference.py)
#   PART=sweep   gsph bench at 1M, 4M, 16M particles (both scenes) and the CPU row
#   PART=big     gsph bench at 64M particles (dambreak3d)
# Default: all three, in that order (each under its own time limit).
set -u
OUT=${OUT:-out/gpu_perf}; mkdir -p "$OUT"
export PYTHONUNBUFFERED=1 OMP_WAIT_POLICY=passive
PARTS=${PART:-"ref sweep big"}
nvidia-smi --query-gpu=name,driver_version,memory.total,clocks.max.sm --format=csv,noheader | tee "$OUT/card.txt"
git rev-parse HEAD 2>/dev/null | tee -a "$OUT/card.txt"
for p in $PARTS; do
  case $p in
    ref) echo "== CUDA C reference"; timeout ${REF_S:-170} python3 benchmarks/bench_force_reference.py --dp 0.004 0.0025 \
           --warm-steps 100 --json "$OUT/reference.json" 2>&1 | grep -v -i warn | tee "$OUT/reference.log" ;;
    sweep) echo "== gsph bench 1M 4M 16M"; timeout ${SWEEP_S:-300} python3 -m gsph bench --backend cuda --n 1M 4M 16M \
           --steps 50 --warmup 10 --json "$OUT/bench.json" 2>&1 | grep -v -i warn | tee "$OUT/bench.log" ;;
    big) echo "== gsph bench 64M"; timeout ${BIG_S:-240} python3 -m gsph bench --backend cuda --scenes dambreak3d --n 64M \
           --steps 20 --warmup 5 --no-cpu --json "$OUT/bench64.json" 2>&1 | grep -v -i warn | tee "$OUT/bench64.log" ;;
  esac
done

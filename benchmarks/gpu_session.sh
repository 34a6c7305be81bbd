#!/usr/bin/env bash
# One GPU session's measurements (run from the repository root on a machine with a GPU; the
# device tool's wheels in .whl are installed first). Logs go to ${OUT:-out/gpu_session}.
set -u
OUT=${OUT:-out/gpu_session}; mkdir -p "$OUT"
export PYTHONUNBUFFERED=1
nvidia-smi --query-gpu=name,driver_version --format=csv,noheader | tee "$OUT/card.txt"
log() { grep -v -i "warn" | tee -a "$OUT/$1"; }
echo "== real-GPU tests"; GSPH_TEST_GPU=1 timeout 200 python3 -m pytest -q -x tests/test_gpu.py 2>&1 | tail -2 | log tests.log
echo "== dambreak3d full step, phases"; timeout 120 python3 benchmarks/bench_dambreak3d.py --dp 0.004 --steps 1000 --phases \
  --integrator predictor_corrector --json "$OUT/bench_0.004.json" 2>&1 | log bench.log
echo "== models"; timeout 260 python3 benchmarks/bench_models.py --dp 0.005 --steps 200 --json "$OUT/models.json" 2>&1 | tail -28 | log models.log
MPIEXEC=$(command -v mpiexec || find /tmp/site -name mpiexec -type f | head -1)
echo "== 1 and 2 ranks on one GPU ($MPIEXEC)"
for n in 1 2; do
  /usr/bin/time -f "ranks $n wall %e s" timeout 150 "$MPIEXEC" -n $n python3 -m gsph cases/dambreak3d.toml --backend cuda --quiet \
    --set sph.dp=0.004 --set time.max_steps=300 --set output.particles.dt=0 --out "$OUT/mpi$n" 2>&1 | grep -E "done|timing|ranks|imbalance|error" | log mpi.log
done
echo "== GPU against CPU (double), first 100 steps at dp = 0.005"; timeout 280 python3 benchmarks/bench_dambreak3d.py --dp 0.005 --steps 10 \
  --integrator predictor_corrector --compare-dp 0.005 --compare-steps 100 2>&1 | log compare.log

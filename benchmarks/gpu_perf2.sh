#!/bin/bash
# Issue 7, second performance round: the baseline tree (BASE, a copy of main) and this tree in
# one call on one card. Run from this tree's root with PYTHONPATH holding the wheels' site
# (the device tool's command line installs them into /tmp/site):
#   PART=1 BASE=../.gpu_perf2_base bash benchmarks/gpu_perf2.sh
# Logs and JSON go to $OUT (one tarball).
set -u
OUT=${OUT:-/tmp/out}
BASE=${BASE:-../.gpu_perf2_base}
PART=${PART:-1}
T_END=${T_END:-0.4}
SITE=${SITE:-/tmp/site}
export PYTHONUNBUFFERED=1
mkdir -p "$OUT/r"
HERE=$PWD
cp benchmarks/time_to_solution.py "$BASE/benchmarks/tts_phases.py"

tts() {  # tts NAME TREE ARGS...: the time-to-solution run of a tree
    local name=$1 tree=$2; shift 2
    local script=benchmarks/time_to_solution.py
    [ "$tree" = "$BASE" ] && script=benchmarks/tts_phases.py
    echo "=== $name: $tree $script $*"
    local ph=--phases
    [ "${PHASES:-1}" = 0 ] && ph=
    (cd "$tree" && PYTHONPATH=$SITE:$PWD timeout ${TTS_TIMEOUT:-400} python "$script" --dp 0.004 --backend cuda $ph \
        --json "$OUT/r/$name.json" "$@") 2>&1 | tee -a "$OUT/r/all.log"
}

date -u; nvidia-smi -L
cat COMMIT 2>/dev/null
case $PART in
1)
    tts base_v "$BASE" --integrator verlet --t-end "$T_END"
    tts new_v "$HERE" --integrator verlet --t-end "$T_END"
    tts new_v_h "$HERE" --integrator verlet --t-end "$T_END" --set 'sph.cell_size="h"'
    tts new_v_h_s25 "$HERE" --integrator verlet --t-end "$T_END" --set 'sph.cell_size="h"' --set sph.cell_skin=0.25
    tts base_pc_mem "$BASE" --integrator predictor_corrector --t-end 0.001
    tts new_pc_mem "$HERE" --integrator predictor_corrector --t-end 0.001
    (cd "$HERE" && GSPH_TEST_GPU=1 PYTHONPATH=$SITE:$PWD timeout 150 python -m pytest -q -x tests/test_gpu.py) 2>&1 | tee "$OUT/r/test_gpu.log"
    ;;
3)
    # the final call: the baseline's first 0.4 s, this tree's whole second at cfl 0.25 and 0.3
    # (SET3: the chosen --set arguments), the real-GPU tests; files straight under $OUT/r
    SET3=${SET3:-"--set 'sph.cell_size=\"h\"' --set sph.cell_skin=0.25"}
    [ -z "${SKIP_BASE:-}" ] && TTS_TIMEOUT=70 tts base_v04 "$BASE" --integrator verlet --t-end 0.4
    eval "PHASES=0 TTS_TIMEOUT=\${T1:-110} tts new_v_1s \"\$HERE\" --integrator verlet --t-end 1.0 ${SET3:-}"
    eval "PHASES=0 TTS_TIMEOUT=\${T2:-100} tts new_v_1s_cfl03 \"\$HERE\" --integrator verlet --t-end 1.0 ${SET3:-} --set time.cfl=0.3"
    [ -z "${SKIP_TESTS:-}" ] && (cd "$HERE" && GSPH_TEST_GPU=1 PYTHONPATH=$SITE:$PWD timeout 80 python -m pytest -q -x tests/test_gpu.py) 2>&1 | tail -3 | tee -a "$OUT/r/all.log"
    date -u; exit 0
    ;;
2)
    # the whole first second: the baseline, the chosen settings (SET2: --set arguments), the same
    # at GPUSPH's dt factor 0.3; numba against CUDA C; the throughput sweep with Verlet
    tts base_v_1s "$BASE" --integrator verlet --t-end 1.0
    eval "tts new_v_1s \"\$HERE\" --integrator verlet --t-end 1.0 ${SET2:-}"
    [ -n "${CFL3:-}" ] && eval "tts new_v_1s_cfl03 \"\$HERE\" --integrator verlet --t-end 1.0 ${SET2:-} --set time.cfl=0.3"
    (cd "$HERE" && PYTHONPATH=$SITE:$PWD timeout 150 python benchmarks/bench_force_reference.py --dp 0.004 --warm-steps 100 \
        --json "$OUT/r/reference.json") 2>&1 | grep -v -i warn | tail -30 | tee "$OUT/r/reference.log"
    [ -n "${SWEEP:-}" ] && (cd "$HERE" && PYTHONPATH=$SITE:$PWD timeout 240 python -m gsph bench --backend cuda --scenes dambreak3d \
        --n $SWEEP --steps 30 --warmup 10 --no-cpu --no-phases --integrator verlet ${SWEEPSET:-} --json "$OUT/r/sweep.json") 2>&1 \
        | grep -v -i warn | tail -20 | tee "$OUT/r/sweep.log"
    ;;
esac
date -u
tar -C "$OUT" -czf "$OUT/results.tgz" r && rm -rf "$OUT/r"

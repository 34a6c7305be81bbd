#!/usr/bin/env bash
# Sixth-session GPU calls, one part per call (each <= ~560 s, the machine kept warm between them).
# Run from the repository root after the device tool's wheel install:
#   PART=A bash benchmarks/gpu_session6.sh   # issues 4, 7 (and 8's precision cost): timings, card alone
#   PART=B bash benchmarks/gpu_session6.sh   # issues 8, 9: accuracy sweeps + validation runs sharing the card
#   PART=C bash benchmarks/gpu_session6.sh   # issues 3, 7: MPI overlap on one card, phases of the reference scene
#   DO="tests mpi tts" bash benchmarks/gpu_session6.sh   # any steps, in this order (step_* below)
#   PART=W DO=waves WAVE_JOBS="..." bash benchmarks/gpu_session6.sh   # wavemaker runs side by side
#   PART=D DO="disp waves" bash benchmarks/gpu_session6.sh   # the periodic dispersion runs beside wavemaker runs
# Every part writes under $OUT (default out/gpu6) and ends with one tarball gpu6_$PART.tar.gz, cut in
# 15 MiB parts (the device returns files of 16 MiB at most). Carry .whl and .data (cp -r ../shared/data .data).
set -u
PART=${PART:-A}
OUT=${OUT:-out/gpu6}; mkdir -p "$OUT/$PART"
O="$OUT/$PART"
export PYTHONUNBUFFERED=1 OMP_WAIT_POLICY=passive
# the tree's commit for run.json (the device copy's git can be stale): echo HASH > COMMIT first
[ -f COMMIT ] && export GSPH_COMMIT=$(cat COMMIT)
# the reference data (../shared does not travel): cp -r ../shared/data .data here, carry .data
[ -d .data ] && export GSPH_DATA=${GSPH_DATA:-$PWD/.data}
START=$(date +%s); END=$(( START + ${TOTAL_S:-550} ))
left() { echo $(( END - $(date +%s) )); }
lim() { local l; l=$(left); [ "$l" -gt "$1" ] && echo "$1" || echo "$(( l > 5 ? l : 5 ))"; }  # lim CAP
{ date -u; nvidia-smi --query-gpu=name,driver_version,memory.total --format=csv,noheader; cat COMMIT 2>/dev/null; } | tee "$O/card.txt"
case "$PART" in   # each part a list of steps (below); DO picks others, in its order
  A) DO=${DO:-tests tts mirror sweep precision} ;;
  B) DO=${DO:-shared} ;;
  C) DO=${DO:-phases mpi} ;;
  *) DO=${DO:-$PART} ;;
esac
TTS="python3 benchmarks/time_to_solution.py --dp 0.004 --backend cuda --integrator verlet --set sph.cell_size=\"h\" --set sph.cell_skin=0.25 --set time.cfl=0.3"

# The steps, each a function; DO names them in the order they run (a shorter call when
# machines are scarce). The kernel cache is on unless the tests in DO find it broken (or GSPH_CUDA_CACHE=0).
step_tests() {   # real-GPU correctness: CUDA against CPU, forces.nc's sums, prepared launches against numba's
  # GPU_TESTS picks some of them (default all three files)
  GSPH_TEST_GPU=1 timeout "$(lim 200)" python3 -m pytest -q -rf \
    ${GPU_TESTS:-tests/test_gpu.py tests/test_gpu_launch.py tests/test_cuda_cache.py} > "$O/gpu_tests.log" 2>&1
  echo "gpu tests rc=$?"; tail -4 "$O/gpu_tests.log"
  # the prepared launches are the default (gsph.cuda.launch); numba's again if their test fails here
  if [ -z "${GSPH_CUDA_LAUNCH:-}" ] && grep -q "FAILED tests/test_gpu_launch" "$O/gpu_tests.log"; then
    export GSPH_CUDA_LAUNCH=numba
  fi
  # the on-disk kernel cache (gsph.cuda.cache, on by default): off if a second process did not load every kernel
  if [ -z "${GSPH_CUDA_CACHE:-}" ] && grep -q "FAILED tests/test_cuda_cache" "$O/gpu_tests.log"; then
    export GSPH_CUDA_CACHE=0
  fi
  echo "launches from here: ${GSPH_CUDA_LAUNCH:-prepared}; kernel cache: ${GSPH_CUDA_CACHE:-on}" | tee -a "$O/card.txt"
}
step_tts() {     # issue 7: the whole first second of the reference scene (2.67 M particles), front and obstacle force
  timeout "$(lim ${TTS_CAP:-85})" $TTS --t-end 1.0 --json "$O/tts_1s.json" 2>&1 | grep -v -i warn | tail -3
}
step_tts_c0() {  # issue 7: the same second with GPUSPH's acoustic limit cfl h / c0 (time.acoustic_limit = "c0")
  timeout "$(lim ${TTS_CAP:-85})" $TTS --set time.acoustic_limit=\"c0\" --t-end 1.0 --json "$O/tts_1s_c0.json" 2>&1 | grep -v -i warn | tail -3
}
step_setup() {    # issue 7: the set-up with the kernel cache, a cold then a warm process (dp 0.0125, 0.05 s)
  for k in cold warm; do
    timeout "$(lim 40)" $TTS --set time.acoustic_limit=\"c0\" --dp 0.0125 --t-end 0.05 --json "$O/setup_$k.json" 2>&1 | grep -v -i warn | tail -1
  done
}
step_tts_acc() {  # issue 7: GPUSPH's acoustic limit against the double-precision predictor-corrector, dp 0.0125
  local T="python3 benchmarks/time_to_solution.py --dp 0.0125 --backend cuda --t-end 1.0"
  timeout "$(lim 60)" $T --integrator verlet --precision single --set sph.cell_size=\"h\" --set sph.cell_skin=0.25 \
    --set time.cfl=0.3 --set time.acoustic_limit=\"c0\" --json "$O/tts_0.0125_verlet_c0.json" 2>&1 | grep -v -i warn | tail -1
  timeout "$(lim 90)" $T --integrator predictor_corrector --precision double --json "$O/tts_0.0125_pc_double.json" 2>&1 | grep -v -i warn | tail -1
  python3 benchmarks/time_to_solution.py --compare "$O/tts_0.0125_verlet_c0.json" "$O/tts_0.0125_pc_double.json" 2>&1 | grep -v -i warn
}
step_mirror() {  # issue 4: the wall mirror's cost (Lennard-Jones, Monaghan-Kajtar), baseline runs between
  timeout "$(lim 140)" python3 benchmarks/bench_models.py --dp 0.005 --steps 150 \
    --only "boundary lennard_jones" "boundary monaghan_kajtar" --json "$O/models_mirror.json" > "$O/models_mirror.log" 2>&1
  tail -6 "$O/models_mirror.log"
}
step_sweep() {   # issue 7: flatness, 1M .. 64M, Verlet with the same settings
  timeout "$(lim 90)" python3 -m gsph bench --backend cuda --scenes dambreak3d --n 1M 4M 16M 64M --steps 20 --warmup 5 \
    --no-cpu --no-phases --integrator verlet --set 'sph.cell_size="h"' --set sph.cell_skin=0.25 --set time.cfl=0.3 \
    --json "$O/sweep.json" 2>&1 | grep -v -i warn | tail -8
}
step_precision() {  # issue 8: the cost of mixed and double precision (Verlet, dp 0.005)
  for p in single mixed double; do
    [ "$(left)" -gt 25 ] || break
    timeout "$(lim 55)" python3 -m gsph bench --backend cuda --scenes dambreak3d --dp 0.005 --steps 100 --warmup 10 \
      --integrator verlet --set "physics.precision=\"$p\"" --no-phases --no-cpu --json "$O/bench_verlet_$p.json" > "$O/bench_$p.log" 2>&1
    tail -2 "$O/bench_$p.log"
  done
}
step_shared() {  # issues 8, 9: the GPU rows of docs/accuracy.md and validation/gpu_session4.sh, sharing the card
  local budget=$(( $(left) - 30 ))
  ( OUT="$O/val" BUDGET=$budget bash validation/gpu_session4.sh > "$O/val.log" 2>&1 ) &
  local S="python3 -m gsph sweep --in-process --backend cuda"
  local DB="cases/dambreak2d.toml --set time.t_end=0.23 --set output.particles.dt=0.01"
  mkdir -p "$O/acc"
  ( timeout $budget $S $DB --vary sph.dp=0.0073,0.00365,0.001825,0.0009125 --vary physics.precision=single,double --out "$O/acc/dambreak2d_dp_gpu" > "$O/acc/db_dp.log" 2>&1 ) &
  ( timeout $budget $S $DB --set sph.dp=0.001825 --vary physics.diffusion=none,molteni,ferrari,fourtakas --out "$O/acc/dambreak2d_diffusion_gpu" > "$O/acc/db_diff.log" 2>&1 ) &
  ( timeout $budget $S cases/standingwave2d.toml --vary sph.dp=0.02,0.01,0.005 --vary physics.diffusion=molteni,fourtakas --out "$O/acc/standingwave2d_dp_gpu" > "$O/acc/sw.log" 2>&1 ) &
  ( timeout $budget $S cases/wavemaker2d.toml --vary sph.dp=0.03,0.015,0.0075 --out "$O/acc/wavemaker2d_dp_gpu" > "$O/acc/wm.log" 2>&1 ) &
  wait
  tail -12 "$O/val.log"; for f in "$O"/acc/*.log; do echo "== $f"; grep -v -i warn "$f" | tail -3; done
}
step_p1c0() {    # issue 9: is P1's ringing acoustic? The impact at twice the sound speed (period ~1/2, amplitude ~2x if so)
  for c in 32.8 65.6; do
    timeout "$(lim 120)" python3 validation/spheric2.py --backend cuda --dp 0.0125 --t-end 0.6 --tag "c0_$c" \
      --set "physics.c0=$c" --out "$O/p1" --quiet > "$O/p1_c0_$c.log" 2>&1; tail -2 "$O/p1_c0_$c.log"
  done
}
step_p1suspects() {  # issue 9: P1's impact spike against its suspects (dp 0.0125, to 0.6 s, ~25 s each alone)
  # fast: 0.1 ms averages, the pulse's shape (an acoustic pulse lasts ~2h/c0 and doubles with c0);
  # then the boundary model, the bed friction, the density diffusion and the probe 2 dp from the face
  local V=("fast|--set output.probes.dt=0.0001" "fast_c0_65.6|--set output.probes.dt=0.0001 --set physics.c0=65.6"
           "mdbc|--set physics.boundary=mdbc" "free_slip|--set physics.wall_slip=free_slip"
           "fourtakas|--set physics.diffusion=fourtakas" "probe2dp|--set probes.0.x=0.8495")
  for v in "${V[@]}"; do
    [ "$(left)" -gt 60 ] || { echo "p1 ${v%%|*} skipped"; continue; }
    timeout "$(lim 90)" python3 validation/spheric2.py --backend cuda --dp 0.0125 --t-end 0.6 --tag "${v%%|*}" \
      ${v#*|} --out "$O/p1" --quiet > "$O/p1_${v%%|*}.log" 2>&1; echo "p1 ${v%%|*} rc=$?"; tail -1 "$O/p1_${v%%|*}.log"
  done
}
step_long() {    # issue 9: the long validation runs side by side to one deadline (2D runs are launch-bound)
  # wave setup at H/dp = 6 (dp 0.01: the dp 0.02 and 1/64 waves decayed before they could shoal);
  # the d/25 run-ups with free-slip walls; the 3D WaveTank's 20 s
  # LONG picks some of them: "setup setup_variant setup_laminar runup runup_noslip wavetank solitary" (default: setup runup wavetank);
  # LONG_S caps their wall time;
  # SETUP_DP and RUNUP_DP set the resolutions (default 0.01 and d/25);
  # LONG_SERIAL=1 runs them one after another (a launch-bound 2D run alone: 3 sharing the card took 4x as long)
  local D=$(( $(date +%s) + $(lim ${LONG_S:-100000}) - 25 )) V="$O/val" L=" ${LONG:-setup runup wavetank} "; mkdir -p "$V"
  ser() { [ -z "${LONG_SERIAL:-}" ] || wait; }
  [[ $L == *" setup "* ]] && python3 validation/wave_setup.py --backend cuda --dp "${SETUP_DP:-0.01}" --t-end 30 --deadline "$D" \
    --out "$V" --quiet > "$V/wave_setup.log" 2>&1 &
  ser
  # "setup_variant": the same with the overrides of SETUP_SET, labelled SETUP_TAG (default: the artificial
  # viscosity alpha = 0.01 of the case before 2026-12-21, which damps the regular wave 5-6 % a wavelength at
  # any resolution; the case now uses the laminar + SPS viscosity: benchmarks/RESULTS.md, twelfth session)
  local SS=${SETUP_SET:-"--set physics.viscosity=\"artificial\" --set physics.alpha=0.01"}
  [[ $L == *" setup_variant "* ]] && python3 validation/wave_setup.py --backend cuda --dp "${SETUP_DP:-0.01}" --t-end 30 --deadline "$D" \
    $SS --tag "${SETUP_TAG:-alpha}" --out "$V" --quiet > "$V/wave_setup_variant.log" 2>&1 &
  ser
  # "setup_laminar": water's viscosity in place of alpha (validation/wavemaker.py's default since 2026-12-14)
  [[ $L == *" setup_laminar "* ]] && python3 validation/wave_setup.py --backend cuda --dp "${SETUP_DP:-0.01}" --t-end 30 --deadline "$D" \
    --set 'physics.viscosity="laminar"' --tag laminar --out "$V" --quiet > "$V/wave_setup_laminar.log" 2>&1 &
  ser
  for H in 0.1 0.3; do   # "runup": free-slip walls; "runup_noslip": the case's no-slip walls
    [[ $L == *" runup "* ]] && python3 validation/solitary_runup.py --backend cuda --dp "${RUNUP_DP:-0.04}" --H $H --tag free_slip \
      --set physics.wall_slip=free_slip --deadline "$D" --out "$V" --quiet > "$V/runup_$H.log" 2>&1 &
    ser
    [[ $L == *" runup_noslip "* ]] && python3 validation/solitary_runup.py --backend cuda --dp "${RUNUP_DP:-0.04}" --H $H \
      --deadline "$D" --out "$V" --quiet > "$V/runup_noslip_$H.log" 2>&1 &
    ser
  done
  [[ $L == *" wavetank "* ]] && python3 validation/gpusph_waves.py --backend cuda --case wavetank --dp 0.03 --t-end 20 \
    --set output.mean.spin_up=10.0 --set output.particles.dt=0.0 --deadline "$D" --out "$V" --quiet > "$V/wavetank.log" 2>&1 &
  ser
  [[ $L == *" solitary "* ]] && python3 validation/gpusph_waves.py --backend cuda --case solitarywave --dp 0.02 --t-end 8 \
    --set output.particles.dt=0.0 --deadline "$D" --out "$V" --quiet > "$V/solitarywave.log" 2>&1 &
  ser
  wait
  for f in "$V"/*.log; do echo "== $f"; grep -v -i warn "$f" | tail -2; done
}
step_damping() {  # issue 9: the waves' damping floor against resolution (2D runs side by side, DAMP_S caps them)
  # The five runs time-share the card: they need about 8 min together (the 300 s of 2026-12-14 ended them all
  # at 90 % of their time); DAMP_N, DAMP_SW_DP pick fewer.
  # the regular wave (piston, kh 1, H/d 0.2, three wavelengths) at d/40 (H/dp 8; the CPU covered d/12-d/24)
  # with the wave settings, with water's viscosity for alpha, and with water's viscosity and the MLS density
  # re-initialisation for the density diffusion (the least damped at d/12); the standing wave (A = 0.02 m) at
  # dp 0.005 and 0.0025 (A/dp 4 and 8; the CPU: dp 0.02) with water's viscosity, and the tank at rest at
  # dp 0.005 (energy.nc: the noise that grows from the initial lattice).
  local cap=$(lim ${DAMP_S:-420}) D="$O/damp" W="--kinds piston --kh 1 --wavelengths 3 --backend cuda --quiet"
  local SW="cases/standingwave2d.toml --backend cuda --in-process --set sph.h_over_dp=1.7 --set physics.alpha=0.01
    --set physics.diffusion=\"fourtakas\" --set time.t_end=3.5 --set output.particles.dt=0.0 --set output.energy.dt=0.01
    --set physics.viscosity=\"laminar\""
  local N=${DAMP_N:-40}
  mkdir -p "$D"
  timeout $cap python3 validation/wavemaker.py $W --n $N --set 'physics.viscosity="artificial"' --out "$D/base" > "$D/wm_n$N.log" 2>&1 &
  timeout $cap python3 validation/wavemaker.py $W --n $N --set 'physics.viscosity="laminar"' --out "$D/laminar" \
    > "$D/wm_laminar_n$N.log" 2>&1 &
  timeout $cap python3 validation/wavemaker.py $W --n $N --set 'physics.viscosity="laminar"' --set 'physics.diffusion="none"' \
    --set 'physics.density_reinit="mls"' --out "$D/laminar_mls" > "$D/wm_laminar_mls_n$N.log" 2>&1 &
  timeout $cap python3 -m gsph sweep $SW --vary sph.dp=${DAMP_SW_DP:-0.005,0.0025} --out "$D/sw_laminar" > "$D/sw_laminar.log" 2>&1 &
  timeout $cap python3 -m gsph sweep $SW --set geometry.1.rotation.angle_deg=0.0 --reference none --vary sph.dp=0.005 \
    --out "$D/sw_rest" > "$D/sw_rest.log" 2>&1 &
  wait
  for f in "$D"/*.log; do echo "== $f"; grep -v -i warn "$f" | tail -2; done
}
step_flume() {   # issue 9: the regular waves on the flume whose back wall clears the paddle's stroke (commit f5303e5)
  # d/80 piston kh 1 (3 wavelengths; before f5303e5 the stroke ran into the wall: 2 a0/H 0.786) at h 1.7 and 2.2 dp,
  # side by side (~100 s each alone on an H200); then the kh sweep (piston and flap, kh 0.5-3) at FLUME_N
  # (default 40) with the wave cases' h 1.7 dp and with h 2.2 dp, two processes at a time, in the analysis
  # window of commit 64539a3 (after the ramp's 2 omega transient). On the CPU (2026-12-22) that window
  # meets both targets at d/16 for kh 2-3, but piston kh 3 at d/24 is 4 % long and 10 % low (not settled):
  # d/40 says whether it converges.
  local V="$O/flume" cap n=${FLUME_N:-40}; mkdir -p "$V"; cap=$(lim ${FLUME_S:-300})
  local W="validation/wavemaker.py --backend cuda --quiet --out $V"
  timeout $cap python3 $W --kinds piston --kh 1 --n 80 --wavelengths 3 > "$V/n80_h1.7.log" 2>&1 &
  timeout $cap python3 $W --kinds piston --kh 1 --n 80 --wavelengths 3 --set sph.h_over_dp=2.2 > "$V/n80_h2.2.log" 2>&1 &
  wait
  for h in 1.7 2.2; do
    cap=$(lim ${FLUME_S:-300})
    for kind in piston flap; do
      timeout $cap python3 $W --kinds $kind --n $n --set sph.h_over_dp=$h > "$V/n${n}_h${h}_$kind.log" 2>&1 &
    done
    wait
  done
  for f in "$V"/*.log; do echo "== $f"; grep -v -i warn "$f" | tail -2; done
  python3 validation/report.py "$V" --doc "$V/validation.md" > "$V/report.log" 2>&1 || tail -3 "$V/report.log"
}
step_waves() {   # issue 9: many single regular-wave runs side by side (2D runs are launch-bound, so WAVE_P of
  # them share the card), one validation/wavemaker.py run a line of WAVE_JOBS (its arguments; "--out X" puts it
  # elsewhere than $O/waves), in that order. Each stops at the call's end with a checkpoint
  # (run.wall_time_limit), so what it reached comes back and the report marks it stopped. The card
  # time-slices between processes: seven at a time gave each run a fifth of the steps/s of two at a
  # time (RESULTS.md, seventeenth session), so WAVE_P defaults to 2.
  local V="$O/waves"; mkdir -p "$V"
  # the default: what the twenty-first session left open, the flume at h = 2.2 dp from d/60 on (the
  # periodic standing wave's own dispersion at d/80 is -1.5 % in k at h 1.7 dp, -0.13 % at 2.2 dp;
  # benchmarks/RESULTS.md, twenty-first session): the gentle kh 3 wave (with mean.nc in its settled
  # window), the case's kh 3 and kh 2 heights: about 2-3 calls, each given its lines with WAVE_JOBS
  local M="--set output.fields.x=[0.5,1.5,0.02] --set output.fields.y=[0.1,0.245,0.005] --set output.mean.spin_up=8.3612 --set output.mean.period=0.5805388"
  local jobs=${WAVE_JOBS:-"--kinds piston --kh 3 --n 80 --height 0.06 --set sph.h_over_dp=2.2 --set time.t_end=12.0 $M
--kinds flap --kh 3 --n 80 --height 0.06 --set sph.h_over_dp=2.2 --set time.t_end=12.0
--kinds piston --kh 3 --n 60 --height 0.06 --set sph.h_over_dp=2.2 --set time.t_end=12.0
--kinds flap --kh 3 --n 60 --height 0.06 --set sph.h_over_dp=2.2 --set time.t_end=12.0
--kinds piston --kh 3 --n 80 --set sph.h_over_dp=2.2
--kinds flap --kh 3 --n 80 --set sph.h_over_dp=2.2
--kinds piston --kh 2 --n 80 --set sph.h_over_dp=2.2"}
  export END V
  printf '%s\n' "$jobs" | nl -w2 -s' ' | xargs -P "${WAVE_P:-2}" -L 1 bash -c '
    i=$1; shift; l=$(( END - $(date +%s) - 30 )); [ $l -gt 20 ] || { echo "waves: no time for job $i: $*"; exit 0; }
    case " $* " in *" --out "*) o=() ;; *) o=(--out "$V") ;; esac
    timeout $(( l + 20 )) python3 validation/wavemaker.py --backend cuda --quiet "${o[@]}" "$@" \
      --set run.wall_time_limit=$l > "$V/job$i.log" 2>&1
    echo "waves job $i rc=$? ($*): $(grep -v -i warn "$V/job$i.log" | tail -1)"' _
  python3 validation/report.py "$V" --doc "$V/validation.md" > "$V/report.log" 2>&1 || tail -3 "$V/report.log"
  # every run's fit from each window start (has it settled?), in the call's output too
  local runs=() r
  for r in $(find "$V" -name run.json -path '*wavemaker*' -printf '%h\n' | sort); do [ -f "$r/transect.nc" ] && runs+=("$r"); done
  [ ${#runs[@]} -gt 0 ] && python3 validation/wavemaker.py --slide "${runs[@]}" > "$V/slide.txt" 2>&1; tail -40 "$V/slide.txt"
}
step_disp() {    # issue 9: the scheme's own dispersion (validation/dispersion.py: periodic standing waves, no walls
  # or paddle) at the flume runs' resolutions, in the background while the steps after it run (the card
  # time-slices; the call's end waits for it). DISP_JOBS: one line of dispersion.py arguments a process
  # (default: h = 2.2 dp at d/60 and d/120, H/d 0.06 and 0.12, whether its +0.07 % at d/80 holds; the
  # h 1.7 dp rows, d/24-d/120, are in benchmarks/RESULTS.md, twentieth and twenty-first sessions).
  local V="$O/disp"; mkdir -p "$V"
  local jobs=${DISP_JOBS:-"--kh 3 --n 60,120 --height 0.06 --set sph.h_over_dp=2.2
--kh 3 --n 120 --height 0.12 --set sph.h_over_dp=2.2"}
  local i=0 a
  while IFS= read -r a; do
    i=$((i + 1)); [ -n "$a" ] || continue
    ( timeout $(( $(left) - 25 )) python3 validation/dispersion.py --backend cuda --quiet --out "$V" $a \
        > "$V/disp$i.log" 2>&1; echo "disp job $i rc=$? ($a)"; grep -v -i warn "$V/disp$i.log" | tail -12 ) &
  done <<< "$jobs"
}
step_p1fine() {  # issue 9: P1 at dp 0.008 to 0.6 s with free-slip walls (the thin front's bed friction)
  timeout "$(lim 300)" python3 validation/spheric2.py --backend cuda --dp 0.008 --t-end 0.6 --tag free_slip \
    --set physics.wall_slip=free_slip --out "$O/p1" --quiet > "$O/p1_fine_free_slip.log" 2>&1
  echo "p1fine rc=$?"; tail -2 "$O/p1_fine_free_slip.log"
}
step_spheric6() {  # issue 9: SPHERIC test 2's 6 s at dp 0.0125 with free-slip walls (H1-H4, P1-P8; ~250 s alone)
  timeout "$(lim 420)" python3 validation/spheric2.py --backend cuda --dp "${SPHERIC_DP:-0.0125}" --tag free_slip \
    --set physics.wall_slip=free_slip --out "$O/p1" --quiet > "$O/spheric6_free_slip.log" 2>&1
  echo "spheric6 rc=$?"; tail -2 "$O/spheric6_free_slip.log"
}
step_runup_nb() {  # issue 9: non-breaking solitary run-up (H/d < 0.030 on 1:19.85): Synolakis' law itself
  # RUNUP_NB_H (default 0.0185, the NOAA benchmark's wave) at RUNUP_NB_DP (default d/50: R ~ 4 dp), one at a
  # time (launch-bound 2D runs), for each of RUNUP_NB_WALLS (default "no_slip free_slip"); RUNUP_NB_SET adds
  # overrides (e.g. --set physics.viscosity=\"laminar\"), RUNUP_NB_TAG labels them
  local V="$O/val" D=$(( $(date +%s) + $(lim ${RUNUP_NB_S:-100000}) - 25 )) w tag; mkdir -p "$V"
  for H in ${RUNUP_NB_H:-0.0185}; do
    for w in ${RUNUP_NB_WALLS:-no_slip free_slip}; do
      tag=${RUNUP_NB_TAG:-}; [ "$w" = no_slip ] || tag=${tag:+${tag}_}$w
      python3 validation/solitary_runup.py --backend cuda --dp "${RUNUP_NB_DP:-0.02}" --H $H ${tag:+--tag $tag} \
        --set physics.wall_slip=$w ${RUNUP_NB_SET:-} --deadline "$D" --out "$V" --quiet > "$V/runup_nb_${w}_${tag}_$H.log" 2>&1
    done
  done
  for f in "$V"/runup_nb_*.log; do echo "== $f"; grep -v -i warn "$f" | tail -2; done
}
step_fine() {  # issue 9: runs longer than one call (<= 600 s), continued from their checkpoints call after call
  # in out/persist (ignored, so kept between the calls of one warm machine; a fresh machine starts them again).
  # FINE picks: "spheric008" (SPHERIC test 2's 6 s at dp 0.008, the case as it is (free-slip walls since
  # 2026-12-22), ~750 s on an H100) and
  # "runup167" (the non-breaking run-up H/d 0.03 at d/167, H/dp 5, c0 20 m/s: ~600 k particles, ~320 k steps).
  # What each has reached comes back every call (without checkpoints and particles). Leave a finished
  # run out of FINE: --restart starts a finished run again.
  local P=out/persist left_s; mkdir -p "$P" "$O/fine"
  for f in ${FINE:-spheric008}; do
    left_s=$(( $(left) - 25 )); [ "$left_s" -gt 60 ] || { echo "fine $f skipped: ${left_s} s left"; continue; }
    case $f in
      spheric008) python3 validation/spheric2.py --backend cuda --dp 0.008 \
                    --wall-time-limit "$left_s" --restart --out "$P" --quiet > "$O/fine_$f.log" 2>&1 ;;
      runup167) python3 validation/solitary_runup.py --backend cuda --dp 0.006 --H 0.03 --set physics.c0=20.0 --tag c20 \
                  --deadline $(( $(date +%s) + left_s )) --restart --out "$P" --quiet > "$O/fine_$f.log" 2>&1 ;;
      *) echo "fine: unknown run $f (allowed: spheric008 runup167)"; continue ;;
    esac
    echo "fine $f rc=$?"; grep -v -i warn "$O/fine_$f.log" | tail -2
  done
  tar cf - --exclude checkpoint --exclude particles -C "$P" . | tar xf - -C "$O/fine"
}
step_sweepmem() {  # gsph sweep's device_bytes on a card (this process's live numba allocations): two sizes
  timeout "$(lim 90)" python3 -m gsph sweep cases/standingwave2d.toml --backend cuda --in-process --set time.t_end=0.05 \
    --set output.particles.dt=0.0 --vary sph.dp=0.01,0.005 --out "$O/sweepmem" > "$O/sweepmem.log" 2>&1
  echo "sweepmem rc=$?"; python3 -c "import json,glob; [print(r['dp'], r['n_particles'], r['device_bytes'], r['status'])
    for r in (json.load(open(f)) for f in sorted(glob.glob('$O/sweepmem/run_*/sweep_run.json')))]"
}
step_phases() {  # issue 7: every pass timed on the first 0.4 s of the reference scene
  timeout "$(lim 60)" $TTS --t-end 0.4 --phases --json "$O/tts_04_phases.json" 2>&1 | grep -v -i warn | tail -3
}
step_mpi() {     # issue 3: halo and migration share, overlap off/on, 2 ranks on one card (cells of 2h)
  OUT="$O/mpi" STEPS=${STEPS:-200} CELLS="2h" RUN_TIMEOUT=$(( ($(left) - 20) / 3 )) bash benchmarks/mpi_overlap.sh 2>&1 | tail -8
}

step_antuono() {  # issue 9: Antuono's diffusion against Fourtakas' on the regular wave (piston kh 1, three
  # wavelengths, water's viscosity) at d/ANTUONO_N (default "24 40"), one run at a time; its cost per step
  # on the 3D dam break (bench_models: the two variants with baselines between)
  local V="$O/antuono"; mkdir -p "$V"
  timeout "$(lim 120)" python3 benchmarks/bench_models.py --dp 0.005 --steps 150 \
    --only "diffusion fourtakas" "diffusion antuono" --json "$O/models_antuono.json" > "$O/models_antuono.log" 2>&1
  tail -6 "$O/models_antuono.log"
  for n in ${ANTUONO_N:-24 40}; do
    for dif in fourtakas antuono; do
      [ "$(left)" -gt 60 ] || { echo "antuono: no time for n=$n $dif"; continue; }
      timeout "$(lim 200)" python3 validation/wavemaker.py --backend cuda --kinds piston --kh 1 --n "$n" --wavelengths 3 \
        --set "physics.diffusion=\"$dif\"" --out "$V/$dif" --quiet > "$V/${dif}_n$n.log" 2>&1
      echo "antuono n=$n $dif rc=$?"; grep -v -i warn "$V/${dif}_n$n.log" | tail -1
    done
  done
}

# the image's own MPI (issue 3: CUDA-aware?) before our mpich wheel shadows it
{ env -u PYTHONPATH /usr/bin/python3 -c "from mpi4py import MPI; print(MPI.Get_library_version())";
  which ompi_info mpichversion mpirun; ompi_info --parsable --all 2>/dev/null | grep -i "cuda_support"; } > "$O/mpi.txt" 2>&1
for st in $DO; do
  [ "$(left)" -gt 20 ] || { echo "no time left for $st"; continue; }
  declare -F "step_$st" > /dev/null || { echo "unknown step $st (allowed: $(declare -F | sed -n 's/.*step_//p' | tr '\n' ' '))"; continue; }
  echo "== $st ($(left) s left)"; "step_$st"
done

wait   # background steps (disp)
rm -rf "$O"/*/*/particles "$O"/*/*/*/particles "$O"/*/*/checkpoint "$O"/*/*/*/checkpoint "$O"/mpi/*/particles "$O"/mpi/*/checkpoint
# what comes back from the device: at most 8 files of 16 MiB (64 MiB in all); a 51 MB tarball
# (18:27 UTC, session 7) came back as nothing. Snapshots go first, then the tarball is cut in
# 15 MiB parts (cat gpu6_X.tar.gz.part-* | tar xz).
rm -f "$O"/val/validation_gpu4.tar.gz   # the same files again
find "$O" \( -name 'particles_*.nc' -o -name 'fields*.nc' -o -name '*.vtu' -o -name '*.vtk' \) -size +1M -delete 2>/dev/null
T=$(mktemp -d); tar czf "$T/gpu6_$PART.tar.gz" --exclude particles --exclude checkpoint --exclude '*.nc.part' -C "$O" . \
  && rm -rf "${O:?}" && mkdir -p "$OUT" && split -b 15M -d -a 1 "$T/gpu6_$PART.tar.gz" "$OUT/gpu6_$PART.tar.gz.part-"
[ "$(ls "$OUT"/gpu6_"$PART".tar.gz.part-* | wc -l)" -le 4 ] || echo "WARNING: more than 4 parts (60 MiB): the rest will not come back"
ls -la "$OUT"; echo "== part $PART done after $(( $(date +%s) - START )) s"

#!/usr/bin/env bash
# Each GPUSPH case at its documented resolution for 1 s of physical time on one GPU (issue 5):
# particles, steps, particle-steps/s, wall time, and one picture (particles coloured by speed at
# t = 1 s). Run from the repository root after the device tool's wheel install. Everything that
# comes back is in ${OUT:-out/gpusph_cases}/gpusph_cases.tar.gz (logs, summary.md, PNGs); the
# particle files are deleted.
set -u
OUT=${OUT:-out/gpusph_cases}; mkdir -p "$OUT/pics" "$OUT/logs"
export PYTHONUNBUFFERED=1 OMP_WAIT_POLICY=passive
START=$(date +%s); END=$(( START + ${TOTAL_S:-540} ))
nvidia-smi --query-gpu=name,driver_version --format=csv,noheader | tee "$OUT/card.txt"
# case and dp (CASES.md: dambreak3d 0.025 coarse to 0.005; the others one documented dp)
RUNS=${RUNS:-"dambreak3d:0.005 dambreak_gate:0.0125 dambreak_objects:0.015 openchannel:0.02 solitarywave:0.01 testtopo:0.05 wavetank:0.015625"}
echo "| case | dp (m) | particles | steps to 1 s | wall (s) | particle-steps/s | first step (s) |" > "$OUT/summary.md"
echo "|---|---|---|---|---|---|---|" >> "$OUT/summary.md"
for r in $RUNS; do c=${r%%:*}; dp=${r##*:}; d="$OUT/run_$c"
  left=$(( END - $(date +%s) - 20 )); [ "$left" -lt 30 ] && { echo "$c: no time left"; continue; }
  timeout $left python3 -m gsph cases/$c.toml --backend ${BACKEND:-cuda} --quiet --set sph.dp=$dp --set time.t_end=1.0 \
    --set output.particles.dt=1.0 --set checkpoint.at_end=false --out "$d" > "$OUT/logs/$c.log" 2>&1
  rc=$?; grep -E "particles \(|done:|timing|error|Error" "$OUT/logs/$c.log" | grep -v -i warn | cut -c1-400
  python3 - "$OUT/logs/$c.log" "$c" "$dp" "$rc" >> "$OUT/summary.md" <<'PY'
import re, sys
log, case, dp, rc = open(sys.argv[1]).read(), sys.argv[2], sys.argv[3], sys.argv[4]
n = re.search(r": (\d+) particles \(", log); done = re.search(r"done: t = ([\d.e+-]+) s in (\d+) steps, wall ([\d.]+) s \(first step incl. compilation ([\d.]+) s\).*?([\d.e+-]+) particle-steps/s", log)
if done: print(f"| {case} | {dp} | {n.group(1) if n else '?'} | {done.group(2)} | {done.group(3)} | {float(done.group(5)):.3g} | {done.group(4)} |")
else: print(f"| {case} | {dp} | {n.group(1) if n else '?'} | not finished (exit {rc}) | | | |")
PY
  last=$(ls "$d"/particles/particles_*.nc 2>/dev/null | tail -1)
  [ -n "$last" ] && python3 -m gsph plot "$last" --color speed -o "$OUT/pics/$c.png" --dpi 110 > /dev/null 2>&1
  rm -rf "$d/particles" "$d/checkpoint"
done
cat "$OUT/summary.md"
T=$(mktemp -d); tar czf "$T/gpusph_cases.tar.gz" -C "$OUT" . && rm -rf "${OUT:?}"/* && mv "$T/gpusph_cases.tar.gz" "$OUT/"
echo "== done after $(( $(date +%s) - START )) s"

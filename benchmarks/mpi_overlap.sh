#!/usr/bin/env bash
# Issue 3: the halo refresh overlapped with the force pass (decomp.overlap), on one GPU shared by
# two ranks (mpirun -n 2), dambreak3d at dp = 0.004 (2.7 M particles), predictor-corrector (its
# second force pass is the one a refresh precedes). Run from the repository root after the
# device tool's wheel install (mpi4py and mpich from the wheels):
#   bash benchmarks/mpi_overlap.sh            # ~6 min on an H100
# Per run, rank 0's lines: the MPI layout, the end summary (steps/s without the first step) and
# the timing summary (the halo and migration wall as a fraction of the run). One rank first as
# the reference. Knobs: DP (0.004), STEPS (400), CELLS ("2h h"), BACKEND (cuda), OUT (out/mpi_overlap).
set -u
OUT=${OUT:-out/mpi_overlap}; mkdir -p "$OUT"
DP=${DP:-0.004}; STEPS=${STEPS:-400}; CELLS=${CELLS:-2h h}; BACKEND=${BACKEND:-cuda}
export PYTHONUNBUFFERED=1 OMP_WAIT_POLICY=passive
# The launcher and the library mpi4py loads must be one MPI: on the device image mpi4py's wheel
# found the system's Open MPI while MPICH's mpiexec (from the wheel) started the ranks, and each
# process ran the whole case alone (gsph now refuses that). Try, in order, until `-n 2` gives
# mpi4py a world of 2 ranks: the MPICH wheel's hydra with mpi4py pointed at its libmpi; the same
# over libfabric's TCP provider; the system's mpirun (Open MPI, root allowed) with the MPI
# mpi4py finds by itself. Every attempt's log goes to $OUT/mpi_check.log.
WHEEL_MPIEXEC=$(command -v mpiexec || find /tmp/site -name mpiexec -type f | head -1)
# The interpreter by its absolute path: Open MPI's mpirun, called as /usr/bin/mpirun, puts /usr/bin
# first on the ranks' PATH, and there python3 is the system's, without the image's packages.
PY=$(command -v python3)
SYS_MPIRUN=$(PATH=$(echo "$PATH" | tr ':' '\n' | grep -v '^/tmp/site' | paste -sd:) command -v mpirun || true)
: > "$OUT/mpi_check.log"
MPIEXEC=""
try_launcher() {  # try_launcher NAME LAUNCHER [VAR=VALUE ...]: exports the vars if it works
    local name=$1 launcher=$2; shift 2
    [ -n "$launcher" ] || return 1
    echo "== $name: $launcher $*" >> "$OUT/mpi_check.log"
    if env "$@" timeout 60 "$launcher" -n 2 "$PY" -c "from mpi4py import MPI; assert MPI.COMM_WORLD.Get_size() == 2, MPI.Get_library_version()[:80]" >> "$OUT/mpi_check.log" 2>&1; then
        for kv in "$@"; do export "$kv"; done
        MPIEXEC=$launcher; echo "launcher: $name" | tee -a "$OUT/mpi_check.log"; return 0
    fi
    return 1
}
LIBMPI_NEXT=$(readlink -f "$(dirname "${WHEEL_MPIEXEC:-/x}")/../lib/libmpi.so.12" 2>/dev/null)
[ -f "$LIBMPI_NEXT" ] || LIBMPI_NEXT=$(find /tmp/site -name 'libmpi.so.12*' | head -1)
# pip --target may leave the wheel's data files (lib/libmpi.so.12) behind: take it from the wheel
if [ ! -f "$LIBMPI_NEXT" ] && ls .whl/mpich-*.whl > /dev/null 2>&1; then
    LIBMPI_NEXT=$("$PY" - .whl/mpich-*.whl <<'PYEOF'
import os, sys, zipfile
z = zipfile.ZipFile(sys.argv[1])   # the whole lib/ tree: libmpi loads lib/mpich/* by rpath
for n in z.namelist():
    if "/data/lib/" in n and not n.endswith("/"):
        z.extract(n, "/tmp/mpich_lib")
print(next(os.path.join(d, "libmpi.so.12") for d, _, f in os.walk("/tmp/mpich_lib") if "libmpi.so.12" in f))
PYEOF
)
fi
try_launcher "mpich wheel" "$WHEEL_MPIEXEC" MPI4PY_LIBMPI="$LIBMPI_NEXT" \
 || try_launcher "mpich wheel, tcp" "$WHEEL_MPIEXEC" MPI4PY_LIBMPI="$LIBMPI_NEXT" FI_PROVIDER=tcp \
 || try_launcher "system mpirun" "$SYS_MPIRUN" OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMPI_MCA_rmaps_base_oversubscribe=1 \
 || { echo "mpi_overlap: no launcher gave mpi4py a world of 2 ranks:"; tail -40 "$OUT/mpi_check.log"; } | tee -a "$OUT/summary.log"
[ -n "$MPIEXEC" ] || exit 1
nvidia-smi --query-gpu=name,driver_version,memory.total --format=csv,noheader 2>/dev/null | tee "$OUT/card.txt"
echo "mpiexec: $MPIEXEC; python: $PY; mpi4py's MPI: $("$PY" -c 'from mpi4py import MPI; print(MPI.Get_library_version().splitlines()[0])'); dp = $DP, $STEPS steps" | tee -a "$OUT/card.txt"
run() {  # run NAME NRANKS SETTINGS...
    local name=$1 n=$2; shift 2
    local sets=(); for s in "$@"; do sets+=(--set "$s"); done
    echo "== $name: $n rank(s) $*" | tee -a "$OUT/summary.log"
    /usr/bin/time -f "$name wall %e s" timeout ${RUN_TIMEOUT:-200} "$MPIEXEC" -n "$n" "$PY" -m gsph cases/dambreak3d.toml \
        --backend $BACKEND --quiet --set sph.dp=$DP --set time.max_steps=$STEPS --set output.particles.dt=0 \
        --set 'time.integrator="predictor_corrector"' "${sets[@]}" --out "$OUT/$name" > "$OUT/$name.log" 2>&1
    grep -E "MPI:|done|timing|error|Error" "$OUT/$name.log" | tee -a "$OUT/summary.log"
    tail -1 "$OUT/$name.log" | grep -q wall && tail -1 "$OUT/$name.log" | tee -a "$OUT/summary.log"
}
for cells in $CELLS; do
    run "one_rank_$cells" 1 "sph.cell_size=\"$cells\""
    for overlap in false true; do
        run "two_ranks_${cells}_overlap_$overlap" 2 "sph.cell_size=\"$cells\"" "decomp.overlap=$overlap"
    done
done
# one line per run: steps/s and the halo / migration share of rank 0's wall after the first step
python3 - "$OUT/summary.log" <<'EOF' | tee "$OUT/table.txt"
import re, sys
name = None
print(f"{'run':36s} {'steps/s':>8s} {'halo %':>7s} {'migration %':>11s} {'forces %':>8s}")
for line in open(sys.argv[1]):
    if line.startswith("== "):
        name = line[3:].split(":")[0]
    m = re.search(r"([\d.]+) steps/s,", line)
    if m and name:
        sps = float(m.group(1))
    # the shares after the first step (its compilation and first exchanges left out)
    t = re.search(r"timing after the first step .*", line)
    if t and name:
        share = {k: v for k, v in re.findall(r"(\w+) [\d.]+ s \((\d+)%\)", line)}
        print(f"{name:36s} {sps:8.2f} {share.get('halo', '-'):>7s} {share.get('migration', '-'):>11s} {share.get('forces', '-'):>8s}")
EOF

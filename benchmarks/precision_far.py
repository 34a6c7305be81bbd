"""float32 far from the origin (issue 8, docs/stability.md): what goes wrong and what each
precision costs.

    python benchmarks/precision_far.py measure   # the far tank: lost increments, the force pass
    python benchmarks/precision_far.py cost      # CPU cost of single, mixed, double (1 thread)

measure: the 0.2 x 0.1 m still-water tank (dp = 0.02) of tests/test_stability.py at x0 = 0 and
200 m (10 000 dp), 2000 steps: per step, the fraction of fluid particles whose x increment
0.5 dt (v^n + v^n+1) was rounded away, and sum |dx - v dt| / sum |v dt|; then the force pass on
the same float32 geometry at 200 m and shifted exactly to 0 m.
cost: cases/dambreak2d.toml at dp = a/40 (4 658 particles), 200 steps after 10 of warm-up, five
interleaved repeats, the best of each; the force pass alone (20 repeats).
"""

import math
import os
import sys
import time
import tomllib
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

os.environ.setdefault("NUMBA_NUM_THREADS", "1")
os.environ.setdefault("OMP_WAIT_POLICY", "passive")

import numpy as np  # noqa: E402


def measure():
    from gsph.case import case_from_dict
    from gsph.simulation import Simulation
    from gsph.backend import CPU

    def far(x0, precision, steps):
        return case_from_dict({
            "schema_version": 1, "case": {"name": "far"}, "domain": {"dim": 2},
            "tank": {"lo": [x0, 0], "hi": [x0 + 0.2, 0.15]}, "fluid": [{"lo": [x0, 0], "hi": [x0 + 0.2, 0.1]}],
            "sph": {"dp": 0.02}, "time": {"t_end": 1e6, "max_steps": steps}, "physics": {"precision": precision},
            "output": {"progress_interval": 0}})

    class Inc:
        """per step: the increments x_new - x_old against 0.5 dt (v_old + v_new) (predictor-corrector)"""
        def __init__(s): s.rows = []
        def start(s, sim): pass
        def before_step(s, sim):
            h = sim.host_state(); s.x = h.posm[:, :2].astype(np.float64); s.v = h.velr[:, :2].astype(np.float64); s.pid = h.pid.copy()
        def after_step(s, sim):
            h = sim.host_state()
            o = np.argsort(s.pid); o2 = np.argsort(h.pid)
            f = (h.kind[o2] == 0)
            dx = h.posm[o2, :2].astype(np.float64) - s.x[o]
            want = 0.5 * sim.dt * (s.v[o] + h.velr[o2, :2].astype(np.float64))
            dx, want = dx[f], want[f]
            dx, want = dx[:, 0], want[:, 0]     # along x (the coordinate at 200 m)
            nz = np.abs(want) > 0
            s.rows.append((sim.step, np.mean(dx[nz] == 0), np.abs(want).max(), np.sum(np.abs(dx - want)) / max(np.sum(np.abs(want)), 1e-300)))
        def finish(s, sim): pass

    for x0, prec in ((0.0, "single"), (200.0, "single"), (200.0, "mixed")):
        sim = Simulation(far(x0, prec, 2000), backend=CPU(), write_output=False, log=lambda m: None)
        inc = Inc(); sim.callbacks.append(inc)
        sim.run(progress=False)
        r = np.array(inc.rows)
        for lo, hi in ((0, 100), (100, 1000), (1000, 2000)):
            q = r[lo:hi]
            print(f"{prec} x0 = {x0:g} m, steps {lo}-{hi}: increments rounded to zero {100*q[:,1].mean():.1f}%, "
                  f"max |v dt| {q[:,2].max():.2e} m, sum |dx - v dt| / sum |v dt| = {q[:,3].mean():.3f}")
        print("  ulp of x:", np.spacing(np.float32(x0 + 0.1)), "dt mean", sim.stats.dt_sum / sim.stats.steps, "final max |v|/sqrt(gH)", sim.stats.mach * sim.c0 / math.sqrt(9.81 * 0.1))

    # the force pass on the same float32 geometry at 200 m and shifted to 0 (the shift x - 200 is exact in float32)
    sims = {}
    for x0 in (200.0, 0.0):
        sims[x0] = Simulation(far(x0, "single", 1), backend=CPU(), write_output=False, log=lambda m: None)
    a, b = sims[200.0], sims[0.0]
    st = a.scene.state
    pos = st.posm.copy()
    shifted = pos.copy(); shifted[:, 0] = pos[:, 0] - np.float32(200.0)
    assert np.all(shifted[:, 0] + np.float32(200.0) == pos[:, 0])
    ref = b.scene.state.posm
    print("float32 lattice at 200 m against the same lattice at 0: max |dx| =", np.abs(shifted[:, 0].astype(np.float64) - ref[:, 0]).max(), "m")
    for s, p in ((a, pos), (b, shifted)):
        s.ws.state.posm[:] = p
        s.sort(force=True)
        s.forces(s.ws.state.posm, s.ws.state.velr, s.ws.state.acc)
    def by_id(s):
        h = s.host_state(); o = np.argsort(h.pid); return h.acc[o].astype(np.float64)
    da, db = by_id(a), by_id(b)
    print("force pass, same float32 geometry at 200 m vs at 0: max |a diff| / max |a| =", np.abs(da - db).max() / np.abs(db).max())


def cost():
    from gsph.backend import CPU
    from gsph.bench import CASES_DIR, _dambreak2d_a
    from gsph.case import load_case
    from gsph.simulation import Simulation
    text = tomllib.loads((CASES_DIR / "dambreak2d.toml").read_text())
    a = _dambreak2d_a(text)
    sims = {}
    for prec in ("single", "mixed", "double"):
        case = load_case(CASES_DIR / "dambreak2d.toml", [f"sph.dp={a / 40!r}", "time.t_end=100.0", f'physics.precision="{prec}"'])
        sim = Simulation(case, backend=CPU(), write_output=False, log=lambda m: None)
        sim.integrator.start(sim)
        for _ in range(10):
            sim.advance()
        sims[prec] = sim
    best = {p: [] for p in sims}
    force = {p: [] for p in sims}
    for rep in range(5):
        for p, sim in sims.items():
            t0 = time.perf_counter()
            for _ in range(200):
                sim.advance()
            best[p].append(time.perf_counter() - t0)
            ws = sim.ws
            t0 = time.perf_counter()
            for _ in range(20):
                sim.kernels.forces(ws, ws.state.posm, ws.state.velr, ws.state.acc)
            force[p].append((time.perf_counter() - t0) / 20)
    n = sims["single"].ws.n
    from gsph.bench import workspace_bytes
    for p in sims:
        w = min(best[p]); f = min(force[p])
        print(f"{p}: N={n}, {1e3 * w / 200:.2f} ms/step, {n * 200 / w:.3e} particle-steps/s, force pass {1e3 * f:.2f} ms, "
              f"workspace {workspace_bytes(sims[p].ws) / n:.0f} B/particle, ratio to single {w / min(best['single']):.3f} (force {f / min(force['single']):.3f})")


if __name__ == "__main__":
    {"measure": measure, "cost": cost}[sys.argv[1] if len(sys.argv) > 1 else "measure"]()

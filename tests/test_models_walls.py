"""Walls of each boundary model hold a hydrostatic column (CPU, 2D, coarse): over 2 s no fluid
particle crosses a wall, the fluid stays still (max |v| < 5% of sqrt(g H)), and the pressure away
from the free surface and the bottom (rows more than 4h below the surface and 2h above the floor;
the median of every particle deeper than 4h) is within 5% of rho g (H_s - y), H_s the free
surface the fluid settled at (its top row + dp/2). mDBC and the repulsive walls with their mirror
(physics.wall_mirror) also hold the rows next to the floor within 5% (dynamic walls: the lowest
row is ~10% low, the pressure gap of the DBC walls). Without the mirror the repulsive walls are
10-20% off (an xfail that records it). With the MLS density re-initialisation every 30 steps the
column stays (GSPH_TEST_SLOW=1)."""

import math
import os

import numpy as np
import pytest

from gsph.backend import CPU
from gsph.physics.eos import tait_B
from gsph.simulation import Simulation

from helpers import tank_case

W, H, G = 0.2, 0.3, 9.81


SLOW = pytest.mark.skipif(os.environ.get("GSPH_TEST_SLOW") != "1", reason="long (set GSPH_TEST_SLOW=1)")


def column_errors(x, y, p, h, dp):
    """(worst row error, worst error of the rows within 2h of the floor, median particle error,
    H_s) of the pressure p of fluid particles at (x, y) against rho g (H_s - y), H_s the settled
    free surface: the mean height of the top row (within dp/2 of the highest particle) + dp/2.
    Rows: each lattice row deeper than 4h below H_s and more than 2h above the floor (the mean
    over the row); the floor rows: the rows within 2h of it, deeper than 4h; the particles: every
    one deeper than 4h."""
    H_s = y[y > y.max() - 0.5 * dp].mean() + 0.5 * dp
    depth = H_s - y
    rowsel = (depth > 4 * h) & (y > 2 * h)
    deep = depth > 4 * h
    rows = np.round(y[rowsel] / dp).astype(int)
    worst = 0.0
    for r in np.unique(rows):
        sel = rows == r
        p_exact = 1000.0 * G * (H_s - y[rowsel][sel].mean())
        worst = max(worst, abs(p[rowsel][sel].mean() - p_exact) / p_exact)
    floor_rows = np.round(y[deep] / dp - 0.5).astype(int)
    worst_floor = 0.0
    for r in range(int(np.ceil(2 * h / dp))):
        sel = floor_rows == r
        p_exact = 1000.0 * G * (H_s - y[deep][sel].mean())
        worst_floor = max(worst_floor, abs(p[deep][sel].mean() - p_exact) / p_exact)
    err = np.abs(p[deep] - 1000.0 * G * depth[deep]) / (1000.0 * G * depth[deep])
    return worst, worst_floor, float(np.median(err)), H_s


@pytest.mark.parametrize("boundary,reinit,mirror", [
    ("dynamic", "none", True), ("mdbc", "none", True), ("lennard_jones", "none", True),
    ("monaghan_kajtar", "none", True),
    pytest.param("lennard_jones", "none", False, marks=SLOW),
    pytest.param("monaghan_kajtar", "none", False, marks=SLOW),
    pytest.param("dynamic", "mls", True, marks=SLOW),
    pytest.param("mdbc", "mls", True, marks=SLOW)])
def test_walls_hold_a_hydrostatic_column(boundary, reinit, mirror):
    case = tank_case(dim=2, dp=0.02, width=W, depth=H, height=0.4, t_end=2.0,
                     physics={"precision": "double", "boundary": boundary, "diffusion": "molteni",
                              "alpha": 0.1, "density_reinit": reinit, "wall_mirror": mirror})
    sim = Simulation(case, backend=CPU(), write_output=False, log=lambda m: None)
    sim.integrator.start(sim)
    x_lo = y_lo = math.inf
    x_hi = -math.inf
    v_max = 0.0
    while sim.t < 2.0 * (1 - 1e-12):
        sim.advance()
        if sim.step % 50 == 0:
            s = sim.host_state()
            f = s.kind == 0
            x_lo = min(x_lo, s.posm[f, 0].min()); x_hi = max(x_hi, s.posm[f, 0].max())
            y_lo = min(y_lo, s.posm[f, 1].min())
            if sim.t > 0.5:   # after the start (the column settles from its lattice)
                v_max = max(v_max, np.linalg.norm(s.velr[f, :2].astype(float), axis=1).max())
    s = sim.host_state()
    f = s.kind == 0
    x, y, rho = s.posm[f, 0], s.posm[f, 1], s.velr[f, 3].astype(float)
    x_lo = min(x_lo, x.min()); x_hi = max(x_hi, x.max()); y_lo = min(y_lo, y.min())
    # no fluid particle crossed a wall (the wall faces are at 0 and W)
    assert x_lo > 0.0 and x_hi < W and y_lo > 0.0, (x_lo, x_hi, y_lo)
    p = tait_B(1000.0, case.c0, 7.0) * ((rho / 1000.0) ** 7 - 1.0)
    worst, worst_floor, median, H_s = column_errors(x, y, p, case.h, case.sph.dp)
    speed = max(v_max, np.linalg.norm(s.velr[f, :2].astype(float), axis=1).max())
    print(f"{boundary} (mirror {mirror}, density re-init {reinit}): row pressure error max {100 * worst:.2f}% "
          f"(rows within 2h of the floor {100 * worst_floor:.2f}%), particle error median {100 * median:.2f}%, "
          f"max |v| after 0.5 s {speed:.3g} m/s, lowest fluid y {y_lo:.4f} m, free surface {H_s:.4f} m")
    still = speed < 0.05 * math.sqrt(G * H)
    if not mirror and not (worst < 0.05 and median < 0.05 and still):
        # GPUSPH's form: the walls outside the SPH sums leave the fluid next to them a truncated
        # kernel, 10-20% off hydrostatic at this resolution (docs/models.md)
        pytest.xfail(f"{boundary} without the mirror: row pressure error {100 * worst:.1f}%, "
                     f"median {100 * median:.1f}% (> 5%), max |v| {speed:.3g} m/s")
    assert worst < 0.05 and median < 0.05 and still
    if boundary != "dynamic":
        assert worst_floor < 0.05

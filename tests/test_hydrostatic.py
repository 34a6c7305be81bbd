"""A tank at rest stays at rest with hydrostatic pressure (CPU backend, 2D)."""

import math

import numpy as np
import pytest

from gsph.backend import CPU
from gsph.physics.eos import tait_B
from gsph.simulation import Simulation

from helpers import tank_case


@pytest.mark.parametrize("precision", ["double", "single"])
def test_hydrostatic_tank_at_rest(precision):
    H, g = 0.4, 9.81
    case = tank_case(dim=2, dp=0.02, width=0.4, depth=H, height=0.5, t_end=1.0, precision=precision,
                     physics={"precision": precision, "diffusion": "molteni", "alpha": 0.05})
    sim = Simulation(case, backend=CPU(), write_output=False, log=lambda m: None)
    sim.run(progress=False)
    assert sim.t == pytest.approx(1.0)
    s = sim.host_state()
    fluid = s.kind == 0
    y = s.posm[fluid, 1].astype(float)
    rho = s.velr[fluid, 3].astype(float)
    speed = np.linalg.norm(s.velr[fluid, :2].astype(float), axis=1)
    assert speed.max() < 0.02 * math.sqrt(g * H), speed.max()
    B = tait_B(1000.0, case.c0, 7.0)
    p = B * ((rho / 1000.0) ** 7 - 1.0)
    # away from the free surface (deeper than 4 h) pressure follows rho g (H - y)
    deep = (H - y) > 4 * case.h
    p_exact = 1000.0 * g * (H - y[deep])
    err = np.abs(p[deep] - p_exact) / p_exact
    assert np.median(err) < 0.05 and np.quantile(err, 0.95) < 0.05, (np.median(err), err.max())
    # nothing crossed a wall
    assert y.min() > 0.0 and s.posm[fluid, 0].min() > 0.0 and s.posm[fluid, 0].max() < 0.4

"""2D dam break with each density diffusion model (CPU, coarse dp = a/16): stable to
T = t sqrt(2 g / a) = 3, the surge front within 10% of the experiments for 1 <= T <= 2.5.
The same with mDBC walls (GSPH_TEST_SLOW=1)."""

import os

import numpy as np
import pytest

from gsph.case import load_case

from conftest import ROOT
from test_dambreak import A, G, front_history, load_front_data


SLOW = pytest.mark.skipif(os.environ.get("GSPH_TEST_SLOW") != "1", reason="long (set GSPH_TEST_SLOW=1)")


@pytest.mark.parametrize("diffusion,boundary", [("molteni", "dynamic"), ("ferrari", "dynamic"), ("fourtakas", "dynamic"),
                                                pytest.param("molteni", "mdbc", marks=SLOW)])
def test_dambreak_with_each_diffusion_model(diffusion, boundary):
    case = load_case(ROOT / "cases" / "dambreak2d.toml",
                     [f"sph.dp={A / 16}", f'physics.diffusion="{diffusion}"', f'physics.boundary="{boundary}"'])
    T, Z = front_history(case, t_end=3.0 / np.sqrt(2 * G / A))
    assert T[-1] >= 2.95 and np.isfinite(Z).all()   # sampled every 20 steps up to T = 3
    data = load_front_data()
    times = np.unique(np.concatenate([d[(d[:, 0] >= 1.0) & (d[:, 0] <= 2.5), 0] for d in data.values()]))
    worst = 0.0
    for t in times:
        z_sim = np.interp(t, T, Z)
        z_exp = np.array([np.interp(t, d[:, 0], d[:, 1]) for d in data.values() if d[0, 0] <= t <= d[-1, 0]])
        err = np.min(np.abs(z_sim - z_exp) / z_exp)
        worst = max(worst, err)
        assert err <= 0.10, f"{diffusion}, {boundary}: T = {t:.3f}: front Z = {z_sim:.3f}, experiments {z_exp.round(3)}"
    print(f"{diffusion}, {boundary}: worst front error {100 * worst:.1f}% for 1 <= T <= 2.5, Z(T = 3) = {np.interp(3.0, T, Z):.2f}")

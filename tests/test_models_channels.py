"""Laminar channel flows, periodic along x (CPU, 2D, coarse): Poiseuille and Couette start-up
against the series solutions of Morris, Fox & Zhu (1997), and the steady laminar film down a
slope (tilted gravity, free surface). Errors are relative to the steady peak velocity."""

import numpy as np
import pytest

from channel_flows import channel_case, couette, film, poiseuille, run_profiles

NU, L = 1e-6, 1e-3
SPH = {"h_over_dp": 1.5}   # the lattice sum of the laminar operator is within 0.3% of 1 at 1.5


def test_poiseuille_startup():
    F = 1e-4
    case = channel_case(n=20, width=L, gravity=(F, 0.0), nu=NU, c0=0.01, t_end=0.5, sph=SPH)
    sim, profiles = run_profiles(case, [0.0225, 0.1125, 0.5])
    v0 = F * L**2 / (8 * NU)
    for t, y, u in profiles:
        err = np.abs(u - poiseuille(y, t, F, NU, L)).max() / v0
        print(f"Poiseuille t = {t:.4f} s: max error {100 * err:.2f}% of the steady peak")
        assert err < 0.03, (t, err)
    assert sim.stats.limits.get("viscous", 0) > 0


def test_couette_startup():
    U = 1.25e-5

    def move_top_plate(sim):
        s = sim.ws.state
        top = (s.kind != 0) & (s.posm[:, 1] > L)
        s.velr[top, 0] = U

    case = channel_case(n=20, width=L, gravity=(0.0, 0.0), nu=NU, c0=0.01, t_end=0.5, sph=SPH)
    sim, profiles = run_profiles(case, [0.0225, 0.1125, 0.5], setup=move_top_plate)
    for t, y, u in profiles:
        err = np.abs(u - couette(y, t, U, NU, L)).max() / U
        print(f"Couette t = {t:.4f} s: max error {100 * err:.2f}% of the plate speed")
        assert err < 0.03, (t, err)


def test_open_channel_film():
    # a laminar film H deep down a 30 degree slope: gravity tilted, free surface, periodic in x
    H, g = 1e-3, 5e-3
    theta = np.radians(30.0)
    gravity = (g * np.sin(theta), -g * np.cos(theta))
    case = channel_case(n=16, width=H, depth=H, top_plate=False, gravity=gravity, nu=NU, c0=0.05,
                        t_end=2.0, sph=SPH)
    sim, profiles = run_profiles(case, [2.0])
    t, y, u = profiles[0]
    exact = film(y, gravity[0], NU, H)
    peak = film(H, gravity[0], NU, H)
    deep = y < H - 1.5 * case.sph.dp     # the top layer is the free surface
    err = np.abs(u[deep] - exact[deep]).max() / peak
    print(f"film t = {t:.2f} s: max error {100 * err:.2f}% of the surface velocity")
    assert err < 0.05, err
    assert y.min() > 0.0

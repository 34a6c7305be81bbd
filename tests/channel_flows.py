"""Periodic channel flows of the model tests: plates of boundary particles (solids), periodic
along x, laminar viscosity; and the series solutions of Morris, Fox & Zhu (1997)."""

import math

import numpy as np

from gsph.backend import CPU
from gsph.case import case_from_dict
from gsph.simulation import Simulation


def channel_case(n=20, width=1e-3, cells=4, gravity=(1e-4, 0.0), nu=1e-6, c0=0.01, t_end=1.0,
                 top_plate=True, depth=None, precision="double", physics=None, sph=None, time=None):
    """Fluid n particles deep between y = 0 and `width` (or `depth` with a free surface),
    periodic along x over `cells` cells; plates of 3 layers below (and above) the fluid."""
    dp = width / n
    h = (sph or {}).get("h_over_dp", 1.3) * dp
    cell = 2.0 * h * 1.1
    length = dp * math.ceil(cells * cell / dp + 1e-9)
    layers = 3
    depth = width if depth is None else depth
    eps = 1e-6 * dp  # keeps the plates clear of the fluid boxes' removal margin
    solids = [{"name": "bottom", "center": [length / 2, -layers * dp / 2 - eps], "size": [length, layers * dp]}]
    top = depth + 2.0 * h if not top_plate else width + layers * dp
    if top_plate:
        solids.append({"name": "top", "center": [length / 2, width + layers * dp / 2 + eps], "size": [length, layers * dp]})
    data = {
        "schema_version": 1,
        "case": {"name": "channel"},
        "domain": {"dim": 2, "lo": [0.0, -layers * dp - 2 * h], "hi": [length, top + 2 * h], "periodic": ["x"]},
        "fluid": [{"lo": [0.0, 0.0], "hi": [length, depth]}],
        "solids": solids,
        "sph": {"dp": dp, **(sph or {})},
        "time": {"t_end": t_end, **(time or {})},
        "physics": {"precision": precision, "viscosity": "laminar", "nu": nu, "c0": c0,
                    "gravity": list(gravity), **(physics or {})},
    }
    return case_from_dict(data)


def poiseuille(y, t, F, nu, L, terms=200):
    """Start-up of plane Poiseuille flow driven by a body force F between plates at 0 and L."""
    u = F / (2 * nu) * y * (L - y)
    for k in range(terms):
        m = 2 * k + 1
        u -= 4 * F * L**2 / (nu * math.pi**3 * m**3) * np.sin(math.pi * y * m / L) * math.exp(-(m * math.pi) ** 2 * nu * t / L**2)
    return u


def couette(y, t, U, nu, L, terms=200):
    """Start-up of plane Couette flow: the plate at L moves at U from t = 0."""
    u = U * y / L
    for n in range(1, terms + 1):
        u += 2 * U / (n * math.pi) * (-1) ** n * np.sin(n * math.pi * y / L) * math.exp(-nu * (n * math.pi) ** 2 * t / L**2)
    return u


def film(y, g_along, nu, H):
    """Steady laminar film of depth H down a slope: u = g sin(theta) / nu (H y - y^2 / 2)."""
    return g_along / nu * (H * y - y * y / 2)


def run_profiles(case, times, setup=None, backend=None):
    """(t, y, u) of the fluid at the first step ending at or after each of `times`
    (compare with the solution at that t)."""
    sim = Simulation(case, backend=backend or CPU(), write_output=False, log=lambda m: None)
    if setup is not None:
        setup(sim)
    sim.integrator.start(sim)
    out = []
    for t in times:
        while sim.t < t * (1 - 1e-12):
            sim.advance()
        s = sim.host_state()
        f = s.kind == 0
        out.append((sim.t, s.posm[f, 1].astype(float), s.velr[f, 0].astype(float)))
    return sim, out

"""Periodic channel flows of the model tests: plates of boundary particles (solids), periodic
along x, laminar viscosity; the series solutions of Morris, Fox & Zhu (1997) live in
gsph.sweep.exact (the sweep references use them too)."""

import math

import numpy as np

from gsph.backend import CPU
from gsph.case import case_from_dict
from gsph.simulation import Simulation
from gsph.sweep.exact import couette, film, poiseuille  # noqa: F401  (the tests import them from here)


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

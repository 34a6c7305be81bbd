"""Build the initial particles of a case: fluid boxes minus solids, tank walls, solid boxes;
hydrostatic initial density, mass rho0 dp^dim, ids in a stable order."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..physics.eos import hydrostatic_density
from ..state import ParticleState
from .lattice import box_walls, fill_box, inside_solid_box, solid_box_shell

FLUID, WALL = 0, 1


@dataclass
class Scene:
    state: ParticleState       # host arrays, in the run's float type
    lo: tuple                  # domain box of the cell grid
    hi: tuple
    n_fluid: int
    n_wall: int
    fluid_volume: float


def _layers(value, auto):
    return auto if value == "auto" else int(value)


def build_scene(case) -> Scene:
    d = case.domain.dim
    v = d - 1
    dp = case.sph.dp
    rho0 = case.physics.rho0
    g = max(-float(case.gravity[v]), 0.0)  # the vertical component sets the hydrostatic density
    c0 = case.c0
    gamma = case.physics.gamma

    fluid_pts, fluid_top = [], []
    for box in case.fluid:
        pts = fill_box(box.lo, box.hi, dp)
        fluid_pts.append(pts)
        fluid_top.append(np.full(len(pts), box.hi[v]))
    fluid = np.concatenate(fluid_pts)
    top = np.concatenate(fluid_top)
    keep = np.ones(len(fluid), bool)
    for s in case.solids:
        keep &= ~inside_solid_box(fluid, s.center, s.size, s.rotate_deg, 0.5 * dp)
    fluid, top = fluid[keep], top[keep]

    walls = []
    if case.tank is not None:
        walls.append(box_walls(case.tank.lo, case.tank.hi, dp, case.wall_layers, case.tank.open_top))
    for s in case.solids:
        walls.append(solid_box_shell(s.center, s.size, s.rotate_deg, dp, _layers(s.layers, case.auto_layers)))
    wall = np.concatenate(walls) if walls else np.zeros((0, d))

    # hydrostatic density: fluid below the top of its box; walls below the fluid above them
    depth_f = np.maximum(top - fluid[:, v], 0.0)
    wall_top = np.full(len(wall), -np.inf)
    reach = 2.0 * case.h
    for box in case.fluid:
        over = np.ones(len(wall), bool)
        for a in range(v):
            over &= (wall[:, a] >= box.lo[a] - reach) & (wall[:, a] <= box.hi[a] + reach)
        wall_top = np.where(over, np.maximum(wall_top, box.hi[v]), wall_top)
    depth_w = np.where(np.isfinite(wall_top), np.maximum(wall_top - wall[:, v], 0.0), 0.0)
    rho_f = hydrostatic_density(rho0, c0, gamma, g, depth_f)
    rho_w = hydrostatic_density(rho0, c0, gamma, g, depth_w)

    pos = np.concatenate([fluid, wall])
    rho = np.concatenate([rho_f, rho_w])
    kind = np.concatenate([np.full(len(fluid), FLUID, np.uint8), np.full(len(wall), WALL, np.uint8)])
    n = len(pos)
    F = np.float32 if case.physics.precision == "single" else np.float64
    state = ParticleState.from_arrays(pos, np.zeros_like(pos), rho, rho0 * dp**d, kind,
                                      np.arange(n, dtype=np.int64), F)
    lo, hi = domain_box(case, pos)
    return Scene(state=state, lo=lo, hi=hi, n_fluid=len(fluid), n_wall=len(wall),
                 fluid_volume=len(fluid) * dp**d)


def domain_box(case, pos):
    """The box the cell grid covers: given, or the particles' extent plus 2h, with room above
    an open top for splashes (one tank height or the fluid height, whichever is larger)."""
    d = case.domain.dim
    if case.domain.lo is not None and case.domain.hi is not None:
        return tuple(case.domain.lo), tuple(case.domain.hi)
    margin = 2.0 * case.h
    lo = pos.min(axis=0) - margin
    hi = pos.max(axis=0) + margin
    v = d - 1
    room = case.fluid_height
    if case.tank is not None:
        room = max(room, case.tank.hi[v] - case.tank.lo[v])
    if case.tank is None or case.tank.open_top:
        hi[v] += room
    if case.domain.lo is not None:
        lo = np.asarray(case.domain.lo, float)
    if case.domain.hi is not None:
        hi = np.asarray(case.domain.hi, float)
    return tuple(float(x) for x in lo), tuple(float(x) for x in hi)

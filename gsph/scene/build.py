"""Build the initial particles of a case: fluid boxes and [[geometry]] fluid minus solids and
walls, tank walls, solid boxes, [[geometry]] solids and walls, moving bodies; hydrostatic
initial density, mass rho0 dp^dim, ids in a stable order: fluid, fixed boundary, then the moving
bodies one after the other (each body's particles a contiguous range of ids)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..physics.eos import hydrostatic_density
from ..state import ParticleState
from .lattice import box_walls, fill_box, inside_solid_box, solid_box_shell
from .shapes import make_shape

FLUID, WALL, MOVING = 0, 1, 2


@dataclass
class Body:
    """A rigid body of boundary particles with a prescribed motion."""
    index: int
    name: str
    motion: object             # gsph.case.Motion
    pid_start: int             # its particles have ids pid_start .. pid_start + count - 1
    count: int
    ref: np.ndarray            # (count, dim) initial positions, by id
    floating: object = None    # gsph.case.Floating, or None for a prescribed motion
    mass: float = 0.0          # floating: mass, centre of mass (3), inertia about it (3x3)
    com: np.ndarray = None
    inertia: np.ndarray = None
    normals: np.ndarray = None # floating: (count, 4) surface normal and depth of each particle (mDBC)


@dataclass
class Scene:
    state: ParticleState       # host arrays, in the run's float type
    lo: tuple                  # domain box of the cell grid
    hi: tuple
    n_fluid: int
    n_wall: int                # all boundary particles, moving ones included
    fluid_volume: float
    bodies: list = field(default_factory=list)
    n_moving: int = 0
    # named solids and geometry pieces of boundary particles: name -> (first id, count) (force output)
    pieces: dict = field(default_factory=dict)


def _layers(value, auto):
    return auto if value == "auto" else int(value)


def lattice_origin(case):
    """Origin of the lattice that [[geometry]] fluid shares: the tank's lower corner, else the
    domain's, else 0."""
    if case.tank is not None:
        return np.asarray(case.tank.lo, float)
    if case.domain.lo is not None:
        return np.asarray(case.domain.lo, float)
    return np.zeros(case.domain.dim)


def build_scene(case) -> Scene:
    d = case.domain.dim
    v = d - 1
    dp = case.sph.dp
    rho0 = case.physics.rho0
    g = max(-float(case.gravity[v]), 0.0)  # the vertical component sets the hydrostatic density
    c0 = case.c0
    gamma = case.physics.gamma
    # fluid closer than dp/2 to a solid goes; fluid exactly dp/2 off a face (the lattice spacing
    # from the solid's particles, dp/2 inside) stays: the tolerance keeps rounding from deciding
    # the tie differently on either side of a body
    margin = 0.5 * dp * (1.0 - 1e-6)

    # fluid: [[fluid]] boxes (each its own exact lattice), [[geometry]] fluid (one shared lattice)
    fluid_pts, fluid_top = [], []
    columns = []   # (lo, hi, top) of each fluid piece: which walls lie below water initially
    for box in case.fluid:
        pts = fill_box(box.lo, box.hi, dp)
        fluid_pts.append(pts)
        fluid_top.append(np.full(len(pts), box.hi[v]))
        columns.append((box.lo, box.hi, box.hi[v]))
    origin = lattice_origin(case)
    shared = []
    pieces = [(gm, make_shape(gm, case)) for gm in case.geometry]
    for gm, shape in pieces:
        if gm.fill != "fluid":
            continue
        pts = shape.fill_fluid(dp, origin)
        lo, hi = shape.world_bounds()
        top_level = hi[v] if gm.surface is None else gm.surface
        shared.append((pts, np.full(len(pts), top_level)))
        columns.append((lo, hi, top_level))
    if shared:
        pts = np.concatenate([p for p, _ in shared])
        tops = np.concatenate([t for _, t in shared])
        # overlapping fluid shapes share lattice points: keep one of each
        idx = np.round((pts - origin) / dp - 0.5).astype(np.int64)
        _, first = np.unique(idx, axis=0, return_index=True)
        first.sort()
        fluid_pts.append(pts[first])
        fluid_top.append(tops[first])
    fluid = np.concatenate(fluid_pts) if fluid_pts else np.zeros((0, d))
    top = np.concatenate(fluid_top) if fluid_top else np.zeros(0)
    keep = np.ones(len(fluid), bool)
    for s in case.solids:
        keep &= ~inside_solid_box(fluid, s.center, s.size, s.rotate_deg, margin)
    for gm, shape in pieces:
        if gm.fill != "fluid" and len(fluid):
            m = margin
            if gm.floating is not None:
                # a floating body: the fluid fills up to its face, dp/2 off it on average whatever
                # the body's orientation to the lattice (its lift is the water it displaces)
                m = 1e-6 * dp
            keep &= ~shape.excludes(fluid, gm.fill, dp, _piece_layers(gm, case), m, gm.open_top)
    fluid, top = fluid[keep], top[keep]

    walls = []
    named = []                 # (name, offset among the fixed walls, count)

    def add_wall(pts, name=""):
        if name:
            named.append((name, sum(len(w) for w in walls), len(pts)))
        walls.append(pts)

    if case.tank is not None:
        add_wall(box_walls(case.tank.lo, case.tank.hi, dp, case.wall_layers, case.tank.open_top))
    for s in case.solids:
        add_wall(solid_box_shell(s.center, s.size, s.rotate_deg, dp, _layers(s.layers, case.auto_layers)), s.name)
    moving = []
    for gm, shape in pieces:
        if gm.fill in ("fluid", "analytic"):
            continue
        layers = None if gm.layers == "full" else _piece_layers(gm, case)
        if gm.fill == "solid":
            pts = shape.fill_solid(dp, layers)
        else:
            pts = shape.fill_walls(dp, layers, gm.open_top)
        if len(pts) == 0:
            raise ValueError(f"geometry {gm.name or gm.shape!r}: no particle at dp = {dp:g} (the shape is smaller than the spacing)")
        if gm.motion is not None or gm.floating is not None:
            moving.append((gm, shape, pts))
        else:
            add_wall(pts, gm.name)
    wall = np.concatenate(walls) if walls else np.zeros((0, d))
    n_fixed = len(wall)
    bodies = []
    pid = len(fluid) + n_fixed
    # prescribed motions first, then floating bodies
    moving.sort(key=lambda item: item[0].floating is not None)
    for b, (gm, shape, pts) in enumerate(moving):
        body = Body(index=b, name=gm.name or f"body{b}", motion=gm.motion, pid_start=pid,
                    count=len(pts), ref=pts.copy(), floating=gm.floating)
        if gm.floating is not None:
            from .floating import mass_properties, wall_normals

            body.mass, body.com, body.inertia = mass_properties(shape, dp, d, gm.floating)
            if case.physics.boundary == "mdbc":
                body.normals = wall_normals(shape, pts)
        bodies.append(body)
        pid += len(pts)
    if moving:
        wall = np.concatenate([wall] + [p for _, _, p in moving])

    # hydrostatic density: fluid below the top of its piece; walls below the fluid above them
    depth_f = np.maximum(top - fluid[:, v], 0.0)
    wall_top = np.full(len(wall), -np.inf)
    reach = 2.0 * case.h
    for lo, hi, level in columns:
        over = np.ones(len(wall), bool)
        for a in range(v):
            over &= (wall[:, a] >= lo[a] - reach) & (wall[:, a] <= hi[a] + reach)
        wall_top = np.where(over, np.maximum(wall_top, level), wall_top)
    depth_w = np.where(np.isfinite(wall_top), np.maximum(wall_top - wall[:, v], 0.0), 0.0)
    rho_f = hydrostatic_density(rho0, c0, gamma, g, depth_f)
    rho_w = hydrostatic_density(rho0, c0, gamma, g, depth_w)

    pos = np.concatenate([fluid, wall])
    rho = np.concatenate([rho_f, rho_w])
    n_moving = len(wall) - n_fixed
    kind = np.concatenate([np.full(len(fluid), FLUID, np.uint8), np.full(n_fixed, WALL, np.uint8),
                           np.full(n_moving, MOVING, np.uint8)])
    n = len(pos)
    prec = case.physics.precision
    F = np.float64 if prec == "double" else np.float32
    state = ParticleState.from_arrays(pos, np.zeros_like(pos), rho, rho0 * dp**d, kind,
                                      np.arange(n, dtype=np.int64), F,
                                      np.float32 if prec == "single" else np.float64)
    reach_pos = pos
    if bodies:
        from .motion import swept_points

        reach_pos = np.concatenate([pos, swept_points([b for b in bodies if b.motion is not None], d, case.time.t_end, g)])
    lo, hi = domain_box(case, reach_pos)
    pieces = {name: (len(fluid) + off, cnt) for name, off, cnt in named}
    pieces.update({b.name: (b.pid_start, b.count) for b in bodies})
    return Scene(state=state, lo=lo, hi=hi, n_fluid=len(fluid), n_wall=len(wall),
                 fluid_volume=len(fluid) * dp**d, bodies=bodies, n_moving=n_moving, pieces=pieces)


def _piece_layers(gm, case):
    if gm.layers == "full":
        return case.auto_layers
    return _layers(gm.layers, case.auto_layers)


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

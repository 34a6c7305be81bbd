"""From a case's ``[[geometry]]`` entry to a placed :class:`gsph.scene.geometry.Shape`."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from . import geometry as G
from .stl import Mesh, read_stl


def _rotation(g, dim):
    r = g.rotation
    if r is None:
        return np.eye(dim)
    return G.rotation_matrix(dim, r.angle_deg, r.axis, r.euler_deg)


def read_topography(path, fmt, dim):
    """(axes, z) of a topography file: a DEM with header or a plain x y z (2D: x y) array."""
    path = Path(path)
    if fmt == "auto":
        with path.open() as f:
            first = ""
            for line in f:
                if line.strip() and not line.lstrip().startswith("#"):
                    first = line
                    break
        fmt = "dem" if ":" in first else "xyz"
    if fmt == "dem":
        if dim != 3:
            raise ValueError(f"{path}: a DEM grid is a 3D topography; a 2D case takes a profile of x y points")
        x, y, z = G.read_dem(path)
        return [x, y], z
    return G.read_xyz(path, dim)


def make_shape(g, case) -> G.Shape:
    """The placed shape of one [[geometry]] entry (files read here)."""
    d = case.domain.dim
    R = _rotation(g, d)
    s = g.shape
    if s == "box":
        if g.size is not None:
            return G.Box(d, g.size, g.center, R)
        lo, hi = np.asarray(g.lo, float), np.asarray(g.hi, float)
        return G.Box(d, hi - lo, (lo + hi) / 2.0, R)
    if s == "sphere":
        return G.Sphere(d, g.radius, g.center, R)
    if s == "cylinder":
        return G.Cylinder(d, g.radius, g.height, g.center, R)
    if s == "cone":
        return G.Cone(d, g.radius, g.radius_top, g.height, g.center, R)
    if s == "torus":
        return G.Torus(d, g.radius, g.minor_radius, g.center, R)
    if s == "disk":
        return G.Disk(d, g.radius, g.center, R)
    if s == "rect":
        return G.Rect(d, g.size, g.center, R)
    if s == "plane":
        if g.fill == "analytic" or (g.lo is None and case.tank is None):
            # an analytic plane is infinite (it only removes the fluid behind it)
            lo, hi = [-1e30] * d, [1e30] * d
        else:
            lo = g.lo if g.lo is not None else case.tank.lo
            hi = g.hi if g.hi is not None else case.tank.hi
        return G.Plane(d, g.point, g.normal, lo, hi)
    if s == "topography":
        axes, z = read_topography(g.file, g.format, d)
        off = np.zeros(d) if g.offset is None else np.asarray(g.offset, float)
        axes = [ax + off[a] for a, ax in enumerate(axes)]
        return G.Heightmap(d, axes, np.asarray(z) + off[d - 1])
    if s == "stl":
        tri = read_stl(g.file) * g.scale
        return Mesh(d, tri, g.center, R, g.inside_test)
    raise ValueError(f"unknown shape {s!r}")

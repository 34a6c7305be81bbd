"""Regular lattices: fluid filled at spacing dp, walls as layers of boundary particles."""

from __future__ import annotations

import math

import numpy as np


def axis_points(lo: float, hi: float, dp: float) -> np.ndarray:
    """Cell-centred points filling [lo, hi] at (about) dp: lo + (i + 1/2) dp', dp' = L / round(L/dp)."""
    n = max(1, int(round((hi - lo) / dp)))
    step = (hi - lo) / n
    return lo + (np.arange(n) + 0.5) * step


def fill_box(lo, hi, dp) -> np.ndarray:
    """Points of a box lattice, shape (n, dim)."""
    axes = [axis_points(a, b, dp) for a, b in zip(lo, hi)]
    grids = np.meshgrid(*axes, indexing="ij")
    return np.stack([g.ravel() for g in grids], axis=1)


def box_walls(lo, hi, dp, layers, open_top=True) -> np.ndarray:
    """Boundary particles around the inside of a box tank: `layers` layers outside every face
    (the top face too unless open_top), corners and edges filled, the inner layer dp/2 from
    the face so that fluid and wall lattices meet at the face."""
    dim = len(lo)
    vert = dim - 1
    axes, is_layer = [], []
    for a in range(dim):
        below = lo[a] - (np.arange(layers)[::-1] + 0.5) * dp
        inner = axis_points(lo[a], hi[a], dp)
        above = hi[a] + (np.arange(layers) + 0.5) * dp
        top_open = open_top and a == vert
        pts = np.concatenate([below, inner] + ([] if top_open else [above]))
        flag = np.concatenate([np.ones(layers, bool), np.zeros(inner.size, bool)]
                              + ([] if top_open else [np.ones(layers, bool)]))
        axes.append(pts)
        is_layer.append(flag)
    grids = np.meshgrid(*axes, indexing="ij")
    flags = np.meshgrid(*is_layer, indexing="ij")
    wall = np.zeros(grids[0].shape, bool)
    for f in flags:
        wall |= f
    return np.stack([g[wall] for g in grids], axis=1)


def rotation(dim: int, deg: float) -> np.ndarray:
    """Rotation about the vertical axis (3D) or in the plane (2D)."""
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    if dim == 2:
        return np.array([[c, -s], [s, c]])
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def solid_box_shell(center, size, deg, dp, layers) -> np.ndarray:
    """Boundary particles in the outer `layers` of a (rotated) solid box."""
    half = np.asarray(size) / 2.0
    local = fill_box(-half, half, dp)
    depth = np.min(half[None, :] - np.abs(local), axis=1)   # distance inside the nearest face
    local = local[depth < layers * dp]
    return local @ rotation(len(size), deg).T + np.asarray(center)


def inside_solid_box(points, center, size, deg, margin) -> np.ndarray:
    """Mask of the points inside the box grown by `margin`."""
    local = (np.asarray(points) - np.asarray(center)) @ rotation(len(size), deg)
    half = np.asarray(size) / 2.0 + margin
    return np.all(np.abs(local) < half[None, :], axis=1)

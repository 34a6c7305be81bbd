"""Geometry primitives and how they are filled with particles (pure numpy, no case objects).

Every primitive lives in its own frame: world point p = center + R q for a local point q, R a
rotation matrix (:func:`rotation_matrix`). Closed shapes (box, sphere, cylinder, cone, torus,
STL mesh) have an inside; a signed distance ``sdf(q)`` is negative inside (exact for the
analytic shapes). Surfaces (rect, disk, plane, topography) have a front (where the fluid is) and
a back; their "inside" is the back, within the footprint.

Three ways to fill one:

* fluid: the points of a lattice inside the shape;
* solid: boundary particles in the outer ``layers`` of the inside (``layers = None``: the whole
  inside), i.e. a body or an obstacle; surfaces: ``layers`` behind the surface;
* walls: boundary particles in ``layers`` just outside a closed shape (a container of fluid,
  open at the top if asked), or behind a surface (as solid).

The fluid is then removed wherever any solid or wall lies (:meth:`Shape.excludes`).
Lattices are cell-centred, so a lattice of spacing dp that starts on a face puts its first layer
dp/2 from that face, and wall and fluid lattices meet with spacing dp across it.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from .lattice import axis_points, box_walls

# ------------------------------------------------------------------------------- rotations


def axis_angle_matrix(axis, angle_rad: float) -> np.ndarray:
    """Rotation by angle_rad about the unit vector along `axis` (Rodrigues), 3x3."""
    a = np.asarray(axis, float)
    n = np.linalg.norm(a)
    if not n > 0:
        raise ValueError(f"rotation axis must be non-zero, got {list(axis)!r}")
    a = a / n
    c, s = math.cos(angle_rad), math.sin(angle_rad)
    K = np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])
    return np.eye(3) * c + s * K + (1.0 - c) * np.outer(a, a)


def euler_matrix(euler_deg) -> np.ndarray:
    """Euler angles [about x, about y, about z] in degrees, applied in that order about the
    fixed (world) axes: R = Rz Ry Rx."""
    ax, ay, az = (math.radians(float(v)) for v in euler_deg)
    return (axis_angle_matrix([0, 0, 1], az) @ axis_angle_matrix([0, 1, 0], ay)
            @ axis_angle_matrix([1, 0, 0], ax))


def rotation_matrix(dim: int, angle_deg: float = 0.0, axis=None, euler_deg=None) -> np.ndarray:
    """dim x dim rotation. 2D: angle_deg in the plane (counter-clockwise). 3D: about `axis` by
    angle_deg, or by Euler angles (see :func:`euler_matrix`)."""
    if dim == 2:
        c, s = math.cos(math.radians(angle_deg)), math.sin(math.radians(angle_deg))
        return np.array([[c, -s], [s, c]])
    if euler_deg is not None:
        return euler_matrix(euler_deg)
    if angle_deg == 0.0:
        return np.eye(3)
    return axis_angle_matrix(axis if axis is not None else [0, 0, 1], math.radians(angle_deg))


# ------------------------------------------------------------------------------- lattices


def lattice(lo, hi, dp, origin=None) -> np.ndarray:
    """Points of a cell-centred lattice in the box [lo, hi].

    origin None: the box is divided exactly (spacing L / round(L / dp) per axis, as
    :func:`gsph.scene.lattice.fill_box`). Otherwise the global lattice origin + (i + 1/2) dp
    clipped to the box, so that several fills share one lattice."""
    axes = []
    for a in range(len(lo)):
        if origin is None:
            axes.append(axis_points(lo[a], hi[a], dp))
        else:
            i0 = math.floor((lo[a] - origin[a]) / dp - 0.5)
            i1 = math.ceil((hi[a] - origin[a]) / dp - 0.5)
            x = origin[a] + (np.arange(i0, i1 + 1) + 0.5) * dp
            axes.append(x[(x >= lo[a]) & (x <= hi[a])])
    grids = np.meshgrid(*axes, indexing="ij")
    return np.stack([g.ravel() for g in grids], axis=1) if grids[0].size else np.zeros((0, len(lo)))


def _norm_xy(q):
    return np.sqrt(q[:, 0] ** 2 + q[:, 1] ** 2)


# ------------------------------------------------------------------------------- shapes


class Shape:
    """A primitive in its local frame, placed by `center` and rotation `R`."""

    closed = True            # has a finite inside
    name = "shape"

    def __init__(self, dim, center=None, R=None):
        self.dim = dim
        self.center = np.zeros(dim) if center is None else np.asarray(center, float)
        self.R = np.eye(dim) if R is None else np.asarray(R, float)

    # frames
    def to_local(self, p):
        return (np.asarray(p, float) - self.center) @ self.R

    def to_world(self, q):
        return q @ self.R.T + self.center

    # to be supplied
    def sdf(self, q):
        raise NotImplementedError

    def local_bounds(self):
        raise NotImplementedError

    def volume(self) -> float:
        raise NotImplementedError

    def world_bounds(self, grow=0.0):
        lo, hi = self.local_bounds()
        lo = np.asarray(lo, float) - grow
        hi = np.asarray(hi, float) + grow
        corners = np.array(np.meshgrid(*[[lo[a], hi[a]] for a in range(self.dim)], indexing="ij")).reshape(self.dim, -1).T
        w = self.to_world(corners)
        return w.min(axis=0), w.max(axis=0)

    def inside(self, p):
        return self.sdf(self.to_local(p)) < 0.0

    # fills
    def fill_fluid(self, dp, origin):
        lo, hi = self.world_bounds()
        pts = lattice(lo, hi, dp, origin)
        return pts[self.inside(pts)] if len(pts) else pts

    def fill_solid(self, dp, layers):
        """Boundary particles in the outer `layers` of the inside (None: all of it)."""
        lo, hi = self.local_bounds()
        q = lattice(lo, hi, dp)
        d = self.sdf(q)
        keep = d < 0.0
        if layers is not None:
            keep &= d > -layers * dp
        return self.to_world(q[keep])

    def fill_walls(self, dp, layers, open_top=False):
        """Boundary particles in `layers` just outside the surface (a container)."""
        lo, hi = self.local_bounds()
        t = layers * dp
        v = self.dim - 1
        hi_l = np.asarray(hi, float) + t
        if open_top:
            hi_l[v] = hi[v]
        q = lattice(np.asarray(lo, float) - t, hi_l, dp, origin=np.asarray(lo, float) - t)
        d = self.sdf(q)
        keep = (d >= 0.0) & (d < t)
        return self.to_world(q[keep])

    def excludes(self, p, fill, dp, layers, margin, open_top=False):
        """Mask of fluid points that must go because this solid or wall occupies them."""
        q = self.to_local(p)
        d = self.sdf(q)
        if fill == "solid":
            return d < margin
        t = layers * dp
        m = (d > -margin) & (d < t + margin)
        if open_top:
            m &= q[:, self.dim - 1] <= self.local_bounds()[1][self.dim - 1]
        return m


class Box(Shape):
    name = "box"

    def __init__(self, dim, size, center=None, R=None):
        super().__init__(dim, center, R)
        self.half = np.asarray(size, float) / 2.0

    def sdf(self, q):
        e = np.abs(q) - self.half
        outside = np.linalg.norm(np.maximum(e, 0.0), axis=1)
        return outside + np.minimum(e.max(axis=1), 0.0)

    def local_bounds(self):
        return -self.half, self.half

    def volume(self):
        return float(np.prod(2.0 * self.half))

    def fill_walls(self, dp, layers, open_top=False):
        # exactly the tank walls (corners and edges filled), then placed
        local = box_walls(-self.half, self.half, dp, layers, open_top)
        return self.to_world(local)


class Sphere(Shape):
    """A sphere (3D) or a circle (2D) of `radius` about its centre."""

    name = "sphere"

    def __init__(self, dim, radius, center=None, R=None):
        super().__init__(dim, center, R)
        self.radius = float(radius)

    def sdf(self, q):
        return np.linalg.norm(q, axis=1) - self.radius

    def local_bounds(self):
        r = np.full(self.dim, self.radius)
        return -r, r

    def volume(self):
        r = self.radius
        return math.pi * r * r if self.dim == 2 else 4.0 / 3.0 * math.pi * r ** 3


class Cylinder(Shape):
    """Axis along local z, base disc centred on `center` (local z = 0), top at z = height."""

    name = "cylinder"

    def __init__(self, dim, radius, height, center=None, R=None):
        super().__init__(dim, center, R)
        self.radius, self.height = float(radius), float(height)

    def sdf(self, q):
        h2 = 0.5 * self.height
        dr = _norm_xy(q) - self.radius
        dz = np.abs(q[:, 2] - h2) - h2
        e = np.stack([dr, dz], axis=1)
        return np.minimum(e.max(axis=1), 0.0) + np.linalg.norm(np.maximum(e, 0.0), axis=1)

    def local_bounds(self):
        r = self.radius
        return np.array([-r, -r, 0.0]), np.array([r, r, self.height])

    def volume(self):
        return math.pi * self.radius ** 2 * self.height


class Cone(Shape):
    """A truncated cone: axis local z, base of `radius` at z = 0 (centred on `center`), top of
    `radius_top` at z = height (radius_top = 0: a sharp cone)."""

    name = "cone"

    def __init__(self, dim, radius, radius_top, height, center=None, R=None):
        super().__init__(dim, center, R)
        self.r1, self.r2, self.height = float(radius), float(radius_top), float(height)

    def sdf(self, q):
        # exact signed distance of a capped cone (I. Quilez), axis shifted to the mid-height
        h = 0.5 * self.height
        r1, r2 = self.r1, self.r2
        qx = _norm_xy(q)
        qy = q[:, 2] - h
        k1x, k1y = r2, h
        k2x, k2y = r2 - r1, 2.0 * h
        cax = qx - np.minimum(qx, np.where(qy < 0.0, r1, r2))
        cay = np.abs(qy) - h
        t = np.clip(((k1x - qx) * k2x + (k1y - qy) * k2y) / (k2x * k2x + k2y * k2y), 0.0, 1.0)
        cbx = qx - k1x + k2x * t
        cby = qy - k1y + k2y * t
        s = np.where((cbx < 0.0) & (cay < 0.0), -1.0, 1.0)
        return s * np.sqrt(np.minimum(cax * cax + cay * cay, cbx * cbx + cby * cby))

    def local_bounds(self):
        r = max(self.r1, self.r2)
        return np.array([-r, -r, 0.0]), np.array([r, r, self.height])

    def volume(self):
        r1, r2 = self.r1, self.r2
        return math.pi * self.height * (r1 * r1 + r1 * r2 + r2 * r2) / 3.0


class Torus(Shape):
    """Ring about the local z axis: `radius` from the axis to the tube centre, tube radius
    `minor_radius`, centred on `center`."""

    name = "torus"

    def __init__(self, dim, radius, minor_radius, center=None, R=None):
        super().__init__(dim, center, R)
        self.R0, self.r = float(radius), float(minor_radius)

    def sdf(self, q):
        a = _norm_xy(q) - self.R0
        return np.sqrt(a * a + q[:, 2] ** 2) - self.r

    def local_bounds(self):
        e = self.R0 + self.r
        return np.array([-e, -e, -self.r]), np.array([e, e, self.r])

    def volume(self):
        return 2.0 * math.pi ** 2 * self.R0 * self.r ** 2


class Surface(Shape):
    """A surface with a front along the local normal (the last local axis) and a back."""

    closed = False

    def height(self, q):
        """Signed distance along the normal (negative behind)."""
        return q[:, self.dim - 1]

    def footprint(self, q):
        raise NotImplementedError

    def area(self) -> float:
        raise NotImplementedError

    def sdf(self, q):
        return self.height(q)

    def fill_solid(self, dp, layers):
        if layers is None:
            raise ValueError(f"a {self.name} is a surface: it needs a finite number of layers")
        lo, hi = self.local_bounds()
        v = self.dim - 1
        lo = np.array(lo, float); hi = np.array(hi, float)
        lo[v], hi[v] = -layers * dp, 0.0
        q = lattice(lo, hi, dp)
        return self.to_world(q[self.footprint(q)])

    fill_walls = lambda self, dp, layers, open_top=False: self.fill_solid(dp, layers)  # noqa: E731

    def excludes(self, p, fill, dp, layers, margin, open_top=False):
        q = self.to_local(p)
        z = self.height(q)
        return self.footprint(q) & (z < margin) & (z > -layers * dp - margin)

    def fill_fluid(self, dp, origin):
        raise ValueError(f"a {self.name} has no inside to fill with fluid")

    def volume(self):
        return 0.0


class Rect(Surface):
    """A rectangle (3D: size [a, b] in local x, y; 2D: a segment of length [a] along local x),
    normal along the last local axis, centred on `center`."""

    name = "rect"

    def __init__(self, dim, size, center=None, R=None):
        super().__init__(dim, center, R)
        self.half = np.asarray(size, float) / 2.0

    def footprint(self, q):
        return np.all(np.abs(q[:, : self.dim - 1]) <= self.half[None, :], axis=1)

    def local_bounds(self):
        return np.append(-self.half, 0.0), np.append(self.half, 0.0)

    def area(self):
        return float(np.prod(2.0 * self.half))


class Disk(Surface):
    """A disc of `radius` about `center`, normal along local z."""

    name = "disk"

    def __init__(self, dim, radius, center=None, R=None):
        super().__init__(dim, center, R)
        self.radius = float(radius)

    def footprint(self, q):
        return _norm_xy(q) <= self.radius

    def local_bounds(self):
        r = self.radius
        return np.array([-r, -r, 0.0]), np.array([r, r, 0.0])

    def area(self):
        return math.pi * self.radius ** 2

    def fill_solid(self, dp, layers):
        # concentric-free lattice in the disc's own frame, centred so that it is symmetric
        return super().fill_solid(dp, layers)


class Plane(Surface):
    """An infinite plane through `point` with unit `normal` (towards the fluid), clipped to the
    box [lo, hi]; everything behind it is solid."""

    name = "plane"

    def __init__(self, dim, point, normal, lo, hi):
        n = np.asarray(normal, float)
        n = n / np.linalg.norm(n)
        # a frame whose last axis is the normal
        e = np.eye(dim)
        R = np.zeros((dim, dim))
        R[:, dim - 1] = n
        k = 0
        basis = []
        for a in np.argsort(np.abs(n)):
            v = e[a] - n * n[a]
            for b in basis:
                v = v - b * (b @ v)
            if np.linalg.norm(v) > 1e-9 and len(basis) < dim - 1:
                basis.append(v / np.linalg.norm(v))
        for b in basis:
            R[:, k] = b
            k += 1
        if np.linalg.det(R) < 0:
            R[:, 0] = -R[:, 0]
        super().__init__(dim, point, R)
        self.normal = n
        self.lo, self.hi = np.asarray(lo, float), np.asarray(hi, float)

    def footprint(self, q):
        p = self.to_world(q)
        return np.all((p >= self.lo) & (p <= self.hi), axis=1)

    def excludes(self, p, fill, dp, layers, margin, open_top=False):
        # the whole half-space behind the plane, not only its layers; fluid exactly `margin` in
        # front of an analytic plane stays (a tie that rounding decided either way, e.g. at
        # dp = 0.0125: the fluid must start dp/2 in front of it)
        z = self.height(self.to_local(p))
        if fill == "analytic":
            return z < margin * (1.0 - 1e-9)
        return z < margin

    def fill_solid(self, dp, layers):
        if layers is None:
            raise ValueError("a plane is a surface: it needs a finite number of layers")
        # a lattice in the plane's frame covering the clip box
        corners = np.array(np.meshgrid(*[[self.lo[a], self.hi[a]] for a in range(self.dim)], indexing="ij")).reshape(self.dim, -1).T
        ql = self.to_local(corners)
        lo, hi = ql.min(axis=0), ql.max(axis=0)
        v = self.dim - 1
        lo[v], hi[v] = -layers * dp, 0.0
        q = lattice(lo, hi, dp, origin=np.zeros(self.dim))
        return self.to_world(q[self.footprint(q)])

    fill_walls = lambda self, dp, layers, open_top=False: self.fill_solid(dp, layers)  # noqa: E731

    def local_bounds(self):
        return np.zeros(self.dim), np.zeros(self.dim)


class Heightmap(Surface):
    """Topography: elevation z = H(x, y) (3D) or y = H(x) (2D) on a regular grid, bilinear in
    between; solid below. Boundary particles are stacked in `layers` below the surface, dp apart
    vertically, on a horizontal lattice of spacing dp over the grid's footprint."""

    name = "topography"

    def __init__(self, dim, axes, z):
        super().__init__(dim)
        self.axes = [np.asarray(a, float) for a in axes]   # increasing grid coordinates
        self.z = np.asarray(z, float)                      # shape (len(axes[0]), len(axes[1]))

    def elevation(self, xy):
        xy = np.atleast_2d(xy)
        if self.dim == 2:
            return np.interp(xy[:, 0], self.axes[0], self.z)
        x, y = self.axes
        fx = np.clip(np.interp(xy[:, 0], x, np.arange(len(x))), 0, len(x) - 1)
        fy = np.clip(np.interp(xy[:, 1], y, np.arange(len(y))), 0, len(y) - 1)
        i = np.minimum(fx.astype(int), len(x) - 2) if len(x) > 1 else np.zeros(len(fx), int)
        j = np.minimum(fy.astype(int), len(y) - 2) if len(y) > 1 else np.zeros(len(fy), int)
        tx = fx - i; ty = fy - j
        i1 = np.minimum(i + 1, len(x) - 1); j1 = np.minimum(j + 1, len(y) - 1)
        z = self.z
        return ((1 - tx) * (1 - ty) * z[i, j] + tx * (1 - ty) * z[i1, j]
                + (1 - tx) * ty * z[i, j1] + tx * ty * z[i1, j1])

    def height(self, q):
        v = self.dim - 1
        return q[:, v] - self.elevation(q[:, :v])

    def footprint(self, q):
        m = np.ones(len(q), bool)
        for a, ax in enumerate(self.axes):
            m &= (q[:, a] >= ax[0]) & (q[:, a] <= ax[-1])
        return m

    def local_bounds(self):
        lo = [ax[0] for ax in self.axes] + [float(self.z.min())]
        hi = [ax[-1] for ax in self.axes] + [float(self.z.max())]
        return np.array(lo), np.array(hi)

    def area(self):
        return float(np.prod([ax[-1] - ax[0] for ax in self.axes]))

    def fill_solid(self, dp, layers):
        if layers is None:
            raise ValueError("topography is a surface: it needs a finite number of layers")
        v = self.dim - 1
        lo, hi = self.local_bounds()
        cols = lattice(lo[:v], hi[:v], dp)
        top = self.elevation(cols)
        k = (np.arange(layers) + 0.5) * dp
        z = top[:, None] - k[None, :]
        xy = np.repeat(cols, layers, axis=0)
        return np.concatenate([xy, z.reshape(-1, 1)], axis=1)

    fill_walls = lambda self, dp, layers, open_top=False: self.fill_solid(dp, layers)  # noqa: E731

    def excludes(self, p, fill, dp, layers, margin, open_top=False):
        q = np.asarray(p, float)
        return self.footprint(q) & (self.height(q) < margin)


# ------------------------------------------------------------------------------- files


def read_dem(path):
    """An ASCII DEM (GRASS ASCII grid as GPUSPH's TestTopo reads): a header of `key: value`
    lines (north, south, east, west, rows, cols; others ignored), then `rows` lines of `cols`
    elevations, the first line the northernmost. Returns (x axis, y axis, z[x, y])."""
    path = Path(path)
    header = {}
    values = []
    with path.open() as f:
        for lineno, line in enumerate(f, 1):
            s = line.strip()
            if not s or s.startswith("#"):
                continue
            if ":" in s and len(values) == 0:
                k, v = s.split(":", 1)
                header[k.strip().lower()] = v.strip()
                continue
            try:
                values.extend(float(t) for t in s.replace(",", " ").split())
            except ValueError:
                raise ValueError(f"{path}:{lineno}: not a row of elevations: {s[:60]!r}") from None
    need = ("north", "south", "east", "west", "rows", "cols")
    missing = [k for k in need if k not in header]
    if missing:
        raise ValueError(f"{path}: DEM header lacks {', '.join(missing)} (needs {', '.join(need)})")
    try:
        north, south, east, west = (float(header[k]) for k in ("north", "south", "east", "west"))
        rows, cols = int(header["rows"]), int(header["cols"])
    except ValueError as exc:
        raise ValueError(f"{path}: bad DEM header value ({exc})") from None
    if len(values) != rows * cols:
        raise ValueError(f"{path}: the header says rows x cols = {rows} x {cols} = {rows * cols} elevations, the file has {len(values)}")
    if not (north > south and east > west and rows >= 2 and cols >= 2):
        raise ValueError(f"{path}: the DEM header needs north > south, east > west, rows and cols >= 2")
    grid = np.array(values).reshape(rows, cols)[::-1, :]     # south first
    x = np.linspace(west, east, cols)
    y = np.linspace(south, north, rows)
    return x, y, grid.T


def read_xyz(path, dim):
    """A plain array of points: columns x z (2D: x y) or x y z on a regular grid, any order.
    Returns (axes, z)."""
    path = Path(path)
    try:
        a = np.loadtxt(path, comments="#", delimiter=None, ndmin=2)
    except ValueError as exc:
        raise ValueError(f"{path}: not a plain numeric array ({exc})") from None
    if a.shape[1] != dim:
        raise ValueError(f"{path}: expected {dim} columns ({'x y' if dim == 2 else 'x y z'}), got {a.shape[1]}")
    if dim == 2:
        order = np.argsort(a[:, 0])
        x = a[order, 0]
        if np.any(np.diff(x) <= 0):
            raise ValueError(f"{path}: x values must be distinct")
        return [x], a[order, 1]
    xs, ix = np.unique(a[:, 0], return_inverse=True)
    ys, iy = np.unique(a[:, 1], return_inverse=True)
    if len(xs) * len(ys) != len(a) or len(xs) < 2 or len(ys) < 2:
        raise ValueError(f"{path}: the points are not a regular x-y grid ({len(xs)} x values, {len(ys)} y values, {len(a)} points)")
    z = np.full((len(xs), len(ys)), np.nan)
    z[ix, iy] = a[:, 2]
    if np.isnan(z).any():
        raise ValueError(f"{path}: the points are not a regular x-y grid (repeated points)")
    return [xs, ys], z

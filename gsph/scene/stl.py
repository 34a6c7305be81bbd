"""STL triangle meshes: reading (ASCII and binary) and filling (inside tests, vectorised numpy).

Two inside tests:

* ``parity``: a ray from each lattice column along +z; a point is inside when an odd number of
  triangles lie above it in its column. O(points + triangle-column pairs); needs a closed mesh.
  The columns are nudged by a tiny irrational offset so that no ray runs exactly along an edge.
* ``winding``: the generalised winding number (sum of the triangles' solid angles / 4 pi,
  van Oosterom & Strackee); > 1/2 is inside. O(points x triangles), robust to small holes.

The shell of a solid (its outer layers) comes from a chessboard erosion of the inside
mask on the lattice.
"""

from __future__ import annotations

import math
import struct
from pathlib import Path

import numpy as np

from .geometry import Shape, lattice


def read_stl(path) -> np.ndarray:
    """Triangles of an ASCII or binary STL file, shape (n, 3, 3)."""
    path = Path(path)
    data = path.read_bytes()
    if len(data) >= 84:
        n = struct.unpack("<I", data[80:84])[0]
        if 84 + 50 * n == len(data):
            rec = np.dtype([("normal", "<f4", 3), ("v", "<f4", (3, 3)), ("attr", "<u2")])
            tri = np.frombuffer(data, rec, count=n, offset=84)["v"].astype(float)
            return tri
    text = data.decode("ascii", errors="replace")
    if not text.lstrip().lower().startswith("solid"):
        raise ValueError(f"{path}: neither a binary STL (size does not match its triangle count) nor an ASCII STL (no 'solid' line)")
    verts = []
    for line in text.splitlines():
        s = line.split()
        if s and s[0].lower() == "vertex":
            try:
                verts.append([float(s[1]), float(s[2]), float(s[3])])
            except (IndexError, ValueError):
                raise ValueError(f"{path}: bad vertex line {line.strip()!r}") from None
    if not verts or len(verts) % 3:
        raise ValueError(f"{path}: ASCII STL with {len(verts)} vertices (need a positive multiple of 3)")
    return np.array(verts, float).reshape(-1, 3, 3)


def write_stl(path, triangles, binary=True):
    """Write triangles (n, 3, 3) as a binary or ASCII STL (used by tests and examples)."""
    tri = np.asarray(triangles, float)
    nrm = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    ln = np.linalg.norm(nrm, axis=1, keepdims=True)
    nrm = nrm / np.where(ln > 0, ln, 1.0)
    if binary:
        rec = np.dtype([("normal", "<f4", 3), ("v", "<f4", (3, 3)), ("attr", "<u2")])
        arr = np.zeros(len(tri), rec)
        arr["normal"] = nrm
        arr["v"] = tri
        with open(path, "wb") as f:
            f.write(b"gsph".ljust(80, b" "))
            f.write(struct.pack("<I", len(tri)))
            f.write(arr.tobytes())
        return
    lines = ["solid gsph"]
    for t, n in zip(tri, nrm):
        lines.append(f"  facet normal {n[0]:.9g} {n[1]:.9g} {n[2]:.9g}")
        lines.append("    outer loop")
        for v in t:
            lines.append(f"      vertex {v[0]:.9g} {v[1]:.9g} {v[2]:.9g}")
        lines.append("    endloop")
        lines.append("  endfacet")
    lines.append("endsolid gsph")
    Path(path).write_text("\n".join(lines) + "\n")


def inside_parity(tri, points) -> np.ndarray:
    """Inside mask by ray parity along +z (see the module docstring)."""
    pts = np.asarray(points, float)
    n = len(pts)
    if n == 0:
        return np.zeros(0, bool)
    scale = max(float(np.ptp(tri.reshape(-1, 3), axis=0).max()), 1e-30)
    # columns: distinct (x, y) of the points
    cols, col_of = np.unique(pts[:, :2], axis=0, return_inverse=True)
    col_of = col_of.ravel()
    cxy = cols + scale * np.array([1.2345678e-9 * math.sqrt(2.0), 2.3456789e-9 * math.sqrt(3.0)])
    order = np.lexsort((cxy[:, 1], cxy[:, 0]))
    sx = cxy[order, 0]
    hit_col, hit_z = [], []
    a, b, c = tri[:, 0], tri[:, 1], tri[:, 2]
    txmin = tri[:, :, 0].min(axis=1); txmax = tri[:, :, 0].max(axis=1)
    tymin = tri[:, :, 1].min(axis=1); tymax = tri[:, :, 1].max(axis=1)
    # candidate (triangle, column) pairs from the x extent, filtered by y, in chunks
    k0 = np.searchsorted(sx, txmin, "left"); k1 = np.searchsorted(sx, txmax, "right")
    counts = k1 - k0
    chunk = 2_000_000
    start = 0
    T = len(tri)
    while start < T:
        csum = np.cumsum(counts[start:])
        stop = start + max(1, int(np.searchsorted(csum, chunk, "right")))
        stop = min(stop, T)
        cnt = counts[start:stop]
        tot = int(cnt.sum())
        if tot:
            t_idx = np.repeat(np.arange(start, stop), cnt)
            offs = np.arange(tot) - np.repeat(np.cumsum(cnt) - cnt, cnt)
            ci = order[k0[t_idx] + offs]
            px, py = cxy[ci, 0], cxy[ci, 1]
            ok = (py >= tymin[t_idx]) & (py <= tymax[t_idx])
            t_idx, ci, px, py = t_idx[ok], ci[ok], px[ok], py[ok]
            ax_, ay_ = a[t_idx, 0], a[t_idx, 1]
            bx_, by_ = b[t_idx, 0], b[t_idx, 1]
            cx_, cy_ = c[t_idx, 0], c[t_idx, 1]
            d = (by_ - cy_) * (ax_ - cx_) + (cx_ - bx_) * (ay_ - cy_)
            nz = d != 0
            with np.errstate(divide="ignore", invalid="ignore"):
                w0 = ((by_ - cy_) * (px - cx_) + (cx_ - bx_) * (py - cy_)) / d
                w1 = ((cy_ - ay_) * (px - cx_) + (ax_ - cx_) * (py - cy_)) / d
                w2 = 1.0 - w0 - w1
            inside = nz & (w0 >= 0) & (w1 >= 0) & (w2 >= 0)
            z = w0 * a[t_idx, 2] + w1 * b[t_idx, 2] + w2 * c[t_idx, 2]
            hit_col.append(ci[inside]); hit_z.append(z[inside])
        start = stop
    if hit_col:
        hc = np.concatenate(hit_col); hz = np.concatenate(hit_z)
    else:
        hc = np.zeros(0, int); hz = np.zeros(0)
    # crossings above each point: sort hits by (column, z) and search
    zlo = min(float(pts[:, 2].min()), float(hz.min()) if len(hz) else 0.0)
    zspan = max(float(pts[:, 2].max()), float(hz.max()) if len(hz) else 0.0) - zlo + 1.0
    key_h = hc.astype(float) + (hz - zlo) / zspan * 0.5
    key_h.sort()
    key_p = col_of.astype(float) + (pts[:, 2] - zlo) / zspan * 0.5
    end_p = np.searchsorted(key_h, col_of.astype(float) + 0.75, "left")
    above = end_p - np.searchsorted(key_h, key_p, "right")
    return (above % 2) == 1


def winding_number(tri, points, chunk=200_000) -> np.ndarray:
    """Generalised winding number of each point (1 inside a closed outward-oriented mesh)."""
    pts = np.asarray(points, float)
    out = np.zeros(len(pts))
    T = len(tri)
    step = max(1, chunk // max(T, 1))
    for s in range(0, len(pts), step):
        p = pts[s:s + step, None, :]
        a = tri[None, :, 0] - p; b = tri[None, :, 1] - p; c = tri[None, :, 2] - p
        la = np.linalg.norm(a, axis=2); lb = np.linalg.norm(b, axis=2); lc = np.linalg.norm(c, axis=2)
        det = np.einsum("ijk,ijk->ij", a, np.cross(b, c))
        den = (la * lb * lc + np.einsum("ijk,ijk->ij", a, b) * lc
               + np.einsum("ijk,ijk->ij", b, c) * la + np.einsum("ijk,ijk->ij", c, a) * lb)
        out[s:s + step] = np.arctan2(det, den).sum(axis=1) / (2.0 * math.pi)
    return out


def _erode(mask, times, border=False):
    """Chessboard erosion of a boolean 3D array `times` times (3x3x3 neighbourhood); cells
    beyond the array count as `border`."""
    m = mask
    for _ in range(times):
        p = np.pad(m, 1, constant_values=border)
        out = np.ones_like(m)
        nx, ny, nz = m.shape
        for dx in range(3):
            for dy in range(3):
                for dz in range(3):
                    out &= p[dx:dx + nx, dy:dy + ny, dz:dz + nz]
        m = out
    return m


class Mesh(Shape):
    """A closed triangle mesh (STL), in its own frame (scaled, then placed by center and R)."""

    name = "stl"

    def __init__(self, dim, triangles, center=None, R=None, test="parity"):
        super().__init__(dim, center, R)
        if dim != 3:
            raise ValueError("STL meshes are 3D")
        self.tri = np.asarray(triangles, float)
        self.test = test

    def inside_local(self, q):
        if self.test == "winding":
            return winding_number(self.tri, q) > 0.5
        return inside_parity(self.tri, q)

    def inside(self, p):
        return self.inside_local(self.to_local(p))

    def local_bounds(self):
        v = self.tri.reshape(-1, 3)
        return v.min(axis=0), v.max(axis=0)

    def volume(self):
        t = self.tri
        return float(abs(np.einsum("ij,ij->i", t[:, 0], np.cross(t[:, 1], t[:, 2])).sum()) / 6.0)

    def _grid(self, dp, grow):
        lo, hi = self.local_bounds()
        # cell-centred from the lower corner of the bounding box: no point on an axis-aligned face
        lo = lo - grow; hi = hi + grow
        axes = [lo[a] + (np.arange(max(1, int(math.ceil((hi[a] - lo[a]) / dp - 1e-9)))) + 0.5) * dp for a in range(3)]
        g = np.meshgrid(*axes, indexing="ij")
        q = np.stack([x.ravel() for x in g], axis=1)
        return q, g[0].shape

    def fill_solid(self, dp, layers):
        q, shape = self._grid(dp, dp)
        ins = self.inside_local(q).reshape(shape)
        if layers is not None:
            ins &= ~_erode(ins, layers)
        return self.to_world(q[ins.ravel()])

    def fill_walls(self, dp, layers, open_top=False):
        q, shape = self._grid(dp, (layers + 1) * dp)
        out = ~self.inside_local(q).reshape(shape)
        keep = out & ~_erode(out, layers, border=True)
        if open_top:
            keep &= (q[:, 2] <= self.local_bounds()[1][2]).reshape(shape)
        return self.to_world(q[keep.ravel()])

    def fill_fluid(self, dp, origin):
        lo, hi = self.world_bounds()
        pts = lattice(lo, hi, dp, origin)
        return pts[self.inside(pts)] if len(pts) else pts

    def excludes(self, p, fill, dp, layers, margin, open_top=False):
        if fill == "solid":
            # inside, or outside within the margin (tested on points pushed along 6 directions)
            m = self.inside(p)
            for a in range(3):
                for s in (-1.0, 1.0):
                    e = np.zeros(3); e[a] = s * margin
                    m |= self.inside(np.asarray(p) + e)
            return m
        # walls: outside, within layers of the surface
        m = np.zeros(len(p), bool)
        if len(p) == 0:
            return m
        ins = self.inside(p)
        near = np.zeros(len(p), bool)
        for a in range(3):
            for s in (-1.0, 1.0):
                e = np.zeros(3); e[a] = s * margin
                near |= ~self.inside(np.asarray(p) + e)
        return near | ~ins


def icosphere(radius=1.0, subdivisions=2) -> np.ndarray:
    """Triangles of a geodesic sphere, outward oriented (tests and examples)."""
    t = (1.0 + 5 ** 0.5) / 2.0
    v = [[-1, t, 0], [1, t, 0], [-1, -t, 0], [1, -t, 0], [0, -1, t], [0, 1, t], [0, -1, -t], [0, 1, -t],
         [t, 0, -1], [t, 0, 1], [-t, 0, -1], [-t, 0, 1]]
    f = [[0, 11, 5], [0, 5, 1], [0, 1, 7], [0, 7, 10], [0, 10, 11], [1, 5, 9], [5, 11, 4], [11, 10, 2],
         [10, 7, 6], [7, 1, 8], [3, 9, 4], [3, 4, 2], [3, 2, 6], [3, 6, 8], [3, 8, 9], [4, 9, 5],
         [2, 4, 11], [6, 2, 10], [8, 6, 7], [9, 8, 1]]
    verts = [np.array(x, float) / np.linalg.norm(x) for x in v]
    faces = f
    for _ in range(subdivisions):
        cache = {}

        def mid(i, j):
            key = (min(i, j), max(i, j))
            if key not in cache:
                m = verts[i] + verts[j]
                verts.append(m / np.linalg.norm(m))
                cache[key] = len(verts) - 1
            return cache[key]

        nf = []
        for a, b, c in faces:
            ab, bc, ca = mid(a, b), mid(b, c), mid(c, a)
            nf += [[a, ab, ca], [b, bc, ab], [c, ca, bc], [ab, bc, ca]]
        faces = nf
    V = np.array(verts) * radius
    return V[np.array(faces)]


def box_triangles(size) -> np.ndarray:
    """Triangles of an axis-aligned box centred at the origin, outward oriented."""
    hx, hy, hz = (s / 2.0 for s in size)
    c = np.array([[x, y, z] for x in (-hx, hx) for y in (-hy, hy) for z in (-hz, hz)])
    # vertex index = 4 ix + 2 iy + iz
    quads = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    tris = []
    for a, b, cc, d in quads:
        tris += [[a, b, cc], [a, cc, d]]
    tri = c[np.array(tris)]
    # orient outward
    cen = tri.mean(axis=1)
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    flip = np.einsum("ij,ij->i", n, cen) < 0
    tri[flip] = tri[flip][:, ::-1]
    return tri

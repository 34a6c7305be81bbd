"""Halo exchange: the particles of a slab's first and last `width` cell columns are copied to
the neighbour ranks (`halo_width`: as many columns as the neighbour search reaches, 1 with
cells of 2h, 2 with cells of h, more where a model's neighbour pre-pass result (mDBC's wall
density, SPS's stress) is read from the halo copies: those must see all of their own
neighbours too).

Before the cell sort, `send_before_sort` appends to the owned particles [0, n_owned) the copies
of the neighbours' edge columns with the fields the sort and the force pass read (posm, velr,
kind, pid). After the sort, `index_lists` finds, on both sides, the sorted indices of those
columns: both ranks sort by (cell, id) on sub-grids of one global grid, so the particles of a
column come in the same order on the owner and on the neighbour, and `refresh` (before every
force pass, e.g. with the predicted state of the predictor-corrector) sends rows by index
without ids. Buffers are packed contiguously and staged through the host; with
decomp.cuda_aware the device buffers go to MPI directly.
"""

from __future__ import annotations

import math

import numpy as np

from ..pairs import uses_density_gradient
from .ops import column_cells, ranges_of

HALO_FIELDS = ("posm", "velr", "kind", "pid")


def halo_width(sim) -> int:
    """Cell columns of a halo (and of the periodic ghost columns): every neighbour of an owned
    particle, and everything a neighbour's pre-pass result depends on, lies in them.

    R = the search reach in columns (Physics.cell_reach). The force pass of an owned particle
    reads particles up to R columns beyond the slab face. With SPS the stress of such a halo
    copy comes from its own neighbours, R columns further: 2R; so does the density gradient of
    Antuono's diffusion. With mDBC the density of a halo wall particle (R columns out) comes
    from the fluid within 2h of its ghost node x_g = x + 2 d n, which lies up to
    G = max |2 d n_x| further along x: 2R + ceil(G / cell) columns
    (an owned wall particle's ghost node needs R + ceil(G / cell)). Moving boundary particles
    (kind 2) count 2 d in any direction (bodies turn) plus half the skin (they move within a
    step; fixed walls do not)."""
    phys = sim.phys
    R = int(phys.cell_reach)
    width = R
    if phys.viscosity == "sps" or uses_density_gradient(phys):
        width = 2 * R
    if phys.boundary == "mdbc":
        width = 2 * R + int(math.ceil(mdbc_ghost_reach(sim) / sim.grid.cell[0]))
    return width


def mdbc_ghost_reach(sim) -> float:
    """G: the largest x distance of an mDBC ghost node from its wall particle (m), over the
    scene's wall particles (fixed walls: |2 d n_x|; moving ones: 2 d + half the skin)."""
    from ..model_passes import scene_wall_geometry

    scene = sim.scene
    geo = scene_wall_geometry(sim.case, scene)
    kind = np.asarray(scene.state.kind)
    pid = np.asarray(scene.state.pid, np.int64)
    g = geo[pid]                                   # rows of the state, by id
    has = g[:, 3] > 0
    fixed = has & (kind == 1)
    moving = has & (kind != 1) & (kind != 0)
    reach = 0.0
    if fixed.any():
        reach = max(reach, float(np.max(np.abs(2.0 * g[fixed, 3] * g[fixed, 0]))))
    half_skin = 0.5 * max(sim.skin, 0.0)
    if moving.any():
        reach = max(reach, float(np.max(2.0 * g[moving, 3])) + half_skin)
    for body in getattr(scene, "bodies", []):
        normals = getattr(body, "normals", None)
        if normals is not None and len(normals):
            reach = max(reach, float(np.max(2.0 * np.asarray(normals)[:, 3])) + half_skin)
    return reach
OTHER_FACE = {"left": "right", "right": "left"}
TAG_HALO, TAG_REFRESH = 302, 310   # + 0/1 by the face a message leaves through (+ 10 k per field)


def pack(arrays) -> np.ndarray:
    """One contiguous byte buffer of host arrays (field after field)."""
    if not arrays:
        return np.zeros(0, np.uint8)
    return np.concatenate([np.ascontiguousarray(a).view(np.uint8).reshape(-1) for a in arrays])


def unpack(buf, m: int, specs):
    """The arrays of m rows that `pack` put in buf; specs: [(row shape, dtype), ...]."""
    out, pos = [], 0
    for tail, dtype in specs:
        dtype = np.dtype(dtype)
        nbytes = m * int(np.prod(tail, dtype=np.int64)) * dtype.itemsize
        out.append(np.frombuffer(buf[pos:pos + nbytes].tobytes(), dtype).reshape((m,) + tuple(tail)))
        pos += nbytes
    return out


def row_bytes(specs) -> int:
    return sum(int(np.prod(tail, dtype=np.int64)) * np.dtype(dt).itemsize for tail, dt in specs)


def specs_of(arrays):
    return [(tuple(a.shape[1:]), a.dtype) for a in arrays]


class Halo:
    """The two faces of a slab, "left" and "right", each with its neighbour rank (None at the
    ends of a non-periodic domain). With periodic x the slabs form a ring: the copies that cross
    the period are shifted by it (posm x), so that they lie in the receiver's ghost column."""

    def __init__(self, dec):
        self.dec = dec
        r, p = dec.rank, dec.size
        ring = dec.periodic
        self.peer = {"left": r - 1 if r > 0 else (p - 1 if ring else None),
                     "right": r + 1 if r < p - 1 else (0 if ring else None)}
        period = float(dec.period)
        # added to x of what this rank sends through a face
        self.shift = {"left": period if (ring and r == 0) else 0.0,
                      "right": -period if (ring and r == p - 1) else 0.0}
        self.n_from = {}      # face -> copies received before the sort
        self.n_to = {}        # face -> copies sent before the sort
        self.cols_to = {}     # face -> copies sent per edge column (width int64, my columns)
        self.cols_image = {}  # face -> the same copies per column where the receiver sorts them
        self.cols_from = {}   # face -> copies received per halo column
        self.send_idx = {}    # face -> sorted indices of my edge column (device)
        self.recv_idx = {}    # face -> sorted indices of the neighbour's copies here (device)
        self.bytes_sent = 0

    def faces(self):
        return [f for f in ("left", "right") if self.peer[f] is not None]

    @staticmethod
    def _tag(base, sent_through):
        # a message is named by the face it leaves through: with two ranks on a ring both faces
        # of a rank lead to the same neighbour
        return base + (0 if sent_through == "left" else 1)

    def _shifted(self, posm_rows, face):
        if self.shift[face] != 0.0 and len(posm_rows):
            posm_rows = np.array(posm_rows)
            posm_rows[:, 0] += posm_rows.dtype.type(self.shift[face])
        return posm_rows

    def _images(self, posm_rows, face):
        """(posm rows as the receiver gets them before its sort, the global column each lands
        in there). Across the period the shifted x is rounded: an image that would land outside
        the receiver's ghost columns (e.g. x = lo + L rounding just below hi, into an owned
        column) is moved by ulps into them; between ghost columns it may land in another column
        than its original's, and `index_lists` orders the rows as the receiver sorts them."""
        dec = self.dec
        rows = self._shifted(posm_rows, face)
        cols = dec.host_columns(rows)
        if self.shift[face] == 0.0 or not len(rows):
            return rows, cols
        K = dec.width
        lo, hi = (dec.nxg - K, dec.nxg) if self.shift[face] > 0 else (0, K)
        for _ in range(64):
            below, above = cols < lo, cols >= hi
            if not (below.any() or above.any()):
                return rows, cols
            x = rows[:, 0]
            x[below] = np.nextafter(x[below], x.dtype.type(np.inf))
            x[above] = np.nextafter(x[above], x.dtype.type(-np.inf))
            cols = dec.host_columns(rows)
        raise RuntimeError(f"halo of rank {dec.rank} ({face} face): periodic images outside the ghost columns "
                           f"{lo}..{hi - 1}: columns {sorted(set(cols.tolist()))}")

    # ------------------------------------------------------------------ before the sort
    def send_before_sort(self):
        """Append the neighbours' edge columns after the owned particles; returns n_local.
        Each message starts with the copies per column (width int64), then the packed rows;
        `index_lists` checks the sorted columns against these counts."""
        dec = self.dec
        ws, ops, comm = dec.ws, dec.ops, dec.comm
        n = dec.n_owned
        K = dec.width
        first, last = dec.bounds[dec.rank], dec.bounds[dec.rank + 1] - 1
        dec.kernels.launch_cells(n, ws.state.posm, ws.gridf, dec.gridn_global, ws.dd_col)
        ops.edge_code(n, ws.dd_col, np.uint32(first), np.uint32(last), np.uint32(K), ws.dd_code)
        lists, counts = ops.select(ws.dd_code, n, 4)
        # code 1: the first K columns, 2: the last K, 3: both (a slab narrower than 2K)
        parts = {"left": (1, 3), "right": (2, 3)}
        col0 = {"left": first, "right": last - K + 1}   # the face's first edge column
        send = {}
        for face in self.faces():
            rows = [(lists[c], int(counts[c])) for c in parts[face] if counts[c]]
            arrays = []
            for name in HALO_FIELDS:
                src = getattr(ws.state, name)
                chunks = [ops.to_host(ops.gather(src, idx, m)) for idx, m in rows]
                a = (np.concatenate(chunks) if chunks else np.zeros((0,) + tuple(src.shape[1:]), src.dtype))
                if name == "posm":
                    a, image_cols = self._images(a, face)
                arrays.append(a)
            cols = [ops.to_host(ops.gather(ws.dd_col, idx, m)) for idx, m in rows]
            cols = np.concatenate(cols).astype(np.int64) if cols else np.zeros(0, np.int64)
            self.cols_to[face] = np.bincount(cols - col0[face], minlength=K)[:K].astype(np.int64)
            # where the receiver sorts them: its halo columns, first to last
            if self.shift[face] > 0:
                g0 = dec.nxg - K
            elif self.shift[face] < 0:
                g0 = 0
            else:
                g0 = col0[face]
            per_col = np.bincount(np.asarray(image_cols, np.int64) - g0, minlength=K)[:K].astype(np.int64)
            self.cols_image[face] = per_col
            self.n_to[face] = sum(m for _, m in rows)
            send[face] = np.concatenate([per_col.view(np.uint8), pack(arrays)])
        specs = [(tuple(getattr(ws.state, k).shape[1:]), getattr(ws.state, k).dtype) for k in HALO_FIELDS]
        rb = row_bytes(specs)
        head = 8 * K
        # one message per face; the receiver learns its size by a probe and grows its buffers
        # before anything is written
        from mpi4py import MPI

        reqs = [comm.Isend(send[f], dest=self.peer[f], tag=self._tag(TAG_HALO, f)) for f in self.faces()]
        bufs = {}
        for face in self.faces():
            # what arrives at my left face left its sender through its right face
            tag = self._tag(TAG_HALO, OTHER_FACE[face])
            status = MPI.Status()
            comm.Probe(source=self.peer[face], tag=tag, status=status)
            nbytes = status.Get_count(MPI.BYTE)
            bufs[face] = np.empty(nbytes, np.uint8)
            comm.Recv(bufs[face], source=self.peer[face], tag=tag)
            self.cols_from[face] = bufs[face][:head].view(np.int64).copy()
            self.n_from[face] = (nbytes - head) // rb
            self.bytes_sent += send[face].nbytes
        _waitall(reqs)
        n_local = n + sum(self.n_from.values())
        dec.ensure_capacity(n_local)
        start = n
        for face in self.faces():        # the left neighbour's copies first, then the right's
            m = self.n_from[face]
            for name, rows in zip(HALO_FIELDS, unpack(bufs[face][head:], m, specs)):
                ops.put(dec.base(getattr(ws.state, name)), start, rows)
            start += m
        return n_local

    # ------------------------------------------------------------------- after the sort
    def index_lists(self):
        """The sorted indices of my edge columns and of the neighbours' copies (same order on
        both sides of a face: column by column, each row by row, each cell by id)."""
        dec = self.dec
        ws, ops = dec.ws, dec.ops
        nx = ws.grid.ncell[0]
        nrows = dec.nrows
        K = dec.width
        x0 = ws.grid.x0
        lo = dec.bounds[dec.rank] - x0          # first owned local column
        hi = dec.bounds[dec.rank + 1] - x0      # one past the last
        cols = {"left": (list(range(lo, lo + K)), list(range(lo - K, lo))),
                "right": (list(range(hi - K, hi)), list(range(hi, hi + K)))}
        # only the offsets of these (at most 4 K) columns come to the host, not the whole grid's
        wanted = sorted({c for f in self.faces() for side in cols[f] for c in side})
        if not wanted:
            return
        cells = np.concatenate([column_cells(nx, nrows, c) for c in wanted])
        where = np.concatenate([cells, cells + 1]).astype(np.uint32)
        bounds = ops.to_host(ops.gather(ws.offset, ops.to_device(where), len(where)))
        k = len(cells)
        starts, ends = bounds[:k].astype(np.int64), bounds[k:].astype(np.int64)
        part = {c: slice(i * nrows, (i + 1) * nrows) for i, c in enumerate(wanted)}

        def listed(columns):
            s = [ranges_of(starts[part[c]], ends[part[c]]) for c in columns]
            return np.concatenate(s), np.array([len(x) for x in s], np.int64)

        for face in self.faces():
            mine, theirs = cols[face]
            s, s_cols = listed(mine)
            t, t_cols = listed(theirs)
            if self.shift[face] != 0.0 and len(s):
                # the receiver sorts my images by (its column, row, id): order mine so
                s = self._receiver_order(s, face)
            if not (np.array_equal(s_cols, self.cols_to[face]) and np.array_equal(t_cols, self.cols_from[face])):
                raise RuntimeError(
                    f"halo bookkeeping of rank {dec.rank} with rank {self.peer[face]} ({face} face): sorted edge "
                    f"particles per column {s_cols.tolist()} for {self.cols_to[face].tolist()} sent, copies per "
                    f"column {t_cols.tolist()} for {self.cols_from[face].tolist()} received (a copy shifted by "
                    f"the period that rounded into another cell column)")
            self.send_idx[face] = (ops.to_device(s), len(s))
            self.recv_idx[face] = (ops.to_device(t), len(t))

    def _receiver_order(self, s, face):
        """My sorted edge rows s (device or host indices) reordered as the receiver sorts
        their periodic images: by (its column, row, id)."""
        dec = self.dec
        ws, ops = dec.ws, dec.ops
        idx = ops.to_device(s)
        m = len(s)
        posm = np.array(ops.to_host(ops.gather(ws.state.posm, idx, m)))
        pid = np.asarray(ops.to_host(ops.gather(ws.state.pid, idx, m)))
        cell = np.asarray(ops.to_host(ops.gather(ws.cellid, idx, m))).astype(np.int64)
        _, col = self._images(posm, face)
        row = cell // ws.grid.ncell[0]
        return np.asarray(s)[np.lexsort((pid, row, col))]

    def refresh(self, arrays):
        """Copy the rows of `arrays` (per-particle, sorted; arrays[0] the positions) of my edge
        columns into the neighbours' copies of them, e.g. the predicted positions before the
        second force pass."""
        dec = self.dec
        if not self.faces():
            return
        if dec.cuda_aware:
            return self._refresh_device(arrays)
        pending = self.start_refresh(arrays)
        self.wait_refresh(pending)
        self.finish_refresh(pending)

    def start_refresh(self, arrays):
        """Host-staged refresh, first part: receives posted, my edge rows gathered to the host
        and sent (nothing of it waits on the receivers). Returns what the other parts need."""
        dec = self.dec
        ops, comm = dec.ops, dec.comm
        faces = self.faces()
        specs = specs_of(arrays)
        reqs, bufs, sends = [], {}, {}
        rb = row_bytes(specs)
        for face in faces:
            bufs[face] = np.empty(self.recv_idx[face][1] * rb, np.uint8)
            reqs.append(comm.Irecv(bufs[face], source=self.peer[face], tag=self._tag(TAG_REFRESH, OTHER_FACE[face])))
        for face in faces:
            idx, m = self.send_idx[face]
            rows = [ops.to_host(ops.gather(a, idx, m)) for a in arrays]
            rows[0] = self._shifted(rows[0], face)
            sends[face] = pack(rows)
            reqs.append(comm.Isend(sends[face], dest=self.peer[face], tag=self._tag(TAG_REFRESH, face)))
            self.bytes_sent += sends[face].nbytes
        return arrays, specs, reqs, bufs, sends

    def wait_refresh(self, pending):
        """Second part: the messages of both faces complete (host only)."""
        if pending[2]:
            _waitall(pending[2])

    def finish_refresh(self, pending):
        """Last part: the received rows scattered into the halo copies."""
        arrays, specs, _, bufs, _ = pending
        ops = self.dec.ops
        for face in self.faces():
            idx, m = self.recv_idx[face]
            for a, rows in zip(arrays, unpack(bufs[face], m, specs)):
                ops.scatter(a, idx, ops.to_device(rows), m)

    def _refresh_device(self, arrays):
        """CUDA-aware MPI: the packed device buffers go to MPI as they are (one per field)."""
        dec = self.dec
        ops, comm, be = dec.ops, dec.comm, dec.backend
        dec.refreshes["device"] += 1
        reqs, recv, keep = [], {}, []
        for face in self.faces():
            idx, m = self.recv_idx[face]
            recv[face] = [be.empty((m,) + tuple(a.shape[1:]), a.dtype) for a in arrays]
            for k, buf in enumerate(recv[face]):
                reqs.append(comm.Irecv(buf, source=self.peer[face], tag=self._tag(TAG_REFRESH + 10 * k, OTHER_FACE[face])))
        be.synchronize()
        for face in self.faces():
            idx, m = self.send_idx[face]
            for k, a in enumerate(arrays):
                buf = ops.gather(a, idx, m)
                if k == 0 and self.shift[face] != 0.0 and m:
                    ops.add_x(buf, self.shift[face], m)
                keep.append(buf)
                be.synchronize()
                reqs.append(comm.Isend(buf, dest=self.peer[face], tag=self._tag(TAG_REFRESH + 10 * k, face)))
        _waitall(reqs)
        for face in self.faces():
            idx, m = self.recv_idx[face]
            for a, buf in zip(arrays, recv[face]):
                ops.scatter(a, idx, buf, m)


def _waitall(reqs):
    from mpi4py import MPI

    MPI.Request.Waitall(reqs)

"""Halo exchange: the particles of a slab's first and last cell column are copied to the
neighbour ranks (the columns are at least the kernel support wide, so one column is the whole
support of a face).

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

import numpy as np

from .ops import column_cells, ranges_of

HALO_FIELDS = ("posm", "velr", "kind", "pid")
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

    # ------------------------------------------------------------------ before the sort
    def send_before_sort(self):
        """Append the neighbours' edge columns after the owned particles; returns n_local."""
        dec = self.dec
        ws, ops, comm = dec.ws, dec.ops, dec.comm
        n = dec.n_owned
        first, last = dec.bounds[dec.rank], dec.bounds[dec.rank + 1] - 1
        dec.kernels.launch_cells(n, ws.state.posm, ws.gridf, dec.gridn_global, ws.dd_col)
        ops.edge_code(n, ws.dd_col, np.uint32(first), np.uint32(last), ws.dd_code)
        lists, counts = ops.select(ws.dd_code, n, 4)
        # code 1: first column, 2: last column, 3: both (a slab one column wide)
        parts = {"left": (1, 3), "right": (2, 3)}
        send = {}
        for face in self.faces():
            rows = [(lists[c], int(counts[c])) for c in parts[face] if counts[c]]
            arrays = []
            for name in HALO_FIELDS:
                src = getattr(ws.state, name)
                chunks = [ops.to_host(ops.gather(src, idx, m)) for idx, m in rows]
                a = (np.concatenate(chunks) if chunks else np.zeros((0,) + tuple(src.shape[1:]), src.dtype))
                arrays.append(self._shifted(a, face) if name == "posm" else a)
            self.n_to[face] = sum(m for _, m in rows)
            send[face] = pack(arrays)
        specs = [(tuple(getattr(ws.state, k).shape[1:]), getattr(ws.state, k).dtype) for k in HALO_FIELDS]
        rb = row_bytes(specs)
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
            self.n_from[face] = nbytes // rb
            self.bytes_sent += send[face].nbytes
        _waitall(reqs)
        n_local = n + sum(self.n_from.values())
        dec.ensure_capacity(n_local)
        start = n
        for face in self.faces():        # the left neighbour's copies first, then the right's
            m = self.n_from[face]
            for name, rows in zip(HALO_FIELDS, unpack(bufs[face], m, specs)):
                ops.put(dec.base(getattr(ws.state, name)), start, rows)
            start += m
        return n_local

    # ------------------------------------------------------------------- after the sort
    def index_lists(self):
        """The sorted indices of my edge columns and of the neighbours' copies (same order on
        both sides of a face)."""
        dec = self.dec
        ws, ops = dec.ws, dec.ops
        nx = ws.grid.ncell[0]
        nrows = dec.nrows
        x0 = ws.grid.x0
        lo = dec.bounds[dec.rank] - x0          # first owned local column
        hi = dec.bounds[dec.rank + 1] - x0      # one past the last
        cols = {"left": (lo, lo - 1), "right": (hi - 1, hi)}
        # only the offsets of these (at most four) columns come to the host, not the whole grid's
        wanted = sorted({c for f in self.faces() for c in cols[f]})
        if not wanted:
            return
        cells = np.concatenate([column_cells(nx, nrows, c) for c in wanted])
        where = np.concatenate([cells, cells + 1]).astype(np.uint32)
        bounds = ops.to_host(ops.gather(ws.offset, ops.to_device(where), len(where)))
        k = len(cells)
        part = {c: slice(i * nrows, (i + 1) * nrows) for i, c in enumerate(wanted)}
        for face in self.faces():
            mine, theirs = cols[face]
            s = ranges_of(bounds[:k][part[mine]], bounds[k:][part[mine]])
            t = ranges_of(bounds[:k][part[theirs]], bounds[k:][part[theirs]])
            if len(s) != self.n_to[face] or len(t) != self.n_from[face]:
                raise RuntimeError(
                    f"halo bookkeeping of rank {dec.rank} with rank {self.peer[face]} ({face} face): {len(s)} "
                    f"sorted edge particles for {self.n_to[face]} sent, {len(t)} copies for "
                    f"{self.n_from[face]} received")
            self.send_idx[face] = (ops.to_device(s), len(s))
            self.recv_idx[face] = (ops.to_device(t), len(t))

    def refresh(self, arrays):
        """Copy the rows of `arrays` (per-particle, sorted; arrays[0] the positions) of my edge
        columns into the neighbours' copies of them, e.g. the predicted positions before the
        second force pass."""
        dec = self.dec
        ops, comm = dec.ops, dec.comm
        faces = self.faces()
        if not faces:
            return
        specs = specs_of(arrays)
        if dec.cuda_aware:
            return self._refresh_device(arrays)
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
        _waitall(reqs)
        for face in faces:
            idx, m = self.recv_idx[face]
            for a, rows in zip(arrays, unpack(bufs[face], m, specs)):
                ops.scatter(a, idx, ops.to_device(rows), m)

    def _refresh_device(self, arrays):
        """CUDA-aware MPI: the packed device buffers go to MPI as they are (one per field)."""
        dec = self.dec
        ops, comm, be = dec.ops, dec.comm, dec.backend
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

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
TAG_HALO, TAG_REFRESH = 302, 303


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
    def __init__(self, dec):
        self.dec = dec
        r, p = dec.rank, dec.size
        self.left = r - 1 if r > 0 else None
        self.right = r + 1 if r < p - 1 else None
        self.n_from = {}      # neighbour -> copies received before the sort
        self.n_to = {}        # neighbour -> copies sent before the sort
        self.send_idx = {}    # neighbour -> sorted indices of my edge column (device)
        self.recv_idx = {}    # neighbour -> sorted indices of its copies here (device)
        self.bytes_sent = 0

    def neighbours(self):
        return [q for q in (self.left, self.right) if q is not None]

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
        parts = {self.left: (1, 3), self.right: (2, 3)}
        send = {}
        for q in self.neighbours():
            rows = [(lists[c], int(counts[c])) for c in parts[q] if counts[c]]
            arrays = []
            for name in HALO_FIELDS:
                src = getattr(ws.state, name)
                chunks = [ops.to_host(ops.gather(src, idx, m)) for idx, m in rows]
                arrays.append(np.concatenate(chunks) if chunks else
                              np.zeros((0,) + tuple(src.shape[1:]), src.dtype))
            self.n_to[q] = sum(m for _, m in rows)
            send[q] = pack(arrays)
        specs = [(tuple(getattr(ws.state, k).shape[1:]), getattr(ws.state, k).dtype) for k in HALO_FIELDS]
        rb = row_bytes(specs)
        # one message per neighbour and direction; the receiver learns its size by a probe and
        # grows its buffers before anything is written
        from mpi4py import MPI

        reqs = [comm.Isend(send[q], dest=q, tag=TAG_HALO) for q in self.neighbours()]
        bufs = {}
        for q in self.neighbours():
            status = MPI.Status()
            comm.Probe(source=q, tag=TAG_HALO, status=status)
            nbytes = status.Get_count(MPI.BYTE)
            bufs[q] = np.empty(nbytes, np.uint8)
            comm.Recv(bufs[q], source=q, tag=TAG_HALO)
            self.n_from[q] = nbytes // rb
            self.bytes_sent += send[q].nbytes
        _waitall(reqs)
        n_local = n + sum(self.n_from.values())
        dec.ensure_capacity(n_local)
        start = n
        for q in self.neighbours():        # left's copies first, then right's
            m = self.n_from[q]
            for name, rows in zip(HALO_FIELDS, unpack(bufs[q], m, specs)):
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
        cols = {self.left: (lo, lo - 1), self.right: (hi - 1, hi)}
        # only the offsets of these (at most four) columns come to the host, not the whole grid's
        wanted = sorted({c for q in self.neighbours() for c in cols[q]})
        if not wanted:
            return
        cells = np.concatenate([column_cells(nx, nrows, c) for c in wanted])
        where = np.concatenate([cells, cells + 1]).astype(np.uint32)
        bounds = ops.to_host(ops.gather(ws.offset, ops.to_device(where), len(where)))
        k = len(cells)
        part = {c: slice(i * nrows, (i + 1) * nrows) for i, c in enumerate(wanted)}
        for q in self.neighbours():
            mine, theirs = cols[q]
            s = ranges_of(bounds[:k][part[mine]], bounds[k:][part[mine]])
            t = ranges_of(bounds[:k][part[theirs]], bounds[k:][part[theirs]])
            if len(s) != self.n_to[q] or len(t) != self.n_from[q]:
                raise RuntimeError(
                    f"halo bookkeeping of rank {dec.rank} with rank {q}: {len(s)} sorted edge particles "
                    f"for {self.n_to[q]} sent, {len(t)} copies for {self.n_from[q]} received")
            self.send_idx[q] = (ops.to_device(s), len(s))
            self.recv_idx[q] = (ops.to_device(t), len(t))

    def refresh(self, arrays):
        """Copy the rows of `arrays` (per-particle, sorted) of my edge columns into the
        neighbours' copies of them, e.g. the predicted positions before the second force pass."""
        dec = self.dec
        ops, comm = dec.ops, dec.comm
        nbrs = self.neighbours()
        if not nbrs:
            return
        specs = specs_of(arrays)
        rb = row_bytes(specs)
        if dec.cuda_aware:
            return self._refresh_device(arrays)
        reqs, bufs, sends = [], {}, {}
        for q in nbrs:
            bufs[q] = np.empty(self.recv_idx[q][1] * rb, np.uint8)
            reqs.append(comm.Irecv(bufs[q], source=q, tag=TAG_REFRESH))
        for q in nbrs:
            idx, m = self.send_idx[q]
            sends[q] = pack([ops.to_host(ops.gather(a, idx, m)) for a in arrays])
            reqs.append(comm.Isend(sends[q], dest=q, tag=TAG_REFRESH))
            self.bytes_sent += sends[q].nbytes
        _waitall(reqs)
        for q in nbrs:
            idx, m = self.recv_idx[q]
            for a, rows in zip(arrays, unpack(bufs[q], m, specs)):
                ops.scatter(a, idx, ops.to_device(rows), m)

    def _refresh_device(self, arrays):
        """CUDA-aware MPI: the packed device buffers go to MPI as they are (one per field)."""
        dec = self.dec
        ops, comm, be = dec.ops, dec.comm, dec.backend
        reqs, recv, keep = [], {}, []
        for q in self.neighbours():
            idx, m = self.recv_idx[q]
            recv[q] = [be.empty((m,) + tuple(a.shape[1:]), a.dtype) for a in arrays]
            for k, buf in enumerate(recv[q]):
                reqs.append(comm.Irecv(buf, source=q, tag=TAG_REFRESH + 10 * k))
        be.synchronize()
        for q in self.neighbours():
            idx, m = self.send_idx[q]
            for k, a in enumerate(arrays):
                buf = ops.gather(a, idx, m)
                keep.append(buf)
                be.synchronize()
                reqs.append(comm.Isend(buf, dest=q, tag=TAG_REFRESH + 10 * k))
        _waitall(reqs)
        for q in self.neighbours():
            idx, m = self.recv_idx[q]
            for a, buf in zip(arrays, recv[q]):
                ops.scatter(a, idx, buf, m)


def _waitall(reqs):
    from mpi4py import MPI

    MPI.Request.Waitall(reqs)

"""Migration: owned particles whose cell column now belongs to another rank move there with
their whole state (every per-particle array of ParticleState, the global id included); the
halo copies of the last step are dropped. One Alltoallv of packed rows (any rank to any rank, so
that a rebalance may move bounds by many columns); counts are exchanged first and the buffers
grow before anything is written, so no particle is ever dropped."""

from __future__ import annotations

import numpy as np

from .halo import pack, row_bytes, unpack


def migrate(dec) -> int:
    """Particles [0, ws.n) (owned ones marked in ws.dd_owned, their global column in ws.dd_col)
    -> the new owned set in ws.state[0, n_owned); returns n_owned."""
    from mpi4py import MPI

    ws, ops, comm = dec.ws, dec.ops, dec.comm
    P, r = dec.size, dec.rank
    n = ws.n
    ops.destination(n, ws.dd_col, ws.dd_owned, dec.rank_of_col, np.uint32(P), ws.dd_code)
    lists, counts = ops.select(ws.dd_code, n, P + 1)     # code P: halo copies, dropped
    send_counts = np.array(counts[:P], np.int64)
    send_counts[r] = 0
    recv_counts = np.array(comm.alltoall([int(c) for c in send_counts]), np.int64)
    n_keep = int(counts[r])
    n_new = n_keep + int(recv_counts.sum())
    dec.ensure_capacity(max(n_new, n))
    names = dec.fields
    specs = [(tuple(getattr(ws.state, k).shape[1:]), getattr(ws.state, k).dtype) for k in names]
    rb = row_bytes(specs)
    segments = []
    for d in range(P):
        m = int(send_counts[d])
        if m:
            segments.append(pack([ops.to_host(ops.gather(getattr(ws.state, k), lists[d], m)) for k in names]))
    sendbuf = np.concatenate(segments) if segments else np.zeros(0, np.uint8)
    recvbuf = np.empty(int(recv_counts.sum()) * rb, np.uint8)
    sc = send_counts * rb
    rc = recv_counts * rb
    sd = np.concatenate([[0], np.cumsum(sc)[:-1]])
    rd = np.concatenate([[0], np.cumsum(rc)[:-1]])
    comm.Alltoallv([sendbuf, (sc, sd), MPI.BYTE], [recvbuf, (rc, rd), MPI.BYTE])
    # the kept particles, compacted into the spare buffers, then the arrivals after them
    for k in names:
        dst = dec.base(getattr(ws.spare, k))
        if n_keep:
            ops.gather_into(getattr(ws.state, k), lists[r], n_keep, dst)
    start = n_keep
    for s in range(P):
        m = int(recv_counts[s])
        if not m:
            continue
        seg = recvbuf[int(rd[s]):int(rd[s]) + m * rb]
        for k, rows in zip(names, unpack(seg, m, specs)):
            ops.put(dec.base(getattr(ws.spare, k)), start, rows)
        start += m
    ws.swap()
    dec.migrated += int(send_counts.sum())
    return n_new

"""The two helpers of gsph.decomp.ops that need atomics on the GPU: a compaction by code and a
histogram. The order within a code is not deterministic; every caller sorts afterwards (the
cell sort orders by (cell, id)), so the results do not depend on it."""

from __future__ import annotations

import numpy as np
from numba import cuda

TPB = 256


@cuda.jit
def _count(code, n, counts):
    i = cuda.grid(1)
    if i < n:
        c = code[i]
        if c < counts.shape[0]:
            cuda.atomic.add(counts, c, np.uint32(1))


@cuda.jit
def _fill(code, n, starts, cursor, out):
    i = cuda.grid(1)
    if i < n:
        c = code[i]
        if c < cursor.shape[0]:
            slot = cuda.atomic.add(cursor, c, np.uint32(1))
            out[starts[c] + slot] = np.uint32(i)


def _blocks(n):
    return (max(n, 1) + TPB - 1) // TPB


def bincount(code, n, nbins):
    counts = cuda.to_device(np.zeros(nbins, np.uint32))
    if n:
        _count[_blocks(n), TPB](code, np.uint32(n), counts)
    return counts.copy_to_host().astype(np.int64)


def select(code, n, ncodes):
    counts = bincount(code, n, ncodes)
    starts = np.concatenate([[0], np.cumsum(counts)]).astype(np.uint32)
    total = int(starts[-1])
    out = cuda.device_array(max(total, 1), np.uint32)
    if n:
        cursor = cuda.to_device(np.zeros(ncodes, np.uint32))
        _fill[_blocks(n), TPB](code, np.uint32(n), cuda.to_device(starts), cursor, out)
    return [out[int(starts[k]):int(starts[k + 1])] for k in range(ncodes)], counts

"""The two helpers of gsph.decomp.ops that need atomics on the GPU: a compaction by code and a
histogram. The order within a code is not deterministic; every caller sorts afterwards (the
cell sort orders by (cell, id)), so the results do not depend on it."""

from __future__ import annotations

import numpy as np
from numba import cuda

from ..cuda.cache import jit as cached_jit

TPB = 256


@cached_jit
def _count(code, n, counts):
    i = cuda.grid(1)
    if i < n:
        c = code[i]
        if c < counts.shape[0]:
            cuda.atomic.add(counts, c, np.uint32(1))


@cached_jit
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


@cached_jit
def _flag(code, n, flags):
    i = cuda.grid(1)
    if i < flags.shape[0]:
        flags[i] = np.uint32(1) if (i < n and code[i] == np.uint32(1)) else np.uint32(0)


@cached_jit
def _split_fill(code, n, pos, ones, zeros):
    i = cuda.grid(1)
    if i < n:
        p = pos[i]
        if code[i] == np.uint32(1):
            ones[p] = np.uint32(i)
        else:
            zeros[np.uint32(i) - p] = np.uint32(i)


_SPLIT = {}   # the split's buffers, grown when short (an allocation per sort would cost a cuMemAlloc)


def _buffer(name, n):
    a = _SPLIT.get(name)
    if a is None or a.shape[0] < n:
        a = cuda.device_array(max(n, 1), np.uint32)
        _SPLIT[name] = a
    return a


def split(code, n):
    """(indices with code == 1, their count, the others, their count), each in ascending order
    (a scan, not atomics: the force pass over a list reads its particles in memory order).
    The lists are views of buffers that the next call overwrites."""
    from ..cuda.kernels import exclusive_scan, scan_scratch

    flags = _buffer("flags", n + 1)[:n + 1]
    _flag[_blocks(n + 1), TPB](code, np.uint32(n), flags)
    pos = _buffer("pos", n + 1)[:n + 1]
    if _SPLIT.get("scratch_n", -1) < n + 1:
        _SPLIT["scratch"], _SPLIT["scratch_n"] = scan_scratch(n + 1), n + 1
    exclusive_scan(flags, pos, _SPLIT["scratch"])
    m1 = int(pos[n:n + 1].copy_to_host()[0])
    ones = _buffer("ones", m1)[:max(m1, 1)]
    zeros = _buffer("zeros", n - m1)[:max(n - m1, 1)]
    if n:
        _split_fill[_blocks(n), TPB](code, np.uint32(n), pos, ones, zeros)
    return ones, m1, zeros, n - m1

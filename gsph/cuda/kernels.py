"""The GPU side of `Kernels`: a counting sort by cell (atomics, a scan, a scatter, then each cell
ordered by particle id so that every run and the CPU backend sum in the same order) and the
block reductions behind the time step and the health check. Nothing leaves the device inside a
step except the four numbers of the reduction."""

from __future__ import annotations

import math

import numpy as np
from numba import cuda

from ..backend import simulator_active
from ..kernels_base import PARTICLE_WORK, KernelsBase, Stats
from ..pairs import PROBLEM_LOST
from .cache import jit as cached_jit
from .launch import FastKernel, copy_to_host, fast_kernel, memset_u32

# elements per scan block (two per thread): 2048 makes the scan of ~2.3M cells (cells of h)
# three launches (two scans and one add) instead of five
SCAN_BLOCK = 2048
U1 = np.uint32(1)
U0 = np.uint32(0)


@fast_kernel
def _zero(a):
    i = cuda.grid(1)
    if i < a.shape[0]:
        a[i] = 0


def _make_cell_count(cell_of):
    """cellid[i] (the exact cell index, gsph.pairs.make_cell_of) and slot[i], the particle's
    place among its cell's particles (an atomic count), in one pass."""

    @fast_kernel
    def cell_count(n, posm, gridf, gridn, cellid, counts, slot):
        i = cuda.grid(1)
        if i < n:
            iu = np.uint32(i)
            cell_of(iu, posm, gridf, gridn, cellid)
            slot[iu] = cuda.atomic.add(counts, cellid[iu], U1)

    return cell_count


@fast_kernel
def _scan_blocks(data, out, block_sums):
    """Exclusive scan of each block of SCAN_BLOCK elements (Blelloch, in shared memory)."""
    temp = cuda.shared.array(SCAN_BLOCK, np.uint32)
    tid = cuda.threadIdx.x
    base = cuda.blockIdx.x * SCAN_BLOCK
    n = data.shape[0]
    for k in range(2):
        g = base + 2 * tid + k
        temp[2 * tid + k] = data[g] if g < n else U0
    offset = 1
    d = SCAN_BLOCK >> 1
    while d > 0:
        cuda.syncthreads()
        if tid < d:
            ai = offset * (2 * tid + 1) - 1
            bi = offset * (2 * tid + 2) - 1
            temp[bi] += temp[ai]
        offset <<= 1
        d >>= 1
    if tid == 0:
        block_sums[cuda.blockIdx.x] = temp[SCAN_BLOCK - 1]
        temp[SCAN_BLOCK - 1] = U0
    d = 1
    while d < SCAN_BLOCK:
        offset >>= 1
        cuda.syncthreads()
        if tid < d:
            ai = offset * (2 * tid + 1) - 1
            bi = offset * (2 * tid + 2) - 1
            t = temp[ai]
            temp[ai] = temp[bi]
            temp[bi] += t
        d <<= 1
    cuda.syncthreads()
    for k in range(2):
        g = base + 2 * tid + k
        if g < out.shape[0]:
            out[g] = temp[2 * tid + k]


@fast_kernel
def _add_block_sums(out, sums):
    g = cuda.grid(1)
    if g < out.shape[0]:
        out[g] += sums[g // SCAN_BLOCK]


def scan_scratch(n: int) -> list:
    """The block-sum buffers of `exclusive_scan` for up to n outputs (allocated once per run:
    an allocation inside the step costs a cuMemAlloc, and numba's deferred frees synchronise)."""
    out = []
    while True:
        nblocks = (n + SCAN_BLOCK - 1) // SCAN_BLOCK
        out.append((cuda.device_array(nblocks, np.uint32), cuda.device_array(nblocks, np.uint32)))
        if nblocks <= 1:
            return out
        n = nblocks


def exclusive_scan(data, out, scratch=None, level=0):
    """out[k] = sum(data[:k]) for k < len(out) (len(out) may be len(data) + 1: the total).
    In place (data is out) as well: each block reads its elements before it writes them.
    scratch: `scan_scratch(len(out))` or larger (None: allocated here)."""
    n = out.shape[0]
    nblocks = (n + SCAN_BLOCK - 1) // SCAN_BLOCK
    if scratch is None:
        scratch = scan_scratch(n)
    sums, scanned = scratch[level]
    _scan_blocks[nblocks, SCAN_BLOCK // 2](data, out, sums)
    if nblocks > 1:
        if sums.shape[0] != nblocks:   # (a larger scratch; a run's is exact: no new views a step)
            sums = sums[:nblocks]
            scanned = scanned[:nblocks]
        exclusive_scan(sums, scanned, scratch, level + 1)
        _add_block_sums[(n + 255) // 256, 256](out, scanned)


@fast_kernel
def _scatter_keys(cellid, slot, offset, pid, perm, key):
    # perm[k]: the particle that goes to place k (cell order, arbitrary within a cell: the
    # atomics' order); key[k] = its id, which _order_cells sorts each cell by
    i = cuda.grid(1)
    if i < cellid.shape[0]:
        k = offset[cellid[i]] + slot[i]
        perm[k] = np.uint32(i)
        key[k] = pid[i]


@fast_kernel
def _order_cells(offset, key, perm, cell_out):
    # Insertion sort of each cell's particles by id, on the contiguous copy key[k] = pid[perm[k]]
    # (no indirect loads): cells hold tens of particles, nearly sorted from the last step.
    # cell_out[k] = c: the sorted particles' cell ids (no gather of cellid needed).
    c = cuda.grid(1)
    if c < offset.shape[0] - 1:
        start = offset[c]
        end = offset[c + 1]
        cu = np.uint32(c)
        if start < end:
            cell_out[start] = cu
        k = start + U1
        while k < end:
            p = perm[k]
            kk = key[k]
            m = k
            while m > start and key[m - U1] > kk:
                key[m] = key[m - U1]
                perm[m] = perm[m - U1]
                m -= U1
            key[m] = kk
            perm[m] = p
            cell_out[k] = cu
            k += U1


@fast_kernel
def _gather_state(perm, posm, velr, acc, kind, dposm, dvelr, dacc, dkind):
    # the sorted copy of the per-particle rows (pid is sorted already: the key of _order_cells)
    k = cuda.grid(1)
    if k < perm.shape[0]:
        ku = np.uint32(k)
        p = perm[ku]
        for c in range(4):
            cu = np.uint32(c)
            dposm[ku, cu] = posm[p, cu]
            dvelr[ku, cu] = velr[p, cu]
            dacc[ku, cu] = acc[p, cu]
        dkind[ku] = kind[p]


STATS_THREADS = 256


NO_PROBLEM = float(1 << 40)


@cached_jit
def _reset_stats(res):
    res[0] = 0.0
    res[1] = 0.0
    res[2] = NO_PROBLEM
    res[3] = 0.0
    res[4] = 0.0


def _make_particle_check(stats, F):
    """One particle's share of the health check: (|a|^2, |v|^2, |rho/rho0 - 1|, problem key,
    lost); the key puts the most telling problem first (lowest code), then the lowest index."""
    LOST = np.uint8(PROBLEM_LOST)

    @cuda.jit(device=True, inline=True)
    def particle_check(i, posm, velr, acc, kind, gridf, prm):
        a2, v2, dv, pr = stats(np.uint32(i), posm, velr, acc, kind, gridf, prm)
        bad = np.int64(1) << np.int64(40); lost = np.int32(0)
        if pr == LOST:
            lost = np.int32(1)
        elif pr != np.uint8(0):
            bad = (np.int64(pr) << np.int64(32)) + np.int64(i)
        return a2, v2, dv, bad, lost

    return particle_check


def _make_stats_kernel(stats, F):
    ZERO = F(0.0)
    BIG = np.int64(1) << np.int64(40)
    check = _make_particle_check(stats, F)
    block_reduce = _make_block_reduce(F)

    @fast_kernel
    def stats_kernel(posm, velr, acc, kind, gridf, prm, mask, use_mask, res, res_next):
        i = cuda.grid(1)
        a2 = ZERO; v2 = ZERO; dv = ZERO; bad = BIG; lost = np.int32(0)
        if i < posm.shape[0] and (use_mask == 0 or mask[i] != np.uint8(0)):
            a2, v2, dv, bad, lost = check(i, posm, velr, acc, kind, gridf, prm)
        block_reduce(a2, v2, dv, bad, lost, res, res_next)

    return stats_kernel


def _make_block_reduce(F):
    """The block's reduction of the health check into res (see stats_kernel), and the reset
    of the next reduction's buffer by thread 0 of the grid."""

    @cuda.jit(device=True, inline=True)
    def block_reduce(a2, v2, dv, bad, lost, res, res_next):
        # res (float64): max |a|^2, max |v|^2, min problem key (problem << 32 | index; exact in
        # float64 below 2^53), max |rho/rho0 - 1|, the number of lost particles: one copy
        # brings the whole answer back. res_next, the buffer of the next reduction, is reset
        # here (nothing else touches it now): no reset launch before each reduction.
        if cuda.grid(1) == 0:
            res_next[0] = 0.0
            res_next[1] = 0.0
            res_next[2] = NO_PROBLEM
            res_next[3] = 0.0
            res_next[4] = 0.0
        sa = cuda.shared.array(STATS_THREADS, F)
        sv = cuda.shared.array(STATS_THREADS, F)
        sd = cuda.shared.array(STATS_THREADS, F)
        sb = cuda.shared.array(STATS_THREADS, np.int64)
        sl = cuda.shared.array(STATS_THREADS, np.int32)
        tid = cuda.threadIdx.x
        sa[tid] = a2; sv[tid] = v2; sd[tid] = dv; sb[tid] = bad; sl[tid] = lost
        s = STATS_THREADS // 2
        while s > 0:
            cuda.syncthreads()
            if tid < s:
                sa[tid] = max(sa[tid], sa[tid + s])
                sv[tid] = max(sv[tid], sv[tid + s])
                sd[tid] = max(sd[tid], sd[tid + s])
                sb[tid] = min(sb[tid], sb[tid + s])
                sl[tid] = sl[tid] + sl[tid + s]
            s //= 2
        if tid == 0:
            cuda.atomic.max(res, 0, np.float64(sa[0]))
            cuda.atomic.max(res, 1, np.float64(sv[0]))
            cuda.atomic.min(res, 2, np.float64(sb[0]))
            cuda.atomic.max(res, 3, np.float64(sd[0]))
            if sl[0] > 0:
                cuda.atomic.add(res, 4, np.float64(sl[0]))

    return block_reduce


def _make_verlet_stats_kernel(verlet, stats, F):
    """The Verlet update and the end-of-step health check of its result in one launch: each
    thread updates its particle, then reads the new state back (its own writes) for the
    reduction. One launch and one pass over the state less a step than verlet + stats."""
    ZERO = F(0.0)
    BIG = np.int64(1) << np.int64(40)
    check = _make_particle_check(stats, F)
    block_reduce = _make_block_reduce(F)

    @fast_kernel
    def verlet_stats(n, posm, velr, prev, acc, kind, dt, dtv, euler, rho0, gridf, prm, res, res_next):
        i = cuda.grid(1)
        a2 = ZERO; v2 = ZERO; dv = ZERO; bad = BIG; lost = np.int32(0)
        if i < n:
            verlet(np.uint32(i), posm, velr, prev, acc, kind, dt, dtv, euler, rho0)
            a2, v2, dv, bad, lost = check(i, posm, velr, acc, kind, gridf, prm)
        block_reduce(a2, v2, dv, bad, lost, res, res_next)

    return verlet_stats


class _ScanScratch:
    def __init__(self, levels):
        self.levels = levels


def _grid(n, tpb=256):
    return (max(n, 1) + tpb - 1) // tpb, tpb


class CUDAKernels(KernelsBase):
    # slot: the sort's atomic counts (each particle's place in its cell); also the lost-particle
    # codes (lost_code is slot: the two are never live at once). perm: the sort's permutation.
    # Both are views of the integrator's first scratch array where it has one (see
    # _init_workspace): 8 bytes a particle less.
    particle_work = PARTICLE_WORK + ("slot", "perm")

    def __init__(self, backend, phys):
        super().__init__(backend, phys)
        self._stats_kernel = _make_stats_kernel(self.stats_fn, self.F)
        self._verlet_stats = _make_verlet_stats_kernel(self.verlet_fn, self.stats_fn, self.F)
        self._cell_count = _make_cell_count(self.cell_fn)

    def _init_workspace(self, ws):
        # The sort's two temporaries live in the integrator's scratch (acc_p, posm_p or velr_p:
        # at least 4 words a particle), which holds nothing at a sort: a step fills it after the
        # sort (the rates, the half step) and spends it before the end-of-step check, whose
        # removal of lost particles (the lost codes, then a sort) comes last.
        scratch = next((getattr(ws, a) for a in ("acc_p", "posm_p", "velr_p") if getattr(ws, a, None) is not None), None)
        if scratch is not None and ws.n > 0:
            words = scratch.reshape(scratch.size).view(np.uint32)
            ws.perm = words[:ws.n]
            ws.slot = words[ws.n:2 * ws.n]
        else:
            ws.slot = cuda.device_array(ws.n, np.uint32)
            ws.perm = cuda.device_array(ws.n, np.uint32)
        # not an array attribute: the MPI decomposition re-views per-cell arrays by their length
        ws.scan = _ScanScratch(scan_scratch(ws.grid.ncells + 1))
        # two result buffers, used in turn (each reduction resets the other)
        res = cuda.device_array((2, 5), np.float64)
        _reset_stats[1, 1](res[0])
        ws.res_rows = (res[0], res[1])
        ws.res_turn = 0
        ws.res_host = cuda.pinned_array(5, np.float64)
        ws.no_mask = cuda.device_array(1, np.uint8)

    def lost_code(self, ws):
        return ws.slot

    def sort(self, ws):
        """Counting sort by cell, each cell ordered by particle id; a memset of the counts and 4
        launches besides the scan (3 launches for up to 4M cells): cells + counts, scatter (+
        the ids as keys), the per-cell order (+ the sorted cell ids), and one gather of posm,
        velr, acc, kind into the spare, which becomes the state."""
        s = ws.state
        n = ws.n
        ncells = ws.grid.ncells
        # the counts go into offset (ncells + 1 entries, the last stays 0), scanned in place:
        # no per-cell counts array (4 bytes a cell: 3-5 bytes a particle with cells of h)
        memset_u32(ws.offset)
        self._cell_count[_grid(n)](np.uint32(n), s.posm, ws.gridf, ws.gridn, ws.cellid, ws.offset, ws.slot)
        exclusive_scan(ws.offset, ws.offset, ws.scan.levels)
        d = ws.spare
        _scatter_keys[_grid(n)](ws.cellid, ws.slot, ws.offset, s.pid, ws.perm, d.pid)
        # the unsorted cell ids are spent: cellid receives the sorted ones
        _order_cells[_grid(ncells)](ws.offset, d.pid, ws.perm, ws.cellid)
        _gather_state[_grid(n)](ws.perm, s.posm, s.velr, s.acc, s.kind, d.posm, d.velr, d.acc, d.kind)
        ws.swap()

    def stats(self, ws, posm=None, velr=None, acc=None, mask=None) -> Stats:
        s = ws.state
        res, res_next = ws.res_rows[ws.res_turn], ws.res_rows[1 - ws.res_turn]
        ws.res_turn = 1 - ws.res_turn
        self._stats_kernel[_grid(ws.n, STATS_THREADS)](
            s.posm if posm is None else posm, s.velr if velr is None else velr,
            s.acc if acc is None else acc, s.kind, ws.gridf, ws.prm,
            ws.no_mask if mask is None else mask, np.int32(mask is not None), res, res_next)
        return self._read_stats(ws, res)

    def verlet_checked(self, ws, dt, dtv, euler) -> Stats:
        """`verlet`, then `stats` of the new state with the rates in ws.acc_p, in one launch."""
        s = ws.state
        res, res_next = ws.res_rows[ws.res_turn], ws.res_rows[1 - ws.res_turn]
        ws.res_turn = 1 - ws.res_turn
        self._verlet_stats[_grid(ws.n, STATS_THREADS)](
            np.uint32(ws.n), s.posm, s.velr, s.acc, ws.acc_p, s.kind, self.F(dt), self.F(dtv),
            np.uint32(1 if euler else 0), ws.rho0, ws.gridf, ws.prm, res, res_next)
        return self._read_stats(ws, res)

    def _read_stats(self, ws, res) -> Stats:
        copy_to_host(res, ws.res_host)
        r = ws.res_host
        key, lost = int(r[2]), int(r[4])
        if key != 1 << 40:
            return Stats(0.0, 0.0, 0.0, key & 0xFFFFFFFF, key >> 32, lost)
        return Stats(float(r[0]), float(r[1]), float(r[3]), -1, 0, lost)

    # -- MPI decomposition (gsph.decomp): the reductions over the particles a rank owns -----
    def stats_masked(self, ws, mask, posm=None, velr=None, acc=None):
        """`stats` over the particles with mask[i] != 0 only (the halo copies are left out)."""
        return self.stats(ws, posm, velr, acc, mask=mask)

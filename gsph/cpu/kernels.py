"""The CPU side of `Kernels`: sorting by cell and the reductions, with numba on the host."""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from ..kernels_base import KernelsBase, Stats
from ..pairs import PROBLEM_LOST
from .cache import njit as stable_njit


@njit(cache=True)
def _cell_offsets(cell_sorted, ncells, offset):
    # offset[c] = first sorted particle of cell c; offset[ncells] = n
    n = cell_sorted.shape[0]
    c = 0
    for k in range(n):
        cell = cell_sorted[k]
        while c <= cell:
            offset[c] = k
            c += 1
    while c <= ncells:
        offset[c] = n
        c += 1


@njit(parallel=True, cache=True)
def _gather_rows(src, perm, dst):
    for k in prange(perm.shape[0]):
        p = perm[k]
        for c in range(src.shape[1]):
            dst[k, c] = src[p, c]


@njit(parallel=True, cache=True)
def _gather(src, perm, dst):
    for k in prange(perm.shape[0]):
        dst[k] = src[perm[k]]


class CPUKernels(KernelsBase):
    def __init__(self, backend, phys):
        super().__init__(backend, phys)
        stats = self.stats_fn

        @stable_njit(parallel=True)
        def _stats(posm, velr, acc, kind, gridf, prm, a2, v2, dv, problem):
            for i in prange(posm.shape[0]):
                a2[i], v2[i], dv[i], problem[i] = stats(np.uint32(i), posm, velr, acc, kind, gridf, prm)

        self._stats = _stats

    def sort(self, ws):
        """Sort particles by (cell, id) into the spare buffers and swap: afterwards ws.spare
        holds the state as it was (the last good state) and ws.state the sorted copy."""
        s = ws.state
        self.launch_cells(ws.n, s.posm, ws.gridf, ws.gridn, ws.cellid)
        perm = np.lexsort((s.pid, ws.cellid))
        d = ws.spare
        for name in ("posm", "velr", "acc"):
            _gather_rows(getattr(s, name), perm, getattr(d, name))
        _gather(s.kind, perm, d.kind)
        _gather(s.pid, perm, d.pid)
        cells = ws.cellid[perm]
        ws.cellid[:] = cells
        _cell_offsets(cells, ws.grid.ncells, ws.offset)
        ws.swap()

    def stats(self, ws, posm=None, velr=None, acc=None, mask=None) -> Stats:
        """The health-check reduction (kernels_base.Stats) over the particles with mask[i] != 0
        when a mask is given (MPI: not the halo copies)."""
        s = ws.state
        n = ws.n
        a2 = np.empty(n, self.F); v2 = np.empty(n, self.F); dv = np.empty(n, self.F)
        problem = np.empty(n, np.uint8)
        self._stats(s.posm if posm is None else posm, s.velr if velr is None else velr,
                    s.acc if acc is None else acc, s.kind, ws.gridf, ws.prm, a2, v2, dv, problem)
        if mask is not None:
            out = np.asarray(mask[:n]) == 0
            a2[out] = 0; v2[out] = 0; dv[out] = 0; problem[out] = 0
        lost = problem == PROBLEM_LOST
        n_lost = int(np.count_nonzero(lost))
        if n_lost:
            problem[lost] = 0
        if problem.any():
            # most telling problem first (lowest code), then the lowest index
            key = np.where(problem > 0, problem.astype(np.int64) << 32, np.int64(1) << 40) + np.arange(n)
            k = int(np.argmin(key))
            return Stats(0.0, 0.0, 0.0, k, int(problem[k]), n_lost)
        return Stats(float(a2.max(initial=0.0)), float(v2.max(initial=0.0)), float(dv.max(initial=0.0)),
                     -1, 0, n_lost)

    # -- MPI decomposition (gsph.decomp): the reductions over the particles a rank owns -----
    def stats_masked(self, ws, mask, posm=None, velr=None, acc=None):
        return self.stats(ws, posm, velr, acc, mask=mask)

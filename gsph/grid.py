"""The cell grid over the (local) domain box: cells of at least the support 2h plus a skin."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Grid:
    lo: tuple
    hi: tuple
    dim: int
    ncell: tuple       # cells per axis (3 entries; 1 on unused axes)
    cell: tuple        # cell size per axis
    # A slab of an MPI decomposition is a sub-grid of the global grid: the same origin, cell
    # size and box (lo, hi), only the cell columns x0 .. x0 + ncell[0] - 1 of nx_global.
    x0: int = 0
    nx_global: int = 0  # 0: the grid is the whole grid (ncell[0])

    @classmethod
    def cover(cls, lo, hi, dim, min_cell) -> "Grid":
        lo3 = list(lo) + [0.0] * (3 - dim)
        hi3 = list(hi) + [0.0] * (3 - dim)
        n, size = [], []
        for a in range(3):
            if a < dim:
                length = hi3[a] - lo3[a]
                k = max(1, int(math.floor(length / min_cell)))
                n.append(k)
                size.append(length / k)
            else:
                n.append(1)
                size.append(1.0)
        return cls(tuple(lo3), tuple(hi3), dim, tuple(n), tuple(size))

    @property
    def ncells(self) -> int:
        return int(np.prod(self.ncell))

    @property
    def min_cell(self) -> float:
        return min(self.cell[: self.dim])

    @property
    def gridf(self) -> np.ndarray:
        """(lo_x, lo_y, lo_z, 1/cell_x, 1/cell_y, 1/cell_z, hi_x, hi_y, hi_z) in float64."""
        return np.array([*self.lo, *(1.0 / c for c in self.cell), *self.hi], np.float64)

    @property
    def gridn(self) -> np.ndarray:
        """(nx, ny, nz, x0, nx_global): the cells of this grid and where its columns lie in the
        global grid (x0 = 0, nx_global = nx without a decomposition)."""
        return np.array([*self.ncell, self.x0, self.nx_global or self.ncell[0]], np.uint32)

    def slab(self, x0: int, nx: int) -> "Grid":
        """The sub-grid of columns x0 .. x0 + nx - 1 of this (global) grid."""
        from dataclasses import replace

        nxg = self.nx_global or self.ncell[0]
        assert self.x0 == 0 and 0 <= x0 and nx >= 1 and x0 + nx <= nxg, (x0, nx, nxg)
        return replace(self, ncell=(nx, *self.ncell[1:]), x0=x0, nx_global=nxg)

"""MPI slab decomposition along x: comm (rank -> GPU), slabs (bounds, load balance), halo
(copies within the support of the slab faces), migrate (particles that cross a face)."""

from .comm import device_for_rank, launched_by_mpi, local_rank, world
from .decomposition import Decomposition, DecompositionError

__all__ = ["Decomposition", "DecompositionError", "device_for_rank", "launched_by_mpi", "local_rank", "world"]

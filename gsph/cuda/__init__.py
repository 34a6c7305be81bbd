"""CUDA backend: numba.cuda launchers, the counting sort by cell and the reductions."""

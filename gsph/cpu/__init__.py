"""CPU backend: numba njit(parallel=True) launchers and the host-side neighbour sort."""

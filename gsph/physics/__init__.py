"""Per-pair and per-particle SPH math, written once as plain Python functions.

Each module offers factories `make_*(F, ...)` that return plain, undecorated functions of scalars
(``math.*`` only, no allocation) with every constant typed as the float type `F`
(``np.float32`` or ``np.float64``): a bare Python literal would promote numba's single-precision
arithmetic to float64. `gsph.backend` compiles the functions for the CPU (``njit``) or the GPU
(``cuda.jit(device=True)``); the same functions run uncompiled in unit tests.
"""

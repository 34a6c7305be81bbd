"""The backend is a value: `CPU()` or `CUDA(device)`.

It compiles the plain physics functions for its target (`jit`), wraps a per-particle function in
a launcher that runs it once per particle (`launcher`), and moves arrays (`to_device`,
`to_host`). The algorithms that cannot be written once (sorting by cell, reductions) live in
gsph.cpu and gsph.cuda behind the same `Kernels` interface.
"""

from __future__ import annotations

import os
import numpy as np
from numba import cuda  # module level: the simulator swaps this global inside kernels

# No `nnan`/`ninf`: the health check must still see NaN and inf.
CPU_FASTMATH = {"nsz", "arcp", "contract", "afn", "reassoc"}


def simulator_active() -> bool:
    return os.environ.get("NUMBA_ENABLE_CUDASIM", "0") not in ("", "0")


class CPU:
    """numba njit(parallel=True) on the host."""

    name = "cpu"

    def __repr__(self):
        return "CPU()"

    def jit(self, fn, fastmath=True):
        from .cpu.cache import njit

        return njit(fastmath=CPU_FASTMATH if fastmath else False)(fn)

    def launcher(self, fn):
        from numba import prange

        from .cpu.cache import njit

        def launch(n, *args):
            for i in prange(n):
                fn(np.uint32(i), *args)

        compiled = njit(parallel=True)(launch)

        def run(n, *args):
            compiled(n, *args)

        def warm(*args):
            # compile for these argument types now (a launch over no particle)
            compiled(0, *args)

        run.warm = warm
        run.dispatcher = compiled
        return run

    def rows_launcher(self, fn):
        """Like `launcher`, over a list of particles: run(m, idx, *args) calls fn(idx[k], *args)
        for k < m (the force pass split around the MPI halo refresh, gsph.decomp)."""
        from numba import prange

        from .cpu.cache import njit

        def launch(m, idx, *args):
            for k in prange(m):
                fn(np.uint32(idx[k]), *args)

        compiled = njit(parallel=True)(launch)

        def run(m, idx, *args):
            if m > 0:
                compiled(m, idx, *args)

        return run

    def to_device(self, a):
        return np.ascontiguousarray(a)

    def to_host(self, a):
        return np.asarray(a)

    def empty(self, shape, dtype):
        return np.empty(shape, dtype)

    def zeros(self, shape, dtype):
        return np.zeros(shape, dtype)

    def kernels(self, phys):
        from .cpu.kernels import CPUKernels

        return _cached(CPUKernels, self, phys)

    def describe(self) -> str:
        from numba import config

        return f"cpu (numba njit, {config.NUMBA_NUM_THREADS} threads)"

    def synchronize(self):
        pass


def per_particle_kernel(fn):
    """The CUDA launcher's kernel: one thread per particle calls fn(i, *args)."""

    # The arrays come as one tuple: numba-cuda's dispatcher takes no *args in a kernel's signature.
    def kernel(n, args):
        i = cuda.grid(1)
        if i < n:
            fn(np.uint32(i), *args)

    return kernel


def rows_kernel(fn):
    """The CUDA rows launcher's kernel: thread k calls fn(idx[k], *args) for k < m."""

    def kernel(m, idx, args):
        k = cuda.grid(1)
        if k < m:
            fn(np.uint32(idx[k]), *args)

    return kernel


class CUDA:
    """numba.cuda kernels on one GPU (or the CUDA simulator when NUMBA_ENABLE_CUDASIM=1)."""

    name = "cuda"
    threads_per_block = 128

    def __init__(self, device: int = 0):
        from numba import cuda

        self.device = device
        if not simulator_active():
            cuda.select_device(device)

    def __repr__(self):
        return f"CUDA({self.device})"

    def jit(self, fn, fastmath=True):
        from numba import cuda

        return cuda.jit(device=True, fastmath=fastmath)(fn)

    def launcher(self, fn, fastmath=True, threads_per_block=None):
        from .cuda.cache import jit
        from .cuda.launch import FastKernel

        kernel = per_particle_kernel(fn)
        compiled = jit(kernel, fastmath=fastmath)
        tpb = int(threads_per_block or self.threads_per_block)
        # prepared argument lists (gsph.cuda.launch): numba's dispatch types and marshals every
        # argument on every launch
        fast = FastKernel(compiled)

        def run(n, *args):
            if n > 0:
                fast.launch((n + tpb - 1) // tpb, tpb, (np.uint32(n), args))

        def warm(*args):
            # compile for these argument types now: one thread that does nothing (i >= n = 0)
            compiled[1, 1](np.uint32(0), args)

        run.warm = warm
        run.kernel = compiled
        return run

    def rows_launcher(self, fn, fastmath=True):
        """`launcher` over a list of particles: run(m, idx, *args), thread k -> particle idx[k]."""
        from .cuda.cache import jit

        compiled = jit(rows_kernel(fn), fastmath=fastmath)
        tpb = self.threads_per_block

        def run(m, idx, *args):
            if m > 0:
                compiled[(m + tpb - 1) // tpb, tpb](np.uint32(m), idx, args)

        return run

    def to_device(self, a):
        from numba import cuda

        return cuda.to_device(np.ascontiguousarray(a))

    def to_host(self, a):
        return a.copy_to_host()

    def empty(self, shape, dtype):
        from numba import cuda

        return cuda.device_array(shape, dtype)

    def zeros(self, shape, dtype):
        from numba import cuda

        return cuda.to_device(np.zeros(shape, dtype))

    ALIGN = 256

    def empty_many(self, specs):
        """Arrays of the (shape, dtype) pairs `specs`, as views of one device allocation (each
        256-byte aligned): one allocation's rounding instead of one per array."""
        from numba import cuda

        sizes = [int(np.prod(shape)) * np.dtype(dt).itemsize for shape, dt in specs]
        starts, total = [], 0
        for nb in sizes:
            starts.append(total)
            total += -(-nb // self.ALIGN) * self.ALIGN
        if simulator_active() or total == 0:
            return [cuda.device_array(shape, dt) for shape, dt in specs]
        buf = cuda.device_array(total, np.uint8)
        out = []
        for (shape, dt), start, nb in zip(specs, starts, sizes):
            if nb == 0:
                out.append(cuda.device_array(shape, dt))
                continue
            out.append(buf[start:start + nb].view(np.dtype(dt)).reshape(shape))
        return out

    def copy_into(self, dev, host):
        dev.copy_to_device(np.ascontiguousarray(host))

    def kernels(self, phys):
        from .cuda.kernels import CUDAKernels

        return _cached(CUDAKernels, self, phys)

    def describe(self) -> str:
        from numba import cuda

        if simulator_active():
            return "cuda (numba CUDA simulator)"
        dev = cuda.get_current_device()
        name = dev.name.decode() if isinstance(dev.name, bytes) else dev.name
        return f"cuda ({name}, compute capability {dev.compute_capability[0]}.{dev.compute_capability[1]})"

    def synchronize(self):
        from numba import cuda

        cuda.synchronize()


_KERNELS: dict = {}


def _cached(cls, backend, phys):
    # Compiled kernels are cached by (backend, Physics record): the record is the key.
    key = (cls.__name__, repr(backend), phys)
    if key not in _KERNELS:
        _KERNELS[key] = cls(backend, phys)
    return _KERNELS[key]


def gpu_available() -> bool:
    if simulator_active():
        return False
    try:
        from numba import cuda

        return bool(cuda.is_available()) and len(cuda.gpus) > 0
    except Exception:
        return False


def select(name: str = "auto", device: int = 0):
    """'cpu', 'cuda' or 'auto' (CUDA when a real GPU is present, else the CPU)."""
    if name == "auto":
        name = "cuda" if gpu_available() else "cpu"
    if name == "cpu":
        return CPU()
    if name == "cuda":
        return CUDA(device)
    raise ValueError(f"backend {name!r}: allowed cpu, cuda, auto")

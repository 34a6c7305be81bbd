"""Kernel launches with the argument list prepared once per set of device arrays.

numba-cuda's `kernel[grid, block](*args)` types every argument (the dispatcher's overload
lookup), then marshals every array into its seven to nine fields (`_Kernel._prepare_args`) and
builds a launch configuration, on every call: tens of microseconds of Python for a kernel with
ten arrays, while the short kernels of a step (the sort's, the update, the reductions) run for
less than that on the GPU. The GPU then waits for the host.

`FastKernel` does the typing and the marshalling once for a set of arguments (keyed by the
identities of the arrays, held by weak references, and the types of the scalars) and keeps the
kernel parameters in ctypes storage; a launch with the same arrays only writes the scalars
into their slots and calls cuLaunchKernel. The parameter layout is numba's own (the fields
`_prepare_args` produces, in its order), so the kernel sees exactly what a numba launch passes.

It is the default since tests/test_gpu_launch.py (prepared launches bit-identical to numba's)
and tests/test_gpu.py passed on an H100 (2026-12-13, benchmarks/RESULTS.md, eighth session):
GSPH_CUDA_LAUNCH = "numba" sends every launch through numba's dispatcher (the baseline of the
measurements there); the simulator always uses numba's path. (Not GSPH_LAUNCH: the slurm/
scripts use that for the MPI launcher.)
"""

from __future__ import annotations

import ctypes
import os
import weakref

import numpy as np

from numba import cuda

from ..backend import simulator_active

_MODE = os.environ.get("GSPH_CUDA_LAUNCH", "prepared")  # (a test may set it: read at each launch)
if _MODE not in ("prepared", "numba"):
    raise ValueError(f"GSPH_CUDA_LAUNCH={_MODE!r}: allowed prepared, numba")

# scalar numba types -> the ctypes storage numba's _prepare_args gives them
_CTYPES = {"uint8": ctypes.c_uint8, "int8": ctypes.c_int8, "uint16": ctypes.c_uint16,
           "int16": ctypes.c_int16, "uint32": ctypes.c_uint32, "int32": ctypes.c_int32,
           "uint64": ctypes.c_uint64, "int64": ctypes.c_int64, "float32": ctypes.c_float,
           "float64": ctypes.c_double, "bool": ctypes.c_bool, "boolean": ctypes.c_bool}

_MAX_ENTRIES = 8  # prepared argument sets kept per kernel (a run alternates state and spare)


_DEVICE_TYPES: set = set()


def _is_device_array(a) -> bool:
    t = type(a)
    if t in _DEVICE_TYPES:
        return True
    if simulator_active():
        return False
    from numba.cuda.cudadrv.devicearray import DeviceNDArray

    if isinstance(a, DeviceNDArray):
        _DEVICE_TYPES.add(t)
        return True
    return False


def _flatten(args, out):
    for a in args:
        if isinstance(a, tuple):
            _flatten(a, out)
        else:
            out.append(a)
    return out


class _Prepared:
    """One argument set's parameter storage: ctypes objects, the void* array that points at
    them, and the slots of the scalars (their positions among the flattened arguments)."""

    __slots__ = ("refs", "storage", "params", "addr", "scalars", "handle")

    def __init__(self, kernel, args, flat):
        from numba.cuda import types

        self.refs = tuple(weakref.ref(a) for a in flat if _is_device_array(a))
        storage = []
        scalars = []
        pos = [0]

        def walk(ty, val):
            if isinstance(ty, types.BaseTuple):
                for t, v in zip(ty, val):
                    walk(t, v)
                return
            i = pos[0]
            pos[0] += 1
            if isinstance(ty, types.Array):
                fields = []
                kernel._prepare_args(ty, val, 0, [], fields)
                storage.extend(ctypes.c_int64(int(f)) for f in fields)
                return
            ct = _CTYPES.get(str(ty))
            if ct is None:
                raise NotImplementedError(f"prepared launch: argument type {ty}")
            c = ct(val)
            storage.append(c)
            scalars.append((i, c))

        for t, v in zip(kernel.argument_types, args):
            walk(t, v)
        self.storage = storage
        self.scalars = tuple(scalars)
        self.params = (ctypes.c_void_p * max(len(storage), 1))(*[ctypes.addressof(c) for c in storage])
        self.addr = ctypes.addressof(self.params)
        self.handle = kernel._codelibrary.get_cufunc().handle


class FastKernel:
    """A `cuda.jit` kernel launched as fk[grid, block](*args), with prepared arguments when
    every array argument is a numba device array (else, and in the simulator, numba's launch)."""

    def __init__(self, dispatcher):
        self.dispatcher = dispatcher
        self.entries: dict = {}
        self.sim = simulator_active()
        # arrays made afresh for every launch (views taken in the caller) never hit the cache:
        # past 32 misses with fewer hits than misses, the kernel stays on numba's path
        self.hits = 0
        self.misses = 0
        self._configs: dict = {}

    def __getitem__(self, config):
        c = self._configs.get(config)
        if c is None:
            grid, block = config
            c = self._configs[config] = _Config(self, int(grid), int(block))
        return c

    def launch(self, grid: int, block: int, args):
        if self.sim or _MODE != "prepared":
            self.dispatcher[grid, block](*args)
            return
        flat = _flatten(args, [])
        key = tuple(id(a) if _is_device_array(a) else type(a) for a in flat)
        e = self.entries.get(key)
        if e:
            for r in e.refs:
                if r() is None:
                    e = None
                    break
        if e is None:
            # the first launch with these arguments goes through numba (it compiles and checks
            # them); the next ones are prepared
            self.dispatcher[grid, block](*args)
            self.misses += 1
            if self.misses <= 32 or self.hits >= self.misses:
                self._prepare(key, args, flat)
            return
        if e is False:
            self.dispatcher[grid, block](*args)
            return
        self.hits += 1
        for i, c in e.scalars:
            c.value = flat[i]
        err, = _driver().cuLaunchKernel(e.handle, grid, 1, 1, block, 1, 1, 0, 0, e.addr, 0)
        if int(err) != 0:
            raise RuntimeError(f"cuLaunchKernel of {self.dispatcher.__name__}: {err!r}")

    def _prepare(self, key, args, flat):
        d = self.dispatcher
        argtypes = tuple(d.typeof_pyval(a) for a in args)
        kernel = d.overloads.get(argtypes)
        if len(self.entries) >= _MAX_ENTRIES:
            self.entries.pop(next(iter(self.entries)))
        # (numpy scalars have a shape too: only host arrays, which numba copies, are refused)
        if kernel is None or any(isinstance(a, np.ndarray) for a in flat):
            self.entries[key] = False  # host arrays (numba copies them): always numba's launch
            return
        try:
            self.entries[key] = _Prepared(kernel, args, flat)
        except NotImplementedError:
            self.entries[key] = False


class _Config:
    __slots__ = ("fk", "grid", "block")

    def __init__(self, fk, grid, block):
        self.fk, self.grid, self.block = fk, grid, block

    def __call__(self, *args):
        if self.grid > 0:
            self.fk.launch(self.grid, self.block, args)


_DRIVER = None


def _driver():
    global _DRIVER
    if _DRIVER is None:
        from cuda.bindings import driver

        _DRIVER = driver
    return _DRIVER


def fast_kernel(fn=None, **jit_options):
    """`cuda.jit(**jit_options)(fn)` (cached on disk: gsph.cuda.cache) wrapped in a FastKernel
    (usable as a decorator)."""
    from .cache import jit

    if fn is None:
        return lambda f: FastKernel(jit(f, **jit_options))
    return FastKernel(jit(fn, **jit_options))


def memset_u32(a, value: int = 0):
    """a[:] = value (a uint32 device array) by cuMemsetD32Async on the default stream: no
    kernel launch, ordered with the kernels (numba's device_memset is synchronous on it)."""
    n = int(a.size)
    if n == 0:
        return
    if simulator_active():
        a[:] = value
        return
    ptr = a.__cuda_array_interface__["data"][0]
    err, = _driver().cuMemsetD32Async(ptr, int(value), n, 0)
    if int(err) != 0:
        raise RuntimeError(f"cuMemsetD32Async: {err!r}")


def copy_to_host(dev, host):
    """dev -> host (a pinned numpy array of the same size) by cuMemcpyDtoH: synchronous, as
    numba's copy_to_host, without its Python (a few microseconds a call instead of tens)."""
    if simulator_active() or _MODE != "prepared":
        dev.copy_to_host(host)
        return host
    err, = _driver().cuMemcpyDtoH(host.ctypes.data, dev.__cuda_array_interface__["data"][0], host.nbytes)
    if int(err) != 0:
        raise RuntimeError(f"cuMemcpyDtoH: {err!r}")
    return host

"""numba's on-disk cache for the CPU backend's closures.

The physics factories (gsph.physics, gsph.pairs) return closures over typed constants and over
other compiled functions. numba keys a cached closure by a pickle of its cell contents, and a
pickled dispatcher carries a per-process uuid, so the key never matches in the next process and
every run (every MPI rank, every test process) recompiled everything (~3-25 s). `njit` here
keys the cells by what determines the code instead: for a compiled function its bytecode
(marshal: code, constants, names), its options, the stamp of its source file, the values of the
plain globals it reads and, recursively, its own cells; for anything else numba's own pickle.
"""

from __future__ import annotations

import hashlib
import marshal
import os
import types

import numpy as np
from numba import njit as _numba_njit
from numba.core.caching import FunctionCache
from numba.core.dispatcher import Dispatcher
from numba.core.serialize import dumps

_PLAIN = (bool, int, float, complex, str, bytes, type(None), np.generic)


def _source_stamp(fn) -> bytes:
    path = getattr(fn.__code__, "co_filename", "")
    try:
        st = os.stat(path)
        return f"{path}:{st.st_mtime_ns}:{st.st_size}".encode()
    except OSError:
        return path.encode()


def _options_key(options) -> bytes:
    # sets (fastmath flags) in a fixed order: their repr follows the per-process string hash
    return repr(sorted((k, sorted(v) if isinstance(v, (set, frozenset)) else v)
                       for k, v in options.items())).encode()


def _function_key(fn, options, seen) -> bytes:
    if id(fn) in seen:
        return b"<cycle>"
    seen = seen | {id(fn)}
    parts = [marshal.dumps(fn.__code__), _options_key(options), _source_stamp(fn)]
    # the module-level values the code reads (numba freezes them as compile-time constants)
    for name in fn.__code__.co_names:
        if name in fn.__globals__:
            parts.append(name.encode() + b"=" + _value_key(fn.__globals__[name], seen, top=False))
    if fn.__closure__:
        parts.extend(_value_key(c.cell_contents, seen) for c in fn.__closure__)
    return b"F(" + b"|".join(parts) + b")"


def _is_dispatcher(v) -> bool:
    # numba's CPU dispatchers, and numba-cuda's (not a numba.core Dispatcher): a compiled
    # function with its source and options
    return isinstance(v, Dispatcher) or (hasattr(v, "py_func") and isinstance(getattr(v, "targetoptions", None), dict))


def _value_key(v, seen, top=True) -> bytes:
    if _is_dispatcher(v):
        return _function_key(v.py_func, v.targetoptions, seen)
    if isinstance(v, types.FunctionType):
        return _function_key(v, {}, seen)
    if isinstance(v, (tuple, list)):
        return b"T(" + b",".join(_value_key(x, seen, top) for x in v) + b")"
    if isinstance(v, _PLAIN):
        return repr((type(v).__name__, v)).encode()
    if isinstance(v, types.ModuleType):
        return b"M:" + v.__name__.encode()
    if not top:
        return b"?" + type(v).__name__.encode()   # globals numba cannot freeze anyway
    return dumps(v)


def code_key(fn) -> tuple:
    """(hash of the bytecode, hash of the cells' stable key): what numba's index key hashes."""
    cells = b""
    if fn.__closure__ is not None:
        cells = b"|".join(_value_key(c.cell_contents, frozenset({id(fn)})) for c in fn.__closure__)
    h = lambda x: hashlib.sha256(x).hexdigest()  # noqa: E731
    return (h(fn.__code__.co_code), h(cells))


def content_tag(fn, options) -> str:
    """A short name suffix per content (see njit)."""
    return hashlib.sha256(_function_key(fn, options, frozenset())).hexdigest()[:16]


class StableFunctionCache(FunctionCache):
    def _index_key(self, sig, codegen):
        return (sig, codegen.magic_tuple(), code_key(self._py_func))


def njit(fn=None, **options):
    """numba.njit(cache=True, **options) with the stable closure key above."""
    def wrap(f):
        # a name per content: the closures of one factory share a qualified name, and numba
        # mangles symbols by name and a per-process counter, so two cached variants (e.g. the
        # periodic and the plain neighbour loop) loaded into one process could share a symbol
        if f.__closure__:
            f.__qualname__ = f"{f.__qualname__}_k{content_tag(f, options)}"
        d = _numba_njit(**options)(f)
        d._cache = StableFunctionCache(d.py_func)
        return d
    return wrap(fn) if fn is not None else wrap

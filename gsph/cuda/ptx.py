"""PTX of the hot kernels, compiled without a GPU (numba-cuda[cu13] brings NVVM).

Used by the CI test that keeps single-precision kernels free of float64 arithmetic and of the
signed-index wraparound code numba adds for negative indices, and by `gsph bench --ptx`.
"""

from __future__ import annotations

import re
import shutil
import subprocess
import tempfile
import types as _pytypes

import numpy as np


def _compile_only_device(cc):
    # Device functions ask the current device for its compute capability, and there is no
    # device here: answer for the target instead (compile-only, nothing is launched).
    import numba.cuda.dispatcher as dispatcher

    dispatcher.get_current_device = lambda: _pytypes.SimpleNamespace(compute_capability=cc)


def _array(dtype, ndim):
    from numba import types

    base = {np.float32: types.float32, np.float64: types.float64}.get(dtype, dtype)
    return base[:, ::1] if ndim == 2 else base[::1]


def force_kernel_ptx(phys, cc=(9, 0)) -> str:
    """PTX of the force kernel for the Physics record `phys`."""
    from numba import cuda, types

    from ..backend import per_particle_kernel
    from ..pairs import make_force_particle

    _compile_only_device(cc)
    fast = phys.precision in ("single", "mixed")
    jit = lambda fn: cuda.jit(device=True, fastmath=fast)(fn)  # noqa: E731
    fn = make_force_particle(phys, jit)
    F = phys.float_type
    Fs = types.float32 if F is np.float32 else types.float64
    f2 = Fs[:, ::1]
    p2 = (types.float32 if phys.pos_type is np.float32 else types.float64)[:, ::1]   # posm (mixed: f64)
    sig = (types.uint32, types.Tuple((p2, f2, types.uint8[::1], types.uint32[::1], types.uint32[::1],
                                      types.uint32[::1], Fs[::1], f2, types.uint32[::1], f2, f2)))
    ptx, _ = cuda.compile_ptx(per_particle_kernel(fn), sig, cc=cc, fastmath=fast)
    return ptx


def verlet_kernel_ptx(cc=(9, 0)) -> str:
    """PTX of the single-precision Verlet update kernel (gsph.physics.updates)."""
    from numba import cuda, types

    from ..backend import per_particle_kernel
    from ..physics.updates import make_updates

    _compile_only_device(cc)
    jit = lambda fn: cuda.jit(device=True, fastmath=True)(fn)  # noqa: E731
    verlet = make_updates(np.float32, jit)[3]
    f2 = types.float32[:, ::1]
    f = types.float32
    sig = (types.uint32, types.Tuple((f2, f2, f2, f2, types.uint8[::1], f, f, types.uint32, f)))
    ptx, _ = cuda.compile_ptx(per_particle_kernel(verlet), sig, cc=cc, fastmath=True)
    return ptx


def count_f64(ptx: str) -> int:
    """float64 arithmetic and conversions (loads/stores of f64 would also count)."""
    return len(re.findall(r"\.f64\b", ptx))


def count_wraparound(ptx: str) -> int:
    """selp.b64: the select numba emits for Python's negative-index wraparound."""
    return len(re.findall(r"\bselp\.b64\b", ptx))


def registers(ptx: str, arch: str = "sm_90") -> int | None:
    """Registers per thread from ptxas -v, where ptxas is installed (else None)."""
    ptxas = shutil.which("ptxas")
    if ptxas is None:
        return None
    for attempt in range(2):
        with tempfile.NamedTemporaryFile("w", suffix=".ptx", delete=False) as f:
            f.write(ptx)
            name = f.name
        proc = subprocess.run([ptxas, f"-arch={arch}", "-v", name, "-o", "/dev/null"], capture_output=True, text=True)
        out = proc.stderr + proc.stdout
        m = re.search(r"Used (\d+) registers", out)
        if m:
            return int(m.group(1))
        # an older ptxas than numba's NVVM: retry with the PTX version it knows (diagnostic only)
        old = re.search(r"current version is '([\d.]+)'", out)
        if not old:
            return None
        ptx = re.sub(r"^\.version [\d.]+", f".version {old.group(1)}", ptx, count=1, flags=re.M)
    return None


def model_pass_ptx(name, phys, cc=(9, 0)) -> str:
    """PTX of a pass of the model menu: 'mdbc' (the mDBC wall pass), 'mls' or 'shepard' (the
    density re-initialisation), 'shift' (the particle shifting's gather), 'density_gradient' (Antuono's
    diffusion's renormalised density gradient)."""
    from numba import cuda, types

    from ..backend import per_particle_kernel
    from .. import pairs

    _compile_only_device(cc)
    fast = phys.precision in ("single", "mixed")
    jit = lambda fn: cuda.jit(device=True, fastmath=fast)(fn)  # noqa: E731
    F = phys.float_type
    Fs = types.float32 if F is np.float32 else types.float64
    f2 = Fs[:, ::1]
    p2 = (types.float32 if phys.pos_type is np.float32 else types.float64)[:, ::1]   # posm (mixed: f64)
    u32 = types.uint32[::1]
    if name == "mdbc":
        fn = pairs.make_mdbc_wall(phys, jit)
        args = (p2, f2, types.uint8[::1], u32, u32, Fs[::1], Fs[::1], types.int64[::1], f2, f2)
    elif name == "density_gradient":
        fn = pairs.make_density_gradient_particle(phys, jit)
        args = (p2, f2, types.uint8[::1], u32, u32, u32, Fs[::1], f2)
    elif name == "shift":
        fn = pairs.make_shift_particle(phys, jit)
        args = (p2, f2, types.uint8[::1], u32, u32, u32, Fs[::1], f2, Fs)
    else:
        fn = {"mls": pairs.make_mls_density, "shepard": pairs.make_shepard_density}[name](phys, jit)
        args = (p2, f2, types.uint8[::1], u32, u32, u32, Fs[::1], f2, Fs[::1])
    ptx, _ = cuda.compile_ptx(per_particle_kernel(fn), (types.uint32, types.Tuple(args)), cc=cc, fastmath=fast)
    return ptx

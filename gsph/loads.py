"""Loads of a packed per-particle record: ``load4(a, i) -> (a[i, 0], a[i, 1], a[i, 2], a[i, 3])``
for an (n, 4) array (posm, velr).

On a GPU in single precision this is one 16-byte vector load through the read-only data cache
(``ld.global.nc.v4.f32``, CUDA C's float4 ``__ldg``): one instruction where four scalar loads
were, measured as the faster layout of the force kernel (benchmarks/RESULTS.md). A record is
16-byte aligned: device allocations are 256-byte aligned and a row is 16 bytes. The arrays read
this way must not be written by the same kernel (the read-only cache is not coherent with the
kernel's own stores): posm in every neighbour loop, velr in the force pass. Elsewhere (the
CPU, double precision, the CUDA simulator) it is the four scalar loads.
"""

from __future__ import annotations

import numpy as np


def _scalar_load4(jit):
    U0 = np.uint32(0); U1 = np.uint32(1); U2 = np.uint32(2); U3 = np.uint32(3)

    def load4(a, i):
        return a[i, U0], a[i, U1], a[i, U2], a[i, U3]

    return jit(load4)


_VECTOR = None


def _vector_load4():
    """The numba-cuda intrinsic (built once; importing numba-cuda's extension API needs no GPU)."""
    global _VECTOR
    if _VECTOR is not None:
        return _VECTOR
    from llvmlite import ir
    from numba import types
    from numba.cuda import cgutils
    from numba.cuda.extending import intrinsic

    @intrinsic
    def load4_f32(typingctx, array, index):
        if not (isinstance(array, types.Array) and array.ndim == 2 and array.dtype == types.float32
                and isinstance(index, types.Integer)):
            return None
        sig = types.UniTuple(types.float32, 4)(array, index)

        def codegen(context, builder, sig, args):
            aty, ity = sig.args
            arr, idx = args
            ary = context.make_array(aty)(context, builder, value=arr)
            i64 = ir.IntType(64)
            row = builder.zext(idx, i64) if not ity.signed else builder.sext(idx, i64)
            ptr = cgutils.get_item_pointer(context, builder, aty, ary, [row, ir.Constant(i64, 0)],
                                           wraparound=False)
            f32 = ir.FloatType()
            out = ir.LiteralStructType([f32, f32, f32, f32])
            fnty = ir.FunctionType(out, [ptr.type])
            asm = ir.InlineAsm(fnty, "ld.global.nc.v4.f32 {$0, $1, $2, $3}, [$4];", "=f,=f,=f,=f,l")
            res = builder.call(asm, [ptr])
            vals = [builder.extract_value(res, k) for k in range(4)]
            return context.make_tuple(builder, sig.return_type, vals)

        return sig, codegen

    _VECTOR = load4_f32
    return _VECTOR


def make_load4(phys, jit):
    """load4 for the jit's target: `jit.target == "cuda"` (set by gsph.kernels_base for a real
    GPU) and single precision give the vector load; anything else the scalar loads."""
    if getattr(jit, "target", None) == "cuda" and phys.float_type == np.float32:
        return _vector_load4()
    return _scalar_load4(jit)

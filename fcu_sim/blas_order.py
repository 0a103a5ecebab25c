"""Scalar dot products summed in the order the BLAS sums them, for allocation-free kernels.

The position loop and the Kalman filter were written with NumPy products (``a @ b`` of
2- and 3-vectors, ``F @ x``, ``F @ P @ F.T``), which numba hands to the BLAS (OpenBLAS
``ddot``, ``dgemv``, ``dgemm``). Rewritten in scalars they must give the same bits, so the
sums here follow the BLAS kernels' order: a fused multiply-add chain over the terms, left
to right, from 0 (``fma(a2, b2, fma(a1, b1, fma(a0, b0, 0.0)))``).
``tests/fcu_sim/test_scalar_kernels.py`` checks each against the NumPy product.
"""

from __future__ import annotations

from numba import njit, types
from numba.extending import intrinsic


@intrinsic
def fma(typingctx, a, b, c):
    """``a * b + c`` rounded once (LLVM ``llvm.fma.f64``)."""
    if not all(t == types.float64 for t in (a, b, c)):
        return None
    sig = types.float64(types.float64, types.float64, types.float64)

    def codegen(context, builder, signature, args):
        return builder.fma(*args)

    return sig, codegen


@njit(cache=True)
def dot2(a0, a1, b0, b1):
    """``a @ b`` of 2-vectors as ``ddot`` sums it."""
    return fma(a1, b1, fma(a0, b0, 0.0))


@njit(cache=True)
def dot3(a0, a1, a2, b0, b1, b2):
    """``a @ b`` of 3-vectors as ``ddot`` (and ``dgemv``/``dgemm`` per element) sum it."""
    return fma(a2, b2, fma(a1, b1, fma(a0, b0, 0.0)))

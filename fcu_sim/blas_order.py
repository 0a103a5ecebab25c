"""Scalar dot products summed in the order the BLAS sums them, for allocation-free kernels.

The position loop and the Kalman filter were written with NumPy products (``a @ b`` of
2- and 3-vectors, ``F @ x``, ``F @ P @ F.T``), which numba hands to the BLAS (scipy's
OpenBLAS 0.3.30: ``ddot``, ``dgemv``, ``dgemm``). Rewritten in scalars they must give the
same bits, so each sum follows its BLAS kernel (measured on this build and CPU, AVX-512):

* ``ddot`` (``a @ b``): plain products added left to right from 0;
* ``dgemv`` (``F @ x``, one row): ``fma(a2, b2, fma(a0, b0, a1 b1))`` added to 0;
* ``dgemm`` (``F @ P``, one element): a fused multiply-add chain from 0.

Another OpenBLAS kernel (another CPU or build) may sum differently: the NumPy forms then
differ from these in the last bits, while these stay the same everywhere.
``tests/fcu_sim/test_scalar_kernels.py`` checks them against the NumPy products.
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
    return 0.0 + a0 * b0 + a1 * b1


@njit(cache=True)
def dot3(a0, a1, a2, b0, b1, b2):
    """``a @ b`` of 3-vectors as ``ddot`` sums it."""
    return 0.0 + a0 * b0 + a1 * b1 + a2 * b2


@njit(cache=True)
def gemv_dot3(a0, a1, a2, b0, b1, b2):
    """One element of ``F @ x`` (3x3 by 3) as ``dgemv`` sums it."""
    return 0.0 + fma(a2, b2, fma(a0, b0, a1 * b1))


@njit(cache=True)
def gemm_dot3(a0, a1, a2, b0, b1, b2):
    """One element of ``A @ B`` (3x3 by 3x3) as ``dgemm`` sums it."""
    return fma(a2, b2, fma(a1, b1, fma(a0, b0, 0.0)))

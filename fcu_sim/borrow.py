"""Borrowed array views for the batch kernel's inner loops.

numba counts references on every array view it makes (an atomic add and subtract on the
parent's memory record): ~11 ns a view, where the view of one member's state is taken
~30 times per rate-loop tick and passed to a compiled function. :func:`borrow` returns the
same array without a memory record, so its views cost no counting (~1 ns); it is only
valid while the array it borrows from lives, i.e. inside the compiled call that received
that array (never return or store it).
"""

from __future__ import annotations

from numba.core import cgutils
from numba.extending import intrinsic


@intrinsic
def borrow(typingctx, arr):
    """``arr`` as a view without reference counting (see the module docstring)."""
    def codegen(context, builder, sig, args):
        src = context.make_array(sig.args[0])(context, builder, args[0])
        dst = context.make_array(sig.return_type)(context, builder)
        for name in ("nitems", "itemsize", "data", "shape", "strides"):
            setattr(dst, name, getattr(src, name))
        dst.meminfo = cgutils.get_null_value(dst.meminfo.type)
        dst.parent = cgutils.get_null_value(dst.parent.type)
        return dst._getvalue()
    return arr(arr), codegen

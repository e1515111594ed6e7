"""numba intrinsics of motorcap's compiled loops: a generated kernel called at its address, memory
read at an address, and a block of memory of the C library's own.

They let numba-compiled code run on plain addresses (int64), so that its entry points take one
number where they would take arrays, and so that the servo loop compiles into code that needs
nothing of numba's at run time (:mod:`motorcap.trials.servo_code`).
"""

from __future__ import annotations

from llvmlite import ir
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic

_BYTES = ir.IntType(8).as_pointer()


def _data(context, builder, ty, value):  # the data pointer of an array, or an address as a pointer
    if isinstance(ty, types.Array):
        return builder.bitcast(context.make_array(ty)(context, builder, value).data, _BYTES)
    return builder.inttoptr(value, _BYTES)


@intrinsic
def call_kernel(typingctx, address, P, W):
    """Call the generated kernel ``void(double *P, double *W)`` at ``address`` (int64) with ``P``
    and ``W``, each an array (its data) or an address (int64)."""
    sig = types.void(types.int64, P, W)

    def codegen(context, builder, signature, args):
        fn = builder.inttoptr(args[0], ir.FunctionType(ir.VoidType(), [_BYTES, _BYTES]).as_pointer())
        builder.call(fn, [_data(context, builder, t, v) for t, v in zip(signature.args[1:], args[1:], strict=True)])
        return context.get_dummy_value()

    return sig, codegen


def pointer_to(dtype):
    """An intrinsic that reads the address (int64) as a pointer to ``dtype`` (for ``numba.carray``)."""
    @intrinsic
    def pointer(typingctx, address):
        def codegen(context, builder, signature, args):
            return builder.inttoptr(args[0], context.get_data_type(dtype).as_pointer())

        return types.CPointer(dtype)(types.int64), codegen

    return pointer


doubles, ints, flags = pointer_to(types.float64), pointer_to(types.int64), pointer_to(types.boolean)


@intrinsic
def double_of_bits(typingctx, bits):
    """The float64 whose bits are the int64 ``bits``."""
    def codegen(context, builder, signature, args):
        return builder.bitcast(args[0], ir.DoubleType())

    return types.float64(types.int64), codegen


@intrinsic
def allocate(typingctx, nbytes):
    """``malloc(nbytes)`` of the C library, as an address (0 when it failed): memory that needs
    nothing of numba's runtime (:func:`release` frees it)."""
    def codegen(context, builder, signature, args):
        fn = cgutils.get_or_insert_function(builder.module, ir.FunctionType(_BYTES, [ir.IntType(64)]), "malloc")
        return builder.ptrtoint(builder.call(fn, [args[0]]), ir.IntType(64))

    return types.int64(types.int64), codegen


@intrinsic
def release(typingctx, address):
    """``free`` the memory at ``address`` that :func:`allocate` returned."""
    def codegen(context, builder, signature, args):
        fn = cgutils.get_or_insert_function(builder.module, ir.FunctionType(ir.VoidType(), [_BYTES]), "free")
        builder.call(fn, [builder.inttoptr(args[0], _BYTES)])
        return context.get_dummy_value()

    return types.void(types.int64), codegen

"""A loaded numba kernel called from other compiled code by its address, with its signature in its type.

A compiled function that calls another (``f(...)`` in its body) links the callee's code into its own,
and numba's cache stores it twice: loading the caller then loads the callee's code again. The
compiled run of a platoon's steps (:mod:`cosim.core.compiled_run`) calls the controllers' and the
plants' one-call steps, which hold the law and the RK4 and which the batches have loaded already;
linked in, its cached code took 110-120 ms to load at every run's start, about as much as all the
other kernels of a run together.

:class:`NativeFunction` is a kernel's compiled code for one signature, as a value: its address, and
that signature in its numba type (:class:`NativeFunctionType`), so that a compiled caller cannot call
the address with other argument types (:func:`call_native` casts the arguments to the signature's,
or refuses at compile time). The caller's cache key holds the signature, the address is read when
the caller is called (it differs from one process to the next), and the call goes through numba's
own calling convention, errors included, as a direct call's does.

.. code-block:: python

    step = NativeFunction(_fused_step, (numba.int64, numba.float64, ...))  # loads it if need be

    @njit(cache=True)
    def caller(step, ...):
        return call_native(step, (k, t, ...))  # as _fused_step(k, t, ...)
"""

from __future__ import annotations

from typing import Any

from llvmlite import ir
from numba.core import cgutils, errors, types
from numba.core.typing import signature
from numba.extending import NativeValue, intrinsic, models, register_model, typeof_impl, unbox

__all__ = ["NativeFunction", "NativeFunctionType", "call_native"]


class NativeFunction:
    """``dispatcher``'s compiled code for argument types ``args`` (a tuple of numba types): loaded from
    numba's cache or compiled here, once. ``address`` is its entry; the dispatcher keeps the code."""

    def __init__(self, dispatcher: Any, args: tuple):
        args = tuple(args)
        dispatcher.compile(args)
        cres = dispatcher.overloads[args]
        self.signature = cres.signature
        self.address = int(cres.library.get_pointer_to_function(cres.fndesc.llvm_func_name))
        self._dispatcher = dispatcher  # what holds the code at address

    def __repr__(self) -> str:
        return f"NativeFunction({self._dispatcher.py_func.__qualname__}, {self.signature})"


class NativeFunctionType(types.Type):
    """The numba type of a :class:`NativeFunction` of signature ``sig``: an address in compiled code."""

    def __init__(self, sig: Any):
        self.sig = sig
        super().__init__(name=f"NativeFunction({sig})")


@register_model(NativeFunctionType)
class _NativeFunctionModel(models.PrimitiveModel):
    def __init__(self, dmm: Any, fe_type: NativeFunctionType):
        super().__init__(dmm, fe_type, ir.IntType(64))


@typeof_impl.register(NativeFunction)
def _typeof_native_function(val: NativeFunction, c: Any) -> NativeFunctionType:
    return NativeFunctionType(val.signature)


@unbox(NativeFunctionType)
def _unbox_native_function(typ: NativeFunctionType, obj: Any, c: Any) -> NativeValue:
    address = c.pyapi.object_getattr_string(obj, "address")
    native = c.unbox(types.int64, address)
    c.pyapi.decref(address)
    return NativeValue(native.value, is_error=native.is_error)


@intrinsic
def call_native(typingctx, fn, args):
    """``fn``'s function called on the tuple ``args`` (cast to its signature's types), in compiled code."""
    if not isinstance(fn, NativeFunctionType) or not isinstance(args, types.BaseTuple):
        return None
    want = fn.sig.args
    if len(args.types) != len(want):
        raise errors.TypingError(f"{fn}: {len(args.types)} arguments given, {len(want)} expected")
    for i, (have, need) in enumerate(zip(args.types, want)):
        if typingctx.can_convert(have, need) is None:
            raise errors.TypingError(f"{fn}: argument {i} is {have}, which does not convert to {need}")
    resty = fn.sig.return_type

    def codegen(context, builder, sig, llargs):
        fnty = context.call_conv.get_function_type(resty, want)
        callee = builder.inttoptr(llargs[0], fnty.as_pointer())
        items = [
            context.cast(builder, builder.extract_value(llargs[1], i), args.types[i], want[i]) for i in range(len(want))
        ]
        status, res = context.call_conv.call_function(builder, callee, resty, want, items)
        with cgutils.if_unlikely(builder, status.is_error):  # the callee's error, raised in the caller
            context.call_conv.return_status_propagate(builder, status)
        return res

    return signature(resty, fn, args), codegen

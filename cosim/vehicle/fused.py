"""The compiled step's C entry points called from numba, so that a batch's whole step is one call.

``cosim.vehicle._pinstep`` exports ``cosim_rk4`` and ``cosim_terms`` (the arithmetic of ``Models.rk4``
and ``Models.terms``: one C++ function each, ``rk4_core`` and ``terms_core``, serves both the Python
method and the C entry), and gives their addresses and each ``Models`` object's. :func:`rk4_columns`
and :func:`terms_rows` call them from compiled code with the pointers of the caller's arrays, so no
Python (and no pybind11 argument conversion: 3.3 us of the 7.1 us an ``rk4`` call for one body, 1.2
of 2.9 for ``terms``) sits between a numba kernel and Pinocchio. The addresses are arguments, not
constants in the compiled code, so the kernels that call them stay in numba's on-disk cache (a
ctypes function passed instead costs 1.5 us a call to unbox).
"""

from __future__ import annotations

from llvmlite import ir
from numba import types
from numba.extending import intrinsic

from ..kernel_cache import njit


def _c_call(address, args, returns_int):
    """The typing and code of ``(*f)(*args)`` for the C function at ``address`` returning ``void`` or
    ``int64_t``; ``args`` a tuple of integers (C ``uintptr_t`` or ``int64_t``) and floats (C ``double``),
    which the x86-64 and AArch64 calling conventions pass as LLVM's ``i64`` and ``double``. None where
    the arguments are not of those types."""
    if not isinstance(address, types.Integer) or not isinstance(args, types.BaseTuple):
        return None
    for t in args.types:
        if not isinstance(t, (types.Integer, types.Float)) or t.bitwidth != 64:
            return None

    def codegen(context, builder, signature, llargs):
        addr, tup = llargs
        values = [builder.extract_value(tup, i) for i in range(len(args.types))]
        fnty = ir.FunctionType(ir.IntType(64) if returns_int else ir.VoidType(), [v.type for v in values])
        result = builder.call(builder.inttoptr(addr, fnty.as_pointer()), values)
        return result if returns_int else context.get_dummy_value()

    return (types.int64 if returns_int else types.void)(address, args), codegen


@intrinsic
def _call_void(typingctx, address, args):  # pragma: no cover (compiled)
    """``(*f)(*args)`` for the C function ``void f(...)`` at ``address`` (:func:`_c_call`)."""
    return _c_call(address, args, False)


@intrinsic
def _call_int64(typingctx, address, args):  # pragma: no cover (compiled)
    """``(*f)(*args)`` for the C function ``int64_t f(...)`` at ``address`` (:func:`_c_call`)."""
    return _c_call(address, args, True)


@njit(cache=True)
def call_step(step, batch, t):  # pragma: no cover (compiled)
    """``ControllerBatch.step(t, True)`` from compiled code: ``step`` is ``ControllerBatch.step_address``,
    ``batch`` the bound batch's ``address``; returns its first non-finite command (-1: none)."""
    return _call_int64(step, (batch, types.float64(t), types.int64(1)))


@njit(cache=True)
def call_plant_step(step, batch, t, h):  # pragma: no cover (compiled)
    """``PlantBatch.step(t, h)`` from compiled code: ``step`` is ``PlantBatch.step_address``, ``batch``
    the bound batch's ``address``; returns its code (-1: stepped)."""
    return _call_int64(step, (batch, types.float64(t), types.float64(h)))


@njit(cache=True)
def call_network_step(step, network):  # pragma: no cover (compiled)
    """``Network.step`` (no loss, no link forced down) from compiled code: ``step`` is
    ``Network.step_address``, ``network`` the bound network's ``address``; returns -1."""
    return _call_int64(step, (network,))


@njit(cache=True)
def call_monitor_step(step, stats, k, t):  # pragma: no cover (compiled)
    """``MonitorStats.part_step(k, t)`` from compiled code: ``step`` is ``MonitorStats.step_address``,
    ``stats`` the bound statistics' ``address``; returns 0 where the monitor's Python is asked for, else -1."""
    return _call_int64(step, (stats, types.int64(k), types.float64(t)))


@njit(cache=True)
def rk4_columns(
    rk4, models, q, v, tau, extra, D_lin, D_quad, scale, base, h, substeps, q_out, v_out, a_out
):  # pragma: no cover
    """``Models.rk4`` from compiled code: ``rk4`` is ``Models.rk4_address``, ``models`` the object's
    ``address``; the arrays as ``Models.rk4`` takes them, their shapes checked by the caller once
    (:func:`check_columns`): ``cosim_rk4`` reads and writes through their pointers unchecked."""
    isz = base.itemsize
    _call_void(
        rk4,
        (
            models,
            types.int64(q.shape[1]),
            q.ctypes.data,
            v.ctypes.data,
            tau.ctypes.data,
            extra.ctypes.data,
            D_lin.ctypes.data,
            D_quad.ctypes.data,
            scale.ctypes.data,
            base.ctypes.data,
            types.int64(base.strides[0] // isz),
            types.int64(base.strides[1] // isz),
            types.float64(h),
            types.int64(substeps),
            q_out.ctypes.data,
            v_out.ctypes.data,
            a_out.ctypes.data,
        ),
    )


@njit(cache=True)
def terms_rows(terms, models, own, M, C_eta_dot, G):  # pragma: no cover (compiled)
    """``Models.terms`` from compiled code: ``terms`` is ``Models.terms_address``; ``own`` (n, >=2, 6),
    ``M`` (n, 6, 6), ``C_eta_dot``, ``G`` (n, 6) any strides of whole elements, checked by the caller
    once (:func:`check_rows`)."""
    d = own.itemsize
    _call_void(
        terms,
        (
            models,
            types.int64(own.shape[0]),
            own.ctypes.data,
            types.int64(own.strides[0] // d),
            types.int64(own.strides[1] // d),
            types.int64(own.strides[2] // d),
            M.ctypes.data,
            types.int64(M.strides[0] // d),
            types.int64(M.strides[1] // d),
            types.int64(M.strides[2] // d),
            C_eta_dot.ctypes.data,
            types.int64(C_eta_dot.strides[0] // d),
            types.int64(C_eta_dot.strides[1] // d),
            G.ctypes.data,
            types.int64(G.strides[0] // d),
            types.int64(G.strides[1] // d),
        ),
    )


def check_rows(models: int, own, M, C_eta_dot, G) -> None:
    """Raise unless the arrays are what :func:`terms_rows` hands to C++ unchecked: float64, ``own``
    (n, >=2, 6), ``M`` (n, 6, 6), ``C_eta_dot`` and ``G`` (n, 6) writeable, n at most ``models``,
    strides of whole elements."""
    n = own.shape[0]
    shapes = own.ndim == 3 and own.shape[1] >= 2 and own.shape[2] == 6 and n <= models
    shapes = shapes and M.shape == (n, 6, 6) and C_eta_dot.shape == (n, 6) and G.shape == (n, 6)
    for a in (own, M, C_eta_dot, G):
        if a.dtype.kind != "f" or a.itemsize != 8 or any(s % 8 for s in a.strides):
            shapes = False
    if not shapes or not all(a.flags.writeable for a in (M, C_eta_dot, G)):
        raise ValueError("the compiled terms take own (n, 3, 6), M (n, 6, 6), C_eta_dot and G (n, 6) float64")


def check_columns(n: int, substeps: int, base, *columns) -> None:
    """Raise unless every one of ``columns`` is a writeable Fortran-ordered (6, ``n``) float64 array and
    ``base`` a (3 ``substeps`` + 1, 6) float64 array with strides of whole elements: what
    :func:`rk4_columns` hands to C++ unchecked."""
    for a in columns:
        if a.dtype.kind != "f" or a.itemsize != 8 or a.shape != (6, n) or not a.flags.f_contiguous:
            raise ValueError(f"the compiled step takes Fortran-ordered (6, {n}) float64 columns, not {a.shape}")
    if base.dtype.itemsize != 8 or base.shape != (3 * substeps + 1, 6) or any(s % 8 for s in base.strides):
        raise ValueError(f"the compiled step's disturbance rows must be (3 substeps + 1, 6), not {base.shape}")

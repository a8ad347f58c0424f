"""A compiled kernel's arrays held in one numba struct across its calls.

numba wraps every array argument anew at every call of a compiled function (a meminfo, and the
array's fields read from the numpy object): 40-50 ns an array, measured on a compiled no-op. A
batch's one-call step reads the same arrays, rewritten in place, at every macro step: the
controllers' 14 arguments hold 42 arrays (2.2 us a call of the no-op taking them), the plants' 22
arrays (1.1 us). A struct (``numba.experimental.structref``) holds them, already wrapped, from its
construction on, and a call unwraps one object: 0.47 and 0.5 us for the same no-ops, 0.2 us of it
their scalars. The struct's fields refer to the same memory as the numpy arrays it was made of, so
what the kernel writes is what Python reads, and the struct keeps those arrays alive.

Each kernel declares its struct at module level (the classes must be importable: the cached kernels
refer to them by name):

.. code-block:: python

    @structref.register
    class _StepArraysType(types.StructRef):
        pass

    class StepArrays(structref.StructRefProxy):
        pass

    declare(StepArrays, _StepArraysType, ("own", "M", ...))

and a cached ``njit`` function ``_step_arrays(*fields)`` returning ``StepArrays(*fields)``: the
struct's constructor, compiled once for the arrays' types (its entry takes them as one tuple). The
readable path the kernels stand in for is held to them, bit for bit, by ``tests/test_fast_paths.py``
and ``tests/test_compiled_step.py``.
"""

from __future__ import annotations

from numba.core import types
from numba.experimental import structref

__all__ = ["declare"]


def declare(proxy: type[structref.StructRefProxy], struct_type: type[types.StructRef], fields: tuple[str, ...]) -> None:
    """Make ``proxy(*arrays)`` construct a ``struct_type`` of ``fields`` in compiled code (its field
    types those of the arguments), box it as ``proxy`` and unbox it back (numba's ``define_constructor``
    and ``define_boxing``). The fields are read in compiled code only."""
    structref.define_constructor(proxy, struct_type, list(fields))
    structref.define_boxing(struct_type, proxy)

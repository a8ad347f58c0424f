"""A compiled kernel's arrays held in one numba struct across its calls.

numba wraps every array argument anew at every call of a compiled function (a meminfo, and the
array's fields read from the numpy object): 40-50 ns an array, measured on a compiled no-op. A
batch's one-call step reads the same arrays, rewritten in place, at every macro step: the
controllers' 14 arguments hold 42 arrays (2.2 us a call of the no-op taking them), the plants' 22
arrays (1.1 us). A struct (``numba.experimental.structref``) holds them, already wrapped, from its
construction on, and a call unwraps one object: 0.47 and 0.5 us for the same no-ops, 0.2 us of it
their scalars. The struct's fields refer to the same memory as the numpy arrays it was made of, so
what the kernel writes is what Python reads, and the struct keeps those arrays alive.

Each kernel declares its struct at module level, under the names the classes are made with (the
cached kernels refer to them by module and name):

.. code-block:: python

    STEP_ARRAYS = ("own", "M", ...)
    _StepArraysType, StepArrays = struct_classes(__name__, "StepArrays", STEP_ARRAYS, "what it holds")

    @njit(cache=True)
    def _step_arrays(*fields):
        return StepArrays(*fields)

``_step_arrays`` is the struct's constructor, compiled once for the arrays' types (its entry, from
``.compile``, takes them as one tuple). The readable path the kernels stand in for is held to them,
bit for bit, by ``tests/test_fast_paths.py`` and ``tests/test_compiled_step.py``.
"""

from __future__ import annotations

from numba.core import types
from numba.experimental import structref

__all__ = ["struct_classes"]


def struct_classes(
    module: str, name: str, fields: tuple[str, ...], doc: str
) -> tuple[type[types.StructRef], type[structref.StructRefProxy]]:
    """``(_<name>Type, <name>)``: a numba struct type of ``fields`` and its Python proxy, of ``module``;
    ``<name>(*arrays)`` in compiled code constructs one (its field types those of the arguments), which
    boxes as the proxy and unboxes back (numba's ``define_constructor`` and ``define_boxing``). The
    fields are read in compiled code only. Assign both to globals of ``module`` under these names."""
    struct_type = type(f"_{name}Type", (types.StructRef,), {"__module__": module})
    structref.register(struct_type)
    proxy = type(name, (structref.StructRefProxy,), {"__module__": module, "__doc__": doc})
    structref.define_constructor(proxy, struct_type, list(fields))
    structref.define_boxing(struct_type, proxy)
    return struct_type, proxy

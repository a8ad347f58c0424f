"""The batches' arrays held in one numba struct (cosim/kernel_args.py): the struct's fields are the
numpy arrays it was made of (what compiled code writes through them is what Python reads), and it
keeps them alive after Python dropped its own references."""

import gc
import weakref

import numba
import numpy as np

from cosim.platoon.components.plant import STEP_ARRAYS, _step_arrays


@numba.njit
def _write_through(w, x):
    w.eta[1, 2] = x  # a strided (A-layout) view
    w.a[0, 0] = 2.0 * x  # a C-contiguous array
    return w.sin_margin + w.scale.sum()


def _fields() -> tuple:
    rows = np.zeros((3, 40))
    fields = [np.zeros((3, 6)) for _ in STEP_ARRAYS]
    fields[STEP_ARRAYS.index("eta")] = rows[:, 4:10]
    fields[STEP_ARRAYS.index("sin_margin")] = 0.25
    fields[STEP_ARRAYS.index("scale")] = np.ones((3, 6))
    return tuple(fields)


def test_the_struct_s_fields_are_the_arrays_it_was_made_of():
    fields = _fields()
    pack = _step_arrays.compile((numba.typeof(fields),))
    w = pack(fields)
    assert _write_through(w, 1.5) == 0.25 + 18.0
    eta, a = fields[STEP_ARRAYS.index("eta")], fields[STEP_ARRAYS.index("a")]
    assert eta[1, 2] == 1.5 and a[0, 0] == 3.0 and eta.base[1, 6] == 1.5
    assert np.count_nonzero(eta) == 1 and np.count_nonzero(a) == 1  # nothing else written
    # the same struct's type for other arrays of the same types: what a member's initialization passes
    other = _fields()
    assert numba.typeof(pack(other)) == numba.typeof(w)


def test_the_struct_keeps_its_arrays_alive():
    fields = _fields()
    w = _step_arrays.compile((numba.typeof(fields),))(fields)
    a = fields[STEP_ARRAYS.index("a")]
    alive = weakref.ref(a)
    del fields, a
    gc.collect()
    assert alive() is not None  # held by the struct
    _write_through(w, 4.0)
    assert alive()[0, 0] == 8.0
    del w
    gc.collect()
    assert alive() is None  # and released with it


def test_every_struct_s_classes_are_found_by_their_module_and_name():
    """The cached kernels refer to a struct's classes by module and name (numba pickles the types so):
    each module keeps both under the names :func:`cosim.kernel_args.struct_classes` made them with."""
    import importlib

    from cosim.platoon.components import controller, plant
    from cosim.platoon.running import monitor

    pairs = [(plant._StepArraysType, plant.StepArrays), (controller._StepArraysType, controller.StepArrays)]
    pairs.append((monitor._AccumulateArraysType, monitor.AccumulateArrays))
    for struct_type, proxy in pairs:
        for cls in (struct_type, proxy):
            assert getattr(importlib.import_module(cls.__module__), cls.__qualname__) is cls

"""Which path the platoon's Pinocchio work takes: the C++ step, or Pinocchio's Python bindings.

``pip install .`` builds ``cosim.vehicle._pinstep`` (cosim/vehicle/pinstep/, setup.py) against the
pin wheel's headers: the plants' RK4 with ABA (:class:`cosim.vehicle.plant.PlantBatch`) and the law's
``M``, ``C eta'``, ``G`` (:func:`law_terms`) for every UAV of a batch in one call each. The same
operations in the same order as the Python path they stand in for, so the same bits (tests hold them
equal); the Python path stays, as the readable form and as what runs where the extension was not
built (no C++ compiler at install) or is turned off (``COSIM_COMPILED=0``).

Only the two-joint model (``joints="spherical"``, the default) has a compiled form; the six-joint
chain, the tests' reference, always runs through the bindings.
"""

from __future__ import annotations

import os
from types import ModuleType
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from .dynamics import VehicleDynamics


def _load() -> tuple[ModuleType | None, str]:
    if os.environ.get("COSIM_COMPILED", "1") == "0":
        return None, "turned off (COSIM_COMPILED=0)"
    try:
        from . import _pinstep  # type: ignore[attr-defined]  # the C++ extension, built by pip install
    except ImportError as exc:
        return None, f"not built at install (no C++ compiler?): {exc}"
    return _pinstep, "built"


_module, _why = _load()
#: whether the C++ step is there to use
AVAILABLE = _module is not None


def path() -> str:
    """One line naming the path the Pinocchio work takes (``cosim run``'s header, ``cosim bench``)."""
    if AVAILABLE:
        return "compiled step (C++ over Pinocchio's API: RK4 with ABA, M, C eta', G per batch)"
    return f"Python over Pinocchio's bindings; the compiled step is {_why}"


def models(dynamics: list[VehicleDynamics]):  # -> _pinstep.Models
    """The C++ models of ``dynamics`` (one each, built as :class:`VehicleDynamics` builds its own: the
    body's mass, centre of mass and inertia appended to the second joint, the model's gravity), or None
    where the compiled step is not available or one of them is not the two-joint model."""
    if _module is None or any(d.joints != "spherical" for d in dynamics):
        return None
    return _module.Models(
        np.array([d.mass for d in dynamics], dtype=float),
        np.array([d.com for d in dynamics], dtype=float),
        np.array([d.inertia_com for d in dynamics], dtype=float),
        np.array([d.model.gravity.linear for d in dynamics], dtype=float),
    )

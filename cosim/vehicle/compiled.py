"""Which path the platoon's Pinocchio work takes: the C++ step, or Pinocchio's Python bindings.

``pip install .`` builds ``cosim.vehicle._pinstep`` (cosim/vehicle/pinstep/, setup.py) against the
pin wheel's headers: the plants' RK4 with ABA (:class:`cosim.vehicle.plant.PlantBatch`) and the law's
``M``, ``C eta'``, ``G`` (``Models.terms``, from ``evaluate`` in cosim/platoon/components/controller.py)
for every UAV of a batch in one call each. The same
operations in the same order as the Python path they stand in for, so the same bits (tests hold them
equal); the Python path stays, as the readable form and as what runs where the extension was not
built (no C++ compiler at install) or is turned off (``COSIM_COMPILED=0``).

Only the two-joint model (``joints="spherical"``, the default) has a compiled form; the six-joint
chain, the tests' reference, always runs through the bindings.
"""

from __future__ import annotations

import hashlib
import importlib.metadata
import importlib.util
import os
from pathlib import Path
from types import ModuleType
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from .dynamics import VehicleDynamics


def _source_hash(folder: Path) -> str | None:
    """The hash setup.py gives the extension of the C++ sources in ``folder``, or None without them
    (setup.py computes it the same way: it cannot import this package, whose dependencies the build
    environment lacks; tests/test_compiled_step.py holds the two equal)."""
    files = sorted(folder.glob("*.[ch]pp"))
    if not files:
        return None
    h = hashlib.sha256()
    for f in files:
        h.update(f.name.encode() + b"\0" + f.read_bytes())
    return h.hexdigest()


def _installed_copy() -> Path | None:
    """The extension pip built into the installed distribution, when this module is not that copy:
    ``python -m pytest`` at the repository root imports the source tree, which has no build in it."""
    # every copy on the path: a source tree's own egg-info (an in-tree build leaves one) lists no build
    for dist in importlib.metadata.distributions(name="uav-platoon-cosim"):
        for f in dist.files or []:
            if f.parent.as_posix() == "cosim/vehicle" and f.name.startswith("_pinstep."):
                path = Path(str(f.locate()))
                if path.suffix == ".so" and path.is_file() and path.parent.resolve() != HERE.resolve():
                    return path
    return None


def _load() -> tuple[ModuleType | None, str]:
    if os.environ.get("COSIM_COMPILED", "1") == "0":
        return None, "turned off (COSIM_COMPILED=0)"
    try:
        from . import _pinstep  # type: ignore[attr-defined]  # the C++ extension, built by pip install

        module: ModuleType = _pinstep
    except ImportError as exc:
        path = _installed_copy()
        if path is None:
            return None, f"not built at install (no C++ compiler?): {exc}"
        spec = importlib.util.spec_from_file_location(f"{__package__}._pinstep", path)
        if spec is None or spec.loader is None:
            return None, f"not loadable from {path}"
        try:
            module = importlib.util.module_from_spec(spec)
            spec.loader.exec_module(module)
        except ImportError as exc2:
            return None, f"not loadable from {path}: {exc2}"
    tree = _source_hash(HERE / "pinstep")
    if tree is not None and tree != getattr(module, "source_hash", None):
        return None, f"built from other sources than {HERE / 'pinstep'} (reinstall: pip install .)"
    return module, "built"


HERE = Path(__file__).parent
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

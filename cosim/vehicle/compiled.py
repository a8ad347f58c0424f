"""The compiled core (``cosim.vehicle._pinstep``), and which path the plants' Pinocchio work takes.

``pip install .`` builds the core (cosim/vehicle/pinstep/, setup.py) against the pin wheel's headers:
the law's step for a batch of UAVs (``ControllerBatch``: law.hpp's equations over ``M``, ``C eta'``,
``G`` it computes with Pinocchio's C++ API; :func:`core`, :func:`law_models`) and the plants' RK4 with
ABA (:class:`cosim.vehicle.plant.PlantBatch`, :func:`models`). The law always runs in the core. The
plants can be turned to Pinocchio's Python bindings (``COSIM_COMPILED=0``): the same operations in
the same order, so the same bits (tests hold them equal).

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

from ..errors import CosimError

if TYPE_CHECKING:
    from .dynamics import VehicleDynamics


class CompiledCoreMissing(CosimError):
    """The compiled core was not built at install, or not from these sources."""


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
_core, _core_why = _load()
# the plants' RK4 and their terms can be turned off (COSIM_COMPILED=0), to run them through
# Pinocchio's bindings; the law always runs in the core
_module, _why = (_core, _core_why)
if os.environ.get("COSIM_COMPILED", "1") == "0":
    _module, _why = None, "turned off (COSIM_COMPILED=0)"
#: whether the C++ step is there to use
AVAILABLE = _module is not None


def core() -> ModuleType:
    """The compiled core (the law's step, the models), or a :class:`CompiledCoreMissing` saying why not."""
    if _core is None:
        raise CompiledCoreMissing(f"the compiled core is {_core_why}; reinstall with a C++ compiler: pip install .")
    return _core


def law_models(dynamics: list[VehicleDynamics]):  # -> _pinstep.Models
    """The C++ models of ``dynamics`` for the law's terms (as :func:`models`, whatever COSIM_COMPILED
    says); each must be the two-joint model."""
    module = core()
    for d in dynamics:
        if d.joints != "spherical":
            raise ValueError(f"the law's nominal model must have joints='spherical', not {d.joints!r}")
    return _new_models(module, dynamics)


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
    return _new_models(_module, dynamics)


def _new_models(module: ModuleType, dynamics: list[VehicleDynamics]):
    return module.Models(
        np.array([d.mass for d in dynamics], dtype=float),
        np.array([d.com for d in dynamics], dtype=float),
        np.array([d.inertia_com for d in dynamics], dtype=float),
        np.array([d.model.gravity.linear for d in dynamics], dtype=float),
    )

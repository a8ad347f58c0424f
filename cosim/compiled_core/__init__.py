"""The compiled core (``cosim.compiled_core._core``): its loader.

``pip install .`` builds the core from the C++ sources beside this file (setup.py) against the pin
wheel's headers: every hot step of a run (the law's, the plants', the network's, the monitor's, the
runs of steps; docs/architecture.md, "The compiled core"). :func:`core` gives the loaded extension,
:func:`models` the Pinocchio models of a batch of vehicles; the tests hold the core to plain
transcriptions (tests/oracle/).

Only the two-joint model (``joints="spherical"``, the default) has a compiled form; the six-joint
chain, the tests' reference, always runs through the bindings.
"""

from __future__ import annotations

import hashlib
import importlib.metadata
import importlib.util
from pathlib import Path
from types import ModuleType
from typing import Any, Sequence

import numpy as np

from ..errors import CosimError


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
            if f.parent.as_posix() == "cosim/compiled_core" and f.name.startswith("_core."):
                path = Path(str(f.locate()))
                if path.suffix == ".so" and path.is_file() and path.parent.resolve() != HERE.resolve():
                    return path
    return None


def _load() -> tuple[ModuleType | None, str]:
    try:
        from . import _core  # type: ignore[attr-defined]  # the C++ extension, built by pip install

        module: ModuleType = _core
    except ImportError as exc:
        path = _installed_copy()
        if path is None:
            return None, f"not built at install (no C++ compiler?): {exc}"
        spec = importlib.util.spec_from_file_location(f"{__package__}._core", path)
        if spec is None or spec.loader is None:
            return None, f"not loadable from {path}"
        try:
            module = importlib.util.module_from_spec(spec)
            spec.loader.exec_module(module)
        except ImportError as exc2:
            return None, f"not loadable from {path}: {exc2}"
    tree = _source_hash(HERE)
    if tree is not None and tree != getattr(module, "source_hash", None):
        return None, f"built from other sources than {HERE} (reinstall: pip install .)"
    return module, "built"


HERE = Path(__file__).parent
_loaded, _why = _load()
#: whether the compiled core is there (the install builds it; a source tree needs its build)
AVAILABLE = _loaded is not None


def core() -> ModuleType:
    """The compiled core (the law's and the plants' steps, the models), or a :class:`CompiledCoreMissing`
    saying why not."""
    if _loaded is None:
        hint = "" if "reinstall" in _why else "; reinstall with a C++ compiler: pip install ."
        raise CompiledCoreMissing(f"the compiled core is {_why}{hint}")
    return _loaded


def models(dynamics: Sequence[Any]):  # -> _core.Models
    """The C++ models of ``dynamics`` (:class:`cosim.vehicle.dynamics.VehicleDynamics`, one model each,
    built as it builds its own: the
    body's mass, centre of mass and inertia appended to the second joint, the model's gravity); each must
    be the two-joint model."""
    module = core()
    for d in dynamics:
        if d.joints != "spherical":
            raise ValueError(f"the compiled core's model has joints='spherical', not {d.joints!r}")
    return module.Models(
        np.array([d.mass for d in dynamics], dtype=float),
        np.array([d.com for d in dynamics], dtype=float),
        np.array([d.inertia_com for d in dynamics], dtype=float),
        np.array([d.model.gravity.linear for d in dynamics], dtype=float),
    )


def path() -> str:
    """One line naming the compiled core (``cosim run``'s header, ``cosim bench``)."""
    if AVAILABLE:
        return "compiled core (C++ over Pinocchio's API: the law, RK4 with ABA, per batch)"
    return f"the compiled core is {_why}"

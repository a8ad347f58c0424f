"""Any FMU file as a component: co-simulation (cosim.core.fmu), or model exchange integrated by its
component (cosim.core.fmu_me), by what it offers or what is asked."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from .errors import FMUError
from .fmu import Fmu3Component, FmuComponent, open_fmu
from .fmu_me import Fmu3MeComponent, FmuMeComponent
from .fmu_variables import is_fmi3

#: how a component uses an FMU: its co-simulation interface, its model-exchange one (integrated by
#: the component, cosim.core.fmu_me), or "auto": co-simulation where the FMU offers it
INTERFACES = ("auto", "cs", "me")


def fmu_component(
    name: str,
    path: str | Path,
    parameters: dict[str, Any] | None = None,
    sampled: bool = False,
    label: str | None = None,
    interface: str = "auto",
    solver: str = "rk4",
    substeps: int = 1,
) -> FmuComponent:
    """The component of an FMU file, FMI 2.0 or 3.0 (read from its model description): co-simulation,
    or model exchange integrated with ``solver`` in ``substeps`` steps a macro step (``interface``)."""
    _, md = open_fmu(path, label)
    if interface not in INTERFACES:
        raise FMUError(f"{label or path}: interface {interface!r}: allowed {', '.join(INTERFACES)}")
    me = interface == "me" or (interface == "auto" and md.coSimulation is None)
    if me:
        if md.modelExchange is None:
            raise FMUError(f"{label or path}: interface 'me': it is no model-exchange FMU")
        cls_me = Fmu3MeComponent if is_fmi3(md) else FmuMeComponent
        return cls_me(name, path, parameters, sampled, label, solver=solver, substeps=substeps)
    if md.coSimulation is None:
        raise FMUError(f"{label or path}: interface 'cs': it is no co-simulation FMU (it offers model exchange)")
    cls = Fmu3Component if is_fmi3(md) else FmuComponent
    return cls(name, path, parameters, sampled, label)

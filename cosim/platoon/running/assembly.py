"""From a scenario's system description to a running platoon: a backend's components.

:func:`cosim.platoon.scenario.description.describe` resolves a scenario into a plain
:class:`~cosim.core.system.SystemDescription`; :func:`build_platoon` makes it live with one backend:
``native`` (our classes), ``fmu`` (every component from its FMU), or ``ssp`` (the FMUs inside a
package). The result carries typed handles to the plants,
controllers and network for the monitor and the log, so nothing looks components up by name.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Mapping

from ...core.component import Component
from ...core.fmu import FmuComponent
from ...core.fmu_component import fmu_component
from ...core.system import ComponentSpec, System, SystemDescription, instantiate
from ...vehicle.dynamics import InertiaOverride, VehicleDynamics
from ..components import KINDS
from ..components.fmu_catalogue import BUILD_DIR, builtin_path, ensure_fmus, model_identifier
from ..components.plant import mesh_folders, vehicle_path
from ..errors import ScenarioError
from ..scenario.backends import Backend


@dataclass
class Platoon:
    """A live platoon system and typed handles to its parts (native or FMU components alike)."""

    description: SystemDescription
    system: System
    backend: Backend
    reference: Component
    network: Component
    controllers: list[Component]
    plants: list[Component]
    vehicles: list[VehicleDynamics]  # the plants' true models (G(eta) for the monitor, airframes for the log)
    replacements: list = field(default_factory=list)
    #: UAV i -> its attitude loop (the cascade's UAVs only: the law there controls position and yaw)
    attitudes: dict[int, Component] = field(default_factory=dict)  # ReplacementInfo of each component an FMU replaces

    @property
    def n(self) -> int:
        return len(self.plants)


def fmu_source(spec: ComponentSpec, fmu_dir: Path | str) -> Path:
    if spec.source is None:
        raise ScenarioError(f"component {spec.name!r} of kind 'fmu' has no source file")
    if spec.source.startswith("builtin:"):
        return builtin_path(spec.source.split(":", 1)[1], where=f"component {spec.name!r}", out_dir=fmu_dir)
    return Path(spec.source)


def factory(
    desc: SystemDescription,
    backend: Backend,
    fmu_dir: Path | str = BUILD_DIR,
    fmu_files: Mapping[str, Path] | None = None,
    native: frozenset[str] = frozenset(),
) -> Callable[[ComponentSpec], Component]:
    """How ``backend`` makes each component of ``desc``: our class, the class's FMU (built on
    demand), or the FMU a package carries; an FMU of kind ``fmu`` is always loaded as itself, and
    the kinds in ``native`` are our classes whatever the backend (``cosim bench`` measures the FMU
    backend with its plants native: the most one FMU holding all the plants could save)."""
    built: dict[str, Path] = {}

    def make(spec: ComponentSpec) -> Component:
        if spec.kind == "fmu":
            return fmu_component(spec.name, fmu_source(spec, fmu_dir), dict(spec.parameters), sampled=spec.sampled)
        cls = KINDS.get(spec.kind)
        if cls is None:
            raise ScenarioError(f"component {spec.name!r}: unknown kind {spec.kind!r} (known: {', '.join(KINDS)}, fmu)")
        if backend == "native" or spec.kind in native:
            return cls(spec.name, spec.parameters, **spec.structure)
        if backend == "ssp":
            path = (fmu_files or {})[spec.name]
        else:
            if not built:
                sizes = tuple(s.structure["n"] for s in desc.components if s.kind == "network") or (5,)
                built.update(ensure_fmus(sizes, fmu_dir))
            path = built[model_identifier(spec.kind, dict(spec.structure))]
        return FmuComponent(spec.name, path, dict(spec.parameters), sampled=cls.sampled)

    return make


def build_platoon(
    desc: SystemDescription,
    backend: Backend = "native",
    fmu_dir: Path | str = BUILD_DIR,
    fmu_files: Mapping[str, Path] | None = None,
    native: frozenset[str] = frozenset(),
) -> Platoon:
    """Make ``desc`` live with ``backend`` (the kinds in ``native`` as our classes, :func:`factory`);
    components are terminated again if one fails to build."""
    make = factory(desc, backend, fmu_dir, fmu_files, native)
    made: list[Component] = []

    def tracked(spec: ComponentSpec) -> Component:
        c = make(spec)
        made.append(c)
        return c

    try:
        system = instantiate(desc, tracked)
    except BaseException:
        for c in made:
            c.terminate()
        raise
    by_name = system.components
    n = sum(1 for s in desc.components if (s.replaced or s).kind == "plant")
    plants = [by_name[f"plant_{i}"] for i in range(1, n + 1)]
    vehicles = []
    for i in range(1, n + 1):
        spec = desc.component(f"plant_{i}")
        p = (spec.replaced or spec).parameters  # a foreign plant: the vehicle the scenario says it is
        vehicles.append(
            VehicleDynamics(
                vehicle_path(p["vehicle"]),
                InertiaOverride(p["mass_scale"]),
                package_path=mesh_folders(p.get("mesh_path", "")),
            )
        )
    attitudes = {i: by_name[f"attitude_{i}"] for i in range(1, n + 1) if f"attitude_{i}" in by_name}
    return Platoon(
        desc,
        system,
        backend,
        by_name["reference"],
        by_name["network"],
        [by_name[f"controller_{i}"] for i in range(1, n + 1)],
        plants,
        vehicles,
        attitudes=attitudes,
    )

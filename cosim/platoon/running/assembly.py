"""From a scenario to a running platoon: the system description, then a backend's components.

:func:`describe` resolves a scenario into a plain :class:`~cosim.core.system.SystemDescription`
(``reference``, ``network``, and per UAV ``controller_i`` and ``plant_i``, ``i = 1..n``, plus the
scenario's ``[[fmu]]`` components), with every parameter value filled in. :func:`build_platoon`
makes it live with one backend: ``native`` (our classes), ``fmu`` (every component from its FMU),
or ``ssp`` (the FMUs inside a package). The result carries typed handles to the plants,
controllers and network for the monitor and the log, so nothing looks components up by name.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Mapping

from ...core.component import Component
from ...core.fmu import FmuComponent
from ...core.fmu_component import fmu_component
from ...core.system import ComponentSpec, Connection, System, SystemDescription, instantiate
from ...vehicle.attitude import SEPARATION
from ...vehicle.dynamics import InertiaOverride, VehicleDynamics
from ...vehicle.eta import AXES
from ..components import (
    KINDS,
    AttitudeComponent,
    ControllerComponent,
    NetworkComponent,
    PlantComponent,
    ReferenceComponent,
)
from ..components.plant import mesh_folders, vehicle_path
from ..errors import ScenarioError
from ..scenario.backends import Backend
from ..scenario.model import Scenario
from .fmu_backend import BUILD_DIR, builtin_path, ensure_fmus, model_identifier

STATE = ("eta", "eta_dot", "eta_ddot")
#: the axes the law controls under the cascade: x, y, z and yaw (roll and pitch are the attitude loop's)
CASCADE_AXES = (1.0, 1.0, 1.0, 0.0, 0.0, 1.0)


def platoon_connections(n: int, cascade: tuple[int, ...] | list[int] = ()) -> list[Connection]:
    """The platoon's connections (the same for every backend); the UAVs in ``cascade`` have an
    ``attitude_i`` between controller and plant (docs/control-law.md §9)."""
    cons = [Connection("reference", q, "network", f"{q}_0") for q in STATE]
    cons.append(Connection("reference", "valid", "network", "valid_0"))
    for i in range(1, n + 1):
        for q in STATE:
            cons.append(Connection(f"plant_{i}", q, "network", f"{q}_{i}"))
            cons.append(Connection(f"plant_{i}", q, f"controller_{i}", q))
            cons.append(Connection("network", f"pred_{q}_{i}", f"controller_{i}", f"pred_{q}"))
        cons.append(Connection("network", f"link_up_{i}", f"controller_{i}", "link_up"))
        cons.append(Connection(f"plant_{i}", "valid", "network", f"valid_{i}"))
        cons.append(Connection(f"plant_{i}", "valid", f"controller_{i}", "valid"))
        cons.append(Connection("network", f"pred_valid_{i}", f"controller_{i}", "pred_valid"))
        if i in cascade:
            cons.append(Connection(f"controller_{i}", "tau", f"attitude_{i}", "tau_cmd"))
            cons += [Connection(f"plant_{i}", q, f"attitude_{i}", q) for q in ("eta", "eta_dot")]
            cons.append(Connection(f"attitude_{i}", "tau", f"plant_{i}", "tau"))
        else:
            cons.append(Connection(f"controller_{i}", "tau", f"plant_{i}", "tau"))
    return cons


def _fmu_value(v: Any) -> Any:
    return tuple(float(x) for x in v) if isinstance(v, list) else v


def describe(sc: Scenario) -> SystemDescription:
    """The scenario's system: every component with all its parameter values, every connection."""
    return describe_with_replacements(sc)[0]


def describe_with_replacements(sc: Scenario) -> tuple[SystemDescription, list]:
    """:func:`describe`, and what each ``[[fmu]] replaces`` changed
    (:class:`~cosim.platoon.running.fmu_sections.ReplacementInfo`, empty without replacements)."""
    n = sc.platoon.count
    names = {p.name for p in NetworkComponent.params}
    net_faults: dict = {}
    plant_faults: dict[int, dict] = {}
    for fault in sc.faults:
        if fault.kind == "link_down":
            net_faults.update(fault_uav=fault.uav, fault_start=fault.start, fault_stop=fault.stop)
        elif fault.kind == "loss_burst":
            net_faults.update(burst_probability=fault.probability, burst_start=fault.start, burst_stop=fault.stop)
        else:
            assert fault.uav is not None and fault.axis is not None  # FaultSection's check: an actuator fault has both
            plant_faults[fault.uav] = dict(
                fault_axis=AXES.index(fault.axis),
                fault_scale=fault.scale,
                fault_start=fault.start,
                fault_stop=fault.stop,
            )
    comps = [
        ComponentSpec("reference", ReferenceComponent.kind, ReferenceComponent.resolve(sc.reference.model_dump())),
        ComponentSpec(
            "network",
            NetworkComponent.kind,
            NetworkComponent.resolve(
                {**{k: v for k, v in sc.network.model_dump().items() if k in names}, **net_faults}
            ),
            {"n": n},
            sampled=True,
        ),
    ]
    law = sc.controller_given()
    plant = sc.plant.model_dump()
    cascade = sc.cascade_uavs()
    att = sc.attitude.model_dump()
    mesh_path = os.pathsep.join(str(p) for p in sc.mesh_folders())
    eta0, eta_dot0, offsets = sc.initial_eta(), sc.initial_eta_dot(), sc.offsets()
    for i, (vehicle, nominal) in enumerate(zip(sc.vehicle_names(), sc.vehicle_names(nominal=True)), start=1):
        ctrl = {
            **law,
            "vehicle": nominal,
            "nominal_mass_scale": sc.platoon.nominal_mass_scale,
            "h": sc.controller_period(),
            "offset": offsets[i - 1].tolist(),
            **(
                {"axes": CASCADE_AXES, "rate_cap": law.get("rate_cap") or att["omega_n"] / SEPARATION}
                if i in cascade
                else {}
            ),
        }
        comps.append(
            ComponentSpec(
                f"controller_{i}",
                ControllerComponent.kind,
                ControllerComponent.resolve(ctrl, f"controller_{i}: "),
                sampled=True,
                period=sc.controller.period,
            )
        )
        pl = {
            **plant,
            "vehicle": vehicle,
            "mesh_path": mesh_path,
            "eta0": eta0[i - 1].tolist(),
            "eta_dot0": eta_dot0[i - 1].tolist(),
            **plant_faults.get(i, {}),
        }
        if i in cascade:  # the attitude loop between the law and the rotors, at the law's rate
            a = {
                **att,
                "vehicle": nominal,
                "nominal_mass_scale": sc.platoon.nominal_mass_scale,
                "h": sc.controller_period(),
            }
            comps.append(
                ComponentSpec(
                    f"attitude_{i}",
                    AttitudeComponent.kind,
                    AttitudeComponent.resolve(a, f"attitude_{i}: "),
                    sampled=True,
                    period=sc.controller.period,
                )
            )
        comps.append(ComponentSpec(f"plant_{i}", PlantComponent.kind, PlantComponent.resolve(pl, f"plant_{i}: ")))
    cons = platoon_connections(n, cascade)
    for f in sc.fmu:
        if f.replaces is None:
            source = f.path if f.path.startswith("builtin:") else str(sc.fmu_path(f).resolve())
            comps.append(
                ComponentSpec(
                    f.name,
                    "fmu",
                    {k: _fmu_value(v) for k, v in f.parameters.items()},
                    source=source,
                    sampled=bool(f.sampled),
                )
            )
        cons += [Connection(*c) for c in sc.fmu_connections(f)]
    r = sc.run
    desc = SystemDescription(r.name, tuple(comps), tuple(cons), r.t_start, r.t_stop, r.h, r.master, r.description)
    if not any(f.replaces is not None for f in sc.fmu):
        return desc, []
    from .fmu_sections import apply_replacements

    return apply_replacements(sc, desc)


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

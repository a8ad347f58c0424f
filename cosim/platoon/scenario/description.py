"""The scenario resolved into a system: :func:`describe` gives the plain
:class:`~cosim.core.system.SystemDescription` (``reference``, ``network``, and per UAV ``controller_i``,
``attitude_i`` under the cascade, and ``plant_i``, ``i = 1..n``, plus the scenario's ``[[fmu]]``
components), with every parameter value filled in, and :func:`platoon_connections` its wiring. What
the checks read and what a backend builds (:mod:`cosim.platoon.running.assembly`).
"""

from __future__ import annotations

import os
from typing import Any

from ...core.system import ComponentSpec, Connection, SystemDescription
from ...vehicle.attitude import SEPARATION
from ...vehicle.eta import AXES
from ..components import AttitudeComponent, ControllerComponent, NetworkComponent, PlantComponent, ReferenceComponent
from .model import Scenario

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
    (:class:`~cosim.platoon.scenario.replacements.ReplacementInfo`, empty without replacements)."""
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
    from .replacements import apply_replacements

    return apply_replacements(sc, desc)

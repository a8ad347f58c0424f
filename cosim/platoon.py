"""Build the co-simulation system of a scenario: reference, network, and per UAV a controller and a plant.

Component names: ``reference``, ``network``, ``controller_{i}``, ``plant_{i}`` (``i = 1..n``).
"""

from __future__ import annotations

from dataclasses import dataclass

from .component import System
from .components import ControllerComponent, NetworkComponent, NetworkParams, PlantComponent, ReferenceComponent
from .dynamics import InertiaOverride, VehicleDynamics
from .plant import PlantParams
from .scenario import Scenario, _reference

STATE = ("eta", "eta_dot", "eta_ddot")


@dataclass
class Platoon:
    system: System
    n: int
    plant_dynamics: list[VehicleDynamics]  # one per UAV (the plants' own copies)


def plant_params(sc: Scenario) -> PlantParams:
    p = sc.plant
    return PlantParams(tuple(p.D_lin), tuple(p.D_quad), p.disturbance_scale, p.substeps)


def network_params(sc: Scenario) -> NetworkParams:
    n = sc.network
    return NetworkParams(n.range, n.latency_steps, n.loss_probability, n.seed)


def wire(system: System, n: int) -> None:
    """The platoon's connections (the same for native and FMU components)."""
    for q in STATE:
        system.connect("reference", q, "network", f"{q}_0")
    for i in range(1, n + 1):
        for q in STATE:
            system.connect(f"plant_{i}", q, "network", f"{q}_{i}")
            system.connect(f"plant_{i}", q, f"controller_{i}", q)
            system.connect("network", f"pred_{q}_{i}", f"controller_{i}", f"pred_{q}")
        system.connect("network", f"link_up_{i}", f"controller_{i}", "link_up")
        system.connect(f"controller_{i}", "tau", f"plant_{i}", "tau")


def build_native(sc: Scenario, preset: str | None = None) -> Platoon:
    n = sc.platoon.count
    params = sc.controller_params(preset)
    system = System()
    system.add(ReferenceComponent("reference", _reference(sc)))
    system.add(NetworkComponent("network", n, network_params(sc)))
    eta0, eta_dot0, offsets = sc.initial_eta(), sc.initial_eta_dot(), sc.offsets()
    plants_dyn = []
    for i, (urdf, nominal) in enumerate(zip(sc.vehicle_paths(), sc.vehicle_paths(nominal=True)), start=1):
        dyn = VehicleDynamics(urdf, InertiaOverride(sc.plant.mass_scale))
        nom = VehicleDynamics(nominal, InertiaOverride(sc.platoon.nominal_mass_scale))
        system.add(ControllerComponent(f"controller_{i}", params, nom, sc.run.h, offsets[i - 1]))
        system.add(PlantComponent(f"plant_{i}", dyn, plant_params(sc), eta0[i - 1], eta_dot0[i - 1], sc.plant.actuation))
        plants_dyn.append(VehicleDynamics(urdf, InertiaOverride(sc.plant.mass_scale)))
    wire(system, n)
    add_extra_fmus(system, sc)
    return Platoon(system, n, plants_dyn)


def add_extra_fmus(system: System, sc: Scenario) -> None:
    """The scenario's [[fmu]] components (any FMI 2.0 CS FMU) and their connections."""
    if not sc.fmu:
        return
    from .fmu import FmuComponent

    for f in sc.fmu:
        system.add(FmuComponent(f.name, sc.fmu_path(f), dict(f.parameters), sampled=f.sampled))
        for con in sc.fmu_connections(f):
            system.connect(*con)

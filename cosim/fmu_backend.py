"""The platoon with every component loaded from its FMU (``backend = "fmu"``), and extra FMUs.

The FMUs are built on demand into ``build/fmus`` (``cosim build-fmus``); their parameters are the
scenario's values, so FMU and native runs of one scenario compute the same numbers.
"""

from __future__ import annotations

from dataclasses import fields
from pathlib import Path
from typing import Any


import robots
from controllers.params import ControllerParams

from .component import System
from .dynamics import InertiaOverride, VehicleDynamics
from .fmu import FmuComponent
from .platoon import Platoon, add_extra_fmus, wire
from .scenario import Scenario

BUILD_DIR = Path("build") / "fmus"


def ensure_fmus(n: int, out_dir: Path | str = BUILD_DIR) -> dict[str, Path]:
    from fmus.build import build_all

    return build_all(out_dir, network_sizes=(n,), log=lambda msg: None)


def _vehicle_param(path: Path) -> str:
    """A shipped vehicle travels inside the FMU (its name); any other URDF is passed by absolute path."""
    try:
        if robots.path(path.stem).resolve() == path.resolve():
            return path.stem
    except FileNotFoundError:
        pass
    return str(path.resolve())


def controller_fmu_parameters(sc: Scenario, i: int, nominal: Path) -> dict[str, Any]:
    table = dict(sc.controller)
    preset = str(table.pop("preset", "ppc_pt"))
    p: dict[str, Any] = {"preset": preset, "vehicle": _vehicle_param(nominal),
                         "nominal_mass_scale": sc.platoon.nominal_mass_scale, "h": sc.run.h,
                         "offset": sc.offsets()[i - 1].tolist()}
    known = {f.name for f in fields(ControllerParams)}
    for k, v in table.items():
        if k in known:
            p[k] = v
    return p


def plant_fmu_parameters(sc: Scenario, i: int, urdf: Path) -> dict[str, Any]:
    pl = sc.plant
    return {"vehicle": _vehicle_param(urdf), "mass_scale": pl.mass_scale, "D_lin": pl.D_lin, "D_quad": pl.D_quad,
            "disturbance_scale": pl.disturbance_scale, "substeps": pl.substeps, "actuation": pl.actuation,
            "eta0": sc.initial_eta()[i - 1].tolist(), "eta_dot0": sc.initial_eta_dot()[i - 1].tolist()}


def reference_fmu_parameters(sc: Scenario) -> dict[str, Any]:
    r = sc.reference
    return {"kind": r.kind, "eta_0": r.eta, "velocity": r.velocity, "center": r.center, "radius": r.radius,
            "speed": r.speed}


def network_fmu_parameters(sc: Scenario) -> dict[str, Any]:
    nw = sc.network
    return {"range": nw.range, "latency_steps": nw.latency_steps, "loss_probability": nw.loss_probability,
            "seed": nw.seed}


def build_fmu(sc: Scenario, fmu_dir: Path | str = BUILD_DIR) -> Platoon:
    n = sc.platoon.count
    fmus = ensure_fmus(n, fmu_dir)
    system = System()
    system.add(FmuComponent("reference", fmus["UavReference"], reference_fmu_parameters(sc)))
    system.add(FmuComponent("network", fmus[f"UavNetwork{n}"], network_fmu_parameters(sc), sampled=True))
    plants_dyn = []
    for i, (urdf, nominal) in enumerate(zip(sc.vehicle_paths(), sc.vehicle_paths(nominal=True)), start=1):
        system.add(FmuComponent(f"controller_{i}", fmus["UavController"], controller_fmu_parameters(sc, i, nominal),
                                sampled=True))
        system.add(FmuComponent(f"plant_{i}", fmus["UavPlant"], plant_fmu_parameters(sc, i, urdf)))
        plants_dyn.append(VehicleDynamics(urdf, InertiaOverride(sc.plant.mass_scale)))
    wire(system, n)
    add_extra_fmus(system, sc)
    return Platoon(system, n, plants_dyn)



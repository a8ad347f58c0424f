"""The four FMU slaves of a platoon: plant, controller, network (one per platoon size), reference.

Each is a :class:`fmus.slave.ComponentSlave` whose ``build`` makes the same native component the
native backend runs; the parameters mirror the scenario keys.
"""

from __future__ import annotations

from dataclasses import MISSING, fields
from typing import Any

import numpy as np

from .slave import ComponentSlave, Param

ETA6 = ("m",) * 3 + ("rad",) * 3
ETA_DOT6 = ("m/s",) * 3 + ("rad/s",) * 3


def _vehicle(name: str):
    from pathlib import Path

    import robots

    return Path(name) if name.endswith(".urdf") else robots.path(name)


def _string(p: dict, name: str) -> str:
    return str(p[name])


class PlantSlave(ComponentSlave):
    description_text = "UAV plant: Pinocchio rigid body from URDF, RK4, drag and the paper's disturbance."
    params = [
        Param("vehicle", "string", "paper_uav", "shipped URDF name (resources/robots) or an absolute .urdf path"),
        Param("mass_scale", "real", 1.0, "scale of the airframe's mass and inertia"),
        Param("D_lin", "real", 0.0, "linear drag per axis", 6),
        Param("D_quad", "real", 0.0, "quadratic drag per axis", 6),
        Param("disturbance_scale", "real", 1.0, "amplitude scale of the paper's disturbance"),
        Param("substeps", "integer", 1, "RK4 steps per macro step"),
        Param("actuation", "string", "generalized", "generalized | rotors"),
        Param("eta0", "real", 0.0, "initial eta", 6, ETA6),
        Param("eta_dot0", "real", 0.0, "initial eta'", 6, ETA_DOT6),
    ]

    @classmethod
    def variables(cls):
        from cosim.components import PlantComponent

        return PlantComponent.declare()

    def build(self, p: dict[str, Any]):
        from cosim.components import PlantComponent
        from cosim.dynamics import InertiaOverride, VehicleDynamics
        from cosim.plant import PlantParams

        dyn = VehicleDynamics(_vehicle(_string(p, "vehicle")), InertiaOverride(float(p["mass_scale"])))
        pp = PlantParams(tuple(p["D_lin"]), tuple(p["D_quad"]), float(p["disturbance_scale"]), int(p["substeps"]))
        return PlantComponent(self.instance_name, dyn, pp, p["eta0"].copy(), p["eta_dot0"].copy(),
                              _string(p, "actuation"))


def controller_params() -> list[Param]:
    """FMU parameters for every field of ``controllers.ControllerParams`` (declared once, there)."""
    from controllers.params import ControllerParams

    out = []
    for f in fields(ControllerParams):
        default = f.default if f.default is not MISSING else None
        t = str(f.type)
        if t.startswith("Literal"):
            out.append(Param(f.name, "string", "", f"{f.name} (empty: from the preset)"))
        elif t == "bool":
            out.append(Param(f.name, "boolean", bool(default)))
        elif t == "int":
            out.append(Param(f.name, "integer", int(default)))
        elif "PerAxis" in t:
            d = 0.0 if default is None else float(default)
            note = " (0: scale * diag(M(eta_nominal)))" if default is None else ""
            out.append(Param(f.name, "real", d, f"{f.name} per axis{note}", 6))
        else:
            out.append(Param(f.name, "real", float(default)))
    return out


class ControllerSlave(ComponentSlave):
    description_text = ("Predefined-time prescribed-performance platoon controller (Wang, Fang, Li, Drones 2024) "
                        "and its comparison presets, with its own nominal URDF copy.")
    sampled = True
    params = [
        Param("preset", "string", "ppc_pt", "baseline | ppc | pt | ppc_pt"),
        Param("vehicle", "string", "paper_uav", "the controller's nominal URDF (shipped name or absolute path)"),
        Param("nominal_mass_scale", "real", 1.0, "mass scale of the nominal copy"),
        Param("h", "real", 0.001, "macro step the gains are checked against [s]", unit="s"),
        Param("offset", "real", 0.0, "desired offset kappa_{i,i-1} to the predecessor", 6, ETA6),
    ] + controller_params()

    @classmethod
    def variables(cls):
        from cosim.components import ControllerComponent

        return ControllerComponent.declare()

    def build(self, p: dict[str, Any]):
        import controllers as ctl
        from controllers.params import ControllerParams
        from cosim.components import ControllerComponent
        from cosim.dynamics import InertiaOverride, VehicleDynamics

        overrides: dict[str, Any] = {}
        for f in fields(ControllerParams):
            v = p[f.name]
            t = str(f.type)
            if t.startswith("Literal"):
                if v:
                    overrides[f.name] = str(v)
            elif "PerAxis" in t:
                arr = np.asarray(v, dtype=float)
                if f.default is None and not arr.any():
                    continue  # 0 -> scale * diag(M)
                overrides[f.name] = tuple(arr.tolist())
            elif t == "bool":
                overrides[f.name] = bool(v)
            elif t == "int":
                overrides[f.name] = int(v)
            else:
                overrides[f.name] = float(v)
        params = ctl.preset(_string(p, "preset"), **overrides)
        dyn = VehicleDynamics(_vehicle(_string(p, "vehicle")), InertiaOverride(float(p["nominal_mass_scale"])))
        return ControllerComponent(self.instance_name, params, dyn, float(p["h"]), p["offset"].copy())


class NetworkSlave(ComponentSlave):
    """Subclasses fix ``N`` (the FMI variables depend on the platoon size)."""

    N: int = 5
    sampled = True
    params = [
        Param("range", "real", 10.0, "communication range kappa_c", unit="m"),
        Param("latency_steps", "integer", 0, "delay of every sample in macro steps"),
        Param("loss_probability", "real", 0.0, "probability that a sample is lost"),
        Param("seed", "integer", 0, "seed of the loss process"),
    ]

    @classmethod
    def variables(cls):
        from cosim.components import NetworkComponent

        return NetworkComponent.declare(cls.N)

    @property
    def description_text(self) -> str:  # type: ignore[override]
        return f"Range-limited predecessor links of a {self.N}-UAV platoon, optional latency and seeded loss."

    def build(self, p: dict[str, Any]):
        from cosim.components import NetworkComponent, NetworkParams

        return NetworkComponent(self.instance_name, self.N, NetworkParams(
            float(p["range"]), int(p["latency_steps"]), float(p["loss_probability"]), int(p["seed"])))


class ReferenceSlave(ComponentSlave):
    description_text = "Platoon reference eta_0(t): constant, straight line or circle."
    params = [
        Param("kind", "string", "constant", "constant | line | circle"),
        Param("eta_0", "real", 0.0, "eta_0: the constant reference, or a line's start", 6, ETA6),
        Param("velocity", "real", 0.0, "velocity of a line", 6, ETA_DOT6),
        Param("center", "real", 0.0, "circle centre (x, y)", 2, "m"),
        Param("radius", "real", 1.0, "circle radius", unit="m"),
        Param("speed", "real", 0.0, "speed along the circle", unit="m/s"),
    ]

    @classmethod
    def variables(cls):
        from cosim.components import ReferenceComponent

        return ReferenceComponent.declare()

    def build(self, p: dict[str, Any]):
        from cosim.components import ReferenceComponent, ReferencePath

        path = ReferencePath(_string(p, "kind"), tuple(p["eta_0"].tolist()), tuple(p["velocity"].tolist()),
                             (float(p["center"][0]), float(p["center"][1])), float(p["radius"]), float(p["speed"]))
        return ReferenceComponent(self.instance_name, path)


"""Plant component: one UAV (cosim.vehicle.plant.RigidBodyPlant) with optional rotor allocation."""

from __future__ import annotations

from pathlib import Path
from typing import Any, Mapping

import numpy as np

import robots

from ...core.component import Component
from ...core.variables import Param, Variable
from ...vehicle.allocation import allocate, allocation_matrix
from ...vehicle.dynamics import InertiaOverride, VehicleDynamics
from ...vehicle.plant import PlantParams, RigidBodyPlant
from .units import ETA_UNITS

_PAPER = PlantParams()  # the paper scenario's plant values (docs/control-law.md §8), declared there once


def vehicle_path(name: str) -> Path:
    """A shipped vehicle by name (``"paper_uav"``), or a ``.urdf`` file path."""
    if name.endswith(".urdf") and ("/" in name or "\\" in name):
        return Path(name)
    return robots.path(name)


class PlantComponent(Component):
    """Inputs ``tau`` (commanded generalized force) and ``tau_ext`` (extra disturbance force, e.g. a
    gust FMU); outputs the state at ``t + h``, the true disturbance, and the pose for display.

    ``actuation = "rotors"`` realises ``tau`` through the URDF's rotors with thrust limits
    (``tau_applied`` is what the rotors achieved, ``saturated`` flags a wrench they could not give).
    """

    kind = "plant"
    params = (
        Param("vehicle", "paper_uav", "shipped URDF name (robots/) or a .urdf file path"),
        Param("mass_scale", 1.0, "scale of the airframe's mass and inertia (plant-controller mismatch)", gt=0.0),
        Param("D_lin", _PAPER.D_lin, "linear drag D_lin per axis (Z = D_lin eta' + D_quad |eta'| eta')",
              ("N.s/m",) * 3 + ("N.m.s/rad",) * 3, size=6, ge=0.0),
        Param("D_quad", _PAPER.D_quad, "quadratic drag D_quad per axis", ("N.s2/m2",) * 3 + ("N.m.s2/rad2",) * 3,
              size=6, ge=0.0),
        Param("disturbance_scale", _PAPER.disturbance_scale, "amplitude scale of the paper's disturbance tau_dist(t)",
              ge=0.0),
        Param("substeps", _PAPER.substeps, "RK4 steps per macro step", ge=1, le=1000),
        Param("actuation", "generalized", "generalized force (the paper) or through the URDF's rotors",
              choices=("generalized", "rotors")),
        Param("singularity_margin", 0.05, "the plant stops when pitch comes this close to +-pi/2 (ZYX Euler "
              "singularity)", "rad", gt=0.0, lt=0.5),
        Param("eta0", (0.0,) * 6, "initial eta", ETA_UNITS["eta"], size=6),
        Param("eta_dot0", (0.0,) * 6, "initial eta'", ETA_UNITS["eta_dot"], size=6),
    )

    @classmethod
    def declare(cls) -> list[Variable]:
        return [
            Variable("tau", "input", 6, ETA_UNITS["tau"], "commanded generalized force, eta order"),
            Variable("tau_ext", "input", 6, ETA_UNITS["tau"], "additional disturbance force (adds to tau_dist)"),
            Variable("eta", "output", 6, ETA_UNITS["eta"], "generalized coordinates [x, y, z, phi, theta, psi]"),
            Variable("eta_dot", "output", 6, ETA_UNITS["eta_dot"], "generalized velocity"),
            Variable("eta_ddot", "output", 6, ETA_UNITS["eta_ddot"], "generalized acceleration under the held input"),
            Variable("tau_dist", "output", 6, ETA_UNITS["tau"], "true disturbance tau_dist(t) + tau_ext"),
            Variable("tau_applied", "output", 6, ETA_UNITS["tau"], "generalized force actually applied"),
            Variable("saturated", "output", 1, "", "rotor allocation could not realise tau", boolean=True),
            Variable("position", "output", 3, "m", "body origin in the world frame"),
            Variable("quaternion", "output", 4, "", "body attitude [x, y, z, w]"),
        ]

    def __init__(self, name: str, parameters: Mapping[str, Any] | None = None):
        super().__init__(name, self.declare())
        p = self.p = self.resolve(parameters, f"{name}: ")
        self.dynamics = VehicleDynamics(vehicle_path(p["vehicle"]), InertiaOverride(p["mass_scale"]),
                                        singularity_margin=p["singularity_margin"])
        self.plant_params = PlantParams(p["D_lin"], p["D_quad"], p["disturbance_scale"], p["substeps"])
        self.eta0 = np.array(p["eta0"], dtype=float)
        self.eta_dot0 = np.array(p["eta_dot0"], dtype=float)
        self.actuation = p["actuation"]
        if self.actuation == "rotors":
            rotors = self.dynamics.airframe.rotors
            self._A = allocation_matrix(rotors)
            self._f_max = np.array([r.thrust_max for r in rotors])
        self.plant: RigidBodyPlant | None = None

    def setup(self, start_time: float) -> None:
        self.dynamics.check_attitude(self.eta0)
        self.plant = RigidBodyPlant(self.dynamics, self.plant_params, self.eta0, self.eta_dot0, start_time)
        self._publish(start_time)

    def _publish(self, t: float) -> None:
        p, o = self.plant, self.outputs
        eta = p.eta
        o["eta"][:] = eta
        o["eta_dot"][:] = p.eta_dot
        o["eta_ddot"][:] = p.eta_ddot
        o["tau_dist"][:] = p.disturbance(t)
        o["position"][:] = eta[:3]
        o["quaternion"][:] = VehicleDynamics.quaternion(eta)

    def _hold_inputs(self) -> None:
        """Hold ``tau`` (through the rotors if so actuated) and ``tau_ext`` over the next interval."""
        tau = self.inputs["tau"]
        if self.actuation == "generalized":
            applied, saturated = tau, False
        else:
            J = self.dynamics.body_jacobian(self.plant.eta)
            res = allocate(self._A, np.linalg.solve(J.T, tau), self._f_max)
            applied, saturated = J.T @ res.wrench, not res.feasible
        self.outputs["saturated"][0] = 1.0 if saturated else 0.0
        self.outputs["tau_applied"][:] = applied
        self.plant.set_input(applied, self.inputs["tau_ext"])

    def initialize(self, t0: float) -> None:
        """Accelerations at ``t0`` under the initial command (not free fall under ``tau = 0``)."""
        self._hold_inputs()
        self.plant.update_acceleration(t0)
        self._publish(t0)

    def do_step(self, t: float, h: float) -> None:
        p = self.plant
        self._hold_inputs()
        p.step(t, h)
        self.dynamics.check_attitude(p.q)  # q[4] is theta in Pinocchio's order too
        if not (np.isfinite(p.q).all() and np.isfinite(p.v).all()):
            raise FloatingPointError(f"state is not finite: eta = {p.eta.tolist()}")
        self._publish(t + h)

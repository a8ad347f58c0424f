"""Plant component: one UAV (cosim.plant.RigidBodyPlant) with optional rotor allocation."""

from __future__ import annotations

from typing import Literal

import numpy as np

from ..allocation import allocate, allocation_matrix
from ..component import Component, Variable
from ..dynamics import VehicleDynamics
from ..plant import PlantParams, RigidBodyPlant
from .units import ETA_UNITS


class PlantComponent(Component):
    """Inputs ``tau`` (commanded generalized force) and ``tau_ext`` (extra disturbance force, e.g. a
    gust FMU); outputs the state at ``t + h``, the true disturbance, and the pose for display.

    ``actuation = "rotors"`` realises ``tau`` through the URDF's rotors with thrust limits
    (``tau_applied`` is what the rotors achieved, ``saturated`` flags a wrench they could not give).
    """

    @staticmethod
    def declare() -> list[Variable]:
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

    def __init__(
        self,
        name: str,
        dynamics: VehicleDynamics,
        params: PlantParams,
        eta0: np.ndarray,
        eta_dot0: np.ndarray,
        actuation: Literal["generalized", "rotors"] = "generalized",
    ):
        super().__init__(name, self.declare())
        if actuation not in ("generalized", "rotors"):
            raise ValueError(f"actuation = {actuation!r}: allowed values are generalized, rotors")
        self.dynamics = dynamics
        self.params = params
        self.eta0 = np.asarray(eta0, dtype=float).copy()
        self.eta_dot0 = np.asarray(eta_dot0, dtype=float).copy()
        self.actuation = actuation
        if actuation == "rotors":
            rotors = dynamics.airframe.rotors
            self._A = allocation_matrix(rotors)
            self._f_max = np.array([r.thrust_max for r in rotors])
        self.plant: RigidBodyPlant | None = None

    def setup(self, start_time: float) -> None:
        self.dynamics.check_attitude(self.eta0)
        self.plant = RigidBodyPlant(self.dynamics, self.params, self.eta0, self.eta_dot0, start_time)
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

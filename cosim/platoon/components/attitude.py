"""Attitude component: the inner loop of the cascade for under-actuated multirotors
(:mod:`cosim.vehicle.attitude`, docs/control-law.md §9).

Between a UAV's controller and its plant when the plant flies through its rotors and they cannot give
a 6-DoF force (a quadrotor, allocation rank 4): it takes the law's command ``tau_cmd`` and the plant's
state and commands the generalized force of a thrust along the body axis and three body torques.
Its own component, so a user can replace it (``replaces = "attitude_3"``) with their own.
"""

from __future__ import annotations

from typing import Any, Mapping

import numpy as np

from ...core.component import Component
from ...core.variables import Param, Variable
from ...vehicle import attitude as att
from ...vehicle.dynamics import InertiaOverride, VehicleDynamics
from .plant import vehicle_path
from .units import ETA_UNITS


class AttitudeComponent(Component):
    """Inputs: the law's ``tau_cmd``, the plant's ``eta``, ``eta_dot``. Outputs: ``tau`` for the plant,
    the body wrench, the desired attitude, the attitude error and whether the tilt was limited."""

    kind = "attitude"
    sampled = True
    params = (
        Param("vehicle", "paper_uav", "the loop's nominal URDF (its inertia J; shipped name or a .urdf file path)"),
        Param("nominal_mass_scale", 1.0, "mass scale of the nominal copy", gt=0.0),
        Param("omega_n", 40.0, "natural frequency of the roll and pitch error dynamics", "rad/s", gt=0.0),
        Param("damping", 1.0, "damping ratio of the roll and pitch error dynamics", gt=0.0),
        Param("max_tilt", 0.6, "largest tilt of the desired thrust axis from the vertical", "rad", gt=0.0, lt=1.5),
        Param("h", 0.001, "step the loop runs at (the desired body rate is R_d's change over it)", "s", gt=0.0),
    )

    @classmethod
    def declare(cls) -> list[Variable]:
        return [
            Variable("tau_cmd", "input", 6, ETA_UNITS["tau"], "the law's generalized force command"),
            Variable("eta", "input", 6, ETA_UNITS["eta"], "own eta"),
            Variable("eta_dot", "input", 6, ETA_UNITS["eta_dot"], "own eta'"),
            Variable("tau", "output", 6, ETA_UNITS["tau"], "generalized force for the plant, J_b^T w"),
            Variable(
                "wrench",
                "output",
                6,
                ("N",) * 3 + ("N.m",) * 3,
                "body wrench [0, 0, f, m_x, m_y, m_z] at the root link origin",
            ),
            Variable("attitude_d", "output", 3, "rad", "desired attitude R_d as ZYX Euler angles [phi, theta, psi]"),
            Variable("attitude_error", "output", 1, "", "attitude error Psi = tr(I - R_d^T R) / 2 (0: aligned)"),
            Variable("tilt_limited", "output", 1, "", "the desired thrust axis was limited to max_tilt", boolean=True),
        ]

    def __init__(self, name: str, parameters: Mapping[str, Any] | None = None):
        super().__init__(name, self.declare())
        p = self.p = self.resolve(parameters, f"{name}: ")
        self.dynamics = VehicleDynamics(vehicle_path(p["vehicle"]), InertiaOverride(p["nominal_mass_scale"]))
        self.J = self.dynamics.M(np.zeros(6))[3:6, 3:6].copy()  # inertia about the root link origin, body frame
        self._R_d_prev: np.ndarray | None = None

    def setup(self, start_time: float) -> None:
        self._R_d_prev = None

    def _evaluate(self, advance: bool) -> None:
        i, p = self.inputs, self.p
        eta, eta_dot = i["eta"], i["eta_dot"]
        J_b = self.dynamics.body_jacobian(eta)
        Omega = (J_b @ eta_dot)[3:6]  # body rate
        # the desired body rate from R_d's change over the last step (none at the first)
        c = att.command(
            i["tau_cmd"], eta, Omega, J_b, self.J, p["omega_n"], p["damping"], p["max_tilt"], self._R_d_prev, p["h"]
        )
        if advance:
            self._R_d_prev = c.R_d
        o = self.outputs
        o["tau"][:] = c.tau
        o["wrench"][:] = c.wrench
        o["attitude_d"][:] = att.euler_zyx(c.R_d)
        o["attitude_error"][0] = c.Psi
        o["tilt_limited"][0] = 1.0 if c.tilt_limited else 0.0

    def initialize(self, t0: float) -> None:
        self._evaluate(advance=False)

    def do_step(self, t: float, h: float) -> None:
        self._evaluate(advance=True)

"""Attitude component: the inner loop of the cascade for under-actuated multirotors
(docs/control-law.md §9), stepped by the compiled core (cosim/compiled_core/cascade.hpp).

Between a UAV's controller and its plant when the plant flies through its rotors and they cannot give
a 6-DoF force (a quadrotor, allocation rank 4): it takes the law's command ``tau_cmd`` and the plant's
state and commands the generalized force of a thrust along the body axis and three body torques.
Its own component, so a user can replace it (``replaces = "attitude_3"``) with their own. The loops of
one airframe and gains step as one batch of the core (:class:`AttitudeGroup`).
"""

from __future__ import annotations

from typing import Any, Mapping

import numpy as np

from ... import compiled_core
from ...core.compiled_run import part_of
from ...core.component import Batch, Component
from ...core.variables import Param, Variable
from ...vehicle.dynamics import InertiaOverride, VehicleDynamics
from .plant import layouts, vehicle_path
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
        self._layout = layouts(self)
        self._rows = (
            np.zeros((1, sum(n for _, n in self._layout[0]))),
            np.zeros((1, sum(n for _, n in self._layout[1]))),
        )
        self.loop = loops(self, 1)
        self.loop.bind(*self._rows, *starts(self._layout))

    def batch_key(self) -> object | None:
        """Loops of one nominal airframe and gains batch."""
        p = self.p
        return (str(vehicle_path(p["vehicle"]).resolve()), *(p[k] for k in KEYS))

    @classmethod
    def make_batch(cls, members, inputs, outputs):
        return AttitudeGroup(members, inputs, outputs)

    def setup(self, start_time: float) -> None:
        self.loop.reset()

    def _evaluate(self, advance: bool) -> None:
        """The core's loop on this component's own rows: its inputs copied in, its outputs out."""
        rows_in, rows_out = self._rows
        k = 0
        for name, size in self._layout[0]:
            rows_in[0, k : k + size] = self.inputs[name]
            k += size
        self.loop.evaluate(advance)
        k = 0
        for name, size in self._layout[1]:
            self.outputs[name][:] = rows_out[0, k : k + size]
            k += size

    def initialize(self, t0: float) -> None:
        self._evaluate(advance=False)

    def do_step(self, t: float, h: float) -> None:
        self._evaluate(advance=True)


#: the parameters a batch of loops shares besides the airframe (the core's gains)
KEYS = ("nominal_mass_scale", "omega_n", "damping", "max_tilt", "h")
INPUTS = ("tau_cmd", "eta", "eta_dot")
OUTPUTS = ("tau", "wrench", "attitude_d", "attitude_error", "tilt_limited")


def loops(c: AttitudeComponent, n: int) -> Any:
    """The core's batch of ``n`` loops with the gains of ``c``."""
    p = c.p
    return compiled_core.core().AttitudeBatch(n, c.J, p["omega_n"], p["damping"], p["max_tilt"], p["h"])


def starts(layout: tuple[list[tuple[str, int]], list[tuple[str, int]]]) -> tuple[list[int], list[int]]:
    """Where each of :data:`INPUTS` and :data:`OUTPUTS` starts in rows laid out as ``layout``."""
    out = []
    for names, variables in zip((INPUTS, OUTPUTS), layout):
        at, k = {}, 0
        for name, size in variables:
            at[name] = k
            k += size
        out.append([at[x] for x in names])
    return out[0], out[1]


class AttitudeGroup(Batch["AttitudeComponent"]):
    """Attitude loops of one airframe and gains stepped by one call of the core, on the members' input
    and output rows of the exchange buffers, in place."""

    def __init__(self, members: list[AttitudeComponent], inputs: np.ndarray, outputs: np.ndarray):
        super().__init__(members)
        self.loop = loops(members[0], len(members))
        self.loop.bind(inputs, outputs, *starts(members[0]._layout))

    def setup(self, t0: float) -> None:
        self.loop.reset()

    def compiled_part(self) -> Any:
        """:meth:`step` as a part of a compiled run of steps (:mod:`cosim.core.compiled_run`)."""
        return part_of(self.loop)

    def step(self, t: float, h: float) -> None:
        self.loop.evaluate(True)

"""Plant component: one UAV with optional rotor allocation, integrated by
:class:`cosim.vehicle.plant.PlantBatch` in the compiled core (one body alone, or all the platoon's plants
of one model in a :class:`PlantGroup`; bit-identical either way)."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any, Mapping

import numpy as np

import robots
from controllers.params import PAPER_DIAG_M

from ...core.compiled_run import part_of
from ...core.component import Batch, Component
from ...core.variables import Param, Variable
from ...vehicle.allocation import actuation_class, allocation_matrix, axis_weights
from ...vehicle.dynamics import PERM, InertiaOverride, VehicleDynamics
from ...vehicle.errors import EulerSingularityError
from ...vehicle.plant import PlantBatch, PlantParams
from .units import ETA_UNITS, VALID_DOC

_PAPER = PlantParams()  # the paper scenario's plant values (docs/control-law.md §8), declared there once


def vehicle_path(name: str) -> Path:
    """A shipped vehicle by name (``"paper_uav"``), or a ``.urdf`` file path."""
    if name.endswith(".urdf") and ("/" in name or "\\" in name):
        return Path(name)
    return robots.path(name)


def mesh_folders(mesh_path: str) -> list[Path]:
    """The ``mesh_path`` parameter as folders (``os.pathsep``-separated, empty parts skipped)."""
    return [Path(x) for x in mesh_path.split(os.pathsep) if x]


class PlantComponent(Component):
    """Inputs ``tau`` (commanded generalized force) and ``tau_ext`` (extra disturbance force, e.g. a
    gust FMU); outputs the state at ``t + h``, the true disturbance, and the pose for display.

    ``actuation = "rotors"`` realises ``tau`` through the URDF's rotors with thrust limits
    (``tau_applied`` is what the rotors achieved, ``saturated`` flags a wrench they could not give because a
    rotor is at its thrust limit).
    """

    kind = "plant"
    params = (
        Param("vehicle", "paper_uav", "shipped URDF name (robots/) or a .urdf file path"),
        Param(
            "mesh_path",
            "",
            "folders searched first for package:// meshes, separated by the platform's path "
            "separator (then ROS_PACKAGE_PATH, AMENT_PREFIX_PATH); the scene only",
        ),
        Param("mass_scale", 1.0, "scale of the airframe's mass and inertia (plant-controller mismatch)", gt=0.0),
        Param(
            "D_lin",
            _PAPER.D_lin,
            "linear drag D_lin per axis (Z = D_lin eta' + D_quad |eta'| eta')",
            ("N.s/m",) * 3 + ("N.m.s/rad",) * 3,
            size=6,
            ge=0.0,
        ),
        Param(
            "D_quad",
            _PAPER.D_quad,
            "quadratic drag D_quad per axis",
            ("N.s2/m2",) * 3 + ("N.m.s2/rad2",) * 3,
            size=6,
            ge=0.0,
        ),
        Param(
            "disturbance_scale",
            _PAPER.disturbance_scale,
            "amplitude scale of the paper's disturbance tau_dist(t)",
            ge=0.0,
        ),
        Param("substeps", _PAPER.substeps, "RK4 steps per macro step", ge=1, le=1000),
        Param(
            "vehicle_scale",
            True,
            "D_lin, D_quad and the disturbance are the paper UAV's (diag M = 5, 5, 5, 0.1, "
            "0.1, 0.1): true gives another vehicle them times its own diag(M(0)) / that, axis by axis (per unit "
            "mass and inertia; 1 for the paper UAV); false applies them as given",
        ),
        Param(
            "actuation",
            "generalized",
            "generalized force (the paper) or through the URDF's rotors",
            choices=("generalized", "rotors"),
        ),
        Param(
            "singularity_margin",
            0.05,
            "the plant stops when pitch comes this close to +-pi/2 (ZYX Euler singularity)",
            "rad",
            gt=0.0,
            lt=0.5,
        ),
        Param(
            "fault_axis", -1, "actuator fault: the eta axis (0..5: x..psi) whose force is scaled; -1: none", ge=-1, le=5
        ),
        Param("fault_scale", 0.0, "actuator fault: the share of the commanded force the axis still gives", ge=0.0),
        Param("fault_start", 0.0, "actuator fault: start", "s"),
        Param("fault_stop", 0.0, "actuator fault: end (the fault holds over [start, stop))", "s"),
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
            Variable(
                "saturated", "output", 1, "", "a rotor at its limit: the allocation could not realise tau", boolean=True
            ),
            Variable(
                "thrust_margin",
                "output",
                1,
                "",
                "1 - the largest rotor thrust over its limit (1: generalized actuation; 0: a rotor at its limit)",
                1.0,
            ),
            Variable("position", "output", 3, "m", "body origin in the world frame"),
            Variable("quaternion", "output", 4, "", "body attitude [x, y, z, w]"),
            Variable("valid", "output", 1, "", VALID_DOC, 1.0, boolean=True),
        ]

    def __init__(self, name: str, parameters: Mapping[str, Any] | None = None):
        super().__init__(name, self.declare())
        p = self.p = self.resolve(parameters, f"{name}: ")
        self.dynamics = VehicleDynamics(
            vehicle_path(p["vehicle"]),
            InertiaOverride(p["mass_scale"]),
            singularity_margin=p["singularity_margin"],
            package_path=mesh_folders(p["mesh_path"]),
        )
        axis = np.diag(self.dynamics.M(np.zeros(6))) / np.asarray(PAPER_DIAG_M) if p["vehicle_scale"] else np.ones(6)
        self.plant_params = PlantParams(
            p["D_lin"], p["D_quad"], p["disturbance_scale"], p["substeps"], tuple(axis.tolist())
        )
        self.eta0 = np.array(p["eta0"], dtype=float)
        self.eta_dot0 = np.array(p["eta_dot0"], dtype=float)
        self.actuation = p["actuation"]
        #: the rotors' (A (6, m) column-major, f_max (m,), weights (6,) or none) for the core, when so actuated
        self.rotors: tuple[list[float], list[float], list[float]] | None = None
        if self.actuation == "rotors":
            self.rotors = rotor_rows(self.dynamics)
        #: one body, made by setup (a PlantGroup steps several in one batch)
        self.plant: PlantBatch

    def batch_key(self) -> object | None:
        """Plants of one model, integrator and margin batch (rotors, drag, faults are per plant)."""
        p = self.p
        return (str(vehicle_path(p["vehicle"]).resolve()), p["mass_scale"], p["substeps"], p["singularity_margin"])

    @classmethod
    def make_batch(cls, members, inputs, outputs):
        return PlantGroup(members, inputs, outputs)

    def setup(self, start_time: float) -> None:
        self.dynamics.check_attitude(self.eta0)
        p = self.p
        fault = (int(p["fault_axis"]), float(p["fault_scale"]), float(p["fault_start"]), float(p["fault_stop"]))
        self.plant = PlantBatch(
            self.dynamics, [self.plant_params], self.eta0[None, :], self.eta_dot0[None, :], start_time, [fault]
        )
        if self.rotors is not None:
            self.plant.core.set_rotors(0, *self.rotors)
        self._layout = layouts(self)
        self._in_row = np.zeros((1, sum(n for _, n in self._layout[0])))
        self._out_row = np.zeros((1, sum(n for _, n in self._layout[1])))
        self._out_at = _starts(self._layout[1])
        self.plant.bind(self._in_row, self._out_row, *self._layout)
        self._set("valid", 1.0)
        self._set("thrust_margin", 1.0)
        self._publish()

    def _set(self, name: str, value: Any) -> None:
        k, size = self._out_at[name]
        self._out_row[0, k : k + size] = value

    def _publish(self) -> None:
        """The core's outputs from the state, and the row copied into the outputs."""
        self.plant.core.publish()
        for name, (k, size) in self._out_at.items():
            self.outputs[name][:] = self._out_row[0, k : k + size]

    def fault_active(self, t: float) -> bool:
        p = self.p
        return p["fault_axis"] >= 0 and p["fault_start"] <= t < p["fault_stop"]

    def _hold_inputs(self, t: float) -> None:
        """Hold ``tau`` (through the rotors if so actuated) and ``tau_ext`` over the next interval."""
        k = 0
        for name, size in self._layout[0]:
            self._in_row[0, k : k + size] = self.inputs[name]
            k += size
        self.plant.core.hold(t)  # the fault's scaling, the rotors, tau_applied, the held force and disturbance

    def initialize(self, t0: float) -> None:
        """Accelerations at ``t0`` under the initial command (not free fall under ``tau = 0``)."""
        self._hold_inputs(t0)
        self.plant.update_acceleration(t0)
        self._publish()

    def do_step(self, t: float, h: float) -> None:
        self._hold_inputs(t)
        raise_if_failed(self.plant, [self], self.plant.step(t, h), t, h)
        self._publish()


def rotor_rows(dynamics: VehicleDynamics) -> tuple[list[float], list[float], list[float]]:
    """The core's rotors of an airframe: A (6, m) column-major, f_max (m,), the residual's weights (6,)
    or none (``set_rotors``; a native FMU's vehicle file holds the same numbers)."""
    rotors = dynamics.airframe.rotors
    A = allocation_matrix(rotors)
    f_max = np.array([r.thrust_max for r in rotors])
    # an under-actuated vehicle (the cascade's): saturation keeps thrust before torque
    weights = axis_weights(A, f_max) if actuation_class(A) != "full" else None
    return A.ravel(order="F").tolist(), f_max.tolist(), [] if weights is None else weights.tolist()


def vehicle_file(dynamics: VehicleDynamics) -> str:
    """The vehicle file of an airframe (fmus/native/vehicle_file.hpp): what a native plant FMU needs of
    its URDF, every number as ``repr`` writes it (read back exactly). ``dynamics`` at mass_scale 1."""
    lines = [
        f"# {dynamics.airframe.name}: {dynamics.airframe.path.name}, read by cosim/vehicle",
        f"mass {dynamics.mass!r}",
        "lever " + " ".join(repr(float(x)) for x in dynamics.com),
        "inertia " + " ".join(repr(float(x)) for x in np.asarray(dynamics.inertia_com).ravel()),
        "gravity " + " ".join(repr(float(x)) for x in dynamics.model.gravity.linear),
    ]
    rotors = dynamics.airframe.rotors
    lines.append(f"rotors {len(rotors)}")
    if rotors:
        A, f_max, weights = rotor_rows(dynamics)
        lines += ["A " + " ".join(map(repr, A)), "f_max " + " ".join(map(repr, f_max))]
        if weights:
            lines.append("weights " + " ".join(map(repr, weights)))
    return "\n".join(lines) + "\n"


def layouts(c: Component) -> tuple[list[tuple[str, int]], list[tuple[str, int]]]:
    """``(inputs, outputs)``: each as (name, size) in declaration order, the order of a component's rows."""
    return [(v.name, v.size) for v in c.of("input")], [(v.name, v.size) for v in c.of("output")]


def _starts(layout: list[tuple[str, int]]) -> dict[str, tuple[int, int]]:
    """Each variable's ``(start, size)`` in rows laid out as ``layout``."""
    out, k = {}, 0
    for name, size in layout:
        out[name] = (k, size)
        k += size
    return out


def raise_if_failed(pb: PlantBatch, members: list, code: int, t: float, h: float) -> None:
    """Raise for the body the step from ``t`` left near the Euler singularity or not finite (``code`` of
    :meth:`PlantBatch.step`; -1: none), named by its member, with its whole state before and after."""
    if code < 0:
        return
    if code < pb.n:
        m = members[code]
        raise _named(m, m.dynamics.check_attitude, pb.q[PERM, code])
    i = code - pb.n
    raise _named(
        members[i],
        None,
        pb.q[PERM, i],
        FloatingPointError(
            f"state went non-finite in the step from t = {t:.6g} s to {t + h:.6g} s; before it eta = "
            f"{pb.q_prev[PERM, i].tolist()}, eta_dot = {pb.v_prev[PERM, i].tolist()}; after it eta = "
            f"{pb.q[PERM, i].tolist()}, eta_dot = {pb.v[PERM, i].tolist()}, eta_ddot = {pb.a[PERM, i].tolist()}"
        ),
    )


def _named(member, check, eta, exc: Exception | None = None) -> Exception:
    """The error of one member, carrying which component it was (``failed_member``)."""
    if exc is None:
        try:
            check(eta)
            exc = FloatingPointError(f"pitch theta = {eta[4]:.6f} rad at the Euler singularity")
        except EulerSingularityError as e:
            exc = e
    exc.failed_member = member  # type: ignore[attr-defined]  # rides on the exception to the group's step
    return exc


class PlantGroup(Batch["PlantComponent"]):
    """Plants of one model stepped as one :class:`PlantBatch` in the core, on the members' input and
    output rows of the exchange buffers, in place."""

    def __init__(self, members: list[PlantComponent], inputs: np.ndarray, outputs: np.ndarray):
        super().__init__(members)
        self.inputs, self.outputs = inputs, outputs
        self.layout = layouts(members[0])
        self.out_at = _starts(self.layout[1])

    def setup(self, t0: float) -> None:
        m = self.members
        faults = [
            (int(c.p["fault_axis"]), float(c.p["fault_scale"]), float(c.p["fault_start"]), float(c.p["fault_stop"]))
            for c in m
        ]
        self.pb = PlantBatch(
            m[0].dynamics,
            [c.plant_params for c in m],
            np.array([c.eta0 for c in m]),
            np.array([c.eta_dot0 for c in m]),
            t0,
            faults,
        )
        for j, c in enumerate(m):
            if c.rotors is not None:
                self.pb.core.set_rotors(j, *c.rotors)
        self.pb.bind(self.inputs, self.outputs, *self.layout)
        k, _ = self.out_at["thrust_margin"]
        self.outputs[:, k] = 1.0  # before the first hold: no rotor limit met yet

    def compiled_part(self) -> Any:
        """:meth:`step` as a part of a compiled run of steps (:mod:`cosim.core.compiled_run`): the core's
        step called by its C entry point."""
        return part_of(self.pb.core)

    def part_failed(self, code: int, t: float, h: float) -> None:
        self._raise(code, t, h)

    def _raise(self, code: int, t: float, h: float) -> None:
        try:
            raise_if_failed(self.pb, self.members, code, t, h)
        except Exception as exc:
            self.current = getattr(exc, "failed_member", None)
            raise

    def step(self, t: float, h: float) -> None:
        self._raise(int(self.pb.core.step(float(t), float(h))), t, h)

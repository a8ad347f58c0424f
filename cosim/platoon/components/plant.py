"""Plant component: one UAV with optional rotor allocation, integrated by
:class:`cosim.vehicle.plant.PlantBatch` (one body alone, or all the platoon's plants of one model in a
:class:`PlantGroup`; bit-identical either way, and to the reference ``RigidBodyPlant``)."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any, Callable, Mapping, NamedTuple

import numba
import numpy as np

import robots
from controllers.params import PAPER_DIAG_M

from ...core.compiled_run import part_step_for
from ...core.component import Batch, Component
from ...core.variables import Param, Variable
from ...kernel_args import struct_classes
from ...kernel_cache import njit
from ...native_call import NativeFunction, call_native
from ...vehicle import fused
from ...vehicle.allocation import actuation_class, allocate, allocation_matrix, axis_weights
from ...vehicle.dynamics import PERM, InertiaOverride, VehicleDynamics
from ...vehicle.errors import EulerSingularityError
from ...vehicle.plant import PlantBatch, PlantParams, _stage_disturbances
from .units import ETA_UNITS, VALID_DOC

PERM_T = tuple(int(x) for x in PERM)  # a constant tuple the compiled code can read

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
        if self.actuation == "rotors":
            rotors = self.dynamics.airframe.rotors
            self._A = allocation_matrix(rotors)
            self._f_max = np.array([r.thrust_max for r in rotors])
            # an under-actuated vehicle (the cascade's): saturation keeps thrust before torque
            self._weights = axis_weights(self._A, self._f_max) if actuation_class(self._A) != "full" else None
        #: one body, made by setup (a PlantGroup steps several in one batch)
        self.plant: PlantBatch

    def batch_key(self) -> object | None:
        """Plants of one model, integrator and margin batch (rotor actuation is per plant)."""
        if self.actuation != "generalized":
            return None
        p = self.p
        return (str(vehicle_path(p["vehicle"]).resolve()), p["mass_scale"], p["substeps"], p["singularity_margin"])

    @classmethod
    def make_batch(cls, members, inputs, outputs):
        return PlantGroup(members, inputs, outputs)

    def setup(self, start_time: float) -> None:
        self.dynamics.check_attitude(self.eta0)
        self.plant = PlantBatch(
            self.dynamics, [self.plant_params], self.eta0[None, :], self.eta_dot0[None, :], start_time
        )
        self.scale = self.plant_params.disturbance_axes()[None, :]  # (1, 6) eta order
        self.outputs["valid"][0] = 1.0
        self.outputs["thrust_margin"][0] = 1.0
        self._publish(start_time)

    def _rows(self) -> dict[str, np.ndarray]:
        return {k: v[None, :] for k, v in self.outputs.items()}

    def _publish(self, t: float) -> None:
        publish(self._rows(), self.plant, self.scale, t)

    def fault_active(self, t: float) -> bool:
        p = self.p
        return p["fault_axis"] >= 0 and p["fault_start"] <= t < p["fault_stop"]

    def _hold_inputs(self, t: float) -> None:
        """Hold ``tau`` (through the rotors if so actuated) and ``tau_ext`` over the next interval."""
        tau = self.inputs["tau"]
        if self.fault_active(t):  # a failed or weakened axis gives a share of what is commanded
            tau = tau.copy()
            tau[self.p["fault_axis"]] = tau[self.p["fault_axis"]] * self.p["fault_scale"]
        if self.actuation == "generalized":
            applied, saturated = tau, False
        else:
            J = self.dynamics.body_jacobian(self.plant.q[PERM, 0])
            res = allocate(self._A, np.linalg.solve(J.T, tau), self._f_max, weights=self._weights)
            # saturated: a rotor at its limit left the wrench unreproduced. A wrench off the rotors' span with
            # every rotor inside its limits (a multirotor's thrust computed on the attitude of the step before,
            # as under the Jacobi master) is not a saturation: tau_applied says what was realised.
            applied, saturated = J.T @ res.wrench, not res.feasible and bool(res.saturated.any())
            self.outputs["thrust_margin"][0] = float(np.min(1.0 - res.thrusts / self._f_max))
        self.outputs["saturated"][0] = 1.0 if saturated else 0.0
        self.outputs["tau_applied"][:] = applied
        self.plant.tau_q[:, 0] = applied[PERM]
        self.plant.extra_q[:, 0] = self.inputs["tau_ext"][PERM]

    def initialize(self, t0: float) -> None:
        """Accelerations at ``t0`` under the initial command (not free fall under ``tau = 0``)."""
        self._hold_inputs(t0)
        self.plant.update_acceleration(t0)
        self._publish(t0)

    def do_step(self, t: float, h: float) -> None:
        self._hold_inputs(t)
        advance(self.plant, [self], t, h)
        self._publish(t + h)


def publish(out: dict[str, np.ndarray], pb: PlantBatch, scale: np.ndarray, t: float) -> None:
    """Write the outputs of ``pb``'s bodies at ``t`` into ``out`` (each (n, size): one row per plant)."""
    _publish(
        pb.q,
        pb.v,
        pb.a,
        pb.extra_q,
        scale,
        pb.base_now,  # the batch's own, at its time t
        out["eta"],
        out["eta_dot"],
        out["eta_ddot"],
        out["tau_dist"],
        out["position"],
        out["quaternion"],
    )


@njit(cache=True)
def _publish(q, v, a, extra, scale, base_q, eta, eta_dot, eta_ddot, tau_dist, position, quat):  # pragma: no cover
    """Rows of the outputs from the (6, n) q-order state; ``tau_dist = scale * base + tau_ext`` (``scale``
    (n, 6) eta order, ``base_q`` the unscaled disturbance in q order: ``paper_disturbance(t, s)`` is
    ``s * base`` element by element); the quaternion as
    :meth:`VehicleDynamics.quaternion` (compiled trigonometry: equal to it to about 1e-16)."""
    for j in range(q.shape[1]):
        for r in range(6):
            p = PERM_T[r]
            eta[j, r] = q[p, j]
            eta_dot[j, r] = v[p, j]
            eta_ddot[j, r] = a[p, j]
            tau_dist[j, r] = scale[j, r] * base_q[p] + extra[p, j]
        for r in range(3):
            position[j, r] = q[r, j]
        hf, ht, hp = 0.5 * eta[j, 3], 0.5 * eta[j, 4], 0.5 * eta[j, 5]
        cf, sf, ct, st, cp, sp = np.cos(hf), np.sin(hf), np.cos(ht), np.sin(ht), np.cos(hp), np.sin(hp)
        quat[j, 0] = sf * ct * cp - cf * st * sp
        quat[j, 1] = cf * st * cp + sf * ct * sp
        quat[j, 2] = cf * ct * sp - sf * st * cp
        quat[j, 3] = cf * ct * cp + sf * st * sp


def advance(pb: PlantBatch, members: list, t: float, h: float) -> None:
    """Step the bodies; the first that nears the Euler singularity or goes non-finite stops the run,
    named by its component, with its whole state before and after the step (the step replaces the
    state arrays, so the ones from before it are still there to report)."""
    q_before, v_before = pb.q, pb.v
    pb.step(t, h)
    singular, i = _first_bad(pb.q, pb.v, pb.a, np.sin(members[0].dynamics.singularity_margin))
    _raise_bad(members, singular, i, pb, q_before, v_before, t, h)


def _raise_bad(members: list, singular: int, i: int, pb: PlantBatch, q_before, v_before, t: float, h: float) -> None:
    """Raise for the body :func:`_first_bad` found near the Euler singularity (``singular``) or non-finite
    (``i``) after the step from ``t`` (each -1: none), named by its member."""
    if singular >= 0:
        raise _named(members[singular], members[singular].dynamics.check_attitude, pb.q[PERM, singular])
    if i >= 0:
        raise _named(
            members[i],
            None,
            pb.q[PERM, i],
            FloatingPointError(
                f"state went non-finite in the step from t = {t:.6g} s to {t + h:.6g} s; before it eta = "
                f"{q_before[PERM, i].tolist()}, eta_dot = {v_before[PERM, i].tolist()}; after it eta = "
                f"{pb.q[PERM, i].tolist()}, eta_dot = {pb.v[PERM, i].tolist()}, eta_ddot = {pb.a[PERM, i].tolist()}"
            ),
        )


@njit(cache=True)
def _first_bad(q, v, a, sin_margin):  # pragma: no cover (compiled)
    """``(i, j)``: the first body near the Euler singularity (``|cos theta| < sin_margin``, ``q[4]``
    is theta in Pinocchio's order too) and the first with a non-finite ``q``, ``v`` or ``a`` (each -1:
    none), for the (6, n) state after a step. One pass instead of a dozen numpy calls a step."""
    singular, bad = -1, -1
    for j in range(q.shape[1]):
        if singular < 0 and abs(np.cos(q[4, j])) < sin_margin:
            singular = j
        if bad < 0:
            for r in range(6):
                if not (np.isfinite(q[r, j]) and np.isfinite(v[r, j]) and np.isfinite(a[r, j])):
                    bad = j
                    break
    return singular, bad


@njit(cache=True)
def _hold(tau, ext, tau_applied, saturated, tau_q, extra_q):  # pragma: no cover (compiled)
    """A batch's held inputs from its rows (``tau``, ``ext`` (n, 6) eta order): ``tau_applied = tau``,
    ``saturated = 0`` (generalized actuation), ``tau_q``, ``extra_q`` (6, n) in Pinocchio's order."""
    for j in range(tau.shape[0]):
        saturated[j, 0] = 0.0
        for r in range(6):
            tau_applied[j, r] = tau[j, r]
            p = PERM_T[r]
            tau_q[r, j] = tau[j, p]
            extra_q[r, j] = ext[j, p]


#: :class:`StepArrays`' fields: the disturbance input, the held inputs and their Pinocchio-order
#: columns, the drag and disturbance coefficients, the stage disturbances, the acceleration, the
#: singularity margin, the disturbance axes and the outputs
STEP_ARRAYS = tuple(
    "ext tau_applied saturated tau_q extra_q D_lin D_quad S base a sin_margin scale eta eta_dot eta_ddot tau_dist "
    "position quat".split()
)
_StepArraysType, StepArrays = struct_classes(__name__, "StepArrays", STEP_ARRAYS, "a plant batch's step's arrays")


@njit(cache=True)
def _step_arrays(*fields):  # pragma: no cover (compiled)
    """A :class:`StepArrays` of the ``STEP_ARRAYS``, in order (its compiled entry takes them as one tuple)."""
    return StepArrays(*fields)


@njit(cache=True)
def _fused_step(rk4, models, t, h, substeps, tau, q, v, q_new, v_new, w):  # pragma: no cover (compiled)
    """A plant batch's step from ``q``, ``v`` into ``q_new``, ``v_new`` under the command ``tau``, with the
    rest of its arrays in ``w`` (:class:`StepArrays`): what :meth:`PlantGroup.step` does piece by piece
    (:func:`_hold`, ``PlantBatch.step``'s :func:`_stage_disturbances` and C++ RK4, :func:`_first_bad`,
    :func:`_publish`), in one call. Returns :func:`_first_bad`'s ``(singular, bad)``; the new state is
    copied into ``q``, ``v`` and the outputs written only when both are -1 (the pieces raise before
    publishing; the caller then takes ``q_new``, ``v_new`` as the state reached)."""
    tau_q, extra_q, base, a = w.tau_q, w.extra_q, w.base, w.a
    _hold(tau, w.ext, w.tau_applied, w.saturated, tau_q, extra_q)
    _stage_disturbances(t, h, substeps, base)
    fused.rk4_columns(rk4, models, q, v, tau_q, extra_q, w.D_lin, w.D_quad, w.S, base, h, substeps, q_new, v_new, a)
    singular, bad = _first_bad(q_new, v_new, a, w.sin_margin)
    if singular < 0 and bad < 0:
        q[:] = q_new  # the new state where the batch keeps it (the Python path's pb.q, pb.v)
        v[:] = v_new
        _publish(
            q_new,
            v_new,
            a,
            extra_q,
            w.scale,
            base[3 * substeps],
            w.eta,
            w.eta_dot,
            w.eta_ddot,
            w.tau_dist,
            w.position,
            w.quat,
        )
    return singular, bad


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
    """Plants of one model stepped as one :class:`PlantBatch` (one ``abaInParallel`` per RK4 stage)."""

    def __init__(self, members: list[PlantComponent], inputs: np.ndarray, outputs: np.ndarray):
        super().__init__(members)
        self.out = _columns(members[0].of("output"), outputs)
        self.inp = _columns(members[0].of("input"), inputs)

    def setup(self, t0: float) -> None:
        m = self.members
        self.pb = PlantBatch(
            m[0].dynamics,
            [c.plant_params for c in m],
            np.array([c.eta0 for c in m]),
            np.array([c.eta_dot0 for c in m]),
            t0,
        )
        self.scale = np.array([c.plant_params.disturbance_axes() for c in m])  # (n, 6) eta order
        self.out["thrust_margin"][:] = 1.0  # generalized actuation: no rotor limit
        self.faulty = [(j, c) for j, c in enumerate(m) if c.p["fault_axis"] >= 0]  # members with an axis fault
        self.sin_margin = float(np.sin(m[0].dynamics.singularity_margin))
        #: the step in one compiled call (:func:`_fused_step`), or None: piece by piece
        self.one_call = self._bind_fused()

    def _bind_fused(self) -> Callable[[float, float, np.ndarray, np.ndarray, np.ndarray], tuple[int, int]] | None:
        """The whole step in one compiled call (:func:`_fused_step`) where the C++ step is built, or None
        (then :meth:`step` runs it piece by piece, the same arithmetic). Its kernel is looked up once
        for the arrays' types, which never change (the state arrays are replaced each step by arrays of
        the same type), as the law's kernel is (``LawBatch.bind``)."""
        pb = self.pb
        cpp = pb._cpp
        if cpp is None:
            return None
        o, i = self.out, self.inp
        fused.check_columns(
            pb.n, pb.substeps, pb._base, pb.q, pb.v, pb.tau_q, pb.extra_q, pb.D_lin, pb.D_quad, pb.scale, pb.a
        )
        rk4, models = int(cpp.rk4_address), int(cpp.address)
        fields: tuple[Any, ...] = (
            i["tau_ext"],
            o["tau_applied"],
            o["saturated"],
            pb.tau_q,
            pb.extra_q,
            pb.D_lin,
            pb.D_quad,
        )
        fields += (pb.scale, pb._base, pb.a, self.sin_margin, self.scale, o["eta"], o["eta_dot"], o["eta_ddot"])
        fields += (o["tau_dist"], o["position"], o["quaternion"])
        # the arrays in one struct (cosim/kernel_args.py), made once: a call unwraps it, not each array
        w = _step_arrays.compile((numba.typeof(fields),))(fields)
        state = tuple(numba.typeof(a) for a in (i["tau"], pb.q, pb.v, pb.q, pb.v))
        signature = (numba.int64, numba.int64, numba.float64, numba.float64, numba.int64, *state, numba.typeof(w))
        kernel = None  # looked up at the first step (a compiled run of steps never calls it: its part does)
        substeps, keep = pb.substeps, cpp  # keep: the C++ object the addresses point into lives as long
        self._scratch = (np.empty_like(pb.q, order="F"), np.empty_like(pb.v, order="F"))  # each step's new state
        self._signature = signature
        self._part_fields = (rk4, models, substeps, w)
        pb.base_now = pb._base[3 * pb.substeps]

        def step(t: float, h: float, tau: np.ndarray, q_new: np.ndarray, v_new: np.ndarray) -> tuple[int, int]:
            nonlocal kernel
            assert keep is not None
            if kernel is None:
                kernel = _fused_step.compile(signature)
            return kernel(rk4, models, t, h, substeps, tau, pb.q, pb.v, q_new, v_new, w)

        return step

    def step(self, t: float, h: float) -> None:
        tau, ext = self.inp["tau"], self.inp["tau_ext"]
        if self.faulty and any(c.fault_active(t) for _, c in self.faulty):
            tau = tau.copy()
            for j, c in self.faulty:
                if c.fault_active(t):
                    a = c.p["fault_axis"]
                    tau[j, a] = tau[j, a] * c.p["fault_scale"]
        if self.one_call is not None:
            self._step_fused(t, h, tau)
            return
        _hold(tau, ext, self.out["tau_applied"], self.out["saturated"], self.pb.tau_q, self.pb.extra_q)
        try:
            advance(self.pb, self.members, t, h)
        except Exception as exc:
            self.current = getattr(exc, "failed_member", None)
            raise
        publish(self.out, self.pb, self.scale, t + h)

    def _step_fused(self, t: float, h: float, tau: np.ndarray) -> None:
        """:meth:`step` as one compiled call: the held inputs, the disturbance at the stage times, the
        C++ RK4, the checks and the outputs, in the order the pieces run (the same bits)."""
        assert self.one_call is not None
        q_new, v_new = self._scratch
        singular, i = self.one_call(t, h, tau, q_new, v_new)  # the new state copied into pb.q, pb.v
        pb = self.pb
        pb.base_now = pb._base[3 * pb.substeps]
        if singular >= 0 or i >= 0:
            self._failed(singular, i, t, h)

    def _failed(self, singular: int, i: int, t: float, h: float) -> None:
        """Raise the error of the step from ``t`` that reached the state in the scratch arrays (which
        becomes the batch's), naming the member (:attr:`current`)."""
        pb = self.pb
        q_before, v_before = pb.q, pb.v
        pb.q, pb.v = self._scratch
        self._scratch = (q_before, v_before)
        try:
            _raise_bad(self.members, singular, i, pb, q_before, v_before, t, h)
        except Exception as exc:
            self.current = getattr(exc, "failed_member", None)
            raise

    def compiled_part(self) -> Any:
        """:meth:`step` as a part of a compiled run of steps (:mod:`cosim.core.compiled_run`): its one
        compiled call on the same arrays, where there is one and no member has an actuator fault (whose
        scaled command is numpy's), else None."""
        if self.one_call is None or self.faulty:
            return None
        self._bad = np.full(2, -1, np.int64)
        step = NativeFunction(_fused_step, self._signature)
        fields = (step, *self._part_fields, self.inp["tau"], self.pb.q, self.pb.v, *self._scratch, self._bad)
        return PlantPart(*fields)

    def part_failed(self, code: int, t: float, h: float) -> None:
        self._failed(int(self._bad[0]), int(self._bad[1]), t, h)


class PlantPart(NamedTuple):
    """A plant batch's step as a part (:meth:`PlantGroup.compiled_part`): :func:`_fused_step` (its loaded
    code, called by address: ``cosim/native_call.py``), its C++ addresses and arrays, the command ``tau``
    (n, 6), the state (6, n) and the arrays of the next, ``bad`` (2,) where a failed step's
    ``(singular, bad)`` go."""

    step: NativeFunction
    rk4: int
    models: int
    substeps: int
    arrays: Any  # StepArrays
    tau: np.ndarray
    q: np.ndarray
    v: np.ndarray
    q_new: np.ndarray
    v_new: np.ndarray
    bad: np.ndarray


@part_step_for(PlantPart)
def _plant_part_step(w, k, t, h):  # pragma: no cover (compiled)
    args = (w.rk4, w.models, t, h, w.substeps, w.tau, w.q, w.v, w.q_new, w.v_new, w.arrays)
    singular, bad = call_native(w.step, args)  # _fused_step
    if singular >= 0 or bad >= 0:
        w.bad[0] = singular
        w.bad[1] = bad
        return 0
    return -1


def _columns(variables, rows: np.ndarray) -> dict[str, np.ndarray]:
    """Each variable's (n, size) view of the members' rows (declaration order, as the buffers are)."""
    out, k = {}, 0
    for v in variables:
        out[v.name] = rows[:, k : k + v.size]
        k += v.size
    return out

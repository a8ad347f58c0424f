"""Controller component: one UAV's ``controllers.PlatoonController`` with its own nominal URDF copy.

Its parameters are the law's (every field of :class:`controllers.ControllerParams`, read from the
declaration on that field) plus what a component needs around it: the preset, the nominal
vehicle, the step the gains are checked against, and the desired offset.
"""

from __future__ import annotations

from typing import Any, Callable, Mapping, NamedTuple

import numba
import numpy as np

import controllers as ctl
from controllers.gains import gamma, gamma_compiled
from controllers.kernel import LawBatch, Outputs, _step_batch
from controllers.params import DEFAULT_PRESET, PARAMS, PRESETS, ControllerParams

from ...core.compiled_run import part_step_for
from ...core.component import Batch, Component
from ...core.errors import ParameterError
from ...core.variables import Param, Variable
from ...kernel_args import struct_classes
from ...kernel_cache import njit
from ...native_call import NativeFunction, call_native
from ...vehicle import compiled, fused
from ...vehicle.dynamics import InertiaOverride, VehicleDynamics
from .plant import vehicle_path
from .units import ETA_UNITS

DIAGNOSTICS = (
    ("delta", 6, "platoon error delta = eta_i - eta_{i-1} - kappa_{i,i-1}"),
    ("s", 6, "normalized error s = delta / (lambda1 rho)"),
    ("zeta", 6, "transformed error zeta(s) (eq. 10)"),
    ("lower", 6, "enforced funnel lower bound -H lambda1 rho"),
    ("upper", 6, "enforced funnel upper bound lambda1 rho"),
    ("eps", 6, "lumped error eps (eq. 11)"),
    ("tau_hat", 6, "disturbance estimate tau_hat (eq. 19)"),
)

#: fields a preset sets; "" (the default) takes the preset's value
PRESET_FIELDS = tuple(sorted({k for v in PRESETS.values() for k in v}))


def law_params() -> tuple[Param, ...]:
    """The component's parameters: the law's own declarations (:data:`controllers.params.PARAMS`), but that
    preset-set fields default to ``""`` (from the preset) and an optional per-axis gain (``K_eps``)
    defaults to zeros, meaning "derived" (its scale times ``diag(M)``): an FMU has no ``None``."""
    out = []
    for name, d in PARAMS.items():
        if name in PRESET_FIELDS:
            out.append(Param(name, "", f"{d.description} (empty: from the preset)", choices=("",) + (d.choices or ())))
        elif d.optional:
            out.append(Param(name, (0.0,) * d.size, f"{d.description} (all 0: derived)", d.unit, size=d.size, ge=0.0))
        else:
            out.append(d)
    return tuple(out)


def controller_params(p: Mapping[str, Any]) -> ControllerParams:
    """The law's parameters from resolved component parameters ``p``."""
    overrides: dict[str, Any] = {}
    for name, d in PARAMS.items():
        v = p[name]
        if name in PRESET_FIELDS and v == "":
            continue
        if d.optional and not any(v):
            continue  # zeros: scale * diag(M)
        overrides[name] = v
    return ctl.preset(p["preset"], **overrides)


class ControllerComponent(Component):
    """Inputs: own state and the predecessor state as received, ``link_up``.
    Outputs: ``tau`` to hold over the next interval, and the law's diagnostics."""

    kind = "controller"
    sampled = True
    params = (
        Param("preset", DEFAULT_PRESET, "controller preset (the paper's Section 5)", choices=tuple(PRESETS)),
        Param("vehicle", "paper_uav", "the controller's nominal URDF (shipped name or a .urdf file path)"),
        Param("nominal_mass_scale", 1.0, "mass scale of the nominal copy", gt=0.0),
        Param("h", 0.001, "step the law runs at; its gains are checked against it", "s", gt=0.0),
        Param("offset", (0.0,) * 6, "desired offset kappa_{i,i-1} to the predecessor", ETA_UNITS["eta"], size=6),
        Param(
            "axes",
            (1.0,) * 6,
            "1 on the axes the law controls; on a 0 axis it sees own and predecessor "
            "state at 0 (the cascade's roll and pitch, set by the attitude loop)",
            size=6,
            ge=0.0,
            le=1.0,
        ),
    ) + law_params()

    @classmethod
    def declare(cls) -> list[Variable]:
        vs = []
        for q in ("eta", "eta_dot", "eta_ddot"):
            vs.append(Variable(q, "input", 6, ETA_UNITS[q], f"own {q}"))
            vs.append(Variable(f"pred_{q}", "input", 6, ETA_UNITS[q], f"predecessor {q} as received"))
        vs.append(Variable("link_up", "input", 1, "", "predecessor sample is fresh", 1.0, boolean=True))
        vs.append(Variable("valid", "input", 1, "", "own state came from the plant (its valid output)", boolean=True))
        vs.append(Variable("pred_valid", "input", 1, "", "predecessor sample came from the predecessor", boolean=True))
        vs.append(Variable("tau", "output", 6, ETA_UNITS["tau"], "generalized force command (eq. 23/25)"))
        for n, size, desc in DIAGNOSTICS:
            vs.append(
                Variable(
                    n,
                    "output",
                    size,
                    ETA_UNITS["eta"]
                    if n in ("delta", "lower", "upper")
                    else ETA_UNITS["tau"]
                    if n == "tau_hat"
                    else "",
                    desc,
                )
            )
        vs.append(Variable("gamma", "output", 1, "", "gain Gamma(t) (eq. 25)"))
        vs.append(Variable("w_hat_norm", "output", 1, "", "Frobenius norm of W_hat"))
        vs.append(Variable("breach", "output", 6, "", "s outside (-H, 1) on this axis", boolean=True))
        vs.append(Variable("held", "output", 1, "", "predecessor sample held (link down)", boolean=True))
        vs.append(Variable("G", "output", 6, ETA_UNITS["tau"], "gravity term G(eta) of the nominal model"))
        return vs

    def __init__(self, name: str, parameters: Mapping[str, Any] | None = None):
        super().__init__(name, self.declare())
        p = self.p = self.resolve(parameters, f"{name}: ")
        self.params_law = controller_params(p)
        self.dynamics = VehicleDynamics(vehicle_path(p["vehicle"]), InertiaOverride(p["nominal_mass_scale"]))
        # the reference (controllers.law.step) checks the gains and resolves the law; the run uses its
        # compiled batch form (controllers.kernel), alone or with the platoon's other controllers
        self.controller = ctl.PlatoonController(self.params_law, self.dynamics, p["h"], np.array(p["offset"]))
        self.law = LawBatch(self.controller.law, p["h"], np.array(p["offset"])[None, :])
        self.cpp = compiled.models([self.dynamics])  # the law's terms in C++, where built
        #: the one-call kernel of the group this controller is stepped in (set by ControllerGroup), or None
        self.group_kernel: tuple[Callable[..., Any], Callable[..., int]] | None = None  # (pack, kernel)
        self.axes = np.array(p["axes"]) > 0.5
        if set(p["axes"]) - {0.0, 1.0}:
            raise ParameterError(f"{name}: axes = {list(p['axes'])}: each entry is 0 or 1")

    def batch_key(self) -> object | None:
        """Controllers with one law (parameters, nominal model, step) batch; offsets are per UAV."""
        p = self.p
        return (
            self.params_law,
            str(vehicle_path(p["vehicle"]).resolve()),
            p["nominal_mass_scale"],
            p["h"],
            tuple(p["axes"]),
        )

    @classmethod
    def make_batch(cls, members, inputs, outputs):
        return ControllerGroup(members, inputs, outputs)

    def setup(self, start_time: float) -> None:
        self.law.reset()

    def _evaluate(self, t: float, advance: bool) -> None:
        i = self.inputs
        own = np.array([[i["eta"], i["eta_dot"], i["eta_ddot"]]])
        pred = np.array([[i["pred_eta"], i["pred_eta_dot"], i["pred_eta_ddot"]]])
        if self.group_kernel is not None and self.cpp is not None:
            self._evaluate_in_group_kernel(t, masked(own, self.axes), masked(pred, self.axes), advance)
            return
        valid = (i["valid"] > 0.5) & (i["pred_valid"] > 0.5)
        evaluate(
            self.law,
            [self],
            t,
            masked(own, self.axes),
            masked(pred, self.axes),
            i["link_up"] > 0.5,
            {k: v[None, :] for k, v in self.outputs.items()},
            advance,
            valid,
            self.cpp,
        )

    def _evaluate_in_group_kernel(self, t: float, own: np.ndarray, pred: np.ndarray, advance: bool) -> None:
        """:meth:`_evaluate` through the kernel of this member's group (:func:`_fused_step`, the same
        arithmetic as :func:`evaluate`: the flags, the C++ terms, the law's kernel), for one member: the
        initialization of a batched platoon's controllers, one at a time in data-flow order. Through the
        dispatcher it would load the law's kernel a second time, 35-40 ms of start-up. The group's kernel
        was compiled for the types of its views of the exchange buffers, of layout C (its work arrays,
        the law's state) or A (any strides: its input and output rows); every array passed here is
        C-contiguous, which either layout reads right."""
        assert self.group_kernel is not None and self.cpp is not None
        i, law = self.inputs, self.law
        M, C_eta_dot, G = np.empty((1, 6, 6)), np.empty((1, 6)), np.empty((1, 6))
        up, ok = np.empty(1, np.bool_), np.empty(1, np.bool_)
        out = law.outputs({k: v[None, :] for k, v in self.outputs.items()})
        Gamma = float(gamma(t, law.law.p, law.law.gains.Gamma_max))
        terms, models = int(self.cpp.terms_address), int(self.cpp.address)
        flags = (i["link_up"], i["valid"], i["pred_valid"], up, ok)
        pack, kernel = self.group_kernel
        arrays = pack((law.coefficients, law.offset, own, pred, *flags, M, C_eta_dot, G, law.state(), out))
        k = kernel(terms, models, float(t), law.h, Gamma, arrays, advance)
        raise_if_not_finite(k, out.tau, [self])

    def initialize(self, t0: float) -> None:
        self._evaluate(t0, advance=False)

    def do_step(self, t: float, h: float) -> None:
        self._evaluate(t, advance=True)


def masked(x: np.ndarray, axes: np.ndarray) -> np.ndarray:
    """``x`` (n, 3, 6) with the axes the law does not control (``axes`` (6,) false) at 0; ``x`` itself
    when it controls all six."""
    if axes.all():
        return x
    return np.where(axes, x, 0.0)


def evaluate(
    law: LawBatch,
    members: list[ControllerComponent],
    t: float,
    own: np.ndarray,
    pred: np.ndarray,
    link_up: np.ndarray,
    out: dict[str, np.ndarray] | Outputs,
    advance: bool,
    valid: np.ndarray,
    cpp: Any = None,
) -> None:
    """One step of ``members``' laws: ``own``, ``pred`` (n, 3, 6); writes ``out`` (n, size) rows (a dict
    of the outputs, or the law's :class:`~controllers.kernel.Outputs` record of them).

    A member whose inputs did not come from their sources (``valid`` (n,) false: a master that
    exchanged nothing yet) commands its nominal gravity term ``G`` and keeps its law's state, so
    that no made-up error reaches the funnel, the observer or the weights (in the kernel). ``cpp``: the
    members' models in C++ (:func:`cosim.vehicle.compiled.models`), which give their terms in one call,
    else None."""
    n = len(members)
    M, C_eta_dot, G = np.empty((n, 6, 6)), np.empty((n, 6)), np.empty((n, 6))
    nominal_terms(members, own, M, C_eta_dot, G, cpp)
    k = law.step(t, own, pred, link_up, M, C_eta_dot, G, out, advance, valid.reshape(n))
    raise_if_not_finite(k, out.tau if isinstance(out, Outputs) else out["tau"], members)


def nominal_terms(
    members: list[ControllerComponent], own: np.ndarray, M: np.ndarray, C_eta_dot: np.ndarray, G: np.ndarray, cpp: Any
) -> None:
    """Each member's nominal ``M`` (n, 6, 6), ``C eta'`` and ``G`` (n, 6) at its own state ``own`` (n, 3, 6),
    written in place: in C++ where ``cpp`` (:func:`cosim.vehicle.compiled.models`) is given, else one
    ``VehicleDynamics.terms`` each (the same calls, the same bits)."""
    if cpp is not None:
        cpp.terms(own, M, C_eta_dot, G)
    else:
        for k, c in enumerate(members):
            M[k], C_eta_dot[k], G[k] = c.dynamics.terms(own[k, 0], own[k, 1])


def raise_if_not_finite(k: int, tau: np.ndarray, members: list[ControllerComponent]) -> None:
    """Stop the run where the law's kernel found member ``k``'s command ``tau`` (n, 6) not finite (-1: none)."""
    if k >= 0:
        exc = FloatingPointError(f"command tau is not finite: {tau[k].tolist()}")
        exc.failed_member = members[k]  # type: ignore[attr-defined]  # rides on the exception to step() below
        raise exc


class ControllerGroup(Batch["ControllerComponent"]):
    """Controllers of one law stepped by one compiled call (:class:`controllers.kernel.LawBatch`)."""

    def __init__(self, members: list[ControllerComponent], inputs: np.ndarray, outputs: np.ndarray):
        super().__init__(members)
        # input rows: eta, pred_eta, eta_dot, pred_eta_dot, eta_ddot, pred_eta_ddot (6 each), link_up,
        # valid, pred_valid
        q = inputs[:, :36].reshape(len(members), 3, 2, 6)
        self.own, self.pred, self.link_up = q[:, :, 0, :], q[:, :, 1, :], inputs[:, 36]
        self.valid, self.pred_valid = inputs[:, 37], inputs[:, 38]
        self.out, k = {}, 0
        for v in members[0].of("output"):
            self.out[v.name] = outputs[:, k : k + v.size]
            k += v.size
        self.law = LawBatch(members[0].controller.law, members[0].p["h"], np.array([c.p["offset"] for c in members]))
        self.cpp = compiled.models([c.dynamics for c in members])
        self.axes = members[0].axes
        self.all_axes = bool(self.axes.all())
        self.record = self.law.outputs(self.out)  # the kernel's view of the output rows, made once
        # what the law reads, in arrays made once and rewritten in place each step, so that the kernel is
        # bound to their types once (LawBatch.bind)
        n = len(members)
        self.M, self.C_eta_dot, self.G = np.empty((n, 6, 6)), np.empty((n, 6)), np.empty((n, 6))
        self.up, self.ok, self._pred_ok = np.empty(n, np.bool_), np.empty(n, np.bool_), np.empty(n, np.bool_)
        if self.all_axes:
            self.own_in, self.pred_in = self.own, self.pred
        else:  # the axes the law does not control at 0 (masked), written into these
            self.own_in, self.pred_in = np.empty((n, 3, 6)), np.empty((n, 3, 6))
        #: the step in one compiled call (:func:`_fused_step`: the flags, the terms through the C++ step's
        #: C entry, the law's kernel), or None: flags and terms here, the kernel bound by ``LawBatch.bind``
        self.one_call = self._bind_fused()
        self.stepper: Callable[[float, bool], int] = self.one_call or self.law.bind(
            self.own_in, self.pred_in, self.up, self.M, self.C_eta_dot, self.G, self.record, self.ok
        )

    def _bind_fused(self) -> Callable[[float, bool], int] | None:
        """``stepper(t, advance)`` doing the whole step in one compiled call, where the C++ step is built
        (else None); its kernel looked up once for the arrays' types, as ``LawBatch.bind`` does (the
        same arrays, rewritten in place)."""
        if self.cpp is None:
            return None
        law = self.law
        fused.check_rows(len(self.cpp), self.own_in, self.M, self.C_eta_dot, self.G)
        h, terms, models, keep = law.h, int(self.cpp.terms_address), int(self.cpp.address), self.cpp
        flags = (self.link_up, self.valid, self.pred_valid, self.up, self.ok)
        fields: tuple[Any, ...] = (law.coefficients, law.offset, self.own_in, self.pred_in, *flags)
        fields += (self.M, self.C_eta_dot, self.G, law.state(), self.record)
        # the arrays in one struct (cosim/kernel_args.py), made once: a call unwraps it, not each array
        pack = _step_arrays.compile((numba.typeof(fields),))
        arrays = pack(fields)
        sig = (
            numba.int64,
            numba.int64,
            numba.float64,
            numba.float64,
            numba.float64,
            numba.typeof(arrays),
            numba.boolean,
        )
        kernel = _fused_step.compile(sig)
        p, Gamma_max = law.law.p, law.law.gains.Gamma_max
        for m in self.members:  # their initialization, one at a time, through the same compiled code
            m.group_kernel = (pack, kernel)
        schedule = (p.schedule == "constant", p.rate_cap > 0, float(p.k_const), float(p.k_tau), float(p.T))
        step = NativeFunction(_fused_step, sig)
        self._part_fields = (step, terms, models, float(h), *schedule, float(Gamma_max), arrays)

        def stepper(t: float, advance: bool) -> int:
            assert keep is not None  # the C++ object the addresses point into lives as long
            Gamma = float(gamma(t, p, Gamma_max))
            return kernel(terms, models, t, h, Gamma, arrays, advance)

        return stepper

    def setup(self, t0: float) -> None:
        self.law.reset()

    def compiled_part(self) -> Any:
        """:meth:`step` as a part of a compiled run of steps (:mod:`cosim.core.compiled_run`): the one-call
        step with ``Gamma(t)`` computed in it, where there is one and the law controls every axis (else
        None: the masking is numpy's)."""
        if self.one_call is None or not self.all_axes:
            return None
        return StepPart(*self._part_fields)

    def part_failed(self, code: int, t: float, h: float) -> None:
        try:
            raise_if_not_finite(code, self.record.tau, self.members)
        except Exception as exc:
            self.current = getattr(exc, "failed_member", None)
            raise

    def step(self, t: float, h: float) -> None:
        try:
            if not self.all_axes:  # masked(), in place: zeros, then the controlled axes
                for x, into in ((self.own, self.own_in), (self.pred, self.pred_in)):
                    into.fill(0.0)
                    np.copyto(into, x, where=self.axes)
            if self.one_call is None:
                np.greater(self.link_up, 0.5, out=self.up)
                # inputs from their sources: a member not valid commands G and keeps its state (see evaluate)
                np.logical_and(
                    np.greater(self.valid, 0.5, out=self.ok),
                    np.greater(self.pred_valid, 0.5, out=self._pred_ok),
                    out=self.ok,
                )
                nominal_terms(self.members, self.own_in, self.M, self.C_eta_dot, self.G, self.cpp)
            raise_if_not_finite(self.stepper(float(t), True), self.record.tau, self.members)
        except Exception as exc:
            self.current = getattr(exc, "failed_member", None)
            raise


#: :class:`StepArrays`' fields: the law's coefficients and offsets, the masked own and predecessor
#: states (n, 3, 6), the flags' inputs (n,) and their booleans (n,), the terms ``M`` (n, 6, 6),
#: ``C eta'`` and ``G`` (n, 6), the law's state and the output rows it writes
STEP_ARRAYS = tuple("c offset own pred link_up valid pred_valid up ok M C_eta_dot G state out".split())
_StepArraysType, StepArrays = struct_classes(__name__, "StepArrays", STEP_ARRAYS, "a controller batch's step's arrays")


@njit(cache=True)
def _step_arrays(*fields):  # pragma: no cover (compiled)
    """A :class:`StepArrays` of the ``STEP_ARRAYS``, in order (its compiled entry takes them as one tuple)."""
    return StepArrays(*fields)


@njit(cache=True)
def _fused_step(terms, models, t, h, Gamma, a, advance):  # pragma: no cover (compiled)
    """:meth:`ControllerGroup.step` after the masking, in one call, on the arrays of ``a``
    (:class:`StepArrays`): the link and validity flags (``link_up > 0.5``; ``valid > 0.5`` and
    ``pred_valid > 0.5``, as the numpy calls it stands in for), the nominal ``M``, ``C eta'``, ``G`` at
    ``own`` through the C++ step's C entry, then the law's kernel on them. Returns the kernel's first
    non-finite command (-1: none)."""
    up, ok = a.up, a.ok
    link_up, valid, pred_valid = a.link_up, a.valid, a.pred_valid
    for j in range(a.own.shape[0]):
        up[j] = link_up[j] > 0.5
        ok[j] = valid[j] > 0.5 and pred_valid[j] > 0.5
    fused.terms_rows(terms, models, a.own, a.M, a.C_eta_dot, a.G)
    return _step_batch(
        a.c, t, h, Gamma, a.offset, a.own, a.pred, up, a.M, a.C_eta_dot, a.G, a.state, a.out, advance, ok
    )


class StepPart(NamedTuple):
    """A controller batch's step as a part (:meth:`ControllerGroup.compiled_part`): the one-call step
    (its loaded code, called by address: ``cosim/native_call.py``), its C++ addresses, step and arrays,
    with the gain schedule's numbers for ``Gamma(t)``."""

    step: NativeFunction
    terms: int
    models: int
    h: float
    constant: bool
    capped: bool
    k_const: float
    k_tau: float
    T: float
    Gamma_max: float
    arrays: Any  # StepArrays


@part_step_for(StepPart)
def _step_part_step(w, k, t, h):  # pragma: no cover (compiled)
    Gamma = gamma_compiled(t, w.constant, w.capped, w.k_const, w.k_tau, w.T, w.Gamma_max)  # the stepper's
    return call_native(w.step, (w.terms, w.models, t, w.h, Gamma, w.arrays, True))  # _fused_step

"""Controller component: one UAV's ``controllers.PlatoonController`` with its own nominal URDF copy.

Its parameters are the law's (every field of :class:`controllers.ControllerParams`, read from the
declaration on that field) plus what a component needs around it: the preset, the nominal
vehicle, the step the gains are checked against, and the desired offset.
"""

from __future__ import annotations

from typing import Any, Mapping

import numpy as np

import controllers as ctl
from controllers.batch import LawBatch
from controllers.controller import resolve
from controllers.params import DEFAULT_PRESET, PARAMS, PRESETS, ControllerParams

from ...core.compiled_run import part_of
from ...core.component import Batch, Component
from ...core.errors import ParameterError
from ...core.variables import Param, Variable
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
        self.axes = np.array(p["axes"]) > 0.5
        if set(p["axes"]) - {0.0, 1.0}:
            raise ParameterError(f"{name}: axes = {list(p['axes'])}: each entry is 0 or 1")
        #: the law resolved (its gains checked against h)
        self.resolved = resolve(self.params_law, self.dynamics, p["h"], np.array(p["offset"]))
        #: this controller's law in the core, stepped on its own rows (a group steps its members' rows)
        self.law = LawBatch(self.resolved, p["h"], np.array(p["offset"])[None, :], [self.dynamics], self.axes)
        self._layout = ([(v.name, v.size) for v in self.of("input")], [(v.name, v.size) for v in self.of("output")])
        self._rows = (
            np.zeros((1, sum(n for _, n in self._layout[0]))),
            np.zeros((1, sum(n for _, n in self._layout[1]))),
        )
        self.law.bind(*self._rows, *self._layout)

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
        """The law's step on this controller's own rows: its inputs copied in, its outputs out."""
        rows_in, rows_out = self._rows
        k = 0
        for name, size in self._layout[0]:
            rows_in[0, k : k + size] = self.inputs[name]
            k += size
        bad = self.law.step(t, advance)
        k = 0
        for name, size in self._layout[1]:
            self.outputs[name][:] = rows_out[0, k : k + size]
            k += size
        raise_if_not_finite(bad, rows_out[:, :6], [self])

    def initialize(self, t0: float) -> None:
        self._evaluate(t0, advance=False)

    def do_step(self, t: float, h: float) -> None:
        self._evaluate(t, advance=True)


def raise_if_not_finite(k: int, tau: np.ndarray, members: list[ControllerComponent]) -> None:
    """Stop the run where the law found member ``k``'s command ``tau`` (n, 6) not finite (-1: none)."""
    if k >= 0:
        exc = FloatingPointError(f"command tau is not finite: {tau[k].tolist()}")
        exc.failed_member = members[k]  # type: ignore[attr-defined]  # rides on the exception to step() below
        raise exc


class ControllerGroup(Batch["ControllerComponent"]):
    """Controllers of one law stepped by one call of the core (:class:`controllers.LawBatch`), on the
    members' input and output rows of the exchange buffers, in place."""

    def __init__(self, members: list[ControllerComponent], inputs: np.ndarray, outputs: np.ndarray):
        super().__init__(members)
        first = members[0]
        offsets = np.array([c.p["offset"] for c in members])
        self.law = LawBatch(first.resolved, first.p["h"], offsets, [c.dynamics for c in members], first.axes)
        self.law.bind(inputs, outputs, *first._layout)
        self.tau = outputs[:, :6]  # the command, the first output (raise_if_not_finite names it)
        assert first._layout[1][0] == ("tau", 6)

    def setup(self, t0: float) -> None:
        self.law.reset()

    def compiled_part(self) -> Any:
        """:meth:`step` as a part of a compiled run of steps (:mod:`cosim.core.compiled_run`): the core's
        step called by its C entry point."""
        return part_of(self.law.core)

    def part_failed(self, code: int, t: float, h: float) -> None:
        try:
            raise_if_not_finite(code, self.tau, self.members)
        except Exception as exc:
            self.current = getattr(exc, "failed_member", None)
            raise

    def step(self, t: float, h: float) -> None:
        try:
            raise_if_not_finite(self.law.step(t, True), self.tau, self.members)
        except Exception as exc:
            self.current = getattr(exc, "failed_member", None)
            raise

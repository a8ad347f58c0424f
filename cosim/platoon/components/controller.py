"""Controller component: one UAV's ``controllers.PlatoonController`` with its own nominal URDF copy.

Its parameters are the law's (every field of :class:`controllers.ControllerParams`, read from the
declaration on that field) plus what a component needs around it: the preset, the nominal
vehicle, the step the gains are checked against, and the desired offset.
"""

from __future__ import annotations

from dataclasses import fields
from typing import Any, Mapping

import numpy as np

import controllers as ctl
from controllers.law import Measurement
from controllers.params import PRESETS, ControllerParams

from ...core.component import Component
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
    """One :class:`Param` per field of :class:`ControllerParams`, from the field's declaration.

    Preset-set fields default to ``""`` (from the preset); an optional per-axis gain
    (``K_eps``) defaults to zeros, meaning "derived" (its scale times ``diag(M)``).
    """
    out = []
    for f in fields(ControllerParams):
        m = f.metadata
        bounds = {k: m[k] for k in ("gt", "ge", "lt", "le")}
        if f.name in PRESET_FIELDS:
            out.append(Param(f.name, "", f"{m['doc']} (empty: from the preset)", choices=("",) + m["choices"]))
        elif m["choices"]:
            out.append(Param(f.name, f.default, m["doc"], choices=m["choices"]))
        elif m["optional"]:
            out.append(Param(f.name, (0.0,) * m["size"], f"{m['doc']} (all 0: derived)", m["unit"], size=m["size"],
                             ge=0.0))
        else:
            out.append(Param(f.name, f.default, m["doc"], m["unit"], size=m["size"], **bounds))
    return tuple(out)


def controller_params(p: Mapping[str, Any]) -> ControllerParams:
    """The law's parameters from resolved component parameters ``p``."""
    overrides: dict[str, Any] = {}
    for f in fields(ControllerParams):
        v = p[f.name]
        if f.name in PRESET_FIELDS and v == "":
            continue
        if f.metadata["optional"] and not any(v):
            continue  # zeros: scale * diag(M)
        overrides[f.name] = v
    return ctl.preset(p["preset"], **overrides)


class ControllerComponent(Component):
    """Inputs: own state and the predecessor state as received, ``link_up``.
    Outputs: ``tau`` to hold over the next interval, and the law's diagnostics."""

    kind = "controller"
    sampled = True
    params = (
        Param("preset", "ppc_pt", "controller preset (the paper's Section 5)", choices=tuple(PRESETS)),
        Param("vehicle", "paper_uav", "the controller's nominal URDF (shipped name or a .urdf file path)"),
        Param("nominal_mass_scale", 1.0, "mass scale of the nominal copy", gt=0.0),
        Param("h", 0.001, "step the law runs at; its gains are checked against it", "s", gt=0.0),
        Param("offset", (0.0,) * 6, "desired offset kappa_{i,i-1} to the predecessor", ETA_UNITS["eta"], size=6),
    ) + law_params()

    @classmethod
    def declare(cls) -> list[Variable]:
        vs = []
        for q in ("eta", "eta_dot", "eta_ddot"):
            vs.append(Variable(q, "input", 6, ETA_UNITS[q], f"own {q}"))
            vs.append(Variable(f"pred_{q}", "input", 6, ETA_UNITS[q], f"predecessor {q} as received"))
        vs.append(Variable("link_up", "input", 1, "", "predecessor sample is fresh", 1.0, boolean=True))
        vs.append(Variable("tau", "output", 6, ETA_UNITS["tau"], "generalized force command (eq. 23/25)"))
        for n, size, desc in DIAGNOSTICS:
            vs.append(Variable(n, "output", size, ETA_UNITS["eta"] if n in ("delta", "lower", "upper")
                               else ETA_UNITS["tau"] if n == "tau_hat" else "", desc))
        vs.append(Variable("gamma", "output", 1, "", "gain Gamma(t) (eq. 25)"))
        vs.append(Variable("w_hat_norm", "output", 1, "", "Frobenius norm of W_hat"))
        vs.append(Variable("breach", "output", 6, "", "s outside (-H, 1) on this axis", boolean=True))
        vs.append(Variable("held", "output", 1, "", "predecessor sample held (link down)", boolean=True))
        return vs

    def __init__(self, name: str, parameters: Mapping[str, Any] | None = None):
        super().__init__(name, self.declare())
        p = self.p = self.resolve(parameters, f"{name}: ")
        self.params_law = controller_params(p)
        self.dynamics = VehicleDynamics(vehicle_path(p["vehicle"]), InertiaOverride(p["nominal_mass_scale"]))
        self.controller = ctl.PlatoonController(self.params_law, self.dynamics, p["h"], np.array(p["offset"]))
        i = self.inputs
        self._own = Measurement(i["eta"], i["eta_dot"], i["eta_ddot"])
        self._pred = Measurement(i["pred_eta"], i["pred_eta_dot"], i["pred_eta_ddot"])

    def setup(self, start_time: float) -> None:
        self.controller.reset()

    def _evaluate(self, t: float, advance: bool) -> None:
        # the inputs are checked by the orchestrator's wiring; step() copies what it keeps (the held sample)
        tau, d = self.controller.step(t, self._own, self._pred, bool(self.inputs["link_up"][0] > 0.5),
                                      validate=False, advance=advance)
        if not np.isfinite(tau).all():
            raise FloatingPointError(f"command tau is not finite: {tau.tolist()}")
        o = self.outputs
        o["tau"][:] = tau
        for n, _, _ in DIAGNOSTICS:
            o[n][:] = getattr(d, n)
        o["gamma"][0] = d.Gamma
        o["w_hat_norm"][0] = d.W_hat_norm
        o["breach"][:] = d.breach
        o["held"][0] = 1.0 if d.held else 0.0

    def initialize(self, t0: float) -> None:
        self._evaluate(t0, advance=False)

    def do_step(self, t: float, h: float) -> None:
        self._evaluate(t, advance=True)

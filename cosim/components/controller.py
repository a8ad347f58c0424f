"""Controller component: one UAV's ``controllers.PlatoonController`` with its own nominal URDF copy."""

from __future__ import annotations

import numpy as np

import controllers as ctl
from controllers.law import Measurement

from ..component import Component, Variable
from ..dynamics import VehicleDynamics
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


class ControllerComponent(Component):
    """Inputs: own state and the predecessor state as received, ``link_up``.
    Outputs: ``tau`` to hold over the next interval, and the law's diagnostics."""

    sampled = True

    @staticmethod
    def declare() -> list[Variable]:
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

    def __init__(self, name: str, params: ctl.ControllerParams, dynamics: VehicleDynamics, h: float,
                 offset: np.ndarray):
        super().__init__(name, self.declare())
        self.controller = ctl.PlatoonController(params, dynamics, h, offset)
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

"""The platoon control law's parameters resolved for one vehicle and macro step (docs/control-law.md
§§2-7, paper eqs. 5-26), and the records a step reads and writes.

The step itself is the compiled core's (cosim/compiled_core/law.hpp: every equation once),
driven by :class:`controllers.batch.LawBatch` for ``n`` UAVs and by
:class:`controllers.controller.PlatoonController` for one.

Integration rule: the command ``tau_k`` is computed from the measurements at ``t_k`` and held over
``[t_k, t_k + h)``; the internal states ``kappa`` and ``W_hat`` advance by explicit Euler,
``x_{k+1} = x_k + h x'(t_k)``, consistent with that zero-order hold.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from .gains import ResolvedGains, resolve_gains
from .params import ControllerParams, per_axis
from .rbf import RBFNetwork


class Measurement(NamedTuple):
    """A UAV's (or the reference's) state: ``eta, eta', eta''``, each (6,) in eta order."""

    eta: np.ndarray
    eta_dot: np.ndarray
    eta_ddot: np.ndarray


class Diagnostics(NamedTuple):
    """One step's internals, for logs and metrics (all (6,) unless stated)."""

    delta: np.ndarray
    s: np.ndarray  # delta / (lambda1 rho), before clamping
    zeta: np.ndarray
    lower: np.ndarray  # enforced funnel: -H lambda1 rho
    upper: np.ndarray  # lambda1 rho
    eps: np.ndarray
    Gamma: float
    tau_hat: np.ndarray
    W_hat_norm: float  # Frobenius norm
    breach: np.ndarray  # (6,) bool: s outside (-H, 1) (clamped for the PPC map)
    held: bool  # the predecessor sample is a held one (link down)


@dataclass(frozen=True)
class Law:
    """Parameters resolved into arrays for one vehicle and macro step."""

    p: ControllerParams
    gains: ResolvedGains
    rbf: RBFNetwork
    offset: np.ndarray  # (6,) kappa_{i,i-1}
    lambda1: np.ndarray
    H: np.ndarray
    rho_0: np.ndarray
    rho_inf: np.ndarray
    l: np.ndarray
    mu: np.ndarray
    K_s: np.ndarray

    @staticmethod
    def build(p: ControllerParams, M_nominal: np.ndarray, h: float, offset: np.ndarray | None = None) -> "Law":
        off = np.zeros(6) if offset is None else per_axis(offset, "offset")
        network = RBFNetwork.diagonal(p.rbf_count, p.rbf_low, p.rbf_high, p.rbf_width)
        return Law(
            p,
            resolve_gains(p, M_nominal, h),
            network,
            off,
            per_axis(p.lambda1, "lambda1"),
            per_axis(p.H, "H"),
            per_axis(p.rho_0, "rho_0"),
            per_axis(p.rho_inf, "rho_inf"),
            per_axis(p.l, "l"),
            per_axis(p.mu, "mu"),
            per_axis(p.K_s, "K_s"),
        )

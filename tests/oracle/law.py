"""The paper's control law transcribed plainly in numpy (docs/control-law.md §§2-7, paper eqs. 5-26):
the oracle the compiled core's step (cosim/compiled_core/law.hpp) is held to. Written from the
document, not from the core: vectors of the six axes, numpy's own products and solves.

``step`` is pure: the resolved law (:class:`controllers.Law`) + state + measurements in, new state +
command + diagnostics out. The command ``tau_k`` from the measurements at ``t_k`` is held over
``[t_k, t_k + h)``; ``kappa`` and ``W_hat`` advance by explicit Euler.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np


class Measurement(NamedTuple):
    eta: np.ndarray
    eta_dot: np.ndarray
    eta_ddot: np.ndarray


@dataclass(frozen=True)
class State:
    kappa: np.ndarray | None  # (6,) observer state; None before the first step (then K_kap eps(0))
    W_hat: np.ndarray  # (m, 6) RBF weights
    held: Measurement | None  # the last predecessor sample received


class Out(NamedTuple):
    tau: np.ndarray
    delta: np.ndarray
    s: np.ndarray
    zeta: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    eps: np.ndarray
    tau_hat: np.ndarray
    breach: np.ndarray
    w_hat_norm: float
    held: bool
    gamma: float
    G: np.ndarray


def initial_state(law) -> State:
    return State(None, np.zeros((law.rbf.count, 6)), None)


def wrap(a: np.ndarray) -> np.ndarray:
    """Angles to (-pi, pi]."""
    return np.pi - np.mod(np.pi - a, 2.0 * np.pi)


def gamma(t: float, p, Gamma_max: float) -> float:
    """Gamma(t) (eqs. 23/25): k_const, or min(k_tau / (T - t), Gamma_max) before T and k_tau after; a
    rate cap keeps it at most Gamma_max, after T too."""
    capped = p.rate_cap > 0
    if p.schedule == "constant":
        return min(p.k_const, Gamma_max) if capped else p.k_const
    if t >= p.T:
        return min(p.k_tau, Gamma_max) if capped else p.k_tau
    return min(p.k_tau / (p.T - t), Gamma_max)


def step(law, state: State, t: float, h: float, own: Measurement, pred: Measurement, link_up: bool, M, C_eta_dot, G):
    """One macro step: ``(new_state, Out)``; ``M`` (6, 6), ``C_eta_dot``, ``G`` (6,) the nominal model at ``own``."""
    p, g = law.p, law.gains
    held = pred if (link_up or state.held is None) else state.held
    # platoon errors (eqs. 5-9)
    delta = own.eta - held.eta - law.offset
    delta[3:] = wrap(delta[3:])
    delta_dot = own.eta_dot - held.eta_dot
    # prescribed performance (eqs. 6, 7, 10)
    decay = (law.rho_0 - law.rho_inf) * np.exp(-law.l * t)
    rho, rho_dot = decay + law.rho_inf, -law.l * decay
    upper = law.lambda1 * rho
    lower = -law.H * upper
    s = delta / (law.lambda1 * rho)
    if p.error_map == "ppc":
        lo, hi = -law.H + p.clamp_margin, 1.0 - p.clamp_margin
        breach = ~((s > lo) & (s < hi))
        s_c = np.fmax(np.fmin(s, hi), lo)
        s_dot = (delta_dot * rho - delta * rho_dot) / (law.lambda1 * rho * rho)
        zeta = np.log((law.H + s_c) / (law.H * (1.0 - s_c)))
        L = (1.0 + law.H) / ((law.H + s_c) * (1.0 - s_c)) * s_dot
    else:  # the linear map: zeta = delta, L = delta'
        breach = ~((s > -law.H) & (s < 1.0))
        zeta, L = delta, delta_dot
    # lumped error (eq. 11)
    if p.lumped_error == "relative":
        eps, a_ref = delta_dot + law.mu * zeta, held.eta_ddot
    else:
        eps, a_ref = own.eta_dot + law.mu * zeta, np.zeros(6)
    nu = law.mu * L - a_ref
    # RBF estimate (eqs. 13-16)
    c, b = law.rbf.centres, law.rbf.widths
    S = np.exp(-np.sum((own.eta_dot[None, :] - c) ** 2, axis=1) / (2.0 * b * b))
    W_hat = state.W_hat
    Z_hat = W_hat.T @ S
    Gamma = gamma(t, p, g.Gamma_max)
    if p.compensation == "observer":
        kappa = g.K_kap * eps if state.kappa is None else state.kappa
        tau_hat = kappa - g.K_kap * eps  # eq. 19
        tau = -Gamma * g.K_eps * eps - M @ nu + C_eta_dot + Z_hat + tau_hat + G  # eqs. 23/25
        r = tau - C_eta_dot - Z_hat - G - tau_hat + M @ nu
        kappa_next = kappa + h * (-g.m_ratio * eps + g.K_kap * np.linalg.solve(M, r))  # eqs. 19/22
    else:  # the baseline's boundary-layer sliding term
        tau_hat = np.zeros(6)
        tau = -Gamma * g.K_eps * eps - M @ nu + C_eta_dot + Z_hat + G - law.K_s * np.clip(eps / p.phi, -1.0, 1.0)
        kappa_next = None
    # adaptive law (eqs. 24/26)
    if p.adaptive_law == "standard":
        W_dot = -g.Lambda * (np.outer(S, eps) + p.sigma_w * W_hat)
    else:
        eps_dot = own.eta_ddot - a_ref + law.mu * L
        W_dot = -g.Lambda * np.outer(S, eps + M @ eps_dot)
    out = Out(
        tau, delta, s, zeta, lower, upper, eps, tau_hat, breach, float(np.linalg.norm(W_hat)), not link_up, Gamma, G
    )
    held_next = Measurement(*(np.array(x, dtype=float) for x in held))
    return State(kappa_next, W_hat + h * W_dot, held_next), out

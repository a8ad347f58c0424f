"""Gain schedules and the discrete-time gain bounds (docs/control-law.md §7).

With macro step ``h`` and zero-order hold, ``eps_{k+1} ~ (I - h Gamma M^{-1} K_eps) eps_k``: the
loop is unstable once ``h Gamma lambda_max(M^{-1} K_eps) > 2``. The predefined-time gain
``k_tau / (T - t)`` diverges at ``T``, hence the cap ``Gamma_max = g_c / (h lambda_max(M^{-1} K_eps))``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .params import ControllerParams, ParameterError, per_axis

#: ``h Gamma lambda_max(M^-1 K)`` must not exceed this (the strongest cap, ``g_c = 1``, half the
#: stability limit 2, so a constant gain gets the same margin as a capped predefined-time gain).
DISCRETE_BOUND = 1.0


@dataclass(frozen=True)
class ResolvedGains:
    """Numbers the law uses, resolved from :class:`ControllerParams` and the nominal ``M``."""

    K_eps: np.ndarray  # (6,) diagonal
    K_kap: np.ndarray  # (6,) diagonal
    lam_eps: float  # lambda_max(M^-1 K_eps) at the nominal pose [1/s]
    lam_kap: float  # lambda_max(M^-1 K_kap)
    lam_s: float  # lambda_max(M^-1) K_s / phi (baseline sliding term, linearised in its boundary layer)
    Gamma_max: float  # cap on Gamma (inf if the cap is off)
    Lambda: np.ndarray  # (6,) the adaptation gain per axis: Lambda m_ratio
    #: (6,) diag(M_nominal) / M_ref: what the paper's unit gains become on another vehicle (the observer's
    #: eps term, eq. 22, and Lambda); 1.0 exactly for the paper UAV
    m_ratio: np.ndarray


def _lam_max(M: np.ndarray, K: np.ndarray) -> float:
    # eigenvalues of M^-1 K for diagonal K > 0 are real: those of K^1/2 M^-1 K^1/2
    k = np.sqrt(K)
    return float(np.max(np.linalg.eigvalsh(k[:, None] * np.linalg.inv(M) * k[None, :])))


def resolve_gains(p: ControllerParams, M_nominal: np.ndarray, h: float) -> ResolvedGains:
    """Resolve ``K_eps``, ``K_kap`` (default ``scale * diag(M(eta_nominal))``), ``Gamma_max`` for step ``h``
    and the per-axis adaptation gain ``Lambda diag(M(eta_nominal)) / M_ref``."""
    if not (h > 0 and math.isfinite(h)):
        raise ParameterError(f"macro step h = {h!r}: must be > 0 [s]")
    d = np.diag(M_nominal)
    K_eps = p.K_eps_scale * d if p.K_eps is None else per_axis(p.K_eps, "K_eps")
    K_kap = p.K_kap_scale * d if p.K_kap is None else per_axis(p.K_kap, "K_kap")
    lam_eps, lam_kap = _lam_max(M_nominal, K_eps), _lam_max(M_nominal, K_kap)
    K_s = per_axis(p.K_s, "K_s")
    lam_s = float(np.max(np.linalg.eigvalsh(np.linalg.inv(M_nominal)))) * float(np.max(K_s)) / p.phi
    cap = p.g_c / (h * lam_eps) if p.gamma_cap else math.inf
    if p.rate_cap > 0:  # the cascade's time-scale separation (§9): the law slower than the attitude loop
        cap = min(cap, p.rate_cap / lam_eps)
    m_ratio = d / per_axis(p.M_ref, "M_ref")  # the paper UAV: 1.0 exactly
    return ResolvedGains(K_eps, K_kap, lam_eps, lam_kap, lam_s, cap, p.Lambda * m_ratio, m_ratio)


def peak_gamma(p: ControllerParams, Gamma_max: float) -> float:
    """Largest ``Gamma`` over a run (inf for an uncapped predefined-time gain)."""
    if p.rate_cap > 0:
        return min(p.k_const if p.schedule == "constant" else max(p.k_tau, Gamma_max), Gamma_max)
    if p.schedule == "constant":
        return p.k_const
    return max(p.k_tau, Gamma_max)


def gain_problems(p: ControllerParams, M_nominal: np.ndarray, h: float) -> list[str]:
    """Every discrete-time bound of §7 that ``p`` breaks at macro step ``h`` (empty: admissible).

    Each message names the gains and the largest macro step that would work.
    """
    g = resolve_gains(p, M_nominal, h)
    problems = []
    Gp = peak_gamma(p, g.Gamma_max)
    lam_tau = Gp * g.lam_eps + (g.lam_s if p.compensation == "sliding" else 0.0)
    if not math.isfinite(lam_tau):
        problems.append(
            f"schedule = 'predefined' with gamma_cap = false: Gamma = k_tau/(T - t) = {p.k_tau}/({p.T} - t) "
            "is unbounded as t -> T, so h Gamma lambda_max(M^-1 K_eps) exceeds 2 just before T at any "
            "macro step; set gamma_cap = true"
        )
    elif h * lam_tau > DISCRETE_BOUND:
        what = (f"k_const = {p.k_const}" if p.schedule == "constant" else f"Gamma_max = {Gp:g}") + (
            f", K_eps = {np.round(g.K_eps, 6).tolist()}"
        )
        if p.compensation == "sliding":
            what += f", K_s / phi = {np.max(per_axis(p.K_s, 'K_s')) / p.phi:g}"
        problems.append(
            f"{what}: h * lambda_max = {h * lam_tau:.3g} > {DISCRETE_BOUND} at h = {h:g} s; "
            f"the largest admissible macro step is {DISCRETE_BOUND / lam_tau:.3g} s"
        )
    if h * g.lam_kap > DISCRETE_BOUND and p.compensation == "observer":
        problems.append(
            f"K_kap = {np.round(g.K_kap, 6).tolist()}: h lambda_max(M^-1 K_kap) = {h * g.lam_kap:.3g} > 1 at "
            f"h = {h:g} s; the largest admissible macro step is {1.0 / g.lam_kap:.3g} s"
        )
    return problems


def max_admissible_step(p: ControllerParams, M_nominal: np.ndarray) -> float:
    """Largest macro step ``h`` [s] at which :func:`gain_problems` finds nothing (0 if none)."""
    g = resolve_gains(p, M_nominal, 1.0)
    limits = []
    if p.compensation == "observer":
        limits.append(DISCRETE_BOUND / g.lam_kap)
    if p.schedule == "constant":
        lam = p.k_const * g.lam_eps + (g.lam_s if p.compensation == "sliding" else 0.0)
        limits.append(DISCRETE_BOUND / lam)
    elif not p.gamma_cap:
        return 0.0
    elif p.compensation == "sliding":
        # Gamma_max h lam_eps = g_c is independent of h; the sliding part needs h lam_s <= 1 - g_c
        limits.append((DISCRETE_BOUND - p.g_c) / g.lam_s if p.g_c < DISCRETE_BOUND else 0.0)
    if p.schedule == "predefined":
        # a capped predefined gain peaks at max(k_tau, Gamma_max): k_tau alone must also pass
        limits.append(DISCRETE_BOUND / (p.k_tau * g.lam_eps))
    return float(min(limits))

"""Disturbance observer (docs/control-law.md §6, paper eqs. 19-22)."""

from __future__ import annotations

import numpy as np


def tau_hat(kappa: np.ndarray, K_kap: np.ndarray, eps: np.ndarray) -> np.ndarray:
    """Disturbance estimate ``tau_hat = kappa - K_kap eps`` (eq. 19), all (6,), ``K_kap`` diagonal (6,)."""
    return kappa - K_kap * eps


def kappa_dot(
    kappa_eps: np.ndarray,
    K_kap: np.ndarray,
    M: np.ndarray,
    tau: np.ndarray,
    C_eta_dot: np.ndarray,
    Z_hat: np.ndarray,
    G: np.ndarray,
    tau_hat_: np.ndarray,
    M_nu: np.ndarray,
) -> np.ndarray:
    """``kappa' = -eps + K_kap M^{-1} (tau - C eta' - W_hat^T S - G - tau_hat + M nu)`` (eqs. 19/22).

    ``kappa_eps`` is ``eps`` times the paper's unit gain at the vehicle's scale (``m_ratio eps``,
    :class:`~controllers.gains.ResolvedGains`: ``eps`` itself for the paper UAV); ``C_eta_dot = C eta'``,
    ``Z_hat = W_hat^T S``, ``M_nu = M nu``.
    With these signs ``tau_tilde' = tau_w' + eps - K_kap M^{-1} (W_tilde^T S + tau_tilde)``.
    """
    return -kappa_eps + K_kap * np.linalg.solve(M, tau - C_eta_dot - Z_hat - G - tau_hat_ + M_nu)


def kappa_initial(K_kap: np.ndarray, eps0: np.ndarray) -> np.ndarray:
    """``kappa(0) = K_kap eps(0)``, so ``tau_hat(0) = 0`` (no jump in the first command)."""
    return K_kap * eps0

"""Disturbance observer (docs/control-law.md §6, paper eqs. 19-22).

Compiled (numba): the readable law and the batched kernel call these same functions.
"""

from __future__ import annotations

import numpy as np

from cosim.kernel_cache import njit

from .ordered import all_finite, spd_solve


@njit(cache=True)
def tau_hat(kappa: np.ndarray, K_kap: np.ndarray, eps: np.ndarray) -> np.ndarray:
    """Disturbance estimate ``tau_hat = kappa - K_kap eps`` (eq. 19), element-wise (``K_kap`` diagonal)."""
    return kappa - K_kap * eps


@njit(cache=True)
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
    """``kappa' = -eps + K_kap M^{-1} (tau - C eta' - W_hat^T S - G - tau_hat + M nu)`` (eqs. 19/22), (6,).

    ``kappa_eps`` is ``eps`` times the paper's unit gain at the vehicle's scale (``m_ratio eps``,
    :class:`~controllers.gains.ResolvedGains`: ``eps`` itself for the paper UAV); ``C_eta_dot = C eta'``,
    ``Z_hat = W_hat^T S``, ``M_nu = M nu``; ``M`` (6, 6).
    With these signs ``tau_tilde' = tau_w' + eps - K_kap M^{-1} (W_tilde^T S + tau_tilde)``.
    ``M^{-1}`` is applied by Cholesky (:func:`~controllers.ordered.spd_solve`: ``M`` is a mass matrix).
    A non-finite input gives NaN (the command is then non-finite too, which the caller reports).
    """
    r = residual(tau, C_eta_dot, Z_hat, G, tau_hat_, M_nu)
    if not (all_finite(r) and all_finite(M)):
        return np.full(r.shape[0], np.nan)
    return kappa_rate(kappa_eps, K_kap, spd_solve(M, r))


@njit(cache=True)
def residual(
    tau: np.ndarray, C_eta_dot: np.ndarray, Z_hat: np.ndarray, G: np.ndarray, tau_hat_: np.ndarray, M_nu: np.ndarray
) -> np.ndarray:
    """``r = tau - C eta' - W_hat^T S - G - tau_hat + M nu``, what :func:`kappa_dot` applies ``M^{-1}`` to;
    element-wise (the batched kernel calls it on one axis's scalars)."""
    return tau - C_eta_dot - Z_hat - G - tau_hat_ + M_nu


@njit(cache=True)
def kappa_rate(kappa_eps: np.ndarray, K_kap: np.ndarray, Minv_r: np.ndarray) -> np.ndarray:
    """``kappa' = -kappa_eps + K_kap M^{-1} r`` from ``M^{-1} r`` (:func:`kappa_dot`), element-wise."""
    return -kappa_eps + K_kap * Minv_r


@njit(cache=True)
def kappa_initial(K_kap: np.ndarray, eps0: np.ndarray) -> np.ndarray:
    """``kappa(0) = K_kap eps(0)``, so ``tau_hat(0) = 0`` (no jump in the first command)."""
    return K_kap * eps0

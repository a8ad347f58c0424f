"""The command ``tau`` (docs/control-law.md §§6-7, paper eqs. 23/25), and the baseline's.

Compiled (numba), element-wise: the readable law (on (6,) arrays) and the batched kernel (on one axis)
call these same functions.
"""

from __future__ import annotations

import numpy as np

from cosim.kernel_cache import njit


@njit(cache=True)
def tau_observer(
    Gamma: float,
    K_eps: np.ndarray,
    eps: np.ndarray,
    M_nu: np.ndarray,
    C_eta_dot: np.ndarray,
    Z_hat: np.ndarray,
    tau_hat: np.ndarray,
    G: np.ndarray,
) -> np.ndarray:
    """``tau = -Gamma K_eps eps - M nu + C eta' + W_hat^T S + tau_hat + G`` (eqs. 23/25)."""
    return -Gamma * K_eps * eps - M_nu + C_eta_dot + Z_hat + tau_hat + G


@njit(cache=True)
def tau_sliding(
    Gamma: float,
    K_eps: np.ndarray,
    eps: np.ndarray,
    M_nu: np.ndarray,
    C_eta_dot: np.ndarray,
    Z_hat: np.ndarray,
    G: np.ndarray,
    K_s: np.ndarray,
    phi: float,
) -> np.ndarray:
    """The baseline (no observer): ``... + G - K_s sat(eps / phi)``, a boundary-layer sliding term."""
    return -Gamma * K_eps * eps - M_nu + C_eta_dot + Z_hat + G - K_s * np.minimum(np.maximum(eps / phi, -1.0), 1.0)

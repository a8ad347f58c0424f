"""Adaptive law of the RBF weights (docs/control-law.md §7, paper eqs. 24/26).

``W_hat`` is (m, 6): ``Z_hat = W_hat^T S`` estimates the unknown drag ``Z(eta')``. Compiled (numba) and
element-wise, entry ``(j, k)`` from ``S_j`` and axis ``k``'s values: the readable law passes ``S`` as a column
(m, 1) beside (6,) rows, the batched kernel one entry at a time; both call these same functions.
"""

from __future__ import annotations

import numpy as np

from cosim.kernel_cache import njit

from .ordered import matvec_into


@njit(cache=True)
def W_hat_dot_standard(
    S: np.ndarray, eps: np.ndarray, W_hat: np.ndarray, Lambda: np.ndarray, sigma_w: float
) -> np.ndarray:
    """``W_hat' = -Lambda (S eps^T + sigma_w W_hat)`` (default: sigma-modification keeps ``W_hat`` bounded);
    ``Lambda`` per axis scales column ``k``."""
    return -Lambda * (S * eps + sigma_w * W_hat)


@njit(cache=True)
def paper_error_into(eps: np.ndarray, M: np.ndarray, eps_dot: np.ndarray, r: np.ndarray) -> np.ndarray:
    """``r = eps + M eps'`` (6,), what the printed adaptive law feeds back; ``M`` (6, 6); ``r`` (6,)
    written and returned (the batched kernel's scratch)."""
    matvec_into(M, eps_dot, r)
    for k in range(r.shape[0]):
        r[k] = eps[k] + r[k]
    return r


@njit(cache=True)
def paper_error(eps: np.ndarray, M: np.ndarray, eps_dot: np.ndarray) -> np.ndarray:
    """``eps + M eps'`` (6,), what the printed adaptive law feeds back; ``M`` (6, 6) (:func:`paper_error_into`)."""
    return paper_error_into(eps, M, eps_dot, np.empty(M.shape[0]))


@njit(cache=True)
def W_hat_dot_paper(S: np.ndarray, r: np.ndarray, Lambda: np.ndarray) -> np.ndarray:
    """``W_hat' = -Lambda S r^T`` with ``r = eps + M eps'`` (:func:`paper_error`): the printed eq. 24 with
    signs restored (it needs ``eps'``)."""
    return -Lambda * (S * r)

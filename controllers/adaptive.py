"""Adaptive law of the RBF weights (docs/control-law.md §7, paper eqs. 24/26).

``W_hat`` is (m, 6): ``Z_hat = W_hat^T S`` estimates the unknown drag ``Z(eta')``.
"""

from __future__ import annotations

import numpy as np


def W_hat_dot_standard(S: np.ndarray, eps: np.ndarray, W_hat: np.ndarray, Lambda: np.ndarray | float,
                       sigma_w: float) -> np.ndarray:
    """``W_hat' = -Lambda (S eps^T + sigma_w W_hat)`` (default: sigma-modification keeps W_hat bounded);
    ``Lambda`` (6,) scales column ``k`` (axis ``k``), or a scalar all."""
    return -Lambda * (np.outer(S, eps) + sigma_w * W_hat)


def W_hat_dot_paper(S: np.ndarray, eps: np.ndarray, eps_dot: np.ndarray, M: np.ndarray,
                    Lambda: np.ndarray | float) -> np.ndarray:
    """``W_hat' = -Lambda S (eps + M eps')^T`` (the printed eq. 24 with signs restored; needs ``eps'``);
    ``Lambda`` (6,) per axis, or a scalar."""
    return -Lambda * np.outer(S, eps + M @ eps_dot)

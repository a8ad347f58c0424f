"""Lumped error and its feed-forward (docs/control-law.md §4, paper eq. 11).

Compiled (numba), element-wise: the readable law (on (6,) arrays) and the batched kernel (on one axis)
call these same functions.
"""

from __future__ import annotations

import numpy as np

from cosim.kernel_cache import njit


@njit(cache=True)
def lumped_error(v: np.ndarray, mu: np.ndarray, zeta: np.ndarray) -> np.ndarray:
    """``eps = v + mu zeta`` (eq. 11): ``v = delta'`` (relative, the library default) or ``eta'``
    (absolute, as printed)."""
    return v + mu * zeta


@njit(cache=True)
def feed_forward(mu: np.ndarray, L: np.ndarray, a_ref: np.ndarray) -> np.ndarray:
    """``nu = mu L - a_ref``, with ``eps' = eta'' + nu`` (``a_ref`` the predecessor's ``eta''`` for the
    relative error, 0 for the absolute one): the law cancels ``M nu``."""
    return mu * L - a_ref


@njit(cache=True)
def lumped_error_rate(eta_ddot: np.ndarray, a_ref: np.ndarray, mu: np.ndarray, L: np.ndarray) -> np.ndarray:
    """``eps' = eta'' - a_ref + mu L`` (what the printed adaptive law, eq. 24, needs)."""
    return eta_ddot - a_ref + mu * L

"""Platoon errors (docs/control-law.md §2, paper eqs. 5-9), predecessor-following topology.

Compiled (numba): the readable law and the batched kernel call these same functions.
"""

from __future__ import annotations

import numpy as np

from cosim.kernel_cache import njit


@njit(cache=True)
def wrap_angle(a: np.ndarray) -> np.ndarray:
    """Wrap angles to ``(-pi, pi]``."""
    return np.pi - np.mod(np.pi - a, 2.0 * np.pi)


@njit(cache=True)
def difference(eta: np.ndarray, eta_pred: np.ndarray, offset: np.ndarray) -> np.ndarray:
    """``eta_i - eta_{i-1} - kappa_{i,i-1}`` before the angles' wrap (eq. 5), element-wise."""
    return eta - eta_pred - offset


@njit(cache=True)
def rate_error(eta_dot: np.ndarray, eta_pred_dot: np.ndarray) -> np.ndarray:
    """``delta' = eta_i' - eta_{i-1}'`` (and ``delta''`` from the accelerations), element-wise."""
    return eta_dot - eta_pred_dot


#: the first of the angle components of eta (phi, theta, psi: 3, 4, 5), which the spacing error wraps
ANGLES = 3


@njit(cache=True)
def spacing_error(eta: np.ndarray, eta_pred: np.ndarray, offset: np.ndarray) -> np.ndarray:
    """``delta = eta_i - eta_{i-1} - kappa_{i,i-1}`` (eq. 5), (6,), the angle components wrapped to ``(-pi, pi]``."""
    delta = difference(eta, eta_pred, offset)
    delta[ANGLES:] = wrap_angle(delta[ANGLES:])
    return delta


@njit(cache=True)
def spacing_error_axis(k: int, eta: np.ndarray, eta_pred: np.ndarray, offset: np.ndarray) -> np.ndarray:
    """Entry ``k`` of :func:`spacing_error` from axis ``k``'s values (the batched kernel's scalars)."""
    d = difference(eta, eta_pred, offset)
    return wrap_angle(d) if k >= ANGLES else d


@njit(cache=True)
def spacing_errors(
    eta: np.ndarray,
    eta_dot: np.ndarray,
    eta_ddot: np.ndarray,
    eta_pred: np.ndarray,
    eta_pred_dot: np.ndarray,
    eta_pred_ddot: np.ndarray,
    offset: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(delta, delta', delta'')`` of one UAV against its predecessor (or the reference), all (6,).

    ``delta = eta_i - eta_{i-1} - kappa_{i,i-1}`` with the angle components wrapped to
    ``(-pi, pi]``; ``delta' = eta_i' - eta_{i-1}'``, ``delta'' = eta_i'' - eta_{i-1}''``.
    """
    return spacing_error(eta, eta_pred, offset), rate_error(eta_dot, eta_pred_dot), rate_error(eta_ddot, eta_pred_ddot)

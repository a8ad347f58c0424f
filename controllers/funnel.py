"""Prescribed performance (docs/control-law.md §3, paper eqs. 6, 7, 10).

All functions are element-wise over scalars or arrays of any shape (one entry per axis, or per UAV
and axis), and compiled (numba, ``cache=True``): the readable law (:func:`controllers.law.step`, on (6,)
arrays) and the batched kernel (:mod:`controllers.kernel`, on one axis's scalars) call these same
functions, which is why the two are bit-identical (tests/test_fast_paths.py). :func:`funnel_at`, for
Python's callers, calls them on one axis's scalars too.
"""

from __future__ import annotations

import numpy as np

from cosim.kernel_cache import njit


@njit(cache=True)
def rho(t: float, rho_0: np.ndarray, rho_inf: np.ndarray, l: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Performance function and its derivatives (eq. 6): ``(rho, rho', rho'')`` at time ``t``.

    ``rho(t) = (rho_0 - rho_inf) exp(-l t) + rho_inf``.
    """
    decay = (rho_0 - rho_inf) * np.exp(-l * t)
    return decay + rho_inf, -l * decay, l * l * decay


@njit(cache=True)
def funnel_rate(mu: np.ndarray, H: np.ndarray, lambda1: np.ndarray, rho_t: np.ndarray) -> np.ndarray:
    """The law's rate on the funnel's error map near ``delta = 0`` [1/s]: ``mu (1 + H) / (H lambda1 rho)``.

    Small ``delta`` (``zeta ~ (1 + H) / H * delta / (lambda1 rho)``, ``rho'`` neglected), the law with the
    absolute lumped error closes ``M delta'' = -Gamma K_eps eps - M mu L`` into
    ``(s + Gamma lambda(M^-1 K_eps)) (s + mu (1 + H) / (H lambda1 rho))``: the first rate is the gain
    schedule's (``rate_cap`` bounds it), this second one grows as the funnel narrows (docs/control-law.md §9).
    """
    return mu * (1.0 + H) / (H * lambda1 * rho_t)


@njit(cache=True)
def normalized_error(delta: np.ndarray, rho_t: np.ndarray, lambda1: np.ndarray) -> np.ndarray:
    """``s = delta / (lambda1 rho)`` (eq. 10)."""
    return delta / (lambda1 * rho_t)


@njit(cache=True)
def normalized_error_rate(
    delta: np.ndarray, delta_dot: np.ndarray, rho_t: np.ndarray, rho_dot: np.ndarray, lambda1: np.ndarray
) -> np.ndarray:
    """``s' = (delta' rho - delta rho') / (lambda1 rho^2)``."""
    return (delta_dot * rho_t - delta * rho_dot) / (lambda1 * rho_t * rho_t)


@njit(cache=True)
def normalized_error_accel(
    delta: np.ndarray,
    delta_ddot: np.ndarray,
    s_dot: np.ndarray,
    rho_t: np.ndarray,
    rho_dot: np.ndarray,
    rho_ddot: np.ndarray,
    lambda1: np.ndarray,
) -> np.ndarray:
    """``s'' = (delta'' rho - delta rho'') / (lambda1 rho^2) - 2 rho' s' / rho``."""
    return (delta_ddot * rho_t - delta * rho_ddot) / (lambda1 * rho_t * rho_t) - 2.0 * rho_dot * s_dot / rho_t


@njit(cache=True)
def zeta(s: np.ndarray, H: np.ndarray) -> np.ndarray:
    """Transformed error ``zeta = ln((H + s) / (H (1 - s)))`` (eq. 10), finite on ``-H < s < 1``."""
    return np.log((H + s) / (H * (1.0 - s)))


@njit(cache=True)
def dzeta_ds(s: np.ndarray, H: np.ndarray) -> np.ndarray:
    """``dzeta/ds = 1/(H + s) + 1/(1 - s) = (1 + H) / ((H + s)(1 - s))`` (> 0 on the domain)."""
    return (1.0 + H) / ((H + s) * (1.0 - s))


@njit(cache=True)
def d2zeta_ds2(s: np.ndarray, H: np.ndarray) -> np.ndarray:
    """``d2zeta/ds2 = 1/(1 - s)^2 - 1/(H + s)^2``."""
    return 1.0 / (1.0 - s) ** 2 - 1.0 / (H + s) ** 2


@njit(cache=True)
def L(s: np.ndarray, s_dot: np.ndarray, H: np.ndarray) -> np.ndarray:
    """``L = zeta' = dzeta/ds * s'`` (used by the control law)."""
    return dzeta_ds(s, H) * s_dot


@njit(cache=True)
def L_dot(s: np.ndarray, s_dot: np.ndarray, s_ddot: np.ndarray, H: np.ndarray) -> np.ndarray:
    """``L' = zeta'' = d2zeta/ds2 s'^2 + dzeta/ds s''`` (a test oracle; the law does not use it)."""
    return d2zeta_ds2(s, H) * s_dot * s_dot + dzeta_ds(s, H) * s_ddot


@njit(cache=True)
def bounds(rho_t: np.ndarray, lambda1: np.ndarray, H: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The funnel actually enforced by ``zeta``: ``(-H lambda1 rho, lambda1 rho)``."""
    upper = lambda1 * rho_t
    return -H * upper, upper


def funnel_at(
    t: float, rho_0: np.ndarray, rho_inf: np.ndarray, l: np.ndarray, lambda1: np.ndarray, H: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(rho(t), lower, upper)``, (6,) each (eqs. 6, 7), from (6,) parameters: :func:`rho` and
    :func:`bounds` on each axis's scalars, as the batched kernel calls them. For Python's callers that
    need the funnel once (the scenario checks, the monitor's start): the arrays' forms are numpy
    expressions, which numba compiles with its lowering of numpy's functions, and loading them imports
    that module (``numba.np.npyimpl``) into a run that needs it for nothing else (10-40 ms)."""
    rho_t, lower, upper = np.empty(6), np.empty(6), np.empty(6)
    for k in range(6):
        rho_t[k], _, _ = rho(float(t), rho_0[k], rho_inf[k], l[k])
        lower[k], upper[k] = bounds(rho_t[k], lambda1[k], H[k])
    return rho_t, lower, upper


@njit(cache=True)
def funnel_ratio(s: np.ndarray, H: np.ndarray) -> np.ndarray:
    """``delta`` over the enforced bound on its side: ``max(s, -s/H)``; < 1 means inside the funnel."""
    return np.maximum(s, -s / H)


@njit(cache=True)
def clamp(s: np.ndarray, H: np.ndarray, e: float = 1e-6) -> tuple[np.ndarray, np.ndarray]:
    """Clamp ``s`` into ``[-H + e, 1 - e]`` so ``zeta`` stays finite; returns ``(s_clamped, breach)``.

    ``breach`` (bool, same shape) marks axes where ``s`` had left ``(-H + e, 1 - e)``, or was NaN.
    ``e = 0`` gives the linear map's breach test, ``s`` outside ``(-H, 1)``.
    """
    lo, hi = -H + e, 1.0 - e
    breach = np.logical_not((s > lo) & (s < hi))
    s_c = np.fmax(np.fmin(s, hi), lo)  # fmin/fmax drop NaN: a NaN s maps to the upper bound, flagged
    return s_c, breach

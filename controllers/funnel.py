"""Prescribed performance (docs/control-law.md §3, paper eqs. 6, 7, 10), for Python's callers.

The equations are the compiled core's (cosim/compiled_core/law.hpp, the ones the law's step uses),
element-wise over numbers or numpy arrays of any shape, broadcast as numpy's operators are: the
monitor, the scenario checks and the views of a foreign controller compute the funnel with the law's
own arithmetic. :func:`funnel_rate` is the checks' analysis, not the law's.
"""

from __future__ import annotations

import numpy as np

from cosim import compiled_core

_core = compiled_core.core()

#: ``s = delta / (lambda1 rho)`` (eq. 10)
normalized_error = _core.normalized_error
#: ``s' = (delta' rho - delta rho') / (lambda1 rho^2)``
normalized_error_rate = _core.normalized_error_rate
#: the transformed error ``zeta = ln((H + s) / (H (1 - s)))`` (eq. 10), finite on ``-H < s < 1``
zeta = _core.zeta
#: ``dzeta/ds = (1 + H) / ((H + s)(1 - s))`` (> 0 on the domain)
dzeta_ds = _core.dzeta_ds
#: ``L = zeta' = dzeta/ds s'`` (the law's)
L = _core.L


def rho(t, rho_0, rho_inf, l) -> tuple[np.ndarray, np.ndarray]:
    """The performance function and its rate (eq. 6): ``(rho(t), rho'(t))``,
    ``rho(t) = (rho_0 - rho_inf) exp(-l t) + rho_inf``."""
    return _core.rho(t, rho_0, rho_inf, l), _core.rho_dot(t, rho_0, rho_inf, l)


def bounds(rho_t, lambda1, H) -> tuple[np.ndarray, np.ndarray]:
    """The funnel actually enforced by ``zeta`` (eq. 7): ``(-H lambda1 rho, lambda1 rho)``."""
    return _core.lower(rho_t, lambda1, H), _core.upper(rho_t, lambda1, H)


def clamp(s, H, e: float = 1e-6) -> tuple[np.ndarray, np.ndarray]:
    """``s`` clamped into ``[-H + e, 1 - e]`` so that ``zeta`` stays finite, and ``breach`` (bool) where
    ``s`` had left ``(-H + e, 1 - e)`` or is NaN (which maps to the upper bound). ``e = 0``: the linear
    map's breach test, ``s`` outside ``(-H, 1)``."""
    return _core.clamp(s, H, e), _core.breach(s, H, e)


def funnel_at(
    t: float, rho_0: np.ndarray, rho_inf: np.ndarray, l: np.ndarray, lambda1: np.ndarray, H: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(rho(t), lower, upper)``, (6,) each (eqs. 6, 7), from (6,) parameters (the scenario checks, the
    monitor's ``lambda1 rho(T)``)."""
    rho_t, _ = rho(float(t), rho_0, rho_inf, l)
    lower, upper = bounds(rho_t, lambda1, H)
    return rho_t, lower, upper


def funnel_rate(mu: np.ndarray, H: np.ndarray, lambda1: np.ndarray, rho_t: np.ndarray) -> np.ndarray:
    """The law's rate on the funnel's error map near ``delta = 0`` [1/s]: ``mu (1 + H) / (H lambda1 rho)``.

    Small ``delta`` (``zeta ~ (1 + H) / H * delta / (lambda1 rho)``, ``rho'`` neglected), the law with the
    absolute lumped error closes ``M delta'' = -Gamma K_eps eps - M mu L`` into
    ``(s + Gamma lambda(M^-1 K_eps)) (s + mu (1 + H) / (H lambda1 rho))``: the first rate is the gain
    schedule's (``rate_cap`` bounds it), this second one grows as the funnel narrows (docs/control-law.md §9).
    """
    return mu * (1.0 + H) / (H * lambda1 * rho_t)

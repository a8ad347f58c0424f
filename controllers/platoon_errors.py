"""Platoon errors (docs/control-law.md §2, paper eqs. 5-9), predecessor-following topology, for
Python's callers: the compiled core's (cosim/compiled_core/law.hpp, the law's step's own)."""

from __future__ import annotations

import numpy as np

from cosim import compiled_core

_core = compiled_core.core()

#: angles wrapped to ``(-pi, pi]``, element-wise
wrap_angle = _core.wrap_angle


def spacing_error(eta: np.ndarray, eta_pred: np.ndarray, offset: np.ndarray) -> np.ndarray:
    """``delta = eta_i - eta_{i-1} - kappa_{i,i-1}`` (eq. 5), (6,), the angle components wrapped to ``(-pi, pi]``."""
    return np.array(_core.spacing_error(np.asarray(eta, float), np.asarray(eta_pred, float), np.asarray(offset, float)))

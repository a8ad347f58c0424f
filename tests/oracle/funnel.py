"""Second derivatives of the funnel's error map, transcribed plainly (docs/control-law.md §3): what the
tests check the law's first derivatives against (the law itself needs none of them)."""

from __future__ import annotations

import numpy as np


def d2zeta_ds2(s, H):
    """``d2zeta/ds2 = 1/(1 - s)^2 - 1/(H + s)^2``."""
    return 1.0 / (1.0 - s) ** 2 - 1.0 / (H + s) ** 2


def normalized_error_accel(delta, delta_ddot, s_dot, rho_t, rho_dot, rho_ddot, lambda1):
    """``s'' = (delta'' rho - delta rho'') / (lambda1 rho^2) - 2 rho' s' / rho``."""
    return (delta_ddot * rho_t - delta * rho_ddot) / (lambda1 * rho_t * rho_t) - 2.0 * rho_dot * s_dot / rho_t


def rho_ddot(t, rho_0, rho_inf, l):
    """``rho''(t) = l^2 (rho_0 - rho_inf) exp(-l t)``."""
    return l * l * (rho_0 - rho_inf) * np.exp(-l * t)


def L_dot(s, s_dot, s_ddot, H, dzeta_ds):
    """``L' = zeta'' = d2zeta/ds2 s'^2 + dzeta/ds s''``."""
    return d2zeta_ds2(s, H) * s_dot * s_dot + dzeta_ds(s, H) * s_ddot

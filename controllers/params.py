"""Controller parameters with the spec's defaults, and the four presets of the paper's Section 5.

Every **[choice]** of control-law.md is a field here, so the literal paper variant stays reachable.
A field that is "per axis" takes a scalar (broadcast) or six values in eta order
``[x, y, z, phi, theta, psi]``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace
from typing import Literal, Sequence

import numpy as np

PerAxis = float | Sequence[float]

ERROR_MAPS = ("ppc", "linear")
SCHEDULES = ("constant", "predefined")
COMPENSATIONS = ("observer", "sliding")
ADAPTIVE_LAWS = ("standard", "paper")
LUMPED_MODES = ("relative", "absolute")


class ParameterError(ValueError):
    """A controller parameter outside its allowed range (names the parameter and the range)."""


def per_axis(value: PerAxis, name: str, n: int = 6) -> np.ndarray:
    """Broadcast a scalar or check a length-``n`` sequence; returns a float array (n,)."""
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0:
        arr = np.full(n, float(arr))
    if arr.shape != (n,):
        raise ParameterError(f"{name}: expected a number or {n} numbers, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ParameterError(f"{name}: values must be finite, got {arr.tolist()}")
    return arr


@dataclass(frozen=True)
class ControllerParams:
    """All parameters of the platoon control law (control-law.md §§3-7; defaults from §8)."""

    # structure (which preset, see PRESETS)
    error_map: Literal["ppc", "linear"] = "ppc"  # PPC zeta(s) (eq. 10) or zeta = delta (ref. [20])
    schedule: Literal["constant", "predefined"] = "predefined"  # Gamma(t) (eq. 25)
    compensation: Literal["observer", "sliding"] = "observer"  # tau_hat (eq. 19) or -K_s sat(eps/phi)
    adaptive_law: Literal["standard", "paper"] = "standard"  # §7
    lumped_error: Literal["relative", "absolute"] = "relative"  # §4
    # prescribed performance (§3)
    lambda1: PerAxis = 0.8  # funnel scale, 0 < lambda1 < 1
    H: PerAxis = 1.5  # asymmetry of zeta, H >= 1; enforced funnel (-H lambda1 rho, lambda1 rho)
    rho_0: PerAxis = 1.5  # rho(0) [m or rad]
    rho_inf: PerAxis = 0.05  # rho(inf) > 0 [m or rad]
    l: PerAxis = 0.2  # decay rate of rho [1/s]
    clamp_margin: float = 1e-6  # s is clamped to [-H + e, 1 - e] on a breach
    # lumped error (§4)
    mu: PerAxis = 1.0  # eps = (delta' or eta') + mu zeta [1/s]
    # gains (§7): K_eps, K_kap are diagonal; None means  scale * diag(M(eta_nominal))
    k_tau: float = 12.0  # predefined-time gain: Gamma = k_tau / (T - t) (eq. 25)
    # constant schedule: Gamma = k_const. Eq. (23) has no gain factor, i.e. 1; control-law.md §7
    # writes "Gamma = k_tau", but its own reference table (max |tau - G| = 35 N for ppc) matches 1.
    k_const: float = 1.0
    T: float = 20.0  # predefined time [s]
    gamma_cap: bool = True  # cap Gamma at Gamma_max = g_c / (h lambda_max(M^-1 K_eps))
    g_c: float = 0.5  # 0 < g_c <= 1
    K_eps: PerAxis | None = None
    K_eps_scale: float = 5.0
    K_kap: PerAxis | None = None
    K_kap_scale: float = 20.0
    eta_nominal: PerAxis = 0.0  # where M is evaluated for the default K_eps, K_kap (hover)
    # RBF network and adaptive law (§5, §7)
    rbf_count: int = 9
    rbf_low: float = -2.0
    rbf_high: float = 2.0
    rbf_width: float = 1.5
    Lambda: float = 5.0
    sigma_w: float = 0.05
    # baseline sliding term (ref. [20])
    K_s: PerAxis = 2.0
    phi: float = 0.05  # boundary layer

    def __post_init__(self) -> None:
        def choice(name: str, allowed: tuple[str, ...]) -> None:
            if getattr(self, name) not in allowed:
                raise ParameterError(f"{name} = {getattr(self, name)!r}: allowed values are {', '.join(allowed)}")

        choice("error_map", ERROR_MAPS)
        choice("schedule", SCHEDULES)
        choice("compensation", COMPENSATIONS)
        choice("adaptive_law", ADAPTIVE_LAWS)
        choice("lumped_error", LUMPED_MODES)

        def axis_range(name: str, ok, allowed: str) -> np.ndarray:
            arr = per_axis(getattr(self, name), name)
            if not np.all(ok(arr)):
                raise ParameterError(f"{name} = {arr.tolist()}: must be {allowed}")
            return arr

        axis_range("lambda1", lambda a: (a > 0) & (a < 1), "in (0, 1)")
        axis_range("H", lambda a: a >= 1, ">= 1")
        rho_inf = axis_range("rho_inf", lambda a: a > 0, "> 0")
        rho_0 = per_axis(self.rho_0, "rho_0")
        if np.any(rho_0 < rho_inf):
            raise ParameterError(f"rho_0 = {rho_0.tolist()}: must be >= rho_inf = {rho_inf.tolist()}")
        axis_range("l", lambda a: a > 0, "> 0")
        axis_range("mu", lambda a: a > 0, "> 0")
        axis_range("eta_nominal", lambda a: np.abs(a[4]) < math.pi / 2, "a pose with |theta| < pi/2")
        axis_range("K_s", lambda a: a >= 0, ">= 0")
        for name in ("K_eps", "K_kap"):
            if getattr(self, name) is not None:
                axis_range(name, lambda a: a > 0, "> 0")

        def scalar(name: str, ok, allowed: str) -> None:
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or not ok(v):
                raise ParameterError(f"{name} = {v!r}: must be {allowed}")

        scalar("k_tau", lambda v: v > 0, "> 0")
        scalar("k_const", lambda v: v > 0, "> 0")
        scalar("T", lambda v: v > 0, "> 0 [s]")
        scalar("g_c", lambda v: 0 < v <= 1, "in (0, 1]")
        scalar("K_eps_scale", lambda v: v > 0, "> 0")
        scalar("K_kap_scale", lambda v: v > 0, "> 0")
        scalar("rbf_width", lambda v: v > 0, "> 0")
        scalar("rbf_low", lambda v: True, "a number")
        scalar("rbf_high", lambda v: v > self.rbf_low, f"> rbf_low = {self.rbf_low}")
        scalar("Lambda", lambda v: v > 0, "> 0")
        scalar("sigma_w", lambda v: v >= 0, ">= 0")
        scalar("phi", lambda v: v > 0, "> 0")
        scalar("clamp_margin", lambda v: 0 < v < 0.5, "in (0, 0.5)")
        if isinstance(self.rbf_count, bool) or not isinstance(self.rbf_count, int) or self.rbf_count < 1:
            raise ParameterError(f"rbf_count = {self.rbf_count!r}: must be an integer >= 1")
        if not isinstance(self.gamma_cap, bool):
            raise ParameterError(f"gamma_cap = {self.gamma_cap!r}: must be true or false")

    def with_(self, **changes) -> "ControllerParams":
        """A copy with some fields changed (validated again); unknown names are an error."""
        known = {f.name for f in fields(self)}
        unknown = sorted(set(changes) - known)
        if unknown:
            raise ParameterError(f"unknown controller parameter(s) {unknown}; known: {sorted(known)}")
        return replace(self, **changes)


#: The four controllers of the paper's Section 5 (control-law.md §7 table), as structural choices.
PRESETS: dict[str, dict[str, str]] = {
    "baseline": {"error_map": "linear", "schedule": "constant", "compensation": "sliding"},
    "ppc": {"error_map": "ppc", "schedule": "constant", "compensation": "observer"},
    "pt": {"error_map": "linear", "schedule": "predefined", "compensation": "observer"},
    "ppc_pt": {"error_map": "ppc", "schedule": "predefined", "compensation": "observer"},
}


def preset(name: str, **overrides) -> ControllerParams:
    """Parameters of a named preset (``baseline``, ``ppc``, ``pt``, ``ppc_pt``) with optional overrides."""
    if name not in PRESETS:
        raise ParameterError(f"preset {name!r}: allowed values are {', '.join(PRESETS)}")
    return ControllerParams().with_(**{**PRESETS[name], **overrides})

"""Controller parameters with the spec's defaults, and the four presets of the paper's Section 5.

Every **[choice]** of docs/control-law.md is a field here, so the literal paper variant stays reachable.
A field that is "per axis" takes a scalar (broadcast) or six values in eta order
``[x, y, z, phi, theta, psi]``. Each field is declared once as a :class:`cosim.core.variables.Param`
(:data:`PARAMS`), the project's one parameter declaration and validator: the law, its component,
the FMU and the scenario's ``[controller]`` section all check against it, and raise its one
:class:`~cosim.core.errors.ParameterError`.
"""

from __future__ import annotations

import math
from dataclasses import MISSING, Field, dataclass, field, fields, replace
from typing import Sequence

import numpy as np

from cosim.core.errors import ParameterError
from cosim.core.variables import Param

PerAxis = float | Sequence[float] | np.ndarray

#: diag(M) of the paper's UAV at hover (5 kg, inertia 0.1 kg m^2): the vehicle the paper's gains,
#: drag and disturbance are stated for; another vehicle gets them in proportion to its own diag(M)
PAPER_DIAG_M = (5.0, 5.0, 5.0, 0.1, 0.1, 0.1)

ERROR_MAPS = ("ppc", "linear")
SCHEDULES = ("constant", "predefined")
COMPENSATIONS = ("observer", "sliding")
ADAPTIVE_LAWS = ("standard", "paper")
LUMPED_MODES = ("relative", "absolute")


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


def spec(
    default,
    doc: str,
    unit: str | tuple[str, ...] = "",
    *,
    size: int = 1,
    gt: float | None = None,
    ge: float | None = None,
    lt: float | None = None,
    le: float | None = None,
    choices: tuple[str, ...] | None = None,
    optional: bool = False,
):
    """A field of :class:`ControllerParams`: its default, and in ``metadata`` what :data:`PARAMS` declares
    of it (description, unit, size (6: per axis, a scalar broadcasts), bounds on every entry, choices;
    ``optional``: ``None`` is allowed and means "derived", see the description)."""
    declared = dict(
        description=doc, unit=unit, size=size, gt=gt, ge=ge, lt=lt, le=le, choices=choices, optional=optional
    )
    return field(default=default, metadata={"declared": declared})


#: per-axis units of a spacing quantity ``[x, y, z, phi, theta, psi]``
ETA_UNIT = ("m",) * 3 + ("rad",) * 3


@dataclass(frozen=True)
class ControllerParams:
    """All parameters of the platoon control law (docs/control-law.md §§3-7; defaults from §8).

    Each field is declared once with :func:`spec`, which :data:`PARAMS` turns into a
    :class:`~cosim.core.variables.Param`; the checks below, the controller component, its FMU and the
    scenario's ``[controller]`` section all read that declaration.
    """

    # structure (which preset, see PRESETS)
    error_map: str = spec("ppc", "PPC zeta(s) (eq. 10) or zeta = delta (ref. [20])", choices=ERROR_MAPS)
    schedule: str = spec("predefined", "Gamma(t): constant (eq. 23) or predefined time (eq. 25)", choices=SCHEDULES)
    compensation: str = spec(
        "observer", "disturbance observer tau_hat (eq. 19) or sliding term -K_s sat(eps/phi)", choices=COMPENSATIONS
    )
    adaptive_law: str = spec(
        "standard", "W_hat' (§7): sigma-modified or the literal paper reading", choices=ADAPTIVE_LAWS
    )
    lumped_error: str = spec(
        "relative", "eps from delta' (relative) or eta' (absolute, as printed) (eq. 11, §4)", choices=LUMPED_MODES
    )
    # prescribed performance (§3)
    lambda1: PerAxis = spec(0.8, "funnel scale lambda1 (eq. 7)", size=6, gt=0.0, lt=1.0)
    H: PerAxis = spec(
        1.5, "asymmetry H of zeta (eq. 10); enforced funnel (-H lambda1 rho, lambda1 rho)", size=6, ge=1.0
    )
    rho_0: PerAxis = spec(1.5, "rho(0) (eq. 6), >= rho_inf", ETA_UNIT, size=6, gt=0.0)
    rho_inf: PerAxis = spec(0.05, "rho(inf) (eq. 6)", ETA_UNIT, size=6, gt=0.0)
    l: PerAxis = spec(0.2, "decay rate l of rho (eq. 6)", "1/s", size=6, gt=0.0)
    clamp_margin: float = spec(1e-6, "s is clamped to [-H + e, 1 - e] on a funnel breach (§3)", gt=0.0, lt=0.5)
    # lumped error (§4)
    mu: PerAxis = spec(1.0, "eps = (delta' or eta') + mu zeta (eq. 11)", "1/s", size=6, gt=0.0)
    # gains (§7): K_eps, K_kap are diagonal; None means  scale * diag(M(eta_nominal))
    k_tau: float = spec(12.0, "predefined-time gain: Gamma = k_tau / (T - t) (eq. 25)", gt=0.0)
    # constant schedule: Gamma = k_const. Eq. (23) has no gain factor, i.e. 1; the reference numbers
    # (max |tau - G| = 35 N for ppc, docs/control-law.md §8) match 1, not k_tau.
    k_const: float = spec(1.0, "constant gain Gamma = k_const (eq. 23)", gt=0.0)
    T: float = spec(20.0, "predefined time T (eq. 25)", "s", gt=0.0)
    gamma_cap: bool = spec(True, "cap Gamma at Gamma_max = g_c / (h lambda_max(M^-1 K_eps)) (§7)")
    g_c: float = spec(0.5, "gain cap fraction g_c (§7)", gt=0.0, le=1.0)
    rate_cap: float = spec(
        0.0,
        "cap on the law's fastest rate Gamma lambda_max(M^-1 K_eps), before and after T "
        "(0: none); the cascade sets it to its attitude loop's omega_n / 6 (§9)",
        "1/s",
        ge=0.0,
    )
    K_eps: PerAxis | None = spec(
        None, "diagonal of K_eps (eq. 23); None: K_eps_scale diag(M(eta_nominal))", size=6, gt=0.0, optional=True
    )
    K_eps_scale: float = spec(5.0, "K_eps = K_eps_scale diag(M(eta_nominal)) when K_eps is not given", gt=0.0)
    K_kap: PerAxis | None = spec(
        None,
        "diagonal of the observer gain K_kap (eq. 19); None: K_kap_scale diag(M(eta_nominal))",
        size=6,
        gt=0.0,
        optional=True,
    )
    K_kap_scale: float = spec(20.0, "K_kap = K_kap_scale diag(M(eta_nominal)) when K_kap is not given", gt=0.0)
    eta_nominal: PerAxis = spec(0.0, "pose where M is evaluated for the default K_eps, K_kap (hover)", ETA_UNIT, size=6)
    # RBF network and adaptive law (§5, §7)
    rbf_count: int = spec(9, "number m of RBF centres (eq. 13)", ge=1, le=1000)
    rbf_low: float = spec(-2.0, "lowest RBF centre (eq. 13)")
    rbf_high: float = spec(2.0, "highest RBF centre, > rbf_low (eq. 13)")
    rbf_width: float = spec(1.5, "RBF width b (eq. 13)", gt=0.0)
    Lambda: float = spec(
        5.0,
        "adaptation gain Lambda (eqs. 24/26) for a vehicle whose diag(M(eta_nominal)) is "
        "M_ref; on axis k the law uses Lambda diag(M)_k / M_ref_k",
        gt=0.0,
    )
    M_ref: PerAxis = spec(
        PAPER_DIAG_M,
        "diag(M) of the vehicle Lambda is stated for (the paper UAV's, 5 kg and "
        "0.1 kg m^2): Lambda follows M like K_eps and K_kap",
        ("kg",) * 3 + ("kg.m2",) * 3,
        size=6,
        gt=0.0,
    )
    sigma_w: float = spec(0.05, "sigma-modification of the standard adaptive law (§7)", ge=0.0)
    # baseline sliding term (ref. [20])
    K_s: PerAxis = spec(2.0, "sliding gain K_s of the baseline (ref. [20])", ("N",) * 3 + ("N.m",) * 3, size=6, ge=0.0)
    phi: float = spec(0.05, "boundary layer phi of the baseline's sat(eps/phi)", gt=0.0)

    def __post_init__(self) -> None:
        for name, declared in PARAMS.items():
            declared.check(getattr(self, name))
        rho_0, rho_inf = per_axis(self.rho_0, "rho_0"), per_axis(self.rho_inf, "rho_inf")
        if np.any(rho_0 < rho_inf):
            raise ParameterError(f"rho_0 = {rho_0.tolist()}: must be >= rho_inf = {rho_inf.tolist()}")
        if not abs(per_axis(self.eta_nominal, "eta_nominal")[4]) < math.pi / 2:
            raise ParameterError(f"eta_nominal = {self.eta_nominal!r}: must be a pose with |theta| < pi/2")
        if not self.rbf_high > self.rbf_low:
            raise ParameterError(f"rbf_high = {self.rbf_high!r}: must be > rbf_low = {self.rbf_low}")

    def with_(self, **changes) -> "ControllerParams":
        """A copy with some fields changed (validated again); unknown names are an error."""
        known = {f.name for f in fields(self)}
        unknown = sorted(set(changes) - known)
        if unknown:
            raise ParameterError(f"unknown controller parameter(s) {unknown}; known: {sorted(known)}")
        return replace(self, **changes)


def _declared(f: Field) -> Param:
    assert f.default is not MISSING, f.name  # spec() gives every field a plain default
    return Param(f.name, f.default, **f.metadata["declared"])


#: every field's declaration, in field order: the one validator of the law's parameters
PARAMS: dict[str, Param] = {f.name: _declared(f) for f in fields(ControllerParams)}

#: The four controllers of the paper's Section 5 (docs/control-law.md §7 table), as structural choices.
PRESETS: dict[str, dict[str, str]] = {
    "baseline": {"error_map": "linear", "schedule": "constant", "compensation": "sliding"},
    "ppc": {"error_map": "ppc", "schedule": "constant", "compensation": "observer"},
    "pt": {"error_map": "linear", "schedule": "predefined", "compensation": "observer"},
    "ppc_pt": {"error_map": "ppc", "schedule": "predefined", "compensation": "observer"},
}
#: the paper's method, the preset a scenario gets when it names none
DEFAULT_PRESET = "ppc_pt"


def preset(name: str, **overrides) -> ControllerParams:
    """Parameters of a named preset (``baseline``, ``ppc``, ``pt``, ``ppc_pt``) with optional overrides."""
    if name not in PRESETS:
        raise ParameterError(f"preset {name!r}: allowed values are {', '.join(PRESETS)}")
    return ControllerParams().with_(**{**PRESETS[name], **overrides})

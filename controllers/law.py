"""The platoon control law for one UAV (docs/control-law.md §§2-7, paper eqs. 5-26).

``step`` is pure: parameters + state + measurements in, new state + command + diagnostics out.
:class:`PlatoonController` holds the state and the controller's own nominal dynamics (anything with
``M(eta)``, ``C(eta, eta_dot)``, ``G(eta)``; e.g. ``cosim.vehicle.dynamics.VehicleDynamics`` on a URDF).

Every equation is one compiled function of the modules it imports (``funnel``, ``lumped``, ``rbf``,
``observer``, ``command``, ``adaptive``), which the batched kernel (:mod:`controllers.kernel`) calls
too, axis by axis: the two are bit-identical by construction (tests/test_fast_paths.py).

Integration rule: the command ``tau_k`` is computed from the measurements at ``t_k`` and held over
``[t_k, t_k + h)``; the internal states ``kappa`` and ``W_hat`` advance by explicit Euler,
``x_{k+1} = x_k + h x'(t_k)``, consistent with that zero-order hold.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple, Protocol

import numpy as np

from . import adaptive, command, funnel, lumped, observer, rbf
from .gains import ResolvedGains, gain_problems, gamma, resolve_gains
from .ordered import frobenius, matvec
from .params import ControllerParams, ParameterError, per_axis
from .platoon_errors import spacing_errors
from .rbf import RBFNetwork


class Dynamics(Protocol):
    def M(self, eta: np.ndarray) -> np.ndarray: ...
    def terms(self, eta: np.ndarray, eta_dot: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(M (6, 6), C eta' (6,), G (6,))`` at the state: all the law needs of the model."""
        ...


class Measurement(NamedTuple):
    """A UAV's (or the reference's) state: ``eta, eta', eta''``, each (6,) in eta order."""

    eta: np.ndarray
    eta_dot: np.ndarray
    eta_ddot: np.ndarray


@dataclass(frozen=True)
class State:
    """What persists between macro steps."""

    kappa: np.ndarray | None  # (6,) observer state; None before the first step (then K_kap eps(0))
    W_hat: np.ndarray  # (m, 6) RBF weights
    held: Measurement | None  # last predecessor sample received (zero-order hold while the link is down)


class Diagnostics(NamedTuple):
    """One step's internals, for logs and metrics (all (6,) unless stated)."""

    delta: np.ndarray
    s: np.ndarray  # delta / (lambda1 rho), before clamping
    zeta: np.ndarray
    lower: np.ndarray  # enforced funnel: -H lambda1 rho
    upper: np.ndarray  # lambda1 rho
    eps: np.ndarray
    Gamma: float
    tau_hat: np.ndarray
    W_hat_norm: float  # Frobenius norm
    breach: np.ndarray  # (6,) bool: s outside (-H, 1) (clamped for the PPC map)
    held: bool  # the predecessor sample is a held one (link down)


@dataclass(frozen=True)
class Law:
    """Parameters resolved into arrays for one vehicle and macro step."""

    p: ControllerParams
    gains: ResolvedGains
    rbf: RBFNetwork
    offset: np.ndarray  # (6,) kappa_{i,i-1}
    lambda1: np.ndarray
    H: np.ndarray
    rho_0: np.ndarray
    rho_inf: np.ndarray
    l: np.ndarray
    mu: np.ndarray
    K_s: np.ndarray

    @staticmethod
    def build(p: ControllerParams, M_nominal: np.ndarray, h: float, offset: np.ndarray | None = None) -> "Law":
        off = np.zeros(6) if offset is None else per_axis(offset, "offset")
        network = RBFNetwork.diagonal(p.rbf_count, p.rbf_low, p.rbf_high, p.rbf_width)
        return Law(
            p,
            resolve_gains(p, M_nominal, h),
            network,
            off,
            per_axis(p.lambda1, "lambda1"),
            per_axis(p.H, "H"),
            per_axis(p.rho_0, "rho_0"),
            per_axis(p.rho_inf, "rho_inf"),
            per_axis(p.l, "l"),
            per_axis(p.mu, "mu"),
            per_axis(p.K_s, "K_s"),
        )

    def initial_state(self) -> State:
        return State(None, np.zeros((self.rbf.count, 6)), None)


def step(
    law: Law,
    state: State,
    t: float,
    h: float,
    own: Measurement,
    pred: Measurement,
    link_up: bool,
    M: np.ndarray,
    C_eta_dot: np.ndarray,
    G: np.ndarray,
) -> tuple[State, np.ndarray, Diagnostics]:
    """One macro step of the law: ``(new_state, tau (6,), diagnostics)``.

    ``M`` (6, 6), ``C_eta_dot = C(eta, eta') eta'`` and ``G`` (6,) are the controller's nominal model
    at the own state ``own`` (the law never needs the matrix ``C`` alone).
    """
    p = law.p
    held = state.held
    if link_up or held is None:  # nothing received yet: use what arrives even if flagged down
        held = Measurement(pred.eta.copy(), pred.eta_dot.copy(), pred.eta_ddot.copy())
    is_held = not link_up

    # platoon errors (eqs. 5-9)
    delta, delta_dot, _ = spacing_errors(
        own.eta, own.eta_dot, own.eta_ddot, held.eta, held.eta_dot, held.eta_ddot, law.offset
    )
    # prescribed performance (eqs. 6, 7, 10)
    rho, rho_dot, _ = funnel.rho(t, law.rho_0, law.rho_inf, law.l)
    lower, upper = funnel.bounds(rho, law.lambda1, law.H)
    s = funnel.normalized_error(delta, rho, law.lambda1)
    if p.error_map == "ppc":
        s_c, breach = funnel.clamp(s, law.H, p.clamp_margin)
        s_dot = funnel.normalized_error_rate(delta, delta_dot, rho, rho_dot, law.lambda1)
        zeta = funnel.zeta(s_c, law.H)
        L = funnel.L(s_c, s_dot, law.H)
    else:  # linear map of ref. [20]: zeta = delta, L = delta'
        _, breach = funnel.clamp(s, law.H, 0.0)
        zeta, L = delta, delta_dot

    # lumped error (eq. 11, §4)
    if p.lumped_error == "relative":
        eps = lumped.lumped_error(delta_dot, law.mu, zeta)
        a_ref = held.eta_ddot
    else:
        eps = lumped.lumped_error(own.eta_dot, law.mu, zeta)
        a_ref = np.zeros(6)
    nu = lumped.feed_forward(law.mu, L, a_ref)
    M_nu = matvec(M, nu)

    # RBF estimate of the drag (eqs. 13-16)
    S = rbf.activations(own.eta_dot, law.rbf.centres, law.rbf.widths)
    W_hat = state.W_hat
    Z_hat = rbf.estimate(W_hat, S)

    Gamma = gamma(t, p, law.gains.Gamma_max)
    K_eps = law.gains.K_eps
    if p.compensation == "observer":
        kappa = observer.kappa_initial(law.gains.K_kap, eps) if state.kappa is None else state.kappa
        tau_hat = observer.tau_hat(kappa, law.gains.K_kap, eps)  # eq. 19
        tau = command.tau_observer(Gamma, K_eps, eps, M_nu, C_eta_dot, Z_hat, tau_hat, G)  # eqs. 23/25
        kappa_next = kappa + h * observer.kappa_dot(
            law.gains.m_ratio * eps, law.gains.K_kap, M, tau, C_eta_dot, Z_hat, G, tau_hat, M_nu
        )
    else:  # baseline: boundary-layer sliding term instead of the observer
        tau_hat = np.zeros(6)
        tau = command.tau_sliding(Gamma, K_eps, eps, M_nu, C_eta_dot, Z_hat, G, law.K_s, p.phi)
        kappa_next = None

    # adaptive law (eqs. 24/26)
    if p.adaptive_law == "standard":
        W_dot = adaptive.W_hat_dot_standard(S[:, None], eps, W_hat, law.gains.Lambda, p.sigma_w)  # (m, 6)
    else:
        eps_dot = lumped.lumped_error_rate(own.eta_ddot, a_ref, law.mu, L)
        W_dot = adaptive.W_hat_dot_paper(S[:, None], adaptive.paper_error(eps, M, eps_dot), law.gains.Lambda)
    W_next = W_hat + h * W_dot

    diag = Diagnostics(delta, s, zeta, lower, upper, eps, Gamma, tau_hat, frobenius(W_hat), breach, is_held)
    return State(kappa_next, W_next, held), tau, diag


def _check_vector(name: str, v: np.ndarray) -> np.ndarray:
    a = np.asarray(v, dtype=float)
    if a.shape != (6,):
        raise ParameterError(f"{name}: expected shape (6,), got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ParameterError(f"{name}: non-finite values {a.tolist()}")
    return a


class PlatoonController:
    """One UAV's controller: :func:`step` with its state and its own nominal dynamics.

    Parameters
    ----------
    params : the law's parameters (e.g. ``controllers.preset("ppc_pt")``).
    dynamics : the controller's nominal model (``M``, ``C``, ``G`` in eta order).
    h : macro step [s]; gains are checked against it unless ``check_gains=False``.
    offset : desired offset to the predecessor ``kappa_{i,i-1}`` (6,).
    """

    def __init__(
        self,
        params: ControllerParams,
        dynamics: Dynamics,
        h: float,
        offset: np.ndarray | None = None,
        check_gains: bool = True,
    ):
        self.params = params
        self.dynamics = dynamics
        self.h = float(h)
        M_nom = dynamics.M(per_axis(params.eta_nominal, "eta_nominal"))
        if check_gains:
            problems = gain_problems(params, M_nom, self.h)
            if problems:
                raise ParameterError("gains not admissible for the macro step: " + "; ".join(problems))
        self.law = Law.build(params, M_nom, self.h, offset)
        self.state = self.law.initial_state()

    def reset(self) -> None:
        self.state = self.law.initial_state()

    def step(
        self,
        t: float,
        own: Measurement,
        pred: Measurement,
        link_up: bool = True,
        validate: bool = True,
        advance: bool = True,
    ) -> tuple[np.ndarray, Diagnostics]:
        """Command ``tau`` (6,) to hold over ``[t, t + h)`` and the step's diagnostics.

        ``advance=False`` evaluates the law without advancing its state (an initialization pass).
        """
        if validate:
            own = Measurement(*(_check_vector(f"own.{n}", v) for n, v in zip(Measurement._fields, own)))
            pred = Measurement(*(_check_vector(f"pred.{n}", v) for n, v in zip(Measurement._fields, pred)))
        d = self.dynamics
        M, C_eta_dot, G = d.terms(own.eta, own.eta_dot)
        new_state, tau, diag = step(self.law, self.state, t, self.h, own, pred, link_up, M, C_eta_dot, G)
        if advance:
            self.state = new_state
        return tau, diag

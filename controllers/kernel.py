"""The control law compiled (numba) for ``n`` UAVs at once: the fast path of :func:`controllers.law.step`.

:func:`controllers.law.step` stays the readable specification. Both are compositions of the same
compiled equations (``funnel``, ``lumped``, ``rbf``, ``observer``, ``command``, ``adaptive``,
``platoon_errors``): the law calls them on (6,) arrays, :func:`_step_batch` on one axis's scalars
inside its loop over UAVs (the element-wise arithmetic is the same either way), and the few that need
whole vectors (``M nu``, the RBF activations and estimate, the observer's Cholesky solve) in their
``_into`` forms, which write into scratch arrays made once per call. So the two are bit-identical on
every preset, one UAV stepped alone equals the same UAV stepped in a batch (tests/test_fast_paths.py),
and a UAV's step in the kernel makes no array: the 15 that the array forms made (the observer's
presets; numba fuses some) took 0.6 of its 1.5 us at n = 100 (``cosim bench`` case (g): 1.52 us
before, 0.91 after).
Being bit-identical is what lets the orchestrator batch identical components without changing any result.

:class:`Coefficients` is a :class:`~controllers.law.Law` as the compiled code reads it, one typed
record (a NamedTuple, typed by numba) instead of its fields by position; :class:`BatchState` holds
what persists between steps for the ``n`` UAVs and :class:`Outputs` where a step writes. Typing and
unboxing the three records cost more per call than the 46 positional arguments of a former kernel
(:meth:`LawBatch.bind` skips the typing). A numba
structref would pass each record as one pointer, but its constructor is compiled again in every
process (about 3 s of start-up), so the records are NamedTuples.
"""

from __future__ import annotations

from typing import Any, Callable, NamedTuple

import numba
import numpy as np

from cosim.kernel_cache import njit

from . import adaptive, command, funnel, lumped, observer, platoon_errors, rbf
from .gains import gamma
from .law import Law
from .ordered import all_finite, frobenius, matvec_into, spd_solve_into


class Coefficients(NamedTuple):
    """A :class:`Law` resolved for the compiled step: the choices as flags, per-axis values (6,)."""

    ppc: bool  # error_map == "ppc"
    relative: bool  # lumped_error == "relative"
    observer: bool  # compensation == "observer"
    standard: bool  # adaptive_law == "standard"
    lambda1: np.ndarray
    H: np.ndarray
    rho_0: np.ndarray
    rho_inf: np.ndarray
    l: np.ndarray
    mu: np.ndarray
    K_s: np.ndarray
    K_eps: np.ndarray
    K_kap: np.ndarray
    Lambda: np.ndarray
    m_ratio: np.ndarray
    sigma_w: float
    phi: float
    clamp_margin: float
    centres: np.ndarray  # (m, 6) RBF centres
    widths: np.ndarray  # (m,)

    @staticmethod
    def of(law: Law) -> "Coefficients":
        p, g = law.p, law.gains
        value: dict[str, Any] = dict(
            ppc=p.error_map == "ppc",
            relative=p.lumped_error == "relative",
            observer=p.compensation == "observer",
            standard=p.adaptive_law == "standard",
            lambda1=law.lambda1,
            H=law.H,
            rho_0=law.rho_0,
            rho_inf=law.rho_inf,
            l=law.l,
            mu=law.mu,
            K_s=law.K_s,
            K_eps=g.K_eps,
            K_kap=g.K_kap,
            Lambda=g.Lambda,
            m_ratio=g.m_ratio,
            sigma_w=float(p.sigma_w),
            phi=float(p.phi),
            clamp_margin=float(p.clamp_margin),
            centres=law.rbf.centres,
            widths=law.rbf.widths,
        )
        typed: dict[str, Any] = {
            k: v if isinstance(v, (bool, float)) else np.ascontiguousarray(v, dtype=float) for k, v in value.items()
        }
        return Coefficients(**typed)


class BatchState(NamedTuple):
    """What persists between macro steps, first axis the UAV (the arrays are advanced in place)."""

    kappa: np.ndarray  # (n, 6) observer state
    kappa_set: np.ndarray  # (n,) bool: kappa holds a value (else K_kap eps at the next step)
    W_hat: np.ndarray  # (n, m, 6) RBF weights
    held: np.ndarray  # (n, 3, 6) the last predecessor sample received
    held_set: np.ndarray  # (n,) bool


class Outputs(NamedTuple):
    """Where one step writes the command and its diagnostics, (n, 6) but ``w_hat_norm``, ``held`` and
    ``gamma`` (n, 1)."""

    tau: np.ndarray
    delta: np.ndarray
    s: np.ndarray
    zeta: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    eps: np.ndarray
    tau_hat: np.ndarray
    breach: np.ndarray  # 1.0 where s left the funnel
    w_hat_norm: np.ndarray
    held: np.ndarray  # 1.0 where the link was down (a held sample)
    gamma: np.ndarray  # the predefined-time gain Gamma(t) of the command (eqs. 23/25), (n, 1)
    G: np.ndarray  # the nominal gravity term the command used, (n, 6)


#: the names of :class:`Outputs`
OUTPUTS = Outputs._fields


@njit(cache=True)
def _step_batch(
    c, t, h, Gamma, offset, own, pred, link_up, M, C_eta_dot, G, state, out, advance, valid
):  # pragma: no cover (compiled)
    """One macro step of ``n`` UAVs (:meth:`LawBatch.step`): ``c`` :class:`Coefficients`, ``state``
    :class:`BatchState` (advanced in place where ``valid`` (n,)), ``out`` :class:`Outputs` (written).
    Returns the first UAV whose command is not finite, -1 if none."""
    n = own.shape[0]
    bad = -1
    # scratch for one UAV at a time, made once per call: the shared functions' ``_into`` forms and
    # the per-axis loops write here, so that a UAV's step makes no array (15 of them did: 0.6 us a UAV)
    hs = np.empty((3, 6))
    delta = np.empty(6)
    delta_dot = np.empty(6)
    eps = np.empty(6)
    nu = np.empty(6)
    L = np.empty(6)
    a_ref = np.empty(6)
    tau = np.empty(6)
    tau_hat = np.empty(6)
    kappa = np.empty(6)
    M_nu = np.empty(6)
    Z_hat = np.empty(6)
    r = np.empty(6)
    r_w = np.empty(6)
    eps_dot = np.empty(6)
    Minv_r = np.empty(6)
    chol = np.empty((6, 6))
    S = np.empty(c.centres.shape[0])
    # the funnel at t (eqs. 6, 7) is every UAV's: evaluated once per call
    rho, rho_dot, lower, upper = np.empty(6), np.empty(6), np.empty(6), np.empty(6)
    for k in range(6):
        rho[k], rho_dot[k], _ = funnel.rho(t, c.rho_0[k], c.rho_inf[k], c.l[k])
        lower[k], upper[k] = funnel.bounds(rho[k], c.lambda1[k], c.H[k])
    for i in range(n):
        # the predecessor sample: fresh when the link is up (or nothing was received yet), else held
        fresh = link_up[i] or not state.held_set[i]
        for q in range(3):
            for k in range(6):
                hs[q, k] = pred[i, q, k] if fresh else state.held[i, q, k]
        for k in range(6):
            # platoon errors (eqs. 5-9), spacing_errors' entry k
            delta[k] = platoon_errors.spacing_error_axis(k, own[i, 0, k], hs[0, k], offset[i, k])
            delta_dot[k] = platoon_errors.rate_error(own[i, 1, k], hs[1, k])
            # prescribed performance (eq. 10)
            s = funnel.normalized_error(delta[k], rho[k], c.lambda1[k])
            if c.ppc:
                s_c, breach = funnel.clamp(s, c.H[k], c.clamp_margin)
                s_dot = funnel.normalized_error_rate(delta[k], delta_dot[k], rho[k], rho_dot[k], c.lambda1[k])
                zeta = funnel.zeta(s_c, c.H[k])
                L[k] = funnel.L(s_c, s_dot, c.H[k])
            else:  # linear map: zeta = delta, L = delta'
                _, breach = funnel.clamp(s, c.H[k], 0.0)
                zeta = delta[k]
                L[k] = delta_dot[k]
            # lumped error (eq. 11)
            if c.relative:
                eps[k] = lumped.lumped_error(delta_dot[k], c.mu[k], zeta)
                a_ref[k] = hs[2, k]
            else:
                eps[k] = lumped.lumped_error(own[i, 1, k], c.mu[k], zeta)
                a_ref[k] = 0.0
            nu[k] = lumped.feed_forward(c.mu[k], L[k], a_ref[k])
            out.delta[i, k] = delta[k]
            out.s[i, k] = s
            out.zeta[i, k] = zeta
            out.upper[i, k] = upper[k]
            out.lower[i, k] = lower[k]
            out.eps[i, k] = eps[k]
            out.breach[i, k] = 1.0 if breach else 0.0
        matvec_into(M[i], nu, M_nu)
        # RBF estimate of the drag (eqs. 13-16)
        rbf.activations_into(own[i, 1], c.centres, c.widths, S)
        W_hat = state.W_hat[i]
        rbf.estimate_into(W_hat, S, Z_hat)
        for k in range(6):
            if c.observer:
                kappa[k] = state.kappa[i, k] if state.kappa_set[i] else observer.kappa_initial(c.K_kap[k], eps[k])
                tau_hat[k] = observer.tau_hat(kappa[k], c.K_kap[k], eps[k])  # eq. 19
                tau[k] = command.tau_observer(
                    Gamma, c.K_eps[k], eps[k], M_nu[k], C_eta_dot[i, k], Z_hat[k], tau_hat[k], G[i, k]
                )  # eqs. 23/25
            else:
                tau_hat[k] = 0.0
                tau[k] = command.tau_sliding(
                    Gamma, c.K_eps[k], eps[k], M_nu[k], C_eta_dot[i, k], Z_hat[k], G[i, k], c.K_s[k], c.phi
                )
            # inputs not from their sources (a master that exchanged nothing yet): the nominal gravity
            # term, and the state kept, so that no made-up error reaches the funnel, observer or weights
            out.tau[i, k] = tau[k] if valid[i] else G[i, k]
            out.tau_hat[i, k] = tau_hat[k]
            out.G[i, k] = G[i, k]
            if bad < 0 and not np.isfinite(out.tau[i, k]):
                bad = i
        out.w_hat_norm[i, 0] = frobenius(W_hat)
        out.held[i, 0] = 0.0 if link_up[i] else 1.0
        out.gamma[i, 0] = Gamma
        if advance and valid[i]:
            # adaptive law (eqs. 24/26), explicit Euler, entry by entry in place
            if c.standard:
                for j in range(S.shape[0]):
                    for k in range(6):
                        W_hat[j, k] = W_hat[j, k] + h * adaptive.W_hat_dot_standard(
                            S[j], eps[k], W_hat[j, k], c.Lambda[k], c.sigma_w
                        )
            else:
                for k in range(6):
                    eps_dot[k] = lumped.lumped_error_rate(own[i, 2, k], a_ref[k], c.mu[k], L[k])
                adaptive.paper_error_into(eps, M[i], eps_dot, r_w)
                for j in range(S.shape[0]):
                    for k in range(6):
                        W_hat[j, k] = W_hat[j, k] + h * adaptive.W_hat_dot_paper(S[j], r_w[k], c.Lambda[k])
            if c.observer:
                # kappa' (eqs. 19/22), observer.kappa_dot axis by axis around its solve
                for k in range(6):
                    r[k] = observer.residual(tau[k], C_eta_dot[i, k], Z_hat[k], G[i, k], tau_hat[k], M_nu[k])
                if all_finite(r) and all_finite(M[i]):
                    spd_solve_into(M[i], r, chol, Minv_r)
                else:
                    Minv_r[:] = np.nan
                for k in range(6):
                    kappa_dot = observer.kappa_rate(c.m_ratio[k] * eps[k], c.K_kap[k], Minv_r[k])
                    state.kappa[i, k] = kappa[k] + h * kappa_dot
                state.kappa_set[i] = True
            state.held[i] = hs
            state.held_set[i] = True
    return bad


class LawBatch:
    """The law of ``n`` UAVs with one parameter set (:class:`Law`), state as arrays; ``offset`` (n, 6)."""

    def __init__(self, law: Law, h: float, offsets: np.ndarray):
        self.law, self.h = law, float(h)
        self.n = n = len(offsets)
        self.offset = np.ascontiguousarray(offsets, dtype=float).reshape(n, 6)
        self.coefficients = Coefficients.of(law)
        self._out: tuple[dict[str, np.ndarray], Outputs] | None = None
        self._all_valid = np.ones(n, np.bool_)
        m = self.law.rbf.count
        self.kappa, self.kappa_set = np.zeros((n, 6)), np.zeros(n, np.bool_)
        self.W_hat, self.held, self.held_set = np.zeros((n, m, 6)), np.zeros((n, 3, 6)), np.zeros(n, np.bool_)
        self._state = BatchState(self.kappa, self.kappa_set, self.W_hat, self.held, self.held_set)

    def reset(self) -> None:
        """The state as at the start, in place (a :meth:`bind` stepper keeps stepping these arrays)."""
        for a in self._state:
            a.fill(0)

    def state(self) -> BatchState:
        """The law's state arrays, first axis the UAV, in place."""
        return self._state

    def outputs(self, out: dict[str, np.ndarray]) -> Outputs:
        """``out``'s arrays as the :class:`Outputs` record the kernel writes (remade only when they change)."""
        if self._out is None or self._out[0] is not out or any(out[k] is not a for k, a in zip(OUTPUTS, self._out[1])):
            self._out = (out, Outputs(*(out[k] for k in OUTPUTS)))  # made once per set of output arrays
        return self._out[1]

    def bind(
        self,
        own: np.ndarray,
        pred: np.ndarray,
        link_up: np.ndarray,
        M: np.ndarray,
        C_eta_dot: np.ndarray,
        G: np.ndarray,
        out: Outputs,
        valid: np.ndarray,
    ) -> Callable[[float, bool], int]:
        """:meth:`step` over these very arrays, which the caller rewrites in place between calls:
        ``stepper(t, advance)`` returns what :meth:`step` does. The compiled kernel for their types is
        looked up once (``Dispatcher.compile``), so a call skips numba's typing of the three records
        (about 6 us a call); safe only because the arrays, hence their types, never change (numba
        checks no more than item sizes when it unboxes an argument)."""
        c, h, offset, state = self.coefficients, self.h, self.offset, self._state
        args = (c, 0.0, h, 0.0, offset, own, pred, link_up, M, C_eta_dot, G, state, out, True, valid)
        kernel = _step_batch.compile(tuple(numba.typeof(a) for a in args))
        p, Gamma_max = self.law.p, self.law.gains.Gamma_max

        def stepper(t: float, advance: bool) -> int:
            Gamma = float(gamma(t, p, Gamma_max))
            return kernel(c, t, h, Gamma, offset, own, pred, link_up, M, C_eta_dot, G, state, out, advance, valid)

        return stepper

    def step(
        self,
        t: float,
        own: np.ndarray,
        pred: np.ndarray,
        link_up: np.ndarray,
        M: np.ndarray,
        C_eta_dot: np.ndarray,
        G: np.ndarray,
        out: dict[str, np.ndarray] | Outputs,
        advance: bool = True,
        valid: np.ndarray | None = None,
    ) -> int:
        """One macro step of every UAV. ``own``, ``pred`` (n, 3, 6): ``eta, eta', eta''``; ``link_up`` (n,)
        bool; ``M`` (n, 6, 6), ``C_eta_dot``, ``G`` (n, 6): each UAV's nominal model at its own state.
        Writes the command and diagnostics into ``out`` (:data:`OUTPUTS`, (n, 6) or (n, 1); a dict, or
        the :class:`Outputs` of :meth:`outputs` made once). A UAV not ``valid`` ((n,) bool, default all)
        commands its nominal ``G`` and keeps its state. Returns the first UAV whose command is not
        finite, -1 if none."""
        Gamma = gamma(t, self.law.p, self.law.gains.Gamma_max)
        return _step_batch(
            self.coefficients,
            float(t),
            self.h,
            float(Gamma),
            self.offset,
            own,
            pred,
            link_up,
            M,
            C_eta_dot,
            G,
            self._state,
            out if isinstance(out, Outputs) else self.outputs(out),
            advance,
            self._all_valid if valid is None else valid,
        )

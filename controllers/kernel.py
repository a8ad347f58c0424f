"""The control law compiled (numba) for ``n`` UAVs at once: the fast path of :func:`controllers.law.step`.

:func:`controllers.law.step` stays the readable specification; :func:`step_batch` computes the
same equations, in the same order, for every UAV of a batch in one call. It equals the reference
to about 1e-13, not bit for bit: numba's ``exp``/``log`` (LLVM/libm) and its LAPACK ``dgesv``
round the last bit differently from numpy's SIMD ``exp``/``log`` and numpy's bundled LAPACK
(measured on this build: 744 of 3000 random ``exp`` vectors and 91 of 3000 solves differ in
the last bit). Within the fast path, one UAV stepped alone and the same UAV stepped in a batch are
bit-identical (the per-UAV arithmetic does not depend on the batch), which is what lets the
orchestrator batch identical components without changing any result.

:class:`LawBatch` holds what persists between steps for the ``n`` UAVs (observer state ``kappa``,
weights ``W_hat``, the held predecessor sample) as arrays.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .gains import gamma
from .law import Law

#: diagnostics written by :func:`step_batch`, each (n, 6) but the last two (n,)
OUTPUTS = ("tau", "delta", "s", "zeta", "lower", "upper", "eps", "tau_hat", "breach", "w_hat_norm", "held")


@njit(cache=True)
def _step_batch(t, h, Gamma, ppc, relative, observer, standard, lambda1, H, rho_0, rho_inf, l, mu, K_s, K_eps, K_kap,
                Lambda, m_ratio, sigma_w, phi, e, centres, widths, offset, own, pred, link_up, M, C_eta_dot, G,
                kappa, kappa_set, W, held, held_set, advance, tau_out, delta_out, s_out, zeta_out, lower_out,
                upper_out, eps_out, tau_hat_out, breach_out, wnorm_out, held_out):  # pragma: no cover (compiled)
    n = own.shape[0]
    m = centres.shape[0]
    dim = centres.shape[1]
    two_pi = 2.0 * math.pi
    # per-UAV scratch, allocated once per call (scalar loops below: no temporaries per operation)
    hs = np.empty((3, 6))
    eps = np.empty(6)
    nu = np.empty(6)
    L = np.empty(6)
    a_ref = np.empty(6)
    M_nu = np.empty(6)
    Z_hat = np.empty(6)
    S = np.empty(m)
    tau = np.empty(6)
    tau_hat = np.empty(6)
    r = np.empty(6)
    for i in range(n):
        # the predecessor sample: fresh when the link is up (or nothing was received yet), else held
        fresh = link_up[i] or not held_set[i]
        for q in range(3):
            for k in range(6):
                hs[q, k] = pred[i, q, k] if fresh else held[i, q, k]
        for k in range(6):
            # platoon errors (eqs. 5-9), angles wrapped to (-pi, pi]
            delta = own[i, 0, k] - hs[0, k] - offset[i, k]
            if k >= 3:
                delta = math.pi - np.mod(math.pi - delta, two_pi)
            delta_dot = own[i, 1, k] - hs[1, k]
            # prescribed performance (eqs. 6, 7, 10)
            decay = (rho_0[k] - rho_inf[k]) * np.exp(-l[k] * t)
            rho = decay + rho_inf[k]
            rho_dot = -l[k] * decay
            upper = lambda1[k] * rho
            s = delta / (lambda1[k] * rho)
            if ppc:
                lo = -H[k] + e
                hi = 1.0 - e
                breach = not (s > lo and s < hi)
                s_c = max(min(s, hi), lo) if s == s else hi  # fmin/fmax: a NaN s maps to the upper bound
                s_dot = (delta_dot * rho - delta * rho_dot) / (lambda1[k] * rho * rho)
                zeta = np.log((H[k] + s_c) / (H[k] * (1.0 - s_c)))
                L[k] = (1.0 + H[k]) / ((H[k] + s_c) * (1.0 - s_c)) * s_dot
            else:
                breach = not (s > -H[k] and s < 1.0)
                zeta = delta
                L[k] = delta_dot
            # lumped error (eq. 11)
            if relative:
                eps[k] = delta_dot + mu[k] * zeta
                a_ref[k] = hs[2, k]
            else:
                eps[k] = own[i, 1, k] + mu[k] * zeta
                a_ref[k] = 0.0
            nu[k] = mu[k] * L[k] - a_ref[k]
            delta_out[i, k] = delta
            s_out[i, k] = s
            zeta_out[i, k] = zeta
            upper_out[i, k] = upper
            lower_out[i, k] = -H[k] * upper
            eps_out[i, k] = eps[k]
            breach_out[i, k] = 1.0 if breach else 0.0
        for k in range(6):
            acc = 0.0
            for j in range(6):
                acc += M[i, k, j] * nu[j]
            M_nu[k] = acc
        # RBF estimate of the drag (eqs. 13-16)
        for j in range(m):
            d = own[i, 1, 0] - centres[j, 0]
            acc = d * d
            for k in range(1, dim):
                d = own[i, 1, k] - centres[j, k]
                acc = acc + d * d
            S[j] = np.exp(-acc / (2.0 * widths[j] * widths[j]))
        for k in range(6):
            acc = 0.0
            for j in range(m):
                acc += W[i, j, k] * S[j]
            Z_hat[k] = acc
        if observer:
            for k in range(6):
                kap = kappa[i, k] if kappa_set[i] else K_kap[k] * eps[k]
                tau_hat[k] = kap - K_kap[k] * eps[k]  # eq. 19
                tau[k] = -Gamma * K_eps[k] * eps[k] - M_nu[k] + C_eta_dot[i, k] + Z_hat[k] + tau_hat[k] + G[i, k]
                r[k] = tau[k] - C_eta_dot[i, k] - Z_hat[k] - G[i, k] - tau_hat[k] + M_nu[k]
            x = np.linalg.solve(M[i], r)
        else:
            for k in range(6):
                tau_hat[k] = 0.0
                sat = min(max(eps[k] / phi, -1.0), 1.0)
                tau[k] = -Gamma * K_eps[k] * eps[k] - M_nu[k] + C_eta_dot[i, k] + Z_hat[k] + G[i, k] - K_s[k] * sat
        wn = 0.0
        for j in range(m):
            for k in range(6):
                wn += W[i, j, k] * W[i, j, k]
        for k in range(6):
            tau_out[i, k] = tau[k]
            tau_hat_out[i, k] = tau_hat[k]
        wnorm_out[i] = math.sqrt(wn)
        held_out[i] = 0.0 if link_up[i] else 1.0
        if advance:
            # adaptive law (eqs. 24/26), explicit Euler
            if standard:
                for j in range(m):
                    for k in range(6):
                        W[i, j, k] = W[i, j, k] + h * (-Lambda[k] * (S[j] * eps[k] + sigma_w * W[i, j, k]))
            else:
                for k in range(6):  # r := eps + M eps', eps' = eta'' - a_ref + mu L
                    acc = 0.0
                    for j in range(6):
                        acc += M[i, k, j] * (own[i, 2, j] - a_ref[j] + mu[j] * L[j])
                    r[k] = eps[k] + acc
                for j in range(m):
                    for k in range(6):
                        W[i, j, k] = W[i, j, k] + h * (-Lambda[k] * (S[j] * r[k]))
            if observer:
                for k in range(6):
                    kap = kappa[i, k] if kappa_set[i] else K_kap[k] * eps[k]
                    kappa[i, k] = kap + h * (-(m_ratio[k] * eps[k]) + K_kap[k] * x[k])
                kappa_set[i] = True
            for q in range(3):
                for k in range(6):
                    held[i, q, k] = hs[q, k]
            held_set[i] = True


class LawBatch:
    """The law of ``n`` UAVs with one parameter set (:class:`Law`), state as arrays; ``offset`` (n, 6)."""

    def __init__(self, law: Law, h: float, offsets: np.ndarray):
        self.law, self.h = law, float(h)
        self.n = n = len(offsets)
        self.offset = np.ascontiguousarray(offsets, dtype=float).reshape(n, 6)
        p = law.p
        self._flags = (p.error_map == "ppc", p.lumped_error == "relative", p.compensation == "observer",
                       p.adaptive_law == "standard")
        g = law.gains
        self._params = (law.lambda1, law.H, law.rho_0, law.rho_inf, law.l, law.mu, law.K_s, g.K_eps, g.K_kap,
                        np.ascontiguousarray(g.Lambda, dtype=float), np.ascontiguousarray(g.m_ratio, dtype=float),
                        float(p.sigma_w), float(p.phi), float(p.clamp_margin),
                        np.ascontiguousarray(law.rbf.centres), np.ascontiguousarray(law.rbf.widths))
        self.reset()

    def reset(self) -> None:
        n, m = self.n, self.law.rbf.count
        self.kappa = np.zeros((n, 6))
        self.kappa_set = np.zeros(n, np.bool_)
        self.W_hat = np.zeros((n, m, 6))
        self.held = np.zeros((n, 3, 6))
        self.held_set = np.zeros(n, np.bool_)

    def state(self) -> tuple[np.ndarray, ...]:
        """The law's state arrays, first axis the UAV: ``kappa``, ``W_hat``, the held sample and flags."""
        return self.kappa, self.kappa_set, self.W_hat, self.held, self.held_set

    def step(self, t: float, own: np.ndarray, pred: np.ndarray, link_up: np.ndarray, M: np.ndarray,
             C_eta_dot: np.ndarray, G: np.ndarray, out: dict[str, np.ndarray], advance: bool = True) -> None:
        """One macro step of every UAV. ``own``, ``pred`` (n, 3, 6): ``eta, eta', eta''``; ``link_up`` (n,)
        bool; ``M`` (n, 6, 6), ``C_eta_dot``, ``G`` (n, 6): each UAV's nominal model at its own state.
        Writes the command and diagnostics into ``out`` (:data:`OUTPUTS`, (n, 6) or (n,))."""
        Gamma = gamma(t, self.law.p, self.law.gains.Gamma_max)
        _step_batch(float(t), self.h, float(Gamma), *self._flags, *self._params, self.offset, own, pred, link_up, M,
                    C_eta_dot, G, self.kappa, self.kappa_set, self.W_hat, self.held, self.held_set, advance,
                    *(out[k] for k in OUTPUTS))

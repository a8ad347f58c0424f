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
                Lambda, sigma_w, phi, e, centres, widths, offset, own, pred, link_up, M, C_eta_dot, G,
                kappa, kappa_set, W, held, held_set, advance, tau_out, delta_out, s_out, zeta_out, lower_out,
                upper_out, eps_out, tau_hat_out, breach_out, wnorm_out, held_out):  # pragma: no cover (compiled)
    n = own.shape[0]
    m = centres.shape[0]
    two_pi = 2.0 * math.pi
    for i in range(n):
        # the predecessor sample: fresh when the link is up (or nothing was received yet), else held
        hs = held[i].copy()
        if link_up[i] or not held_set[i]:
            hs[:, :] = pred[i]
        # platoon errors (eqs. 5-9), angles wrapped to (-pi, pi]
        delta = own[i, 0] - hs[0] - offset[i]
        for k in range(3, 6):
            delta[k] = math.pi - np.mod(math.pi - delta[k], two_pi)
        delta_dot = own[i, 1] - hs[1]
        # prescribed performance (eqs. 6, 7, 10)
        decay = (rho_0 - rho_inf) * np.exp(-l * t)
        rho = decay + rho_inf
        rho_dot = -l * decay
        upper = lambda1 * rho
        lower = -H * upper
        s = delta / (lambda1 * rho)
        breach = np.zeros(6, np.bool_)
        if ppc:
            lo = -H + e
            hi = 1.0 - e
            s_c = np.empty(6)
            for k in range(6):
                breach[k] = not (s[k] > lo[k] and s[k] < hi)
                s_c[k] = max(min(s[k], hi), lo[k]) if s[k] == s[k] else hi  # fmin/fmax: NaN -> upper
            s_dot = (delta_dot * rho - delta * rho_dot) / (lambda1 * rho * rho)
            zeta = np.log((H + s_c) / (H * (1.0 - s_c)))
            L = (1.0 + H) / ((H + s_c) * (1.0 - s_c)) * s_dot
        else:
            for k in range(6):
                breach[k] = not (s[k] > -H[k] and s[k] < 1.0)
            zeta = delta.copy()
            L = delta_dot.copy()
        # lumped error (eq. 11)
        if relative:
            eps = delta_dot + mu * zeta
            a_ref = hs[2].copy()
        else:
            eps = own[i, 1] + mu * zeta
            a_ref = np.zeros(6)
        nu = mu * L - a_ref
        M_nu = M[i] @ nu
        # RBF estimate of the drag (eqs. 13-16); squared distances summed axis by axis, in order
        S = np.empty(m)
        for j in range(m):
            acc = (own[i, 1, 0] - centres[j, 0]) * (own[i, 1, 0] - centres[j, 0])
            for k in range(1, centres.shape[1]):
                d = own[i, 1, k] - centres[j, k]
                acc = acc + d * d
            S[j] = np.exp(-acc / (2.0 * widths[j] * widths[j]))
        Z_hat = W[i].T @ S
        if observer:
            kap = kappa[i].copy() if kappa_set[i] else K_kap * eps
            tau_hat = kap - K_kap * eps  # eq. 19
            tau = -Gamma * K_eps * eps - M_nu + C_eta_dot[i] + Z_hat + tau_hat + G[i]  # eqs. 23/25
            r = tau - C_eta_dot[i] - Z_hat - G[i] - tau_hat + M_nu
            kappa_next = kap + h * (-eps + K_kap * np.linalg.solve(M[i], r))
        else:
            tau_hat = np.zeros(6)
            sat = np.empty(6)
            for k in range(6):
                sat[k] = min(max(eps[k] / phi, -1.0), 1.0)
            tau = -Gamma * K_eps * eps - M_nu + C_eta_dot[i] + Z_hat + G[i] - K_s * sat
            kappa_next = kappa[i].copy()
        # adaptive law (eqs. 24/26)
        if standard:
            W_dot = -Lambda * (np.outer(S, eps) + sigma_w * W[i])
        else:
            eps_dot = own[i, 2] - a_ref + mu * L
            W_dot = -Lambda * np.outer(S, eps + M[i] @ eps_dot)
        wn = 0.0
        for j in range(m):
            for k in range(6):
                wn += W[i, j, k] * W[i, j, k]
        tau_out[i] = tau
        delta_out[i] = delta
        s_out[i] = s
        zeta_out[i] = zeta
        lower_out[i] = lower
        upper_out[i] = upper
        eps_out[i] = eps
        tau_hat_out[i] = tau_hat
        for k in range(6):
            breach_out[i, k] = 1.0 if breach[k] else 0.0
        wnorm_out[i] = math.sqrt(wn)
        held_out[i] = 0.0 if link_up[i] else 1.0
        if advance:
            W[i] = W[i] + h * W_dot
            if observer:
                kappa[i] = kappa_next
                kappa_set[i] = True
            held[i] = hs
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
                        float(p.Lambda), float(p.sigma_w), float(p.phi), float(p.clamp_margin),
                        np.ascontiguousarray(law.rbf.centres), np.ascontiguousarray(law.rbf.widths))
        self.reset()

    def reset(self) -> None:
        n, m = self.n, self.law.rbf.count
        self.kappa = np.zeros((n, 6))
        self.kappa_set = np.zeros(n, np.bool_)
        self.W_hat = np.zeros((n, m, 6))
        self.held = np.zeros((n, 3, 6))
        self.held_set = np.zeros(n, np.bool_)

    def step(self, t: float, own: np.ndarray, pred: np.ndarray, link_up: np.ndarray, M: np.ndarray,
             C_eta_dot: np.ndarray, G: np.ndarray, out: dict[str, np.ndarray], advance: bool = True) -> None:
        """One macro step of every UAV. ``own``, ``pred`` (n, 3, 6): ``eta, eta', eta''``; ``link_up`` (n,)
        bool; ``M`` (n, 6, 6), ``C_eta_dot``, ``G`` (n, 6): each UAV's nominal model at its own state.
        Writes the command and diagnostics into ``out`` (:data:`OUTPUTS`, (n, 6) or (n,))."""
        Gamma = gamma(t, self.law.p, self.law.gains.Gamma_max)
        _step_batch(float(t), self.h, float(Gamma), *self._flags, *self._params, self.offset, own, pred, link_up, M,
                    C_eta_dot, G, self.kappa, self.kappa_set, self.W_hat, self.held, self.held_set, advance,
                    *(out[k] for k in OUTPUTS))

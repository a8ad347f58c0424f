"""Prescribed-performance maths (docs/control-law.md §3: the compiled core's, through controllers.funnel)
against finite differences and closed forms."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from controllers import funnel

from .oracle import funnel as second

H_VALUES = st.floats(1.0, 3.0)


@settings(max_examples=200, deadline=None, derandomize=True)
@given(H=H_VALUES, u=st.floats(0.01, 0.99))
def test_zeta_derivatives_match_finite_differences(H, u):
    s = -H + u * (1 + H)  # inside (-H, 1)
    e = 1e-6 * min(1 - s, H + s)
    fd1 = (funnel.zeta(s + e, H) - funnel.zeta(s - e, H)) / (2 * e)
    fd2 = (funnel.dzeta_ds(s + e, H) - funnel.dzeta_ds(s - e, H)) / (2 * e)
    assert np.isclose(funnel.dzeta_ds(s, H), fd1, rtol=1e-5)
    assert np.isclose(second.d2zeta_ds2(s, H), fd2, rtol=1e-4, atol=1e-6)
    assert np.isclose(funnel.dzeta_ds(s, H), 1 / (H + s) + 1 / (1 - s), rtol=1e-12)
    assert funnel.dzeta_ds(s, H) > 0  # monotone


@settings(max_examples=100, deadline=None, derandomize=True)
@given(s=st.floats(-0.999, 0.999))
def test_zeta_is_two_artanh_at_H_1(s):
    assert np.isclose(funnel.zeta(s, 1.0), 2 * np.arctanh(s), rtol=1e-10, atol=1e-12)


def test_zeta_zero_and_monotone():
    for H in (1.0, 1.5, 2.0):
        assert funnel.zeta(0.0, H) == 0.0
        s = np.linspace(-H + 1e-3, 1 - 1e-3, 2001)
        assert np.all(np.diff(funnel.zeta(s, H)) > 0)


def test_L_and_L_dot_along_a_trajectory():
    """L = d zeta/dt and L' = d L/dt for delta(t) = 0.4 sin(t), a decaying rho, by finite differences."""
    rho_0, rho_inf, l, lam, H = 1.5, 0.05, 0.2, 0.8, 1.5

    def parts(t):
        delta, delta_dot, delta_ddot = 0.4 * np.sin(t), 0.4 * np.cos(t), -0.4 * np.sin(t)
        r, rd = funnel.rho(t, rho_0, rho_inf, l)
        rdd = second.rho_ddot(t, rho_0, rho_inf, l)
        s = funnel.normalized_error(delta, r, lam)
        sd = funnel.normalized_error_rate(delta, delta_dot, r, rd, lam)
        sdd = second.normalized_error_accel(delta, delta_ddot, sd, r, rd, rdd, lam)
        return s, sd, sdd

    for t in (0.3, 2.0, 5.0):
        e = 1e-6
        s, sd, sdd = parts(t)
        zeta_rate = (funnel.zeta(parts(t + e)[0], H) - funnel.zeta(parts(t - e)[0], H)) / (2 * e)
        L_rate = (funnel.L(*parts(t + e)[:2], H) - funnel.L(*parts(t - e)[:2], H)) / (2 * e)
        assert np.isclose(funnel.L(s, sd, H), zeta_rate, rtol=1e-6)
        assert np.isclose(second.L_dot(s, sd, sdd, H, funnel.dzeta_ds), L_rate, rtol=1e-5)


def test_rho_derivatives():
    e = 1e-6
    for t in (0.0, 3.0, 30.0):
        r, rd = funnel.rho(t, 1.5, 0.05, 0.2)
        assert np.isclose(rd, (funnel.rho(t + e, 1.5, 0.05, 0.2)[0] - funnel.rho(t - e, 1.5, 0.05, 0.2)[0]) / (2 * e))
    assert funnel.rho(0.0, 1.5, 0.05, 0.2)[0] == 1.5


def test_enforced_bounds_are_asymmetric():
    lower, upper = funnel.bounds(1.5, 0.8, 1.5)
    assert np.isclose(upper, 1.2) and np.isclose(lower, -1.8)


def test_clamp_at_and_beyond_bounds():
    H = np.full(6, 1.5)
    s = np.array([-1.5, 1.0, -10.0, 10.0, np.nan, 0.2])
    s_c, breach = funnel.clamp(s, H)
    assert breach.tolist() == [True, True, True, True, True, False]
    z = funnel.zeta(s_c, H)
    assert np.all(np.isfinite(z)) and np.all(np.isfinite(funnel.dzeta_ds(s_c, H)))
    assert s_c[5] == 0.2 and s_c[4] == 1 - 1e-6

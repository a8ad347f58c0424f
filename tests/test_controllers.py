"""The paper's control law: observer, adaptive law, presets in closed loop, gain checks, bad input."""

from __future__ import annotations

import numpy as np
import pytest

import controllers as ctl
import robots
from controllers import funnel
from controllers.law import Measurement
from controllers.params import ParameterError
from cosim.vehicle.dynamics import VehicleDynamics
from cosim.vehicle.plant import PlantParams

from . import single_follower

T = 20.0


@pytest.fixture(scope="module")
def runs():
    """Each preset once, 22 s (past T = 20 s), paper scenario values, absolute lumped error."""
    return {name: single_follower.run(ctl.preset(name, lumped_error="absolute"), 22.0) for name in ctl.PRESETS}


def test_ppc_presets_stay_inside_the_funnel(runs):
    for name in ("ppc", "ppc_pt"):
        h = runs[name]
        assert h.finite
        assert not h.breach.any(), f"{name}: funnel breached"
        assert np.nanmax(h.ratio) < 1.0


def test_ppc_pt_inside_lambda1_rho_T_at_T(runs):
    h = runs["ppc_pt"]
    k = int(round(T / 1e-3))
    assert np.all(np.abs(h.delta[k]) < h.upper[k]), (h.delta[k], h.upper[k])
    assert np.all(np.abs(h.delta[k:]) < h.upper[k:])  # and stays inside after T


def test_all_presets_bounded_inputs(runs):
    for name, h in runs.items():
        assert h.finite, name
        assert np.nanmax(np.abs(h.tau)) < 200.0, name


def test_baseline_is_worse_than_ppc_pt(runs):
    k = int(round(T / 1e-3))
    assert np.linalg.norm(runs["baseline"].delta[k]) > 10 * np.linalg.norm(runs["ppc_pt"].delta[k])


def test_uncapped_predefined_gain_blows_up_near_T():
    """Why Gamma_max exists: uncapped, h Gamma lambda_max(M^-1 K_eps) passes 2 just before T."""
    p = ctl.preset("ppc_pt", lumped_error="absolute", gamma_cap=False)
    h = single_follower.run(p, 20.5, check_gains=False)
    k_first = int(np.argmax(h.breach))
    assert h.breach.any() and 19.9 < h.t[k_first] < T
    assert not h.finite
    assert not h.breach[: int(19.9 / 1e-3)].any()


def test_observer_converges_to_constant_disturbance():
    """Known constant disturbance and known drag, true M, C, G: tau_hat -> d, |W_hat| bounded."""
    d = np.array([2.0, -1.5, 3.0, 0.3, -0.2, 0.25])
    p = ctl.preset("ppc", lumped_error="relative")
    # W_hat first absorbs part of d; sigma-modification (Lambda sigma_w = 0.25/s) hands it to tau_hat
    hist = single_follower.run(p, 30.0, plant_params=PlantParams(disturbance_scale=0.0), extra=d)
    assert hist.finite
    err = np.abs(hist.tau_hat[-1] - d)
    err_15 = np.abs(hist.tau_hat[15000] - d)
    assert np.all(err < 0.05 * np.abs(d)), err
    assert np.all(err < 0.5 * err_15), (err, err_15)  # still converging at about exp(-0.25 t)
    assert np.nanmax(hist.W_norm) < 5.0  # peaks near 2.1 while the weights absorb part of d
    assert hist.W_norm[-1] < 0.1 * np.nanmax(hist.W_norm)


def test_link_down_holds_last_sample():
    dyn = VehicleDynamics(robots.path("paper_uav"))
    c = ctl.PlatoonController(ctl.preset("ppc_pt"), dyn, 1e-3, offset=np.zeros(6))
    own = Measurement(np.zeros(6), np.zeros(6), np.zeros(6))
    pred = Measurement(np.full(6, 0.1), np.zeros(6), np.zeros(6))
    _, d0 = c.step(0.0, own, pred, True)
    moved = Measurement(np.full(6, 0.5), np.zeros(6), np.zeros(6))
    _, d1 = c.step(1e-3, own, moved, False)
    assert d1.held and not d0.held
    np.testing.assert_allclose(d1.delta, d0.delta)


def test_angle_errors_are_wrapped():
    dyn = VehicleDynamics(robots.path("paper_uav"))
    c = ctl.PlatoonController(ctl.preset("ppc_pt"), dyn, 1e-3)
    own = Measurement(np.array([0, 0, 0, 0, 0, np.pi - 0.05]), np.zeros(6), np.zeros(6))
    pred = Measurement(np.array([0, 0, 0, 0, 0, -np.pi + 0.05]), np.zeros(6), np.zeros(6))
    _, d = c.step(0.0, own, pred)
    assert d.delta[5] == pytest.approx(-0.1)


def test_first_command_has_no_observer_jump():
    dyn = VehicleDynamics(robots.path("paper_uav"))
    c = ctl.PlatoonController(ctl.preset("ppc_pt"), dyn, 1e-3)
    _, d = c.step(
        0.0,
        Measurement(np.zeros(6), np.zeros(6), np.zeros(6)),
        Measurement(single_follower.ETA_0, np.zeros(6), np.zeros(6)),
    )
    np.testing.assert_array_equal(d.tau_hat, np.zeros(6))


# --- gain checks ---------------------------------------------------------------------------------
M_PAPER = VehicleDynamics(robots.path("paper_uav")).M(np.zeros(6))


def test_paper_gains_admissible_at_1ms():
    for name in ctl.PRESETS:
        assert ctl.gain_problems(ctl.preset(name), M_PAPER, 1e-3) == []
    g = ctl.resolve_gains(ctl.preset("ppc_pt"), M_PAPER, 1e-3)
    assert g.Gamma_max == pytest.approx(100.0)
    np.testing.assert_allclose(g.K_eps, [25, 25, 25, 0.5, 0.5, 0.5])


def test_constant_gain_too_large_for_step_is_rejected():
    p = ctl.preset("ppc", k_const=300.0)
    problems = ctl.gain_problems(p, M_PAPER, 1e-3)
    assert len(problems) == 1
    assert "k_const = 300" in problems[0] and "K_eps" in problems[0]
    h_max = ctl.max_admissible_step(p, M_PAPER)
    assert h_max == pytest.approx(1 / 1500)
    assert f"{h_max:.3g} s" in problems[0]
    assert ctl.gain_problems(p, M_PAPER, 0.99 * h_max) == []
    with pytest.raises(ParameterError, match="k_const = 300"):
        ctl.PlatoonController(p, VehicleDynamics(robots.path("paper_uav")), 1e-3)


def test_observer_gain_too_large_is_rejected():
    p = ctl.preset("ppc_pt", K_kap_scale=2000.0)
    problems = ctl.gain_problems(p, M_PAPER, 1e-3)
    assert any("K_kap" in m and "largest admissible macro step is 0.0005 s" in m for m in problems), problems


def test_uncapped_predefined_gain_is_rejected():
    problems = ctl.gain_problems(ctl.preset("ppc_pt", gamma_cap=False), M_PAPER, 1e-3)
    assert problems and "gamma_cap" in problems[0]
    assert ctl.max_admissible_step(ctl.preset("ppc_pt", gamma_cap=False), M_PAPER) == 0.0


# --- bad input -----------------------------------------------------------------------------------
@pytest.mark.parametrize(
    "changes, message",
    [
        ({"lambda1": 1.0}, "lambda1"),
        ({"lambda1": 0.0}, "lambda1"),
        ({"H": 0.9}, "H ="),
        ({"rho_inf": 0.0}, "rho_inf"),
        ({"rho_0": 0.01}, "rho_0"),
        ({"T": 0.0}, "T ="),
        ({"k_tau": -1.0}, "k_tau"),
        ({"K_eps": [1, 1, 1, 1, 1, -1]}, "K_eps"),
        ({"K_kap": 0.0}, "K_kap"),
        ({"Lambda": 0.0}, "Lambda"),
        ({"mu": [1, 2]}, r"mu = \[1, 2\]: 2 values; allowed: a number or 6 numbers > 0"),
        ({"g_c": 1.5}, "g_c"),
        ({"error_map": "quadratic"}, "error_map"),
        ({"rbf_count": 0}, "rbf_count"),
        ({"rho_0": float("nan")}, "finite"),
    ],
)
def test_bad_parameters(changes, message):
    with pytest.raises(ParameterError, match=message):
        ctl.preset("ppc_pt", **changes)


def test_unknown_parameter_and_preset():
    with pytest.raises(ParameterError, match="unknown controller parameter"):
        ctl.preset("ppc_pt", lamda1=0.5)
    with pytest.raises(ParameterError, match="allowed values are baseline, ppc, pt, ppc_pt"):
        ctl.preset("pid")


def test_bad_states_rejected_before_stepping():
    c = ctl.PlatoonController(ctl.preset("ppc_pt"), VehicleDynamics(robots.path("paper_uav")), 1e-3)
    z = np.zeros(6)
    with pytest.raises(ParameterError, match=r"own.eta: expected shape \(6,\)"):
        c.step(0.0, Measurement(np.zeros(5), z, z), Measurement(z, z, z))
    with pytest.raises(ParameterError, match="pred.eta_dot: non-finite"):
        c.step(0.0, Measurement(z, z, z), Measurement(z, np.full(6, np.inf), z))


def test_bad_macro_step():
    with pytest.raises(ParameterError, match="macro step"):
        ctl.PlatoonController(ctl.preset("ppc_pt"), VehicleDynamics(robots.path("paper_uav")), 0.0)


def test_preset_structure_matches_table():
    assert ctl.preset("baseline").compensation == "sliding" and ctl.preset("baseline").error_map == "linear"
    assert ctl.preset("pt").schedule == "predefined" and ctl.preset("pt").error_map == "linear"
    assert ctl.preset("ppc").schedule == "constant" and ctl.preset("ppc").error_map == "ppc"
    assert funnel.zeta(0.5, 1.5) > 0


def test_paper_adaptive_law_runs_but_weights_grow(runs):
    """The literal eq. (24) reading (needs eps'): bounded, same funnel behaviour, but |W_hat| settles
    two orders of magnitude above the sigma-modified default (docs/control-law.md §7: about 50 vs 0.14)."""
    h = single_follower.run(ctl.preset("ppc_pt", lumped_error="absolute", adaptive_law="paper"), 22.0)
    std = runs["ppc_pt"]
    assert h.finite and not h.breach.any()
    assert h.W_norm[-1] > 30.0 and std.W_norm[-1] < 1.0
    k = int(round(T / 1e-3))
    assert np.all(np.abs(h.delta[k]) < h.upper[k])


def test_observer_solve_equals_lapack_on_mass_matrices():
    """The observer's ``M^{-1} r`` (Cholesky, the core's law.hpp ``spd_solve``) against LAPACK's LU on the
    mass matrices of every shipped airframe at random states, and on random SPD matrices up to a
    condition number of 1e6; a matrix that is not positive definite, or not finite, gives NaN."""
    from cosim import compiled_core as compiled

    def spd_solve(A, b):
        return np.array(compiled.core().spd_solve(np.ravel(A).tolist(), list(b)))

    rng = np.random.default_rng(7)
    for name in robots.available():
        dyn = VehicleDynamics(robots.path(name))
        for _ in range(20):
            eta = np.concatenate([rng.normal(size=3), rng.uniform(-1.2, 1.2, size=3)])
            M = dyn.terms(eta, rng.normal(size=6))[0]
            r = rng.normal(size=6) * 10.0
            x = np.linalg.solve(M, r)
            assert np.allclose(spd_solve(M, r), x, rtol=1e-12, atol=1e-12 * np.abs(x).max()), name
    for cond in (1.0, 1e3, 1e6):
        Q = np.linalg.qr(rng.normal(size=(6, 6)))[0]
        A = Q @ np.diag(np.geomspace(1.0, cond, 6)) @ Q.T
        A = (A + A.T) / 2
        b = rng.normal(size=6)
        x = np.linalg.solve(A, b)
        assert np.abs(spd_solve(A, b) - x).max() <= 1e-15 * cond * np.abs(x).max() * 10
    assert np.isnan(spd_solve(-np.eye(6), np.ones(6))).all()
    assert np.isnan(spd_solve(np.diag([1.0, 1.0, 0.0, 1.0, 1.0, 1.0]), np.ones(6))).all()
    bad = np.eye(6)
    bad[3, 3] = np.nan
    assert np.isnan(spd_solve(bad, np.ones(6))).all()

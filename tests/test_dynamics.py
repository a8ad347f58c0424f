"""Pinocchio dynamics in eta coordinates, for every shipped URDF (real Pinocchio, seeded states)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import robots
from controllers.params import PAPER_DIAG_M
from cosim.vehicle.dynamics import PERM, InertiaOverride, VehicleDynamics
from cosim.vehicle.errors import EulerSingularityError

from .conftest import ALL_URDFS, assert_close, random_states


@pytest.fixture(scope="module", params=ALL_URDFS)
def dyn(request) -> VehicleDynamics:
    return VehicleDynamics(robots.path(request.param))


def test_shipped_variants():
    assert {"paper_uav", "quad_x", "hex_tilted"} <= set(ALL_URDFS)
    assert VehicleDynamics(robots.path("paper_uav")).mass == pytest.approx(5.0, abs=1e-12)
    assert VehicleDynamics(robots.path("quad_x")).mass == pytest.approx(1.5, abs=1e-12)


def test_mass_matrix_spd_with_translation_block(dyn):
    for eta, v, _ in random_states(1):
        M = dyn.M(eta)
        assert_close(M, M.T, 1e-14, "M symmetric")
        assert np.linalg.eigvalsh(M)[0] > 0
        assert_close(M[:3, :3], dyn.mass * np.eye(3), 1e-12, "translational block m I")


def test_Mdot_minus_2C_skew(dyn):
    h = 1e-6
    for eta, v, _ in random_states(2):
        Mdot = (dyn.M(eta + h * v) - dyn.M(eta - h * v)) / (2 * h)
        N = Mdot - 2 * dyn.C(eta, v)
        assert np.max(np.abs(N + N.T)) <= 1e-6 * max(1.0, np.max(np.abs(Mdot)))


def test_C_and_G_match_rnea(dyn):
    for eta, v, _ in random_states(3):
        lhs = dyn.C(eta, v) @ v + dyn.G(eta)
        q = eta[PERM]
        rnea = pin.rnea(dyn.model, dyn.data, q, v[PERM], np.zeros(6))[PERM]
        assert_close(lhs, rnea, 1e-10, "C v + G vs rnea(q, v, 0)")
        assert_close(dyn.nonlinear_effects(eta, v), rnea, 1e-10, "nonlinear_effects")


def test_aba_matches_inverse_mass(dyn):
    # forces at the vehicle's own scale (as for its drag and disturbance): the paper UAV's random forces
    # times diag(M(0)) / its diag(M), so a 27 g Crazyflie gets accelerations of the same order, not 1e6
    scale = np.diag(dyn.M(np.zeros(6))) / np.asarray(PAPER_DIAG_M)
    for eta, v, tau in random_states(4):
        tau = tau * scale
        a = dyn.forward_dynamics(eta, v, tau)
        ref = np.linalg.solve(dyn.M(eta), tau - dyn.C(eta, v) @ v - dyn.G(eta))
        assert_close(a, ref, 1e-10, "aba vs M^-1 (tau - C v - G)")
        assert_close(dyn.inverse_dynamics(eta, v, a), tau, 1e-9, "rnea(aba) round trip")


def test_gravity_is_weight_at_com(dyn):
    eta = np.zeros(6)
    G = dyn.G(eta)
    assert G[2] == pytest.approx(dyn.mass * 9.81, rel=1e-12)
    assert_close(G[:2], np.zeros(2), 1e-12, "no horizontal gravity")


def _euler_rate_matrix(phi, theta):
    """W with omega_body = W [phi', theta', psi'] for ZYX Euler angles, and its partials."""
    sf, cf, st, ct = np.sin(phi), np.cos(phi), np.sin(theta), np.cos(theta)
    W = np.array([[1, 0, -st], [0, cf, sf * ct], [0, -sf, cf * ct]])
    dW_dphi = np.array([[0, 0, 0], [0, -sf, cf * ct], [0, -cf, -sf * ct]])
    dW_dtheta = np.array([[0, 0, -ct], [0, 0, -sf * st], [0, 0, -cf * st]])
    return W, dW_dphi, dW_dtheta


def test_single_body_matches_analytic_newton_euler():
    """Newton-Euler for a rigid body written out by hand vs Pinocchio on paper_uav.urdf."""
    dyn = VehicleDynamics(robots.path("paper_uav"))
    m, J, g = 5.0, np.diag([0.1, 0.1, 0.1]), 9.81
    # a non-spherical variant exercises the gyroscopic term
    dyn2 = VehicleDynamics(robots.path("paper_uav"), InertiaOverride(extra_inertia=(0.05, 0.2, 0.0)))
    J2 = J + np.diag([0.05, 0.2, 0.0])
    for d, Jb in ((dyn, J), (dyn2, J2)):
        for eta, v, tau in random_states(5):
            phi, theta = eta[3], eta[4]
            W, Wf, Wt = _euler_rate_matrix(phi, theta)
            assert_close(d.M(eta)[3:, 3:], W.T @ Jb @ W, 1e-12, "rotational M = W^T J W")
            w = W @ v[3:]
            Wdot = Wf * v[3] + Wt * v[4]
            tau_body = np.linalg.solve(W.T, tau[3:])
            wdot = np.linalg.solve(Jb, tau_body - np.cross(w, Jb @ w))
            ang_dd = np.linalg.solve(W, wdot - Wdot @ v[3:])
            lin_dd = tau[:3] / m - np.array([0, 0, g])
            assert_close(
                d.forward_dynamics(eta, v, tau), np.concatenate([lin_dd, ang_dd]), 1e-10, "aba vs analytic Newton-Euler"
            )


def test_body_jacobian_maps_wrench_power(dyn):
    """Power balance: tau . eta' == w . [v_body; omega_body] for tau = J^T w."""
    rng = np.random.default_rng(6)
    for eta, v, _ in random_states(6):
        J = dyn.body_jacobian(eta)
        wrench = rng.normal(size=6)
        assert (J.T @ wrench) @ v == pytest.approx(wrench @ (J @ v), rel=1e-12)
        R = dyn.rotation(eta)
        assert_close(J[:3, :3], R.T, 1e-12, "linear body velocity = R^T p'")


def test_quaternion_matches_rotation():
    for eta, _, _ in random_states(7):
        x, y, z, w = VehicleDynamics.quaternion(eta)
        R = pin.Quaternion(w, x, y, z).toRotationMatrix()
        assert_close(R, VehicleDynamics.rotation(eta), 1e-12, "quaternion vs rotation")
        # and the Pinocchio chain gives the same body orientation
    d = VehicleDynamics(robots.path("paper_uav"))
    for eta, _, _ in random_states(8):
        pin.forwardKinematics(d.model, d.data, eta[PERM])
        assert_close(d.data.oMi[d.body_joint].rotation, d.rotation(eta), 1e-12, "ZYX chain")


def test_mass_scale_override():
    base = VehicleDynamics(robots.path("paper_uav"))
    heavy = VehicleDynamics(robots.path("paper_uav"), InertiaOverride(mass_scale=1.2))
    eta = np.array([0, 0, 0, 0.1, -0.2, 0.3])
    assert_close(heavy.M(eta), 1.2 * base.M(eta), 1e-12, "mass_scale scales M")


def test_euler_singularity_detected():
    d = VehicleDynamics(robots.path("paper_uav"))
    d.check_attitude(np.array([0, 0, 0, 0, 1.5, 0]))  # 0.07 rad away: allowed
    for theta in (np.pi / 2 - 0.01, -np.pi / 2 + 0.02, np.pi / 2):
        with pytest.raises(EulerSingularityError, match="pitch"):
            d.check_attitude(np.array([0, 0, 0, 0, theta, 0]))


def test_the_two_joints_equal_the_six_joint_chain(dyn):
    """Translation + SphericalZYX (the model every component uses) against the six single-DoF joints
    with massless bodies between (the reference): M, C eta' + G, G, the matrix C, ABA, RNEA and the
    body Jacobian agree on 200 random states; and the two-joint model has two joints, the chain six."""
    chain = VehicleDynamics(dyn.airframe.path, joints="chain")
    assert dyn.model.njoints == 3 and chain.model.njoints == 7 and dyn.model.nq == dyn.model.nv == 6
    scale = np.diag(dyn.M(np.zeros(6))) / np.asarray(PAPER_DIAG_M)
    rng = np.random.default_rng(11)
    for _ in range(200):
        eta = rng.uniform(-1.0, 1.0, 6) * [3, 3, 3, 3, 1.4, 3]
        v, tau = rng.normal(size=6), rng.normal(size=6) * scale
        M = chain.M(eta)
        tol = 1e-12 * max(1.0, np.abs(M).max())
        assert_close(dyn.M(eta), M, tol, "M")
        for a, b, what in zip(dyn.terms(eta, v), chain.terms(eta, v), ("M", "C eta'", "G")):
            assert_close(a, b, tol * (1 + np.abs(v).max() ** 2), f"terms: {what}")
        assert_close(dyn.C(eta, v), chain.C(eta, v), tol * (1 + np.abs(v).max()), "C")
        assert_close(dyn.nonlinear_effects(eta, v), chain.nonlinear_effects(eta, v), tol * 10, "nle")
        acc = chain.forward_dynamics(eta, v, tau)
        assert_close(dyn.forward_dynamics(eta, v, tau), acc, 1e-10 * max(1.0, np.abs(acc).max()), "aba")
        assert_close(dyn.body_jacobian(eta), chain.body_jacobian(eta), 1e-14, "body Jacobian")


def test_pinocchio_s_coriolis_matrix_of_spherical_zyx_is_not_used():
    """Why C comes from the chain: pin 4.1's computeCoriolisMatrix on SphericalZYX breaks C v + g = rnea
    (upstream issue 2053's family). If a new pin fixes it, this fails and the chain can go."""
    d = VehicleDynamics(robots.path("paper_uav"))
    eta, v = np.array([0.1, -0.2, 0.3, 0.4, -0.5, 0.6]), np.array([0.3, -0.1, 0.2, 1.0, -0.7, 0.5])
    q, vq = eta[PERM], v[PERM]
    C_sph = pin.computeCoriolisMatrix(d.model, d.data, q, vq)
    rnea = pin.rnea(d.model, d.data, q, vq, np.zeros(6))
    g = pin.computeGeneralizedGravity(d.model, d.data, q)
    assert np.abs(C_sph @ vq + g - rnea).max() > 1e-3
    assert_close(d.C(eta, v) @ v + d.G(eta), rnea[PERM], 1e-12, "C from the chain")

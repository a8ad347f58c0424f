"""The compiled core's cascade (cosim/compiled_core/cascade.hpp) and rotor allocation (allocation.hpp)
held to their plain transcription (tests/oracle/cascade.py: numpy, Pinocchio's Jacobian, scipy's BVLS),
one equation at a time and on the exchange rows as the components step them."""

from __future__ import annotations

import numpy as np
import pytest

import robots
from cosim import compiled_core
from cosim.platoon.components.attitude import AttitudeComponent, AttitudeGroup
from cosim.platoon.components.plant import PlantComponent, PlantGroup
from cosim.vehicle import attitude
from cosim.vehicle.allocation import actuation_class, allocate, allocation_matrix, axis_weights
from cosim.vehicle.dynamics import PERM, VehicleDynamics
from cosim.vehicle.urdf import rpy_matrix

from .oracle import cascade as oracle

AIRFRAMES = ("cf2x", "quad_x", "hex_tilted", "paper_uav")
ROTORED = ("cf2x", "quad_x", "hex_tilted")


def _scale(x: np.ndarray) -> float:
    return max(1.0, float(np.abs(x).max()))


def _states(rng: np.random.Generator, n: int) -> list[tuple[np.ndarray, np.ndarray]]:
    """Random (eta, eta_dot): tilts to 1.2 rad, any heading, rates to 3 rad/s."""
    out = []
    for _ in range(n):
        eta = np.concatenate([rng.uniform(-2, 2, 3), rng.uniform(-1.2, 1.2, 2), rng.uniform(-3, 3, 1)])
        out.append((eta, rng.uniform(-3, 3, 6)))
    return out


@pytest.mark.parametrize("name", AIRFRAMES)
def test_body_jacobian_is_pinocchios(name):
    dyn = VehicleDynamics(robots.path(name))
    for eta, _ in _states(np.random.default_rng(1), 50):
        core = np.array(compiled_core.core().body_jacobian(eta))
        np.testing.assert_allclose(core, oracle.body_jacobian(dyn, eta), rtol=0, atol=1e-15)


@pytest.mark.parametrize("name", ("cf2x", "quad_x", "paper_uav"))
def test_attitude_command_equals_the_transcription(name):
    dyn = VehicleDynamics(robots.path(name))
    J = dyn.M(np.zeros(6))[3:6, 3:6]
    mg = dyn.airframe.mass * 9.81
    rng = np.random.default_rng(2)
    limited = 0
    for eta, eta_dot in _states(rng, 200):
        # forces near hover, far sideways and downwards: the tilt limit acts on some
        F = np.concatenate([mg * rng.uniform(-1.5, 1.5, 2), mg * rng.uniform(-0.5, 2.0, 1)])
        tau_law = np.concatenate([F, rng.normal(0, 1e-3, 3)])
        prev = rpy_matrix(rng.uniform(-0.5, 0.5, 3)) if rng.uniform() < 0.5 else None
        c = attitude.command(tau_law, eta, eta_dot, J, 60.0, 0.9, 0.6, prev, 0.001)
        o = oracle.command(tau_law, eta, eta_dot, dyn, J, 60.0, 0.9, 0.6, prev, 0.001)
        for got, want, what in ((c.tau, o.tau, "tau"), (c.wrench, o.wrench, "wrench"), (c.R_d, o.R_d, "R_d")):
            np.testing.assert_allclose(got, want, rtol=0, atol=1e-12 * _scale(want), err_msg=what)
        assert c.Psi == pytest.approx(o.Psi, abs=1e-13)
        assert c.tilt_limited == o.tilt_limited
        np.testing.assert_allclose(c.attitude_d, oracle.euler_zyx(o.R_d), rtol=0, atol=1e-12)
        limited += c.tilt_limited
    assert 20 < limited < 180, limited  # both branches of the tilt limit were met


def test_attitude_command_at_a_thrust_along_the_body_y_axis():
    """b3_d along the body y axis (a 90 degree tilt asked of a vehicle allowed 1.5 rad): the other branch
    of R_d's heading."""
    dyn = VehicleDynamics(robots.path("cf2x"))
    J = dyn.M(np.zeros(6))[3:6, 3:6]
    eta, eta_dot = np.zeros(6), np.zeros(6)
    tau_law = np.array([0.0, 1.0, 1e-14, 0.0, 0.0, 0.0])
    c = attitude.command(tau_law, eta, eta_dot, J, 60.0, 1.0, 1.5699, None, 0.001)
    o = oracle.command(tau_law, eta, eta_dot, dyn, J, 60.0, 1.0, 1.5699, None, 0.001)
    np.testing.assert_allclose(c.R_d, o.R_d, rtol=0, atol=1e-12)
    np.testing.assert_allclose(c.tau, o.tau, rtol=0, atol=1e-12 * _scale(o.tau))


def _rotors(name: str) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    rotors = VehicleDynamics(robots.path(name)).airframe.rotors
    A = allocation_matrix(rotors)
    f_max = np.array([r.thrust_max for r in rotors])
    return A, f_max, axis_weights(A, f_max) if actuation_class(A) != "full" else None


@pytest.mark.parametrize("name", ROTORED)
@pytest.mark.parametrize("weighted", (False, True))
def test_allocation_equals_scipys_bvls(name, weighted):
    """Wrenches inside and far outside what the rotors give: the same thrusts (the minimiser is unique:
    A has full column rank) and the same residual, to the solvers' tolerance."""
    A, f_max, weights = _rotors(name)
    weights = weights if weighted else None
    rng = np.random.default_rng(3)
    infeasible = 0
    for _ in range(300):
        if rng.uniform() < 0.4:  # a wrench the rotors give
            w = A @ (f_max * rng.uniform(0.05, 0.95, A.shape[1]))
        else:  # thrusts beyond their limits, and forces off the rotors' span
            w = A @ (f_max * rng.uniform(-0.3, 1.3, A.shape[1])) + rng.normal(0, 0.02, 6) * (A @ f_max).max()
        got = allocate(A, w, f_max, weights=weights)
        want = oracle.allocate(A, w, f_max, weights=weights)
        assert np.linalg.matrix_rank(A) == A.shape[1]
        np.testing.assert_allclose(got.thrusts, want.thrusts, rtol=0, atol=1e-9 * f_max.max())
        assert got.residual == pytest.approx(want.residual, rel=1e-7, abs=1e-12)
        assert got.feasible == want.feasible
        assert np.all(got.thrusts >= 0) and np.all(got.thrusts <= f_max)
        infeasible += not got.feasible
    assert 30 < infeasible < 290, infeasible  # both the exact and the bounded solutions were met


def test_allocation_of_more_rotors_than_the_wrench_needs():
    """An octorotor's A (6, 8) has a null space: the minimiser is not unique, so the residual is what is
    compared (at most scipy's) and the thrusts stay within their limits."""
    A4, f4, _ = _rotors("cf2x")
    A = np.hstack([A4, 0.8 * A4[:, [1, 2, 3, 0]]])
    f_max = np.concatenate([f4, f4])
    rng = np.random.default_rng(4)
    for _ in range(200):
        w = A @ (f_max * rng.uniform(-0.2, 1.2, 8))
        got, want = allocate(A, w, f_max), oracle.allocate(A, w, f_max)
        assert got.residual <= want.residual + 1e-10 * _scale(w)
        assert np.all(got.thrusts >= 0) and np.all(got.thrusts <= f_max)


def _rows(c, n: int) -> tuple[np.ndarray, np.ndarray]:
    width = [sum(v.size for v in c.of(k)) for k in ("input", "output")]
    return np.zeros((n, width[0])), np.zeros((n, width[1]))


def test_attitude_group_on_rows_equals_one_loop_each():
    """Three loops as one batch of the core on exchange rows, two steps: each row equals the
    transcription's command with its own R_d of the step before."""
    members = [AttitudeComponent(f"a{i}", {"vehicle": str(robots.path("cf2x")), "omega_n": 60.0}) for i in range(3)]
    ins, outs = _rows(members[0], 3)
    group = AttitudeGroup(members, ins, outs)
    group.setup(0.0)
    dyn = members[0].dynamics
    rng = np.random.default_rng(5)
    prev: list[np.ndarray | None] = [None] * 3
    for _ in range(2):
        states = _states(rng, 3)
        for j, (eta, eta_dot) in enumerate(states):
            ins[j, :18] = np.concatenate([rng.normal(0, 0.3, 6), eta, eta_dot])
        group.step(0.0, 0.001)
        for j, (eta, eta_dot) in enumerate(states):
            o = oracle.command(ins[j, :6], eta, eta_dot, dyn, members[0].J, 60.0, 1.0, 0.6, prev[j], 0.001)
            np.testing.assert_allclose(outs[j, :6], o.tau, rtol=0, atol=1e-12 * _scale(o.tau))
            np.testing.assert_allclose(outs[j, 6:12], o.wrench, rtol=0, atol=1e-12 * _scale(o.wrench))
            np.testing.assert_allclose(outs[j, 12:15], oracle.euler_zyx(o.R_d), rtol=0, atol=1e-12)
            assert outs[j, 15] == pytest.approx(o.Psi, abs=1e-13) and outs[j, 16] == float(o.tilt_limited)
            prev[j] = o.R_d


@pytest.mark.parametrize("name", ROTORED)
def test_rotor_plants_hold_what_the_rotors_give(name):
    """A batch of three plants flying through their rotors (one with an actuator fault): tau_applied,
    saturated and the thrust margin as the transcription allocates J_b^-T tau at each plant's state."""
    path = str(robots.path(name))
    fault = {"fault_axis": 2, "fault_scale": 0.5, "fault_start": 0.0, "fault_stop": 1.0}
    members = [
        PlantComponent(f"p{i}", {"vehicle": path, "actuation": "rotors", **(fault if i == 1 else {})}) for i in range(3)
    ]
    ins, outs = _rows(members[0], 3)
    group = PlantGroup(members, ins, outs)
    for m in members:
        m.setup(0.0)
    group.setup(0.0)
    A, f_max, weights = _rotors(name)
    mg = members[0].dynamics.airframe.mass * 9.81
    rng = np.random.default_rng(6)
    at = {
        v.name: k for k, v in zip(np.cumsum([0] + [v.size for v in members[0].of("output")]), members[0].of("output"))
    }
    saturated = 0
    for _ in range(20):
        ins[:, :6] = np.concatenate([mg * rng.uniform(-0.5, 2.5, (3, 3)), rng.normal(0, 0.01, (3, 3))], axis=1)
        group.step(0.0, 0.001)
        for j in range(3):
            eta = group.pb.q_prev[PERM, j]  # the state the step held its inputs at
            tau = ins[j, :6].copy()
            if j == 1:
                tau[2] *= 0.5
            J = oracle.body_jacobian(members[j].dynamics, eta)
            res = oracle.allocate(A, np.linalg.solve(J.T, tau), f_max, weights=weights)
            applied = outs[j, at["tau_applied"] : at["tau_applied"] + 6]
            np.testing.assert_allclose(applied, J.T @ res.wrench, rtol=0, atol=1e-9 * _scale(applied))
            assert outs[j, at["saturated"]] == float(not res.feasible and res.saturated.any())
            assert outs[j, at["thrust_margin"]] == pytest.approx(np.min(1 - res.thrusts / f_max), abs=1e-9)
            saturated += outs[j, at["saturated"]]
    assert saturated > 0  # the limits were met

"""Rotor allocation from URDF rotor frames."""

from __future__ import annotations

import numpy as np
import pytest

import robots
from cosim.vehicle.allocation import allocate, allocation_matrix
from cosim.vehicle.dynamics import VehicleDynamics

from .conftest import assert_close


@pytest.fixture(scope="module")
def hexa():
    return VehicleDynamics(robots.path("hex_tilted"))


def test_tilted_hexarotor_is_fully_actuated(hexa):
    A = allocation_matrix(hexa.airframe.rotors)
    assert A.shape == (6, 6)
    assert np.linalg.matrix_rank(A) == 6


def test_quad_is_not_fully_actuated():
    quad = VehicleDynamics(robots.path("quad_x"))
    assert np.linalg.matrix_rank(allocation_matrix(quad.airframe.rotors)) == 4


def test_feasible_wrench_reproduced_exactly(hexa):
    rotors = hexa.airframe.rotors
    A = allocation_matrix(rotors)
    f_max = np.array([r.thrust_max for r in rotors])
    rng = np.random.default_rng(0)
    for _ in range(5):
        f0 = rng.uniform(0.2, 0.8) * f_max * rng.uniform(0.5, 1.0, 6)
        res = allocate(A, A @ f0, f_max)
        assert res.feasible
        assert_close(res.wrench, A @ f0, 1e-8, "achieved wrench")
        assert_close(res.thrusts, f0, 1e-8, "unique thrusts for a full-rank A")


def test_hover_generalized_force(hexa):
    """The hover generalized force G(0) is realisable: tau = J^T A f."""
    rotors = hexa.airframe.rotors
    A = allocation_matrix(rotors)
    eta = np.zeros(6)
    J = hexa.body_jacobian(eta)
    w = np.linalg.solve(J.T, hexa.G(eta))
    res = allocate(A, w, np.array([r.thrust_max for r in rotors]))
    assert res.feasible
    assert_close(J.T @ res.wrench, hexa.G(eta), 1e-8, "hover")


def test_infeasible_wrench_reports_saturation(hexa):
    rotors = hexa.airframe.rotors
    A = allocation_matrix(rotors)
    f_max = np.array([r.thrust_max for r in rotors])
    res = allocate(A, np.array([0, 0, 10 * f_max.sum(), 0, 0, 0]), f_max)
    assert not res.feasible
    assert res.saturated.all()
    assert res.residual > 1.0
    assert np.all(res.thrusts <= f_max + 1e-12) and np.all(res.thrusts >= -1e-12)


def test_no_rotors_is_an_error():
    with pytest.raises(ValueError, match="no <cosim_rotor>"):
        allocation_matrix(VehicleDynamics(robots.path("paper_uav")).airframe.rotors)

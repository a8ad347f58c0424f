"""The compiled core's plant step (cosim/compiled_core/plant_batch.hpp) against the plain
transcription (tests/oracle/plant.py: ``pin.aba`` through the bindings, numpy, classic RK4), one body
or many, with and without substeps, disturbance and an actuator fault; the rows it reads and writes;
the body it names when one leaves the model."""

from __future__ import annotations

import numpy as np
import pytest

import robots
from cosim.platoon.components.plant import PlantComponent, raise_if_failed
from cosim.vehicle.dynamics import PERM, VehicleDynamics
from cosim.vehicle.errors import EulerSingularityError
from cosim.vehicle.plant import PlantBatch, PlantParams, paper_disturbance

from .oracle import plant as oracle

LAYOUT_IN = [("tau", 6), ("tau_ext", 6)]
LAYOUT_OUT = [
    ("eta", 6),
    ("eta_dot", 6),
    ("eta_ddot", 6),
    ("tau_dist", 6),
    ("tau_applied", 6),
    ("saturated", 1),
    ("position", 3),
    ("quaternion", 4),
    ("thrust_margin", 1),
]


def random_batch(n: int, substeps: int, seed: int, faults=None):
    dyn = VehicleDynamics(robots.path("paper_uav"))
    rng = np.random.default_rng(seed)
    eta0, v0 = rng.normal(size=(n, 6)) * 0.3, rng.normal(size=(n, 6)) * 0.5
    params = [
        PlantParams(
            D_lin=tuple(rng.uniform(0, 1, 6)),
            D_quad=tuple(rng.uniform(0, 0.5, 6)),
            disturbance_scale=[1.0, 0.0, 2.5][i % 3],
            substeps=substeps,
        )
        for i in range(n)
    ]
    refs = [oracle.RigidBodyPlant(dyn, p, eta0[i], v0[i]) for i, p in enumerate(params)]
    return dyn, rng, refs, PlantBatch(dyn, params, eta0, v0, faults=faults)


@pytest.mark.parametrize("substeps", [1, 3])
@pytest.mark.parametrize("n", [1, 7])
def test_the_core_plant_is_the_oracle_bit_for_bit(n, substeps):
    """300 steps under random held inputs: the same stages, forces and ABA in the same order, the same bits."""
    dyn, rng, refs, batch = random_batch(n, substeps, n * 10 + substeps)
    for k in range(300):
        tau = rng.normal(size=(n, 6))
        tau[:, 2] += 49.05
        ext = rng.normal(size=(n, 6)) * 0.1
        for i, r in enumerate(refs):
            r.set_input(tau[i], ext[i])
            r.step(k * 1e-3, 1e-3)
        batch.tau_q[:], batch.extra_q[:] = tau[:, PERM].T, ext[:, PERM].T
        assert batch.step(k * 1e-3, 1e-3) == -1
    for name in ("q", "v", "a"):
        np.testing.assert_array_equal(getattr(batch, name), np.array([getattr(r, name) for r in refs]).T, name)


def test_the_rows_and_a_fault_are_the_oracles():
    """Bound to rows: ``tau`` held with its faulty axis scaled over [start, stop), ``tau_ext``; the outputs
    the oracle's state in eta order, ``tau_dist`` its disturbance, the quaternion of its angles."""
    n = 3
    fault = (2, 0.3, 0.004, 0.009)  # UAV 2's z force at 30 % over [4, 9) ms
    dyn, rng, refs, batch = random_batch(n, 1, 3, [(-1, 1.0, 0.0, 0.0), fault, (-1, 1.0, 0.0, 0.0)])
    inputs, outputs = np.zeros((n, 12)), np.full((n, 46), np.nan)
    batch.bind(inputs, outputs, LAYOUT_IN, LAYOUT_OUT)
    at = {}
    k0 = 0
    for name, size in LAYOUT_OUT:
        at[name] = slice(k0, k0 + size)
        k0 += size
    for k in range(15):
        t = k * 1e-3
        inputs[:] = rng.normal(size=inputs.shape) * np.array([5.0] * 6 + [0.1] * 6)
        for i, r in enumerate(refs):
            tau = inputs[i, :6].copy()
            if i == 1 and fault[2] <= t < fault[3]:
                tau[2] *= fault[1]
            r.set_input(tau, inputs[i, 6:])
            r.step(t, 1e-3)
        assert batch.core.step(t, 1e-3) == -1
        for i, r in enumerate(refs):
            np.testing.assert_array_equal(outputs[i, at["eta"]], r.eta)
            np.testing.assert_array_equal(outputs[i, at["eta_dot"]], r.eta_dot)
            np.testing.assert_array_equal(outputs[i, at["eta_ddot"]], r.eta_ddot)
            np.testing.assert_allclose(outputs[i, at["tau_dist"]], r.disturbance(t + 1e-3), rtol=0, atol=1e-14)
            np.testing.assert_array_equal(outputs[i, at["position"]], r.eta[:3])
            x, y, z, w = outputs[i, at["quaternion"]]
            R = np.array(
                [
                    [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                    [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                    [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
                ]
            )
            phi, theta, psi = r.eta[3:]
            Rz = np.array([[np.cos(psi), -np.sin(psi), 0], [np.sin(psi), np.cos(psi), 0], [0, 0, 1]])
            Ry = np.array([[np.cos(theta), 0, np.sin(theta)], [0, 1, 0], [-np.sin(theta), 0, np.cos(theta)]])
            Rx = np.array([[1, 0, 0], [0, np.cos(phi), -np.sin(phi)], [0, np.sin(phi), np.cos(phi)]])
            np.testing.assert_allclose(R, Rz @ Ry @ Rx, atol=1e-14)
        expected = inputs[:, :6].copy()
        if fault[2] <= t < fault[3]:
            expected[1, 2] *= fault[1]
        np.testing.assert_array_equal(outputs[:, at["tau_applied"]], expected)
        assert not outputs[:, at["saturated"]].any()


def test_the_disturbance_is_the_papers():
    for t in (0.0, 0.37, 12.345, 29.999):
        np.testing.assert_allclose(paper_disturbance(t, 2.0), oracle.paper_disturbance(t, 2.0), rtol=0, atol=1e-15)


def test_a_batch_names_the_body_that_left_the_model():
    """After a batch's step, the first body near the Euler singularity stops the run named as itself
    (before any non-finite one), then the first non-finite body, with its state before and after."""
    members = [PlantComponent(f"plant_{i}") for i in range(1, 4)]
    dyn = members[0].dynamics

    def batch(eta0, eta_dot0):
        return PlantBatch(dyn, [PlantParams()] * 3, np.array(eta0, float), np.array(eta_dot0, float))

    still = [[0.0] * 6] * 3
    near = np.pi / 2 - 0.049  # inside the 0.05 rad margin
    pb = batch([[0.0] * 6, [0, 0, 0, 0, near, 0], [0.0] * 6], [[0.0] * 6, [0.0] * 6, [np.nan] + [0.0] * 5])
    with pytest.raises(EulerSingularityError) as e:
        raise_if_failed(pb, members, pb.step(0.0, 1e-3), 0.0, 1e-3)
    assert e.value.failed_member is members[1]
    pb = batch(still, [[0.0] * 6, [0.0] * 6, [0.0, np.inf] + [0.0] * 4])
    with pytest.raises(FloatingPointError, match="state went non-finite in the step from t = 0 s") as f:
        raise_if_failed(pb, members, pb.step(0.0, 1e-3), 0.0, 1e-3)
    assert f.value.failed_member is members[2] and "before it eta = [0.0, 0.0" in str(f.value)
    pb = batch(still, still)
    assert pb.step(0.0, 1e-3) == -1  # nothing wrong


def test_bad_rows_are_refused_by_name():
    dyn, _, _, batch = random_batch(2, 1, 0)
    with pytest.raises(ValueError, match="outputs: must be a float64 array"):
        batch.bind(np.zeros((2, 12)), np.zeros((2, 46), np.float32), LAYOUT_IN, LAYOUT_OUT)
    with pytest.raises(ValueError, match=r"inputs: must be \(2, >= 1\)"):
        batch.bind(np.zeros((3, 12)), np.zeros((2, 46)), LAYOUT_IN, LAYOUT_OUT)
    with pytest.raises(ValueError, match="an output column is outside the rows"):
        batch.bind(np.zeros((2, 12)), np.zeros((2, 30)), LAYOUT_IN, LAYOUT_OUT)
    with pytest.raises(ValueError, match=r"a plant's rows lack \['tau_ext'\]"):
        batch.bind(np.zeros((2, 12)), np.zeros((2, 46)), LAYOUT_IN[:1], LAYOUT_OUT)
    with pytest.raises(RuntimeError, match="bind its rows first"):
        batch.core.hold(0.0)

"""The cascade of docs/control-law.md §9 transcribed plainly: the attitude loop (Lee, Leok and McClamroch,
*Geometric tracking control of a quadrotor UAV on SE(3)*, CDC 2010, eqs. 11-16) in numpy and the rotors'
bounded allocation by scipy's ``lsq_linear`` (method ``"bvls"``). The oracle the compiled core's
cascade (cosim/compiled_core/cascade.hpp) and allocation (allocation.hpp) are held to.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
import pinocchio as pin
from scipy.optimize import lsq_linear

from cosim.vehicle.dynamics import PERM, VehicleDynamics
from cosim.vehicle.urdf import rpy_matrix

E3 = np.array([0.0, 0.0, 1.0])


def body_jacobian(dynamics: VehicleDynamics, eta: np.ndarray) -> np.ndarray:
    """``J`` (6, 6) with ``[v_body; omega_body] = J eta'``: Pinocchio's LOCAL joint Jacobian of the body."""
    q = eta[PERM]
    pin.computeJointJacobians(dynamics.model, dynamics.data, q)
    return pin.getJointJacobian(dynamics.model, dynamics.data, dynamics.body_joint, pin.ReferenceFrame.LOCAL)[:, PERM]


def hat(v: np.ndarray) -> np.ndarray:
    """The skew matrix (3, 3) of ``v`` (3,): ``hat(v) @ x == cross(v, x)``."""
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def vee(S: np.ndarray) -> np.ndarray:
    """The vector (3,) of a skew matrix (3, 3); inverse of :func:`hat`."""
    return np.array([S[2, 1], S[0, 2], S[1, 0]])


def euler_zyx(R: np.ndarray) -> np.ndarray:
    """ZYX Euler angles ``(phi, theta, psi)`` (3,) of a rotation (3, 3), inverse of
    :func:`cosim.vehicle.urdf.rpy_matrix` (``R = Rz(psi) Ry(theta) Rx(phi)``)."""
    return np.array(
        [np.arctan2(R[2, 1], R[2, 2]), -np.arcsin(np.clip(R[2, 0], -1.0, 1.0)), np.arctan2(R[1, 0], R[0, 0])]
    )


def thrust_axis(F_d: np.ndarray, max_tilt: float) -> tuple[np.ndarray, bool]:
    """Desired thrust axis ``b3_d`` (3,) of the world force ``F_d`` (3,), its tilt from the vertical
    limited to ``max_tilt`` [rad]; and whether the limit acted (a force pointing down, or too far
    sideways, cannot be given by an upright thrust)."""
    n = float(np.linalg.norm(F_d))
    if n < 1e-12:
        return E3.copy(), True
    b3 = F_d / n
    tilt = np.arccos(np.clip(b3[2], -1.0, 1.0))
    if tilt <= max_tilt:
        return b3, False
    horiz = np.hypot(b3[0], b3[1])
    d = b3[:2] / horiz if horiz > 1e-12 else np.array([1.0, 0.0])
    return np.array([np.sin(max_tilt) * d[0], np.sin(max_tilt) * d[1], np.cos(max_tilt)]), True


def desired_attitude(b3_d: np.ndarray, R: np.ndarray) -> np.ndarray:
    """``R_d`` (3, 3) with thrust axis ``b3_d`` that keeps the current heading: ``b1_d`` is the current
    body y axis crossed with ``b3_d`` (Lee et al.'s ``b1_d`` taken from ``R``), so ``R_d = R`` whenever
    ``b3_d`` is ``R``'s thrust axis and ``R_d`` differs from ``R`` by a rotation about an axis
    normal to the thrust axis only (the yaw stays the law's)."""
    b1 = np.cross(R[:, 1], b3_d)
    n = np.linalg.norm(b1)
    if n < 1e-9:  # b3_d along the body y axis (a 90 degree tilt): the body x axis instead
        b1 = R[:, 0] - (R[:, 0] @ b3_d) * b3_d
        n = np.linalg.norm(b1)
    b1 /= n
    return np.column_stack([b1, np.cross(b3_d, b1), b3_d])


def attitude_errors(
    R: np.ndarray, R_d: np.ndarray, Omega: np.ndarray, Omega_d: np.ndarray
) -> tuple[np.ndarray, np.ndarray, float]:
    """Lee et al.'s ``e_R``, ``e_Omega`` (3,) (eqs. 11, 12) and the attitude error function
    ``Psi = tr(I - R_d^T R) / 2`` (0 aligned, 2 upside down)."""
    e_R = 0.5 * vee(R_d.T @ R - R.T @ R_d)
    e_Omega = Omega - R.T @ R_d @ Omega_d
    return e_R, e_Omega, 0.5 * float(np.trace(np.eye(3) - R_d.T @ R))


def body_torque(
    J: np.ndarray, e_R: np.ndarray, e_Omega: np.ndarray, Omega: np.ndarray, omega_n: float, damping: float
) -> np.ndarray:
    """``m = -J (omega_n^2 e_R + 2 damping omega_n e_Omega) + Omega x J Omega`` (3,) (Lee et al. eq. 16
    with ``k_R = omega_n^2 J``, ``k_Omega = 2 damping omega_n J``; the feed-forward of ``Omega_d'`` left out:
    small-angle, each axis is ``J x'' = -J (omega_n^2 x + 2 damping omega_n x')``)."""
    return -J @ (omega_n**2 * e_R + 2.0 * damping * omega_n * e_Omega) + np.cross(Omega, J @ Omega)


class Command(NamedTuple):
    """One step of the attitude loop."""

    tau: np.ndarray  # (6,) generalized force for the plant, J_b^T w
    wrench: np.ndarray  # (6,) body wrench [0, 0, f, m] at the root link origin
    R_d: np.ndarray  # (3, 3) desired attitude
    Psi: float  # attitude error function tr(I - R_d^T R) / 2
    tilt_limited: bool  # the desired thrust axis was limited to max_tilt


def command_from_rate(
    tau_law: np.ndarray,
    eta: np.ndarray,
    Omega: np.ndarray,
    J_b: np.ndarray,
    J: np.ndarray,
    omega_n: float,
    damping: float,
    max_tilt: float,
    R_d_prev: np.ndarray | None = None,
    h: float = 0.0,
) -> Command:
    """The cascade's generalized force from the law's ``tau_law`` (6,) at the state ``eta`` (6,), body
    rate ``Omega`` (3,); ``J_b`` (6, 6) the body Jacobian (twist = ``J_b eta'``), ``J`` (3, 3) the
    inertia about the root link origin in the body frame. ``R_d_prev``: the desired attitude one step
    ``h`` earlier, for the desired body rate ``Omega_d = vee(R_d_prev^T R_d - R_d^T R_d_prev) / (2 h)``
    (none: ``Omega_d = 0``)."""
    R = rpy_matrix(eta[3:6])
    b3_d, limited = thrust_axis(tau_law[0:3], max_tilt)
    R_d = desired_attitude(b3_d, R)
    Omega_d = vee(R_d_prev.T @ R_d - R_d.T @ R_d_prev) / (2.0 * h) if R_d_prev is not None else np.zeros(3)
    e_R, e_Omega, Psi = attitude_errors(R, R_d, Omega, Omega_d)
    m = body_torque(J, e_R, e_Omega, Omega, omega_n, damping)
    f = float(tau_law[0:3] @ R[:, 2])
    # the body yaw torque whose generalized yaw force is the law's, J_b[5, 5] m_z = tau_law[5]; the
    # projections of the roll and pitch torques on psi (J_b[3:5, 5]) are left to the law's observer:
    # cancelling them would ask a multirotor's weak yaw torque (its rotors' drag) for as much as roll
    # and pitch get
    w = np.array([0.0, 0.0, f, m[0], m[1], tau_law[5] / J_b[5, 5]])
    return Command(J_b.T @ w, w, R_d, Psi, limited)


def command(tau_law, eta, eta_dot, dynamics, J, omega_n, damping, max_tilt, R_d_prev=None, h=0.0) -> Command:
    """:func:`command_from_rate` with the body rate from ``eta_dot`` (6,) through Pinocchio's Jacobian."""
    J_b = body_jacobian(dynamics, eta)
    return command_from_rate(tau_law, eta, (J_b @ eta_dot)[3:6], J_b, J, omega_n, damping, max_tilt, R_d_prev, h)


@dataclass(frozen=True)
class Allocation:
    """Result of :func:`allocate`."""

    thrusts: np.ndarray  # (n,) [N], within [thrust_min, thrust_max]
    wrench: np.ndarray  # (6,) achieved body wrench A @ thrusts
    residual: float  # ||A f - w_desired|| [N, N m mixed]
    saturated: np.ndarray  # (n,) bool, rotor at a bound
    feasible: bool  # the desired wrench was reproduced (residual <= tol)


def allocate(
    A: np.ndarray,
    wrench: np.ndarray,
    thrust_max: np.ndarray,
    thrust_min: np.ndarray | float = 0.0,
    tol: float = 1e-8,
    weights: np.ndarray | None = None,
) -> Allocation:
    """Thrusts that best reproduce ``wrench`` (6,) within bounds: ``min ||A f - w||``, bounded least squares.

    ``feasible`` is False when the wrench is outside what the rotors can produce (the paper's
    Remark 6: the predefined-time gain asking for more than the airframe has); ``saturated``
    says which rotors sit at a limit. ``weights`` (6,): minimise ``||diag(weights) (A f - w)||``
    instead (the same solution wherever the wrench is feasible and ``A`` has full row rank on it).
    """
    A = np.asarray(A, dtype=float)
    w = np.asarray(wrench, dtype=float)
    hi = np.broadcast_to(np.asarray(thrust_max, dtype=float), (A.shape[1],))
    lo = np.broadcast_to(np.asarray(thrust_min, dtype=float), (A.shape[1],))
    if weights is not None:  # the exact solution, where it is within the bounds, needs no search
        f, *_ = np.linalg.lstsq(A, w, rcond=None)
        if np.all(f >= lo) and np.all(f <= hi):
            achieved = A @ f
            residual = float(np.linalg.norm(achieved - w))
            if residual <= tol * max(1.0, float(np.linalg.norm(w))):
                span = hi - lo
                return Allocation(f, achieved, residual, (f <= lo + 1e-9 * span) | (f >= hi - 1e-9 * span), True)
    Wt = np.ones(6) if weights is None else np.asarray(weights, dtype=float)
    res = lsq_linear(Wt[:, None] * A, Wt * w, bounds=(lo, hi), method="bvls", tol=1e-12)
    f = np.clip(res.x, lo, hi)
    achieved = A @ f
    residual = float(np.linalg.norm(achieved - w))
    span = hi - lo
    saturated = (f <= lo + 1e-9 * span) | (f >= hi - 1e-9 * span)
    return Allocation(f, achieved, residual, saturated, residual <= tol * max(1.0, float(np.linalg.norm(w))))

"""Rotor allocation: body wrench <-> rotor thrusts, with thrust limits (docs/architecture.md).

Each rotor ``j`` pushes with thrust ``f_j`` along its unit axis ``a_j`` at position ``p_j`` (body
frame) and reacts with torque ``-d_j k_m,j f_j a_j`` (``d_j = +1`` spins about ``+a_j``). The body
wrench at the root link origin is ``w = A f`` with column ``A[:, j] = [a_j; p_j x a_j - d_j k_m,j a_j]``.
A generalized force in eta coordinates is ``tau = J^T w`` with ``J`` from
:meth:`cosim.vehicle.dynamics.VehicleDynamics.body_jacobian`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import compiled_core
from .urdf import RotorSpec


def allocation_matrix(rotors: list[RotorSpec]) -> np.ndarray:
    """``A`` (6, n_rotors) mapping thrusts [N] to the body wrench ``[F; tau]`` [N, N m]."""
    if not rotors:
        raise ValueError("allocation needs at least one rotor (the URDF declares no <cosim_rotor>)")
    cols = []
    for r in rotors:
        a = r.axis / np.linalg.norm(r.axis)
        cols.append(np.concatenate([a, np.cross(r.position, a) - r.direction * r.torque_coefficient * a]))
    return np.column_stack(cols)


def actuation_class(A: np.ndarray, tol: float = 1e-9) -> str:
    """What rotors with allocation ``A`` (6, n) can fly: ``"full"`` (rank 6, any wrench: the law's
    force directly), ``"thrust_torque"`` (a force along body z and every body torque, as a quadrotor:
    the cascade with an attitude loop), or ``"none"`` (neither)."""
    scale = max(1.0, float(np.abs(A).max()))
    if np.linalg.matrix_rank(A, tol * scale) == 6:
        return "full"
    if np.abs(A[0:2]).max() <= tol * scale and np.linalg.matrix_rank(A[2:6], tol * scale) == 4:
        return "thrust_torque"
    return "none"


#: the cascade's priorities when the rotors saturate (multiples of each axis's capacity share):
#: the collective thrust first (the law's position channel), then roll and pitch torque (the thrust
#: axis), then yaw torque; the in-plane forces no multirotor gives keep weight 1
PRIORITY = np.array([1.0, 1.0, 10.0, 1.0, 1.0, 0.1])


def axis_weights(A: np.ndarray, thrust_max: np.ndarray) -> np.ndarray:
    """Per wrench axis (6,), :data:`PRIORITY` over the most the rotors can give on the axis,
    ``sum_j |A_kj| f_max,j`` (a capacity of 0 counts as 1): the allocation's residual weighed as a share
    of each axis's capacity (unweighted, a Crazyflie's 1e-4 N m torques would count for nothing
    against its 0.3 N thrust), and a saturated multirotor keeps its thrust before its torques."""
    cap = np.abs(A) @ np.asarray(thrust_max, dtype=float)
    return PRIORITY / np.where(cap > 0, cap, 1.0)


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
    """Thrusts that best reproduce ``wrench`` (6,) within bounds: ``min ||A f - w||``, bounded least squares
    (the compiled core's, cosim/compiled_core/allocation.hpp, the one the plant steps with).

    ``feasible`` is False when the wrench is outside what the rotors can produce (the paper's
    Remark 6: the predefined-time gain asking for more than the airframe has); ``saturated``
    says which rotors sit at a limit. ``weights`` (6,): minimise ``||diag(weights) (A f - w)||``
    instead (the same solution wherever the wrench is feasible and ``A`` has full row rank on it).
    """
    A = np.asarray(A, dtype=float)
    hi = np.broadcast_to(np.asarray(thrust_max, dtype=float), (A.shape[1],))
    lo = np.broadcast_to(np.asarray(thrust_min, dtype=float), (A.shape[1],))
    f, achieved, residual, saturated, feasible = compiled_core.core().allocate(
        A, np.asarray(wrench, dtype=float), lo, hi, None if weights is None else np.asarray(weights, float), tol
    )
    return Allocation(np.asarray(f), np.asarray(achieved), float(residual), np.asarray(saturated, bool), bool(feasible))

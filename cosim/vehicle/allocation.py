"""Rotor allocation: body wrench <-> rotor thrusts, with thrust limits (docs/architecture.md).

Each rotor ``j`` pushes with thrust ``f_j`` along its unit axis ``a_j`` at position ``p_j`` (body
frame) and reacts with torque ``-d_j k_m,j f_j a_j`` (``d_j = +1`` spins about ``+a_j``). The body
wrench at the root link origin is ``w = A f`` with column ``A[:, j] = [a_j; p_j x a_j - d_j k_m,j a_j]``.
A generalized force in eta coordinates is ``tau = J^T w`` with ``J`` from
:meth:`cosim.dynamics.VehicleDynamics.body_jacobian`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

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
) -> Allocation:
    """Thrusts that best reproduce ``wrench`` (6,) within bounds: ``min ||A f - w||``, bounded least squares.

    ``feasible`` is False when the wrench is outside what the rotors can produce (the paper's
    Remark 6: the predefined-time gain asking for more than the airframe has); ``saturated``
    says which rotors sit at a limit.
    """
    from scipy.optimize import lsq_linear  # imported here: 0.25 s of start-up the plain runs don't need

    A = np.asarray(A, dtype=float)
    w = np.asarray(wrench, dtype=float)
    hi = np.broadcast_to(np.asarray(thrust_max, dtype=float), (A.shape[1],))
    lo = np.broadcast_to(np.asarray(thrust_min, dtype=float), (A.shape[1],))
    res = lsq_linear(A, w, bounds=(lo, hi), method="bvls", tol=1e-12)
    f = np.clip(res.x, lo, hi)
    achieved = A @ f
    residual = float(np.linalg.norm(achieved - w))
    span = hi - lo
    saturated = (f <= lo + 1e-9 * span) | (f >= hi - 1e-9 * span)
    return Allocation(f, achieved, residual, saturated, residual <= tol * max(1.0, float(np.linalg.norm(w))))

"""The plant of one UAV transcribed plainly (docs/control-law.md §1, paper eq. 3): Pinocchio's ABA through
its Python bindings, the drag and the paper's disturbance in numpy, classic RK4. The oracle the compiled
core's plant step (cosim/compiled_core/plant_batch.hpp) is held to.

    M(eta) eta'' = tau - C(eta, eta') eta' - Z(eta') - G(eta) - tau_dist(t)

The state is kept in Pinocchio's joint order (``q = eta[PERM]``); the API speaks eta order.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from cosim.vehicle.dynamics import PERM, VehicleDynamics
from cosim.vehicle.plant import PlantParams


def paper_disturbance(t: float, scale: float | np.ndarray = 1.0) -> np.ndarray:
    """The paper's Section 5 disturbance ``tau_dist(t)`` (6,), eta order, the operator between ``sin(t)``
    and ``cos(0.2 t)`` taken as a minus (docs/control-law.md §1, [choice])."""
    t = float(t)
    base = np.array(
        [
            np.sin(t) - np.cos(0.2 * t) + np.cos(5 * t),
            np.cos(1.2 * t) + np.sin(t),
            np.sin(0.9 * t) + np.cos(0.5 * t),
            np.cos(0.3 * t) + np.sin(t),
            np.sin(3 * t) + np.cos(6 * t),
            np.cos(5 * t) + np.sin(0.9 * t),
        ]
    )
    return scale * base


def paper_disturbance_q(t: float, scale) -> np.ndarray:
    """:func:`paper_disturbance` in Pinocchio's order."""
    return paper_disturbance(t, np.asarray(scale))[PERM]


def drag(eta_dot: np.ndarray, D_lin: np.ndarray, D_quad: np.ndarray) -> np.ndarray:
    """Model uncertainty ``Z = D_lin eta' + D_quad |eta'| eta'`` (element-wise, [choice] of §1)."""
    return D_lin * eta_dot + D_quad * np.abs(eta_dot) * eta_dot


class RigidBodyPlant:
    """RK4 integration of one vehicle under a held generalized force ``tau`` and a held external
    disturbance force ``extra`` (e.g. a gust from another component, added to ``tau_dist``).
    """

    def __init__(
        self, dynamics: VehicleDynamics, params: PlantParams, eta0: np.ndarray, eta_dot0: np.ndarray, t0: float = 0.0
    ):
        self.dyn = dynamics
        self.params = params
        self._model, self._data = dynamics.model, dynamics.data
        D_lin, D_quad = params.drag_coefficients()
        self._D_lin, self._D_quad = D_lin[PERM], D_quad[PERM]
        self._dist = params.disturbance_axes()
        self.q = np.asarray(eta0, dtype=float)[PERM].copy()
        self.v = np.asarray(eta_dot0, dtype=float)[PERM].copy()
        self.tau_q = np.zeros(6)  # held input, q order
        self.extra_q = np.zeros(6)  # held external disturbance, q order
        self.update_acceleration(t0)

    def disturbance(self, t: float) -> np.ndarray:
        """``tau_dist(t)`` (6,) eta order, including the held external part."""
        return paper_disturbance(t, np.asarray(self._dist)) + self.extra_q[PERM]

    def _accel(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        d_q = paper_disturbance_q(t, self._dist) if self.params.disturbance_scale else 0.0
        f = self.tau_q - drag(v, self._D_lin, self._D_quad) - d_q - self.extra_q
        return pin.aba(self._model, self._data, q, v, f, pin.Convention.WORLD)

    def update_acceleration(self, t: float) -> None:
        """Recompute ``eta''`` at ``t`` for the current state and held inputs."""
        self.a = self._accel(t, self.q, self.v)

    def set_input(self, tau: np.ndarray, extra: np.ndarray | None = None) -> None:
        """Hold ``tau`` (6,) eta order (and an extra disturbance force) over the next step."""
        self.tau_q[:] = tau[PERM]
        if extra is not None:
            self.extra_q[:] = extra[PERM]

    def step(self, t: float, h: float) -> None:
        """Advance ``[t, t + h]`` with ``substeps`` classic RK4 steps."""
        n = self.params.substeps
        dt = h / n
        q, v = self.q, self.v
        for k in range(n):
            tk = t + k * dt
            a1 = self._accel(tk, q, v)
            q2, v2 = q + 0.5 * dt * v, v + 0.5 * dt * a1
            a2 = self._accel(tk + 0.5 * dt, q2, v2)
            q3, v3 = q + 0.5 * dt * v2, v + 0.5 * dt * a2
            a3 = self._accel(tk + 0.5 * dt, q3, v3)
            q4, v4 = q + dt * v3, v + dt * a3
            a4 = self._accel(tk + dt, q4, v4)
            q = q + (dt / 6.0) * (v + 2.0 * v2 + 2.0 * v3 + v4)
            v = v + (dt / 6.0) * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
        self.q, self.v = q, v
        self.update_acceleration(t + h)  # under the held input

    @property
    def eta(self) -> np.ndarray:
        return self.q[PERM]

    @property
    def eta_dot(self) -> np.ndarray:
        return self.v[PERM]

    @property
    def eta_ddot(self) -> np.ndarray:
        return self.a[PERM]

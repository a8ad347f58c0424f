"""Plant of one UAV (docs/control-law.md §1, paper eq. 3): Pinocchio dynamics, drag, disturbance, RK4.

    M(eta) eta'' = tau - C(eta, eta') eta' - Z(eta') - G(eta) - tau_dist(t)

The state is kept in Pinocchio's joint order (``q = eta[PERM]``) so that each RK4 stage is one
``aba`` call with no reordering; the API speaks eta order.

:class:`RigidBodyPlant` is the readable reference for one body. :class:`PlantBatch` integrates
``n`` bodies of one model together, each RK4 stage one ``pin.abaInParallel`` call (or the whole step one
C++ call where the compiled step is built, :mod:`cosim.vehicle.compiled`), and is bit-for-bit the
same: both use ABA in Pinocchio's WORLD convention (the one ``abaInParallel`` implements; the
bindings' default LOCAL convention differs from it by about 2e-12), and every other operation is
element-wise, so a column of the batch sees exactly the arithmetic of one reference body.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
import pinocchio as pin

from ..kernel_cache import njit
from . import compiled
from .dynamics import PERM, VehicleDynamics

#: Paper scenario drag (docs/control-law.md §8), eta order.
PAPER_D_LIN = (1.0, 1.0, 1.0, 0.05, 0.05, 0.05)
PAPER_D_QUAD = (0.5, 0.5, 0.5, 0.02, 0.02, 0.02)


@lru_cache(maxsize=16)
def paper_disturbance_q(t: float, scale: float | tuple[float, ...]) -> np.ndarray:
    """``paper_disturbance`` in Pinocchio order, memoised: every UAV of a platoon asks for the same
    few times per step. Read-only (shared between callers)."""
    d = paper_disturbance(t, np.asarray(scale) if isinstance(scale, tuple) else scale)[PERM]
    d.flags.writeable = False
    return d


def paper_disturbance(t: float, scale: float | np.ndarray = 1.0) -> np.ndarray:
    """The paper's Section 5 disturbance ``tau_dist(t)`` (6,), eta order [N, N m]; ``scale`` a number or
    one per axis (6,): ``scale`` times :func:`disturbance_base`."""
    return scale * disturbance_base(float(t))


@njit(cache=True)
def disturbance_base(t: float) -> np.ndarray:
    """``tau_dist(t)`` of unit amplitude (6,), eta order. Compiled so that the plant batch evaluates it at its
    RK4 stage times in one call (:func:`_stage_disturbances`); numba's ``sin`` and ``cos`` are libm's, as
    numpy's and ``math``'s are here.

    The operator between ``sin(t)`` and ``cos(0.2 t)`` is lost in the paper's text; a minus is
    taken (docs/control-law.md §1, [choice]).
    """
    return np.array(
        [
            np.sin(t) - np.cos(0.2 * t) + np.cos(5 * t),
            np.cos(1.2 * t) + np.sin(t),
            np.sin(0.9 * t) + np.cos(0.5 * t),
            np.cos(0.3 * t) + np.sin(t),
            np.sin(3 * t) + np.cos(6 * t),
            np.cos(5 * t) + np.sin(0.9 * t),
        ]
    )


@njit(cache=True)
def _stage_disturbances(t, h, substeps, base):  # pragma: no cover (compiled)
    """``base`` (3 substeps + 1, 6): the unscaled disturbance in q order at each RK4 substep's stage times
    ``tk``, ``tk + dt / 2``, ``tk + dt`` and at ``t + h``, the times :meth:`PlantBatch.step` asks for
    (the same arithmetic for the times)."""
    dt = h / substeps
    for k in range(substeps):
        tk = t + k * dt
        _q_row(base, 3 * k, tk)
        _q_row(base, 3 * k + 1, tk + 0.5 * dt)
        _q_row(base, 3 * k + 2, tk + dt)
    _q_row(base, 3 * substeps, t + h)


@njit(cache=True)
def _q_row(base, i, t):  # pragma: no cover (compiled)
    d = disturbance_base(t)
    for r in range(6):
        base[i, r] = d[PERM[r]]


def drag(eta_dot: np.ndarray, D_lin: np.ndarray, D_quad: np.ndarray) -> np.ndarray:
    """Model uncertainty ``Z = D_lin eta' + D_quad |eta'| eta'`` (element-wise, [choice] of §1)."""
    return D_lin * eta_dot + D_quad * np.abs(eta_dot) * eta_dot


@dataclass(frozen=True)
class PlantParams:
    """Plant-side parameters; the controller knows none of them."""

    D_lin: tuple[float, ...] = PAPER_D_LIN
    D_quad: tuple[float, ...] = PAPER_D_QUAD
    disturbance_scale: float = 1.0
    substeps: int = 1  # RK4 steps per macro step
    #: per axis (eta order), the factor on D_lin, D_quad and the disturbance: a vehicle's own scale
    #: against the one the values are stated for (1: as given)
    axis_scale: tuple[float, ...] = (1.0,) * 6

    def drag_coefficients(self) -> tuple[np.ndarray, np.ndarray]:
        """``(D_lin, D_quad)`` (6,) eta order, at the vehicle's scale."""
        k = np.asarray(self.axis_scale, dtype=float)
        return np.asarray(self.D_lin, dtype=float) * k, np.asarray(self.D_quad, dtype=float) * k

    def disturbance_axes(self) -> np.ndarray:
        """The disturbance's amplitude per axis (6,) eta order: ``disturbance_scale`` at the vehicle's scale."""
        return self.disturbance_scale * np.asarray(self.axis_scale, dtype=float)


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
        self._dist = tuple(params.disturbance_axes().tolist())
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


@njit(cache=True)
def _forces(tau, v, D_lin, D_quad, base, scale, extra, out):  # pragma: no cover (compiled)
    """``out = tau - drag(v) - tau_dist - extra``, (6, n), in the reference's operation order;
    ``tau_dist`` of body ``j`` is ``scale[:, j] * base`` (``base``: the unscaled disturbance, q order),
    or nothing at all where the scale is 0 (as the reference skips it)."""
    for j in range(v.shape[1]):
        for r in range(6):
            s = scale[r, j]
            x = v[r, j]
            f = tau[r, j] - (D_lin[r, j] * x + D_quad[r, j] * abs(x) * x)
            if s != 0.0:
                f = f - s * base[r]
            out[r, j] = f - extra[r, j]


@njit(cache=True)
def _half(q, v, dq, dv, c, q_out, v_out):  # pragma: no cover (compiled)
    """``q_out = q + c dq``, ``v_out = v + c dv`` (an RK4 stage point; ``c`` is ``0.5 dt`` or ``dt``)."""
    for j in range(q.shape[1]):
        for r in range(6):
            q_out[r, j] = q[r, j] + c * dq[r, j]
            v_out[r, j] = v[r, j] + c * dv[r, j]


@njit(cache=True)
def _combine(q, v, v2, v3, v4, a1, a2, a3, a4, c, q_out, v_out):  # pragma: no cover (compiled)
    """``q + c (v + 2 v2 + 2 v3 + v4)``, ``v + c (a1 + 2 a2 + 2 a3 + a4)`` with ``c = dt / 6``."""
    for j in range(q.shape[1]):
        for r in range(6):
            q_out[r, j] = q[r, j] + c * (v[r, j] + 2.0 * v2[r, j] + 2.0 * v3[r, j] + v4[r, j])
            v_out[r, j] = v[r, j] + c * (a1[r, j] + 2.0 * a2[r, j] + 2.0 * a3[r, j] + a4[r, j])


class PlantBatch:
    """``n`` bodies of one vehicle model under held inputs, integrated together (RK4, ``substeps``).

    State and inputs are (6, n) Fortran-ordered arrays in Pinocchio's order (column ``i`` is body
    ``i``), the layout ``pin.abaInParallel`` takes; the element-wise RK4 arithmetic is compiled
    (numba, in the reference's operation order, no fast-math). Per-body parameters (drag,
    disturbance scale) are columns; the model is shared. Bit-identical to ``n``
    :class:`RigidBodyPlant` s (tests/test_fast_paths.py).
    """

    def __init__(
        self,
        dynamics: VehicleDynamics,
        params: list[PlantParams],
        eta0: np.ndarray,
        eta_dot0: np.ndarray,
        t0: float = 0.0,
        use_compiled: bool = True,
    ):
        n = len(params)
        if len({p.substeps for p in params}) != 1:
            raise ValueError("a plant batch needs one substeps value for all its bodies")
        self.n, self.substeps = n, params[0].substeps
        self._pool = pin.ModelPool(dynamics.model, 1)
        #: the C++ step (cosim/vehicle/compiled.py) where built and ``use_compiled`` allows, else None
        self._cpp = compiled.models([dynamics]) if use_compiled else None
        self._base = np.empty((3 * self.substeps + 1, 6))  # the disturbance at its stage times

        def F(a) -> np.ndarray:
            return np.asfortranarray(a, dtype=float)

        self.D_lin = F(np.array([p.drag_coefficients()[0][PERM] for p in params]).T)
        self.D_quad = F(np.array([p.drag_coefficients()[1][PERM] for p in params]).T)
        self.scale = F(np.array([p.disturbance_axes()[PERM] for p in params]).T)  # (6, n)
        self.q = F(np.asarray(eta0, float)[:, PERM].T)  # (6, n)
        self.v = F(np.asarray(eta_dot0, float)[:, PERM].T)
        self.tau_q = F(np.zeros((6, n)))
        self.extra_q = F(np.zeros((6, n)))
        self.a = F(np.zeros((6, n)))
        self._f = F(np.zeros((6, n)))
        self._work = [F(np.zeros((6, n))) for _ in range(10)]
        self.update_acceleration(t0)

    def _accel(self, t: float, q: np.ndarray, v: np.ndarray, out: np.ndarray) -> None:
        # paper_disturbance(t, s) is s * base element by element: the reference's numbers exactly
        _forces(self.tau_q, v, self.D_lin, self.D_quad, paper_disturbance_q(t, 1.0), self.scale, self.extra_q, self._f)
        pin.abaInParallel(1, self._pool, q, v, self._f, out)

    def update_acceleration(self, t: float) -> None:
        self._accel(t, self.q, self.v, self.a)
        #: the unscaled disturbance (6,) q order at the bodies' time, until the next step
        self.base_now = paper_disturbance_q(t, 1.0)

    def step(self, t: float, h: float) -> None:
        """Advance every body over ``[t, t + h]``: the reference's RK4, column by column."""
        if self._cpp is not None:
            self._step_compiled(t, h)
            return
        n = self.substeps
        dt = h / n
        a1, a2, a3, a4, q2, v2, q3, v3, q4, v4 = self._work
        q, v = self.q, self.v
        for k in range(n):
            tk = t + k * dt
            self._accel(tk, q, v, a1)
            _half(q, v, v, a1, 0.5 * dt, q2, v2)
            self._accel(tk + 0.5 * dt, q2, v2, a2)
            _half(q, v, v2, a2, 0.5 * dt, q3, v3)
            self._accel(tk + 0.5 * dt, q3, v3, a3)
            _half(q, v, v3, a3, dt, q4, v4)
            self._accel(tk + dt, q4, v4, a4)
            q_new, v_new = np.empty_like(q, order="F"), np.empty_like(v, order="F")
            _combine(q, v, v2, v3, v4, a1, a2, a3, a4, dt / 6.0, q_new, v_new)
            q, v = q_new, v_new
        self.q, self.v = q, v
        self.update_acceleration(t + h)

    def _step_compiled(self, t: float, h: float) -> None:
        """:meth:`step` in one C++ call (``_pinstep.Models.rk4``: the same stages, forces and ABA in the
        same order); the disturbance at the stage times it needs comes from one compiled call before it
        (:func:`_stage_disturbances`), of the same values the steps' memoised ones have."""
        n = self.substeps
        base = self._base
        _stage_disturbances(t, h, n, base)
        q, v = np.empty_like(self.q, order="F"), np.empty_like(self.v, order="F")
        cpp = self._cpp
        assert cpp is not None
        cpp.rk4(self.q, self.v, self.tau_q, self.extra_q, self.D_lin, self.D_quad, self.scale, base, h, n, q, v, self.a)
        self.q, self.v = q, v
        self.base_now = base[3 * n]

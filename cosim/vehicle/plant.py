"""Plant of one UAV, or of ``n`` of one model (docs/control-law.md §1, paper eq. 3), stepped by the
compiled core (cosim/compiled_core/plant_batch.hpp): Pinocchio's ABA through its C++ API, drag,
the paper's disturbance, RK4.

    M(eta) eta'' = tau - C(eta, eta') eta' - Z(eta') - G(eta) - tau_dist(t)

The state is kept in Pinocchio's joint order (``q = eta[PERM]``), (6, n) with column ``j`` body ``j``, so
that each RK4 stage is one ``aba`` per body with no reordering; the outputs speak eta order. ABA runs in
Pinocchio's WORLD convention. tests/oracle/plant.py (``pin.aba`` through the bindings, numpy) is the
plain transcription the tests hold the core to.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import compiled_core as compiled
from .dynamics import PERM, VehicleDynamics

#: Paper scenario drag (docs/control-law.md §8), eta order.
PAPER_D_LIN = (1.0, 1.0, 1.0, 0.05, 0.05, 0.05)
PAPER_D_QUAD = (0.5, 0.5, 0.5, 0.02, 0.02, 0.02)

#: what a plant batch reads of its input rows and writes into its output rows, in the core's order
INPUTS = ("tau", "tau_ext")
OUTPUTS = (
    "eta",
    "eta_dot",
    "eta_ddot",
    "tau_dist",
    "tau_applied",
    "saturated",
    "position",
    "quaternion",
    "thrust_margin",
)


def paper_disturbance(t: float, scale: float | np.ndarray = 1.0) -> np.ndarray:
    """The paper's Section 5 disturbance ``tau_dist(t)`` (6,), eta order [N, N m], as the core's plant
    step applies it (``disturbance_base`` of plant_batch.hpp); ``scale`` a number or one per axis (6,)."""
    return scale * np.array(compiled.core().disturbance(float(t)))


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


class PlantBatch:
    """``n`` bodies of one vehicle model under held inputs, in the core (RK4 with ``substeps``).

    ``q``, ``v``, ``a`` (the state and the accelerations under the held inputs), ``tau_q`` and ``extra_q``
    (the held force and external disturbance) are (6, n) views of the core's own arrays, Pinocchio's
    order: what a caller writes into ``tau_q`` is what the next :meth:`step` holds. Per-body parameters
    (drag, disturbance amplitude, an actuator fault) are columns; the model is shared.
    """

    def __init__(
        self,
        dynamics: VehicleDynamics,
        params: list[PlantParams],
        eta0: np.ndarray,
        eta_dot0: np.ndarray,
        t0: float = 0.0,
        faults: list[tuple[int, float, float, float]] | None = None,
    ):
        n = len(params)
        if len({p.substeps for p in params}) != 1:
            raise ValueError("a plant batch needs one substeps value for all its bodies")
        self.n, self.substeps = n, params[0].substeps
        core = compiled.core()
        self.models = compiled.models([dynamics])

        def columns(rows) -> list[float]:  # (n, 6) eta order -> (6, n) q order, column-major
            return np.asarray(rows, dtype=float)[:, PERM].ravel().tolist()

        drag = [p.drag_coefficients() for p in params]
        scale = np.array([p.disturbance_axes() for p in params])  # (n, 6) eta order
        self.scale = scale
        fault = [core.Fault(*f) for f in (faults or [(-1, 1.0, 0.0, 0.0)] * n)]
        self.core = core.PlantBatch(
            self.models,
            n,
            self.substeps,
            columns([d[0] for d in drag]),
            columns([d[1] for d in drag]),
            columns(scale),
            scale.ravel().tolist(),
            fault,
            columns(np.asarray(eta0, float).reshape(n, 6)),
            columns(np.asarray(eta_dot0, float).reshape(n, 6)),
            float(np.sin(dynamics.singularity_margin)),
        )
        c = self.core
        self.q, self.v, self.a, self.tau_q, self.extra_q = c.q, c.v, c.a, c.tau_q, c.extra_q
        self.q_prev, self.v_prev = c.q_prev, c.v_prev
        self.update_acceleration(t0)

    def bind(self, inputs: np.ndarray, outputs: np.ndarray, in_layout, out_layout) -> None:
        """The rows :meth:`hold` reads and :meth:`publish` writes: ``inputs`` (n, k) and ``outputs`` (n, m)
        float64 of any strides, laid out as ``in_layout`` and ``out_layout`` (name, size) say."""
        self.core.bind(inputs, outputs, _starts(in_layout, INPUTS), _starts(out_layout, OUTPUTS))

    def update_acceleration(self, t: float) -> None:
        """``a`` at ``t`` for the current state and held inputs."""
        self.core.accelerate(float(t))

    def step(self, t: float, h: float) -> int:
        """Advance every body over ``[t, t + h]`` under the held inputs: -1, or the first body near the
        Euler singularity (its index), else the first whose state is not finite (``n`` + its index)."""
        return int(self.core.advance(float(t), float(h)))


def _starts(layout, names: tuple[str, ...]) -> list[int]:
    """Where each of ``names`` starts in rows laid out as ``layout`` (name, size)."""
    at, k = {}, 0
    for name, size in layout:
        at[name] = k
        k += size
    missing = [x for x in names if x not in at]
    if missing:
        raise ValueError(f"a plant's rows lack {missing}")
    return [at[x] for x in names]

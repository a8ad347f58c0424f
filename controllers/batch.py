"""The law of ``n`` UAVs with one parameter set, stepped by the compiled core.

Every equation of the step (docs/control-law.md §§2-7) is written once, in C++
(cosim/compiled_core/law.hpp, composed for a batch in controller_batch.hpp); this module hands it
the law's resolved numbers (:class:`~controllers.law.Law`) and the rows it reads and writes. A step
reads each UAV's input row (own and predecessor ``eta, eta', eta''``, ``link_up``, ``valid``,
``pred_valid``) and writes its output row (:data:`OUTPUTS`) in place, computing the nominal ``M``,
``C eta'`` and ``G`` at the own state through Pinocchio's C++ API on the way. tests/oracle/law.py is
the plain numpy transcription of the paper's equations that the tests hold the core to.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from cosim import compiled_core as compiled
from cosim.vehicle.dynamics import VehicleDynamics

from .law import Law

#: the law's inputs in the order the core reads their columns, with their sizes
INPUTS = (
    ("eta", 6),
    ("pred_eta", 6),
    ("eta_dot", 6),
    ("pred_eta_dot", 6),
    ("eta_ddot", 6),
    ("pred_eta_ddot", 6),
    ("link_up", 1),
    ("valid", 1),
    ("pred_valid", 1),
)
#: what a step writes, in the order the core takes their columns, with their sizes
OUTPUTS = (
    ("tau", 6),
    ("delta", 6),
    ("s", 6),
    ("zeta", 6),
    ("lower", 6),
    ("upper", 6),
    ("eps", 6),
    ("tau_hat", 6),
    ("breach", 6),  # 1.0 where s left the funnel
    ("w_hat_norm", 1),
    ("held", 1),  # 1.0 where the link was down (a held sample)
    ("gamma", 1),  # the predefined-time gain Gamma(t) of the command (eqs. 23/25)
    ("G", 6),  # the nominal gravity term the command used
)


def coefficients(law: Law) -> dict[str, Any]:
    """The numbers the core's step reads (its ``Coefficients``): the choices as flags, per-axis values,
    the RBF layout and the gain schedule of eqs. 23/25."""
    p, g = law.p, law.gains

    def six(a: np.ndarray) -> list[float]:
        return [float(x) for x in np.broadcast_to(np.asarray(a, dtype=float), (6,))]

    return dict(
        ppc=p.error_map == "ppc",
        relative=p.lumped_error == "relative",
        observer=p.compensation == "observer",
        standard=p.adaptive_law == "standard",
        lambda1=six(law.lambda1),
        H=six(law.H),
        rho_0=six(law.rho_0),
        rho_inf=six(law.rho_inf),
        l=six(law.l),
        mu=six(law.mu),
        K_s=six(law.K_s),
        K_eps=six(g.K_eps),
        K_kap=six(g.K_kap),
        Lambda=six(g.Lambda),
        m_ratio=six(g.m_ratio),
        sigma_w=float(p.sigma_w),
        phi=float(p.phi),
        clamp_margin=float(p.clamp_margin),
        centres=[float(x) for x in law.rbf.centres.ravel()],
        widths=[float(x) for x in law.rbf.widths],
        constant=p.schedule == "constant",
        capped=p.rate_cap > 0,
        k_const=float(p.k_const),
        k_tau=float(p.k_tau),
        T=float(p.T),
        Gamma_max=float(g.Gamma_max),
    )


def columns(layout: list[tuple[str, int]], names: tuple[tuple[str, int], ...], what: str) -> list[int]:
    """Where each of ``names`` starts in a row laid out as ``layout`` (name, size), in ``names``' order;
    a name missing or of another size is refused."""
    at, k = {}, 0
    for name, size in layout:
        at[name] = (k, size)
        k += size
    out = []
    for name, size in names:
        if name not in at or at[name][1] != size:
            raise ValueError(f"the law's {what} {name!r} ({size}) is not in the rows {layout}")
        out.append(at[name][0])
    return out


class LawBatch:
    """The law of ``len(dynamics)`` UAVs (one parameter set, their own nominal models) in the core:
    ``offsets`` (n, 6) ``kappa_{i,i-1}``, ``axes`` (6,) bool the axes the law controls (on the others it
    sees own and predecessor state at 0)."""

    def __init__(
        self, law: Law, h: float, offsets: np.ndarray, dynamics: list[VehicleDynamics], axes: np.ndarray | None = None
    ):
        self.law, self.h = law, float(h)
        offsets = np.asarray(offsets, dtype=float).reshape(-1, 6)
        self.n = len(offsets)
        if len(dynamics) != self.n:
            raise ValueError(f"{self.n} offsets for {len(dynamics)} nominal models")
        self.models = compiled.models(dynamics)
        on = [True] * 6 if axes is None else [bool(a) for a in axes]
        self.core = compiled.core().ControllerBatch(
            coefficients(law), offsets.ravel().tolist(), on, self.h, self.models
        )

    def bind(
        self,
        inputs: np.ndarray,
        outputs: np.ndarray,
        in_layout: list[tuple[str, int]],
        out_layout: list[tuple[str, int]],
    ) -> None:
        """The rows every step reads and writes, in place: ``inputs`` (n, >= 39) and ``outputs`` (n, >= 63)
        float64 of any strides (an exchange buffer's rows), laid out as ``in_layout`` and ``out_layout``
        (name, size) say."""
        self.core.bind(inputs, outputs, columns(in_layout, INPUTS, "input"), columns(out_layout, OUTPUTS, "output"))

    def step(self, t: float, advance: bool = True) -> int:
        """One macro step of every UAV at ``t`` (the command held over ``[t, t + h)``); ``advance`` false
        evaluates without moving the law's state (an initialization pass). A UAV whose inputs are not
        ``valid`` and ``pred_valid`` commands its nominal ``G`` and keeps its state. Returns the first UAV
        whose command is not finite, -1 if none."""
        return int(self.core.step(float(t), bool(advance)))

    def reset(self) -> None:
        """The state as at the start: nothing received, ``kappa`` unset, ``W_hat = 0``."""
        self.core.reset()

    @property
    def kappa(self) -> np.ndarray:
        """The observer's state (n, 6), a copy."""
        return self.core.kappa

    @property
    def W_hat(self) -> np.ndarray:
        """The RBF weights (n, m, 6), a copy."""
        return self.core.W_hat

    @property
    def kappa_set(self) -> np.ndarray:
        """(n,) bool: the observer's state has a value (else ``K_kap eps`` at the next step), a copy."""
        return self.core.kappa_set

    @property
    def held_set(self) -> np.ndarray:
        """(n,) bool: a predecessor sample was received and is held, a copy."""
        return self.core.held_set

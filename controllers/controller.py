"""One UAV's controller: the law of :mod:`controllers.batch` for a single UAV, with its state and its
own nominal dynamics (a :class:`~cosim.vehicle.dynamics.VehicleDynamics` on a URDF), called with
:class:`~controllers.law.Measurement` records. For scripts, checks and tests that step one UAV; a
co-simulation steps its controllers as a batch on the exchange buffers' rows."""

from __future__ import annotations

import numpy as np

from cosim.vehicle.dynamics import VehicleDynamics

from .batch import INPUTS, OUTPUTS, LawBatch
from .gains import gain_problems
from .law import Diagnostics, Law, Measurement
from .params import ControllerParams, ParameterError, per_axis


def _check_vector(name: str, v: np.ndarray) -> np.ndarray:
    a = np.asarray(v, dtype=float)
    if a.shape != (6,):
        raise ParameterError(f"{name}: expected shape (6,), got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ParameterError(f"{name}: non-finite values {a.tolist()}")
    return a


def _slices(layout: tuple[tuple[str, int], ...]) -> dict[str, slice]:
    at, k = {}, 0
    for name, size in layout:
        at[name] = slice(k, k + size)
        k += size
    return at


_IN, _OUT = _slices(INPUTS), _slices(OUTPUTS)


def resolve(
    params: ControllerParams,
    dynamics: VehicleDynamics,
    h: float,
    offset: np.ndarray | None = None,
    check_gains: bool = True,
) -> Law:
    """The law resolved for ``dynamics`` at macro step ``h``: its gains at the nominal pose, checked
    against ``h`` (the discrete-time bounds of docs/control-law.md §7) unless ``check_gains`` is false."""
    M_nom = dynamics.M(per_axis(params.eta_nominal, "eta_nominal"))
    if check_gains:
        problems = gain_problems(params, M_nom, float(h))
        if problems:
            raise ParameterError("gains not admissible for the macro step: " + "; ".join(problems))
    return Law.build(params, M_nom, float(h), offset)


class PlatoonController:
    """One UAV's controller.

    Parameters
    ----------
    params : the law's parameters (e.g. ``controllers.preset("ppc_pt")``).
    dynamics : the controller's nominal model (``M``, ``C``, ``G`` in eta order).
    h : macro step [s]; gains are checked against it unless ``check_gains=False``.
    offset : desired offset to the predecessor ``kappa_{i,i-1}`` (6,).
    """

    def __init__(
        self,
        params: ControllerParams,
        dynamics: VehicleDynamics,
        h: float,
        offset: np.ndarray | None = None,
        check_gains: bool = True,
    ):
        self.params = params
        self.dynamics = dynamics
        self.h = float(h)
        self.law = resolve(params, dynamics, self.h, offset, check_gains)
        self.batch = LawBatch(self.law, self.h, self.law.offset[None, :], [dynamics])
        self._in, self._out = np.zeros((1, 39)), np.zeros((1, 63))
        self.batch.bind(self._in, self._out, list(INPUTS), list(OUTPUTS))

    def reset(self) -> None:
        self.batch.reset()

    def step(
        self,
        t: float,
        own: Measurement,
        pred: Measurement,
        link_up: bool = True,
        validate: bool = True,
        advance: bool = True,
    ) -> tuple[np.ndarray, Diagnostics]:
        """Command ``tau`` (6,) to hold over ``[t, t + h)`` and the step's diagnostics.

        ``advance=False`` evaluates the law without advancing its state (an initialization pass).
        A command that is not finite is returned as it is (the caller decides).
        """
        if validate:
            own = Measurement(*(_check_vector(f"own.{n}", v) for n, v in zip(Measurement._fields, own)))
            pred = Measurement(*(_check_vector(f"pred.{n}", v) for n, v in zip(Measurement._fields, pred)))
        row = self._in[0]
        for name, v in zip(Measurement._fields, own):
            row[_IN[name]] = v
        for name, v in zip(Measurement._fields, pred):
            row[_IN["pred_" + name]] = v
        row[_IN["link_up"]], row[_IN["valid"]], row[_IN["pred_valid"]] = 1.0 if link_up else 0.0, 1.0, 1.0
        self.batch.step(t, advance)
        o = {name: self._out[0, at].copy() for name, at in _OUT.items()}
        diag = Diagnostics(
            o["delta"],
            o["s"],
            o["zeta"],
            o["lower"],
            o["upper"],
            o["eps"],
            float(o["gamma"][0]),
            o["tau_hat"],
            float(o["w_hat_norm"][0]),
            o["breach"] > 0.5,
            bool(o["held"][0] > 0.5),
        )
        return o["tau"], diag

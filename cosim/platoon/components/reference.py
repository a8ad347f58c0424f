"""Reference ``eta_0(t)`` with its derivatives: constant (the paper), straight line, or circle."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal, Mapping

import numpy as np

from ... import compiled_core
from ...core.compiled_run import NoWork
from ...core.component import Component
from ...core.variables import Param, Variable
from .units import ETA_UNITS, VALID_DOC


@dataclass(frozen=True)
class ReferencePath:
    """``kind = "constant"``: ``eta_0``; ``"line"``: ``eta_0 + velocity t``;
    ``"circle"``: ``x, y`` on a circle of ``radius`` about ``center`` at ``speed`` [m/s]
    (counter-clockwise, starting at angle 0), other coordinates from ``eta_0``."""

    kind: Literal["constant", "line", "circle"] = "constant"
    eta_0: tuple[float, ...] = (0.0,) * 6
    velocity: tuple[float, ...] = (0.0,) * 6
    center: tuple[float, float] = (0.0, 0.0)
    radius: float = 1.0
    speed: float = 0.0

    def __call__(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(eta_0, eta_0', eta_0'')`` at ``t``, (6,) each: the core's ``reference_path``
        (cosim/compiled_core/reference.hpp; the native reference FMU calls the same)."""
        e, d, a = compiled_core.core().reference(
            KINDS.index(self.kind), self.eta_0, self.velocity, self.center, self.radius, self.speed, float(t)
        )
        return np.array(e), np.array(d), np.array(a)


#: the path kinds, in the core's order (reference.hpp's PathKind)
KINDS = ("constant", "line", "circle")


class ReferenceComponent(Component):
    """No inputs; outputs ``eta``, ``eta_dot``, ``eta_ddot`` of the reference at ``t + h``."""

    kind = "reference"
    params = (
        Param("kind", "constant", "path kind", choices=KINDS),
        Param("eta_0", (0.0,) * 6, "eta_0: the constant reference, or a line's start", ETA_UNITS["eta"], size=6),
        Param("velocity", (0.0,) * 6, "velocity of a line", ETA_UNITS["eta_dot"], size=6),
        Param("center", (0.0, 0.0), "circle centre (x, y)", "m", size=2),
        Param("radius", 1.0, "circle radius", "m", gt=0.0),
        Param("speed", 0.0, "speed along the circle", "m/s"),
    )

    @classmethod
    def declare(cls) -> list[Variable]:
        return [
            Variable("eta", "output", 6, ETA_UNITS["eta"], "reference generalized coordinates eta_0"),
            Variable("eta_dot", "output", 6, ETA_UNITS["eta_dot"], "reference velocity eta_0'"),
            Variable("eta_ddot", "output", 6, ETA_UNITS["eta_ddot"], "reference acceleration eta_0''"),
            Variable("valid", "output", 1, "", VALID_DOC, 1.0, boolean=True),
        ]

    @staticmethod
    def path_of(p: Mapping[str, Any]) -> ReferencePath:
        """The path of resolved parameters ``p``."""
        return ReferencePath(
            p["kind"], tuple(p["eta_0"]), tuple(p["velocity"]), tuple(p["center"]), p["radius"], p["speed"]
        )

    def __init__(self, name: str, parameters: Mapping[str, Any] | None = None):
        super().__init__(name, self.declare())
        self.p = self.resolve(parameters, f"{name}: ")
        self.path = self.path_of(self.p)

    def _write(self, t: float) -> None:
        e, d, a = self.path(t)
        self.outputs["eta"][:], self.outputs["eta_dot"][:], self.outputs["eta_ddot"][:] = e, d, a

    def setup(self, start_time: float) -> None:
        self.outputs["valid"][0] = 1.0
        self._write(start_time)

    def do_step(self, t: float, h: float) -> None:
        if self.path.kind != "constant":  # a constant reference's outputs are the ones setup wrote
            self._write(t + h)

    def compiled_part(self) -> Any:
        """A constant reference's step does nothing (``NoWork``); a moving one's has no compiled part (None)."""
        return NoWork if self.path.kind == "constant" else None

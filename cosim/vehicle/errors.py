"""Errors of the vehicle layer (URDF airframes and their dynamics)."""

from __future__ import annotations

from ..errors import CosimError


class URDFError(CosimError, ValueError):
    """A vehicle URDF that cannot describe an airframe (names the file and the problem)."""

    def __init__(self, path: object, problem: str):
        self.path = str(path)
        self.problem = problem
        super().__init__(f"{self.path}: {problem}")


class EulerSingularityError(CosimError, ArithmeticError):
    """Pitch too close to +-pi/2, where ZYX Euler angles (and the paper's M(eta)) are singular."""

"""The project's exception types: small, on builtins, each message naming file, key or component."""

from __future__ import annotations


class CosimError(Exception):
    """Base of every error this package raises on purpose."""


class URDFError(CosimError, ValueError):
    """A vehicle URDF that cannot describe an airframe (names the file and the problem)."""

    def __init__(self, path: object, problem: str):
        self.path = str(path)
        self.problem = problem
        super().__init__(f"{self.path}: {problem}")


class EulerSingularityError(CosimError, ArithmeticError):
    """Pitch too close to +-pi/2, where ZYX Euler angles (and the paper's M(eta)) are singular."""


class ScenarioError(CosimError, ValueError):
    """A scenario file or value that is not allowed (names the file, the key and what is allowed)."""


class ComponentFailure(CosimError, RuntimeError):
    """A component failed during a run (names the component, the step and the time)."""

    def __init__(self, component: str, t: float, message: str, step: int | None = None):
        self.component = component
        self.t = t
        self.step = step
        self.message = message
        where = f"t = {t:.6f} s" + (f", step {step}" if step is not None else "")
        super().__init__(f"component {component!r} failed at {where}: {message}")


class FMUError(CosimError, ValueError):
    """An FMU file or FMU connection that cannot be used (names the FMU and the problem)."""

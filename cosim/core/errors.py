"""Errors of the generic co-simulation core: each message names the component, file or key."""

from __future__ import annotations

from ..errors import CosimError


class WiringError(CosimError, ValueError):
    """A system whose components or connections do not fit (unknown names, sizes, loops)."""


class ParameterError(CosimError, ValueError):
    """A component parameter of the wrong type or outside its declared range."""


class RunConfigError(CosimError, ValueError):
    """A macro step, start or stop time, or master that cannot make a fixed-step run."""


class FMUError(CosimError, ValueError):
    """An FMU file or FMU connection that cannot be used (names the FMU and the problem)."""


class SSPError(CosimError, ValueError):
    """An SSP package that cannot be read (names the package and the element)."""


class ComponentFailure(CosimError, RuntimeError):
    """A component failed during a run (names the component, the step and the time)."""

    def __init__(self, component: str, t: float, message: str, step: int | None = None):
        self.component = component
        self.t = t
        self.step = step
        self.message = message
        where = f"t = {t:.6f} s" + (f", step {step}" if step is not None else "")
        super().__init__(f"component {component!r} failed at {where}: {message}")


class SimulationTerminated(CosimError):
    """A component asked to end the run (FMI 2.0 ``fmi2Discard`` with ``fmi2Terminated``, FMI 3.0
    ``terminateSimulation``): the run ends at ``t`` as a success, "terminated by COMPONENT"."""

    def __init__(self, component: str, t: float, message: str = ""):
        self.component, self.t, self.message = component, t, message
        super().__init__(f"terminated by {component!r} at t = {t:g} s" + (f": {message}" if message else ""))

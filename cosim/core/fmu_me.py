"""A model-exchange FMU (FMI 2.0 or 3.0) as a component: the FMU gives the derivatives, its component
integrates them with a fixed-step method inside each macro step, as OMSimulator's master does for
the model-exchange FMUs many Modelica tools export.

Inside ``do_step(t, h)``: the inputs connections feed are set once, held over the step; the step is
cut into ``substeps`` equal integration steps, each shortened to end at the FMU's next time event;
after each one the FMU is told the time and the states, ``completedIntegratorStep`` where it needs
it, and its event indicators are compared with the step's start: a sign change (a state event), a
time event or a step event is handled in event mode (the discrete states updated until they
settle, the continuous states read back if they changed) and integration goes on from there.

The methods (``solver``):

* ``"euler"``: forward Euler, the derivatives at the step's start. The sequence of calls is FMPy's
  ``ForwardEuler`` in its ``simulate_fmu(fmi_type="ModelExchange", solver="Euler")``, so with one
  substep at FMPy's output interval the two runs are the same numbers;
* ``"rk4"`` (default): the classical Runge-Kutta method of order 4 (four derivative evaluations).

State events are detected at the end of an integration step, not located inside it (as FMPy's
Euler): a finer ``substeps`` puts them closer to where they happen.
"""

from __future__ import annotations

from typing import Any, Callable, Literal

import numpy as np

from .errors import FMUError, SimulationTerminated
from .fmu import Fmu3Component, FmuComponent

Solver = Literal["euler", "rk4"]
SOLVERS: tuple[Solver, ...] = ("rk4", "euler")


class ModelExchange:
    """The integration inside a model-exchange component (mixed into the FMI 2.0 and 3.0 classes,
    which give the calls that differ: :meth:`_update_discrete`, :meth:`_derivatives`)."""

    _interface = "modelExchange"
    # what the FMU component it is mixed into has (cosim.core.fmu.FmuComponent)
    _fmu: Any
    md: Any
    name: str
    label: str
    _log: Any
    _stepping: bool
    _call: Callable[..., Any]  # every FMI call through the component's chokepoint (its messages, the signal gate)
    _get: Callable[[float], None]
    _set: Callable[..., None]
    _read_final: Callable[[float], None]
    _derivatives: Any  # the FMI's call for the derivatives (FMI 2.0 getDerivatives, 3.0 getContinuousStateDerivatives)

    def _update_discrete(self) -> tuple:
        """The FMI's discrete-state update (FMI 2.0 newDiscreteStates, 3.0 updateDiscreteStates)."""
        raise NotImplementedError

    def __init__(self, *args: Any, solver: str = "rk4", substeps: int = 1, **kw: Any):
        super().__init__(*args, **kw)  # the FMU component's (next in the method order)
        self._integrator(solver, substeps)

    def _integrator(self, solver: str, substeps: int) -> None:
        if solver not in SOLVERS:
            raise FMUError(f"{self.label}: solver {solver!r}: allowed {', '.join(SOLVERS)}")
        if isinstance(substeps, bool) or not isinstance(substeps, int) or substeps < 1:
            raise FMUError(f"{self.label}: substeps = {substeps!r}: a whole number >= 1 of steps per macro step")
        self.solver, self.substeps = solver, substeps
        self.nx = int(self.md.numberOfContinuousStates or 0)
        self.nz = int(self.md.numberOfEventIndicators or 0)
        self.x, self.dx, self.z = np.zeros(self.nx), np.zeros(self.nx), np.zeros(self.nz)
        self._next_event: float | None = None

    def _ptr(self, a: np.ndarray):
        from ctypes import POINTER, c_double

        return a.ctypes.data_as(POINTER(c_double))

    def _get_x(self, t: float) -> None:
        if self.nx:
            self._call("getContinuousStates", self._fmu.getContinuousStates, self._ptr(self.x), self.nx, t=t)

    def _set_x(self, x: np.ndarray, t: float) -> None:
        if self.nx:
            self.x[:] = x
            self._call("setContinuousStates", self._fmu.setContinuousStates, self._ptr(self.x), self.nx, t=t)

    def _get_dx(self, t: float) -> np.ndarray:
        if self.nx:
            self._call("getDerivatives", self._derivatives, self._ptr(self.dx), self.nx, t=t)
        return self.dx.copy()

    def _get_z(self, t: float) -> np.ndarray:
        if self.nz:
            self._call("getEventIndicators", self._fmu.getEventIndicators, self._ptr(self.z), self.nz, t=t)
        return self.z.copy()

    def _set_time(self, t: float) -> None:
        self._call("setTime", self._fmu.setTime, t, t=t)

    def _event_iteration(self, t: float) -> None:
        """Discrete states updated until they settle (event mode, entered by the caller), then
        continuous-time mode; the next time event noted; a termination raised."""
        needed, terminate = True, False
        next_defined, next_time = False, 0.0
        while needed and not terminate:
            needed, terminate, _, _, next_defined, next_time = self._call(
                "updateDiscreteStates", self._update_discrete, t=t
            )
        if terminate:  # the outputs stay those read before the event
            raise SimulationTerminated(self.name, t, "; ".join(self._log))
        self._next_event = float(next_time) if next_defined else None
        self._call("enterContinuousTimeMode", self._fmu.enterContinuousTimeMode, t=t)

    def exit_initialization(self, t0: float) -> None:
        self._call("exitInitializationMode", self._fmu.exitInitializationMode, t=t0)
        self._event_iteration(t0)
        self._stepping = True
        self._get(t0)

    # --- one macro step ------------------------------------------------------------------------------
    def do_step(self, t: float, h: float) -> None:
        self._set(t)
        t_end = t + h
        for j in range(self.substeps):
            t_next = t_end if j == self.substeps - 1 else t + (j + 1) * h / self.substeps
            now = t + j * h / self.substeps
            while now < t_next and not np.isclose(now, t_next, rtol=1e-12, atol=1e-15):
                stop = t_next
                if self._next_event is not None and now < self._next_event < stop:
                    stop = self._next_event  # a time event ends this integration step
                self._integrate(now, stop)
                now = stop
        self._get(t_end)

    def _integrate(self, t: float, t_next: float) -> None:
        """One integration step from ``t`` to ``t_next``, then the events at ``t_next``."""
        dt = t_next - t
        z0 = self._get_z(t)
        self._get_x(t)
        if self.solver == "euler":  # FMPy's ForwardEuler: x += dt f(t, x); z read before the time is set
            self._set_x(self.x + dt * self._get_dx(t), t)
            z1 = self._get_z(t)
            self._set_time(t_next)
        else:
            x0 = self.x.copy()
            k1 = self._get_dx(t)
            self._set_time(t + dt / 2)
            self._set_x(x0 + dt / 2 * k1, t)
            k2 = self._get_dx(t)
            self._set_x(x0 + dt / 2 * k2, t)
            k3 = self._get_dx(t)
            self._set_time(t_next)
            self._set_x(x0 + dt * k3, t)
            k4 = self._get_dx(t)
            self._set_x(x0 + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4), t_next)
            z1 = self._get_z(t_next)
        state_event = bool(np.any(((z0 < 0) & (z1 >= 0)) | ((z0 > 0) & (z1 <= 0))))
        time_event = self._next_event is not None and np.isclose(t_next, self._next_event, rtol=1e-12, atol=1e-15)
        step_event = False
        if self.md.modelExchange.needsCompletedIntegratorStep:
            step_event, terminate = self._call("completedIntegratorStep", self._fmu.completedIntegratorStep, t=t_next)
            if terminate:
                self._read_final(t_next)
                raise SimulationTerminated(self.name, t_next, "; ".join(self._log))
        if state_event or time_event or step_event:
            self._get(t_next)  # the values before the event: kept if it ends the run (as FMPy)
            self._call("enterEventMode", self._fmu.enterEventMode, t=t_next)
            self._event_iteration(t_next)


class FmuMeComponent(ModelExchange, FmuComponent):
    """An FMI 2.0 model-exchange FMU (FMPy's ``FMU2Model``), integrated inside its component."""

    def _new_slave(self, slave_class, start_time: float):
        from fmpy.fmi2 import FMU2Model

        return self._new_instance(FMU2Model, self.md.modelExchange.modelIdentifier, start_time)

    def _update_discrete(self):
        return self._fmu.newDiscreteStates()

    @property
    def _derivatives(self):
        return self._fmu.getDerivatives


class Fmu3MeComponent(ModelExchange, Fmu3Component):
    """An FMI 3.0 model-exchange FMU (FMPy's ``FMU3Model``), integrated inside its component."""

    def _new_slave(self, slave_class, start_time: float):
        from fmpy.fmi3 import FMU3Model

        return self._new_instance(FMU3Model, self.md.modelExchange.modelIdentifier, start_time)

    def _instantiate_call(self, fmu, start_time: float) -> None:
        self._call("fmi3InstantiateModelExchange", fmu.instantiate, False, True, self._logger3, t=start_time)

    def _update_discrete(self):
        return self._fmu.updateDiscreteStates()

    @property
    def _derivatives(self):
        return self._fmu.getContinuousStateDerivatives

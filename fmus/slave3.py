"""FMI 3.0 co-simulation slave (pythonfmu3) around any declared component class.

The same adapter as :mod:`fmus.slave` (the shared :class:`~fmus.slave.ComponentRunner` builds and
steps the very same class), in FMI 3.0's terms: a vector is one array variable (``eta`` is one
``Float64`` with ``<Dimension start="6"/>``), a real is ``Float64``, an integer and a choice
``Int32``. So an FMI 3.0 FMU computes the numbers of the FMI 2.0 one and of the native class.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from pythonfmu3 import (
    Boolean,
    Dimension,
    Float64,
    Fmi3Causality,
    Fmi3Slave,
    Fmi3Status,
    Fmi3StepResult,
    Fmi3Variability,
    Int32,
    String,
)

from cosim.core.variables import Param, Variable

from .slave import ComponentRunner

_FMI3_TYPE = {"real": Float64, "integer": Int32, "boolean": Boolean, "string": String}


class ComponentSlave3(ComponentRunner, Fmi3Slave):
    """FMI 3.0 slave of a declared component class (``component``, ``structure`` as in FMI 2.0)."""

    ERROR = Fmi3Status.error

    def __init__(self, **kwargs):
        Fmi3Slave.__init__(self, **kwargs)
        self.author = "uav-platoon-cosim"
        self.license = "BSD-3-Clause"
        variables = self._runner_init()
        for p in self.component.params:
            self._register_param(p)
        for v in variables:
            self._register_io(v)

    def _register_param(self, p: Param) -> None:
        cls = _FMI3_TYPE[p.fmi_kind]
        kw: dict[str, Any] = dict(
            causality=Fmi3Causality.parameter,
            variability=Fmi3Variability.fixed,
            description=p.fmi_description(),
            getter=lambda p=p: self._param_get(p),
            setter=lambda value, p=p: self._param_set(p, value),
        )
        if p.size > 1:
            kw["dimensions"] = [Dimension(start=str(p.size))]
            kw["start"] = np.array(p.default, dtype=float)
        else:
            kw["start"] = p.to_fmi(p.default)
        if cls is Float64 and isinstance(p.unit, str) and p.unit:
            kw["unit"] = p.unit
        self.register_variable(cls(p.name, **kw))

    def _register_io(self, v: Variable) -> None:
        a, size = self._offset[v.name], v.size
        if v.causality == "input":

            def set_(value, a=a, size=size):
                self._in_flat[a : a + size] = value
                self._inputs_dirty = True

            kw: dict[str, Any] = dict(
                causality=Fmi3Causality.input,
                setter=set_,
                getter=lambda a=a, size=size: self._get_flat(self._in_flat, a, size),
            )
            kw["start"] = self._in_flat[a : a + size].copy() if size > 1 else float(self._in_flat[a])
        else:
            kw = dict(
                causality=Fmi3Causality.output,
                getter=lambda a=a, size=size: self._get_flat(self._outputs_now(), a, size),
            )
        if size > 1:
            kw["dimensions"] = [Dimension(start=str(size))]
        if isinstance(v.unit, str) and v.unit:
            kw["unit"] = v.unit
        self.register_variable(Float64(v.name, variability=Fmi3Variability.continuous, description=v.description, **kw))

    @staticmethod
    def _get_flat(flat: np.ndarray, a: int, size: int):
        return flat[a : a + size].tolist() if size > 1 else float(flat[a])

    # --- lifecycle ------------------------------------------------------------------------------
    def setup_experiment(self, start_time: float):
        self._t0 = float(start_time)

    def do_step(self, current_time: float, step_size: float):
        error = self._step(current_time, step_size)
        if error:
            self.log(error, Fmi3Status.error)
            return Fmi3StepResult(status=Fmi3Status.error)
        return Fmi3StepResult()

"""The component protocol: what the orchestrator steps, natively or as an FMU.

A component class *declares* its parameters (:attr:`Component.params`) and its variables
(:meth:`Component.declare`) once; everything else is derived from those declarations: the
input/output buffers, the FMI scalar names ``eta[1]..eta[6]``, an FMU's model description, the
SSP parameter values, the connection checks.

Semantics (docs/architecture.md, "Component protocol"): ``outputs`` after ``do_step(t, h)`` are
the values at ``t + h``; a *sampled* component (controller, network) computes them from the inputs
at ``t`` and they hold over the next interval. The life cycle is FMI's: ``setup(t0)`` once (an FMU: instantiate, set
parameters, enter initialization mode); ``initialize(t0)`` computes the outputs at ``t0`` from the
inputs at ``t0`` without advancing any state, as often as the master's initial exchange repeats it
(FMI initialization mode); ``exit_initialization(t0)`` once; then ``do_step``; ``terminate`` last.
"""

from __future__ import annotations

from typing import Any, ClassVar, Generic, Mapping, TypeVar

import numpy as np

from .errors import WiringError
from .variables import Causality, Param, Values, Variable, resolve_parameters


class Component:
    """Base of native components.

    Subclasses set ``kind`` (their name in a system description), ``params`` and ``sampled``,
    implement :meth:`declare` (the variables, which may depend on *structural* arguments such as
    a network's platoon size) and ``do_step``. ``inputs`` and ``outputs`` map variable names to
    float arrays of the declared size, allocated once: the orchestrator copies into ``inputs`` in
    place and reads ``outputs`` without copies.
    """

    #: the component's kind in a system description (empty: not buildable from one)
    kind: ClassVar[str] = ""
    #: declared parameters (name, kind, default, unit, bounds, description)
    params: ClassVar[tuple[Param, ...]] = ()
    #: ``True`` for components whose outputs after ``do_step(t, h)`` are computed from the inputs at
    #: ``t`` (stepped first by the Gauss-Seidel master, in data-flow order).
    sampled: bool = False
    #: the component's own step period, a whole multiple of the macro step (None: every macro step);
    #: set from its ComponentSpec. Between its steps its outputs hold (zero-order hold).
    period: float | None = None

    @classmethod
    def declare(cls, *args: Any, **structure: Any) -> list[Variable]:
        """The declared inputs and outputs (a subclass names its structural arguments, if any)."""
        return []

    @classmethod
    def resolve(cls, given: Mapping[str, Any] | None, where: str = "") -> Values:
        """Every declared parameter's value (``given`` checked, the rest defaults)."""
        return resolve_parameters(cls.params, given or {}, where)

    def __init__(self, name: str, variables: list[Variable]):
        self.name = name
        self.variables: dict[str, Variable] = {}
        #: String and Binary variables (an FMU's; connections carry numbers only): name -> FMI type
        self.text_variables: dict[str, str] = {}
        #: the String and Binary outputs' current values, for the log
        self.text_outputs: dict[str, Any] = {}
        for v in variables:
            if v.name in self.variables:
                raise WiringError(f"component {name!r} declares variable {v.name!r} twice")
            self.variables[v.name] = v
        self.inputs: dict[str, np.ndarray] = {v.name: v.start_array() for v in variables if v.causality == "input"}
        self.outputs: dict[str, np.ndarray] = {v.name: v.start_array() for v in variables if v.causality == "output"}

    # --- protocol -------------------------------------------------------------------------------
    def connect_inputs(self, fed: frozenset[str]) -> None:
        """Which of its inputs connections feed (variable names), told by the master before
        :meth:`setup`; the others hold their start or given value for the whole run. Default: nothing
        (a native component reads every input from its buffer)."""

    def setup(self, start_time: float) -> None:
        """Prepare for a run starting at ``start_time``; outputs hold their values at that time."""

    def initialize(self, t0: float) -> None:
        """Compute outputs at ``t0`` from the inputs at ``t0`` (no state advance; may be called several
        times, inside initialization mode). Default: nothing."""

    def exit_initialization(self, t0: float) -> None:
        """Leave initialization mode (once, after the initial exchange settled). Default: nothing."""

    def do_step(self, t: float, h: float) -> None:
        raise NotImplementedError

    def terminate(self) -> None:
        """Release resources (files, FMU instances)."""

    # --- fast paths ------------------------------------------------------------------------------
    def rebind(self) -> None:
        """Called after the orchestrator replaced ``inputs``/``outputs`` arrays by views of its flat
        exchange buffers (same values): refresh anything that cached the old arrays."""

    def batch_key(self) -> object | None:
        """Components of one class with equal non-None keys may be stepped together by
        :meth:`make_batch` (same model and parameters but per-instance values). None: never."""
        return None

    @classmethod
    def make_batch(cls, members: list["Component"], inputs: np.ndarray, outputs: np.ndarray) -> "Batch":
        """A stepper for ``members`` (consecutive, one class, equal :meth:`batch_key`). ``inputs`` and
        ``outputs`` are (n, k) views of the members' rows of the flat buffers (row ``i`` holds member
        ``i``'s variables in declaration order). Default: step them one by one."""
        return Batch(members)

    # --- helpers ----------------------------------------------------------------------------------
    def of(self, causality: Causality) -> list[Variable]:
        return [v for v in self.variables.values() if v.causality == causality]


M = TypeVar("M", bound=Component)


class Batch(Generic[M]):
    """Steps several components (of type ``M``) together. This default steps them one by one; a
    class's own batch (plants, controllers) does it in one call with, per member, exactly the
    arithmetic of one."""

    def __init__(self, members: list[M]):
        self.members = members

    def setup(self, t0: float) -> None:
        """Called after every member's ``setup``."""

    def step(self, t: float, h: float) -> None:
        for c in self.members:
            self.current = c
            c.do_step(t, h)
        self.current = None

    current: M | None = None  # the member that failed, when known

    def compiled_part(self) -> Any:
        """The group's step as a part of a compiled run of steps (:mod:`cosim.core.compiled_run`): the
        :class:`~cosim.core.compiled_run.Part` of the core object its ``step`` calls; ``NoWork`` where a step
        does nothing; None (this default) where the step has no compiled form. Asked after ``setup``."""
        return None

    def part_failed(self, code: int, t: float, h: float) -> None:
        """Raise what ``step(t, h)`` raises where its part returned ``code`` (setting :attr:`current`)."""
        raise RuntimeError(f"{type(self).__name__}: its compiled part failed with code {code} at t = {t}")

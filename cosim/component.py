"""The component protocol: what the orchestrator steps, natively or as an FMU.

A component *declares* its variables once (name, size, causality, unit, description, start);
everything else is derived from that declaration: the input/output buffers, the FMI scalar names
``eta[1]..eta[6]``, the FMU model description, the connection checks.

Semantics (architecture.md, Components): ``outputs`` after ``do_step(t, h)`` are the values at
``t + h``; a *sampled* component (controller, network) computes them from the inputs at ``t`` and
they hold over the next interval. ``initialize(t0)`` computes the outputs at ``t0`` from the inputs
at ``t0`` without advancing any state (FMI initialization mode).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal, Mapping

import numpy as np

Causality = Literal["input", "output", "parameter"]


@dataclass(frozen=True)
class Variable:
    """One declared variable; vectors have ``size > 1`` and expand to ``name[1]..name[size]``."""

    name: str
    causality: Causality
    size: int = 1
    unit: str | tuple[str, ...] = ""  # one unit, or one per entry
    description: str = ""
    start: tuple[float, ...] | float = 0.0
    boolean: bool = False  # 0/1 valued (link_up, breach); carried as float natively

    def scalar_names(self) -> list[str]:
        return [self.name] if self.size == 1 else [f"{self.name}[{j}]" for j in range(1, self.size + 1)]

    def unit_of(self, j: int) -> str:
        return self.unit if isinstance(self.unit, str) else self.unit[j]

    def start_array(self) -> np.ndarray:
        return np.broadcast_to(np.asarray(self.start, dtype=float), (self.size,)).copy()


def vector_index(scalar: str) -> tuple[str, int | None]:
    """``"eta[3]" -> ("eta", 2)``; ``"gamma" -> ("gamma", None)`` (0-based index)."""
    if scalar.endswith("]") and "[" in scalar:
        base, idx = scalar[:-1].split("[", 1)
        if idx.isdigit() and int(idx) >= 1:
            return base, int(idx) - 1
    return scalar, None


class Component:
    """Base of native components. Subclasses set ``variables`` and implement ``do_step``.

    ``inputs`` and ``outputs`` map variable names to float arrays of the declared size, allocated
    once: the orchestrator copies into ``inputs`` in place and reads ``outputs`` without copies.
    """

    #: ``True`` for components whose outputs after ``do_step(t, h)`` are computed from the inputs at
    #: ``t`` (stepped first by the Gauss-Seidel master, in data-flow order).
    sampled: bool = False

    def __init__(self, name: str, variables: list[Variable]):
        self.name = name
        self.variables: dict[str, Variable] = {}
        for v in variables:
            if v.name in self.variables:
                raise ValueError(f"component {name!r} declares variable {v.name!r} twice")
            self.variables[v.name] = v
        self.inputs: dict[str, np.ndarray] = {
            v.name: v.start_array() for v in variables if v.causality == "input"
        }
        self.outputs: dict[str, np.ndarray] = {
            v.name: v.start_array() for v in variables if v.causality == "output"
        }

    # --- protocol -------------------------------------------------------------------------------
    def setup(self, start_time: float) -> None:
        """Prepare for a run starting at ``start_time``; outputs hold their values at that time."""

    def initialize(self, t0: float) -> None:
        """Compute outputs at ``t0`` from the inputs at ``t0`` (no state advance). Default: nothing."""

    def set_inputs(self, values: Mapping[str, np.ndarray]) -> None:
        for k, v in values.items():
            self.inputs[k][...] = v

    def do_step(self, t: float, h: float) -> None:
        raise NotImplementedError

    def get_outputs(self) -> Mapping[str, np.ndarray]:
        return self.outputs

    def terminate(self) -> None:
        """Release resources (files, FMU instances)."""

    # --- helpers ----------------------------------------------------------------------------------
    def of(self, causality: Causality) -> list[Variable]:
        return [v for v in self.variables.values() if v.causality == causality]


@dataclass(frozen=True)
class Connection:
    """``src.output -> dst.input``, whole vectors (``eta``) or single scalars (``eta[3]``)."""

    src: str
    src_var: str
    dst: str
    dst_var: str

    def __str__(self) -> str:
        return f"{self.src}.{self.src_var} -> {self.dst}.{self.dst_var}"


@dataclass
class System:
    """Components and connections of one co-simulation."""

    components: dict[str, Component] = field(default_factory=dict)
    connections: list[Connection] = field(default_factory=list)

    def add(self, component: Component) -> Component:
        if component.name in self.components:
            raise ValueError(f"two components are named {component.name!r}")
        self.components[component.name] = component
        return component

    def connect(self, src: str, src_var: str, dst: str, dst_var: str | None = None) -> None:
        self.connections.append(Connection(src, src_var, dst, dst_var or src_var))


def _resolve(system: System, comp: str, var: str, causality: Causality) -> tuple[Component, Variable, int | None] | str:
    c = system.components.get(comp)
    if c is None:
        return f"no component named {comp!r} (components: {', '.join(system.components)})"
    base, idx = vector_index(var)
    v = c.variables.get(var) or c.variables.get(base)
    if v is None or (v.name != var and idx is None):
        names = ", ".join(f"{x.name}" for x in c.of(causality))
        return f"component {comp!r} has no variable {var!r} ({causality}s: {names})"
    if v.causality != causality:
        return f"{comp}.{var} is a {v.causality}, a connection needs an {causality} on this side"
    if v.name == var:
        return c, v, None
    if idx is None or idx >= v.size:
        return f"{comp}.{var}: index out of range 1..{v.size}"
    return c, v, idx


def validate(system: System) -> list[str]:
    """Every problem of the wiring (unknown names, causality or size mismatch, inputs driven twice)."""
    problems: list[str] = []
    driven: dict[tuple[str, str, int | None], Connection] = {}
    for con in system.connections:
        src = _resolve(system, con.src, con.src_var, "output")
        dst = _resolve(system, con.dst, con.dst_var, "input")
        for r in (src, dst):
            if isinstance(r, str):
                problems.append(f"connection {con}: {r}")
        if isinstance(src, str) or isinstance(dst, str):
            continue
        (_, sv, si), (_, dv, di) = src, dst
        n_src = 1 if si is not None else sv.size
        n_dst = 1 if di is not None else dv.size
        if n_src != n_dst:
            problems.append(f"connection {con}: size {n_src} -> size {n_dst}")
        su = [sv.unit_of(j) for j in ([si] if si is not None else range(sv.size))]
        du = [dv.unit_of(j) for j in ([di] if di is not None else range(dv.size))]
        if len(su) == len(du) and any(a and b and a != b for a, b in zip(su, du)):
            problems.append(f"connection {con}: unit {su} -> {du}")
        keys = [(con.dst, dv.name, di)] if di is not None else [(con.dst, dv.name, None)]
        for key in keys:
            whole = (key[0], key[1], None)
            clash = driven.get(key) or (driven.get(whole) if key[2] is not None else None)
            if clash is None and key[2] is None:
                clash = next((c for k, c in driven.items() if k[:2] == key[:2]), None)
            if clash is not None:
                problems.append(f"input {con.dst}.{con.dst_var} is driven twice: by {clash} and by {con}")
            driven[key] = con
    return problems


def copy_plan(system: System) -> list[tuple[str, np.ndarray, np.ndarray]]:
    """``(dst_component, dst_view, src_view)`` triples: ``np.copyto(dst_view, src_view)`` moves one connection.

    Views are made once here, so the per-step exchange allocates nothing.
    """
    plan = []
    for con in system.connections:
        sc, sv, si = _resolve(system, con.src, con.src_var, "output")  # type: ignore[misc]
        dc, dv, di = _resolve(system, con.dst, con.dst_var, "input")  # type: ignore[misc]
        src = sc.outputs[sv.name] if si is None else sc.outputs[sv.name][si : si + 1]
        dst = dc.inputs[dv.name] if di is None else dc.inputs[dv.name][di : di + 1]
        plan.append((con.dst, dst, src))
    return plan

"""Systems: the plain description every backend is built from, and the live system it builds.

A :class:`SystemDescription` is data: components (kind, structure, parameter values, or an FMU
file), connections by name, and the experiment (start, stop, macro step, master). A scenario
resolves to one; the native backend, the FMU backend and the SSP export are each built from it,
and reading an SSP package gives one back (docs/architecture.md, "The system description").
A :class:`System` holds live components (native or FMU) and the same connections.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any, Callable, Literal, Mapping, TypeVar, get_args

import numpy as np

from .component import Component
from .errors import WiringError
from .variables import Causality, Variable, vector_index

C = TypeVar("C", bound=Component)  # System.add returns the component it was given, typed as given

Master = Literal["gauss-seidel", "jacobi"]
MASTERS: tuple[str, ...] = get_args(Master)


@dataclass(frozen=True)
class Transform:
    """What a connection does to the values it carries (SSP 1.0 transformations, unit conversions):
    ``y = factor x + offset``, or, with ``mapping``, a table of values (SSP's Boolean and Integer
    mapping transformations; a value the table lacks passes unchanged)."""

    factor: float = 1.0
    offset: float = 0.0
    mapping: tuple[tuple[float, float], ...] = ()

    def __call__(self, x: np.ndarray) -> np.ndarray:
        if self.mapping:
            out = np.array(x, dtype=float, copy=True)
            for a, b in self.mapping:
                out[x == a] = b
            return out
        return x * self.factor + self.offset

    def scalar(self, v: Any) -> Any:
        """One parameter value through the transformation (numbers only; others pass)."""
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            return v
        return float(self(np.array([float(v)]))[0])

    @staticmethod
    def compose(first: "Transform | None", then: "Transform | None") -> "Transform | None":
        """``then(first(x))``; None is the identity."""
        if first is None or then is None:
            return first if then is None else then
        if first.mapping and not then.mapping:
            return (
                Transform(mapping=tuple((a, then.factor * b + then.offset) for a, b in first.mapping))
                if (then.factor, then.offset) == (1.0, 0.0)
                else _unsupported()
            )
        if first.mapping or then.mapping:
            return _unsupported()
        return Transform(first.factor * then.factor, first.offset * then.factor + then.offset)


def _unsupported():
    raise WiringError("a value mapping combined with another transformation on one path is not supported")


@dataclass(frozen=True)
class Connection:
    """``src.output -> dst.input``, whole vectors (``eta``) or single scalars (``eta[3]``), through an
    optional :class:`Transform`."""

    src: str
    src_var: str
    dst: str
    dst_var: str
    transform: Transform | None = None

    def __str__(self) -> str:
        return f"{self.src}.{self.src_var} -> {self.dst}.{self.dst_var}"


@dataclass(frozen=True)
class ComponentSpec:
    """One component of a system description.

    ``kind`` names a registered component class (``"plant"``), or is ``"fmu"`` for any FMU file
    (``source``). ``parameters`` are by declared name, vectors as tuples; for a known kind they
    are complete (defaults filled in), so a description says everything a run uses.
    ``structure`` holds the class's structural arguments (a network's platoon size ``n``).
    ``input_starts`` sets inputs that no connection feeds (``"valid"``, ``"valid_2"``) to a value
    other than their declared start (a replaced source that publishes no such output).
    ``replaced`` is the spec an FMU of kind ``fmu`` stands in for (:mod:`cosim.core.replace`), and
    ``variable_map`` maps that spec's scalar variable names to the FMU's.
    """

    name: str
    kind: str
    parameters: Mapping[str, Any] = field(default_factory=dict)  # each of its Param's kind (Values)
    structure: Mapping[str, int] = field(default_factory=dict)
    source: str | None = None
    sampled: bool = False
    period: float | None = None  # its own step period, a whole multiple of h (None: every macro step)
    input_starts: Mapping[str, float] = field(default_factory=dict)
    replaced: "ComponentSpec | None" = None
    variable_map: Mapping[str, str] = field(default_factory=dict)


@dataclass(frozen=True)
class SystemDescription:
    name: str
    components: tuple[ComponentSpec, ...]
    connections: tuple[Connection, ...]
    t_start: float
    t_stop: float
    h: float
    master: Master = "gauss-seidel"
    description: str = ""

    def component(self, name: str) -> ComponentSpec:
        for c in self.components:
            if c.name == name:
                return c
        raise WiringError(f"no component named {name!r} in system {self.name!r}")

    def with_experiment(self, **changes) -> "SystemDescription":
        """A copy with ``t_start``, ``t_stop``, ``h`` or ``master`` changed."""
        return replace(self, **changes)


@dataclass
class System:
    """Live components and connections of one co-simulation."""

    components: dict[str, Component] = field(default_factory=dict)
    connections: list[Connection] = field(default_factory=list)

    def add(self, component: C) -> C:
        if component.name in self.components:
            raise WiringError(f"two components are named {component.name!r}")
        self.components[component.name] = component
        return component

    def connect(self, src: str, src_var: str, dst: str, dst_var: str | None = None) -> None:
        self.connections.append(Connection(src, src_var, dst, dst_var or src_var))


Factory = Callable[[ComponentSpec], Component]


def instantiate(desc: SystemDescription, factory: Factory) -> System:
    """The live system of ``desc``, each component made by ``factory`` (the backend)."""
    system = System()
    for spec in desc.components:
        c = system.add(factory(spec))
        c.period = spec.period
        for var, value in spec.input_starts.items():
            base, idx = vector_index(var)
            if base not in c.inputs:
                raise WiringError(f"{spec.name}: input_starts names {var!r}, which is not an input")
            c.inputs[base][slice(None) if idx is None else idx] = value
    system.connections.extend(desc.connections)
    return system


# --- wiring checks ---------------------------------------------------------------------------------
def _resolve(system: System, comp: str, var: str, causality: Causality) -> tuple[Component, Variable, int | None] | str:
    c = system.components.get(comp)
    if c is None:
        return f"no component named {comp!r} (components: {', '.join(system.components)})"
    base, idx = vector_index(var)
    v = c.variables.get(var) or c.variables.get(base)
    if v is None and var in c.text_variables:
        return (
            f"{comp}.{var} is {c.text_variables[var]}: connections carry numbers only (Real, Integer, "
            "Boolean, Enumeration and FMI 3.0's Float and Int types); String and Binary variables are "
            "parameters and logged outputs"
        )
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
    first: dict[tuple[str, str], tuple[str, str, int | None]] = {}  # each input's first driven key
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
        # a native variable is a float and takes any number; two FMU variables must hold one kind of value
        # (unless a transformation converts it)
        if sv.fmi_type is not None and dv.fmi_type is not None and sv.kind != dv.kind and con.transform is None:
            problems.append(
                f"connection {con}: {con.src}.{con.src_var} is {sv.fmi_type} ({sv.kind}), "
                f"{con.dst}.{con.dst_var} is {dv.fmi_type} ({dv.kind}); connect like types "
                "or convert with a transformation"
            )
        key = (con.dst, dv.name, di)
        whole = (key[0], key[1], None)
        clash = driven.get(key) or (driven.get(whole) if di is not None else None)
        if clash is None and di is None and key[:2] in first:  # a whole input, of which a part is driven
            clash = driven[first[key[:2]]]
        if clash is not None:
            problems.append(f"input {con.dst}.{con.dst_var} is driven twice: by {clash} and by {con}")
        driven[key] = con
        first.setdefault(key[:2], key)
    return problems


def group_connections(scalar: list[Connection], sizes: Mapping[tuple[str, str], int]) -> list[Connection]:
    """Scalar connections ``a.x[1] -> b.y[1] .. a.x[n] -> b.y[n]`` that cover two whole vectors
    in order become one ``a.x -> b.y`` (the inverse of the SSP export's expansion); the rest stay.

    ``sizes`` maps ``(component, vector variable)`` to its size.
    """
    out: list[Connection] = []
    i = 0
    while i < len(scalar):
        c = scalar[i]
        sb, si = vector_index(c.src_var)
        db, di = vector_index(c.dst_var)
        n = sizes.get((c.src, sb), 1)
        if si == 0 and di == 0 and n > 1 and sizes.get((c.dst, db)) == n and i + n <= len(scalar):
            run = scalar[i : i + n]
            if all(
                r.src == c.src and r.dst == c.dst and r.src_var == f"{sb}[{j + 1}]" and r.dst_var == f"{db}[{j + 1}]"
                for j, r in enumerate(run)
            ):
                out.append(Connection(c.src, sb, c.dst, db))
                i += n
                continue
        out.append(c)
        i += 1
    return out

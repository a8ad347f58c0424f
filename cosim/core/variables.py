"""What a component declares: its variables (inputs, outputs) and its parameters.

Both are declared once on the component class, the way pythonfmu registers variables and Drake
declares ports: the native component, the FMU's variables and ``modelDescription.xml``, the SSP
parameter values and the scenario's validation are all generated from these declarations.
Vectors expand to FMI scalar names ``eta[1]..eta[6]`` in one place, :func:`scalar_names`.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from typing import Any, Iterable, Literal, Mapping, cast

import numpy as np

from .errors import ParameterError

Causality = Literal["input", "output", "parameter"]
Kind = Literal["real", "integer", "boolean", "string", "binary"]
Unit = str | tuple[str, ...]  # one unit for every entry, or one per entry
Value = float | int | bool | str | tuple[float, ...]
#: a resolved parameter set, name -> value. Each value has its :class:`Param`'s declared kind,
#: checked at run time by :meth:`Param.check`; a static type per component would restate its
#: declaration, so the values are ``Any`` to the type checker.
Values = dict[str, Any]


def scalar_names(name: str, size: int) -> list[str]:
    """``("eta", 6) -> ["eta[1]", ..., "eta[6]"]``; a scalar keeps its name."""
    return [name] if size == 1 else [f"{name}[{j}]" for j in range(1, size + 1)]


def vector_index(scalar: str) -> tuple[str, int | None]:
    """``"eta[3]" -> ("eta", 2)``; ``"gamma" -> ("gamma", None)`` (0-based index)."""
    if scalar.endswith("]") and "[" in scalar:
        base, idx = scalar[:-1].split("[", 1)
        if idx.isdigit() and int(idx) >= 1:
            return base, int(idx) - 1
    return scalar, None


class _Scalars:
    """Scalar naming and per-entry units, shared by :class:`Variable` and :class:`Param`."""

    name: str
    size: int
    unit: Unit

    def scalar_names(self) -> list[str]:
        return scalar_names(self.name, self.size)

    def unit_of(self, j: int) -> str:
        return self.unit if isinstance(self.unit, str) else self.unit[j]


@dataclass(frozen=True)
class Variable(_Scalars):
    """One input or output; vectors have ``size > 1`` and expand to ``name[1]..name[size]``."""

    name: str
    causality: Causality
    size: int = 1
    unit: Unit = ""
    description: str = ""
    start: tuple[float, ...] | float = 0.0
    boolean: bool = False  # 0/1 valued (link_up, breach); carried as float natively
    #: the FMI type of an FMU's variable (``Real``, ``Int32``, ``Enumeration``, ...); None: a native
    #: variable (real, or boolean where ``boolean``). Every such value travels as a float64 in the
    #: exchange buffers: exact for every integer type up to 2**53 and for booleans (0/1).
    fmi_type: str | None = None

    def start_array(self) -> np.ndarray:
        return np.broadcast_to(np.asarray(self.start, dtype=float), (self.size,)).copy()

    @property
    def kind(self) -> Kind:
        """``real``, ``integer`` or ``boolean``: what a connection must agree on at both ends."""
        if self.fmi_type is None:
            return "boolean" if self.boolean else "real"
        return FMI_KIND[self.fmi_type]


#: Every FMI 2.0 and 3.0 variable type -> the kind of value it holds. String and Binary are not
#: exchanged through connections (the exchange buffers hold numbers); they are parameters and logged outputs.
FMI_KIND: dict[str, Kind] = {
    "Real": "real",
    "Float64": "real",
    "Float32": "real",
    "Integer": "integer",
    "Enumeration": "integer",
    **{f"{u}Int{b}": "integer" for u in ("", "U") for b in (8, 16, 32, 64)},
    "Boolean": "boolean",
    "String": "string",
    "Binary": "binary",
}


def _kind_of(default: Any) -> Kind:
    v = default[0] if isinstance(default, tuple) else default
    if isinstance(v, bool):
        return "boolean"
    if isinstance(v, int):
        return "integer"
    if isinstance(v, float):
        return "real"
    if isinstance(v, str):
        return "string"
    raise TypeError(f"cannot infer a parameter kind from the default {default!r}")


@dataclass(frozen=True)
class Param(_Scalars):
    """One parameter: name, kind, default, unit, bounds and description, declared once.

    ``kind`` follows the default's Python type (``float`` real, ``int`` integer, ``bool``
    boolean, ``str`` string) unless given. Vectors (``size > 1``) are real, take one number
    (broadcast) or ``size`` numbers, and are normalised to a tuple of floats. Bounds apply to
    every entry; ``choices`` restricts a string. ``optional``: ``None`` is allowed too (and may be
    the default), meaning "derived" as the description says.
    """

    name: str
    default: Value
    description: str = ""
    unit: Unit = ""
    size: int = 1
    kind: Kind | None = None
    gt: float | None = None
    ge: float | None = None
    lt: float | None = None
    le: float | None = None
    choices: tuple[str, ...] | None = None
    optional: bool = False

    def __post_init__(self) -> None:
        if self.kind is None:
            object.__setattr__(self, "kind", "real" if self.size > 1 else _kind_of(self.default))
        object.__setattr__(self, "default", self.check(self.default, "the declared default of "))

    # --- what is allowed ------------------------------------------------------------------------
    def allowed(self) -> str:
        """The allowed values in words, e.g. ``"a number in (0, 1)"``, ``"one of a, b"``."""
        if self.kind == "string":
            return "one of " + ", ".join(self.choices) if self.choices else "a string"
        if self.kind == "boolean":
            return "true or false"
        what = "an integer" if self.kind == "integer" else "a number"
        if self.size > 1:
            what = f"a number or {self.size} numbers"
        lo = f"> {self.gt:g}" if self.gt is not None else f">= {self.ge:g}" if self.ge is not None else ""
        hi = f"< {self.lt:g}" if self.lt is not None else f"<= {self.le:g}" if self.le is not None else ""
        if lo and hi:
            a = ("(" if self.gt is not None else "[") + f"{(self.gt if self.gt is not None else self.ge):g}"
            b = f"{(self.lt if self.lt is not None else self.le):g}" + (")" if self.lt is not None else "]")
            return f"{what} in {a}, {b}"
        return f"{what} {lo or hi}".rstrip()

    def minimum(self) -> float | None:
        """FMI ``min`` (inclusive; an exclusive bound is written as the bound itself)."""
        return self.ge if self.ge is not None else self.gt

    def maximum(self) -> float | None:
        return self.le if self.le is not None else self.lt

    def _in_bounds(self, x: float) -> bool:
        return (
            (self.gt is None or x > self.gt)
            and (self.ge is None or x >= self.ge)
            and (self.lt is None or x < self.lt)
            and (self.le is None or x <= self.le)
        )

    # --- at the FMI boundary ---------------------------------------------------------------------
    # A choice is an FMI Integer (its index in ``choices``), not a String: FMI 2 enumerations are
    # integer-valued, pythonfmu has no Enumeration type, and simple masters (FMPy's simulate_ssp)
    # cannot set String variables. The description lists the choices in a form choices_in reads.
    @property
    def fmi_kind(self) -> Kind:
        return "integer" if self.choices is not None else cast(Kind, self.kind)  # set by __post_init__

    def fmi_description(self) -> str:
        if self.choices is None:
            return self.description
        return self.description + CHOICES_MARK + json.dumps(list(self.choices))

    def to_fmi(self, value: Value) -> Value:
        return self.choices.index(value) if self.choices is not None else value

    def fmi_starts(self) -> tuple[Value, ...]:
        """The default as FMI start values, one per scalar (:meth:`scalar_names` order)."""
        return self.default if isinstance(self.default, tuple) else (self.to_fmi(self.default),)

    def fmi_bounds(self) -> tuple[float | None, float | None]:
        if self.choices is not None:
            return 0, len(self.choices) - 1
        return self.minimum(), self.maximum()

    def check(self, value: Any, where: str = "") -> Value | None:
        """``value`` normalised to this parameter's kind, or :class:`ParameterError` naming it.

        Types are strict: a string is never a number, a bool never a number, a float never an
        integer (``1.0`` for an integer is refused, as TOML keeps them apart).
        """

        def bad(why: str) -> ParameterError:
            return ParameterError(f"{where}{self.name} = {value!r}: {why}; allowed: {self.allowed()}")

        if value is None and self.optional:
            return None  # "derived": only an optional parameter takes it

        def number(x: Any) -> float:
            if isinstance(x, bool) or not isinstance(x, (int, float, np.integer, np.floating)):
                raise bad("not a number")
            x = float(x)
            if not math.isfinite(x):
                raise bad("not finite")
            if not self._in_bounds(x):
                raise bad("out of range")
            return x

        if self.size > 1:
            if isinstance(value, (str, bytes, Mapping)):
                raise bad("not a number or a list of numbers")
            if isinstance(value, (list, tuple, np.ndarray)):
                items = list(np.asarray(value, dtype=object).ravel()) if isinstance(value, np.ndarray) else list(value)
                if len(items) != self.size:
                    raise bad(f"{len(items)} values")
                return tuple(number(x) for x in items)
            return (number(value),) * self.size
        if self.kind == "real":
            return number(value)
        if self.kind == "integer":
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
                raise bad("not an integer")
            if not self._in_bounds(int(value)):
                raise bad("out of range")
            return int(value)
        if self.kind == "boolean":
            if not isinstance(value, (bool, np.bool_)):
                raise bad("not true or false")
            return bool(value)
        if not isinstance(value, str):
            raise bad("not a string")
        if self.choices is not None and value not in self.choices:
            raise bad("not allowed")
        return value


#: How a choice parameter's FMI description ends: the choices, by their FMI Integer value from 0.
CHOICES_MARK = " choices (FMI Integer from 0): "


def choices_in(description: str) -> tuple[str, ...] | None:
    """The choices a description written by :meth:`Param.fmi_description` lists, or None."""
    head, sep, tail = (description or "").rpartition(CHOICES_MARK)
    if not sep:
        return None
    try:
        choices = json.loads(tail)
    except ValueError:
        return None
    return tuple(choices) if isinstance(choices, list) and all(isinstance(c, str) for c in choices) else None


def resolve_parameters(params: Iterable[Param], given: Mapping[str, Any], where: str = "") -> Values:
    """Every declared parameter's value: ``given`` checked, the rest their defaults.

    Unknown names are an error naming the known ones (a typo never passes silently).
    """
    decl = {p.name: p for p in params}
    unknown = sorted(set(given) - set(decl))
    if unknown:
        raise ParameterError(f"{where}unknown parameter(s) {unknown}; known: {', '.join(decl)}")
    return {name: (p.check(given[name], where) if name in given else p.default) for name, p in decl.items()}


def stacked(arrays: list[np.ndarray], writeable: bool = False) -> np.ndarray | None:
    """A (len, size) view of equally spaced, equally sized 1-D arrays of one buffer (the flat
    exchange buffers make a platoon's per-UAV outputs such rows), or None if they are not."""
    if not arrays:
        return None
    a0 = arrays[0]
    size = a0.shape[0]
    if any(a.ndim != 1 or a.shape[0] != size or a.base is None or a.base is not a0.base for a in arrays):
        return None
    if any(a.strides[0] != a0.itemsize for a in arrays):
        return None
    addr = [a.__array_interface__["data"][0] for a in arrays]
    step = addr[1] - addr[0] if len(addr) > 1 else size * a0.itemsize
    if step <= 0 or any(b - a != step for a, b in zip(addr, addr[1:])):
        return None
    return np.lib.stride_tricks.as_strided(
        a0, shape=(len(arrays), size), strides=(step, a0.itemsize), writeable=writeable
    )

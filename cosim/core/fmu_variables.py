"""An FMU's variables as our components see them, read from its model description.

Scalars named ``x[1]..x[n]`` become one vector variable ``x`` of size ``n`` (FMI 3.0 arrays are one
already), so our own FMUs connect exactly like the native components. Every numeric FMI type
(FMI 2.0 Real, Integer, Boolean, Enumeration; FMI 3.0 Float32/64, Int8..UInt64, Boolean,
Enumeration) is a :class:`~cosim.core.variables.Variable` with its ``fmi_type``; String and Binary
inputs and outputs are kept apart (``text``): they are set as parameters and logged, not connected.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .errors import FMUError
from .variables import FMI_KIND, Causality, Variable, choices_in, vector_index

#: causalities that a user may set before the run (FMI 3.0 adds structural parameters)
SETTABLE = ("parameter", "structuralParameter", "input")


def is_fmi3(md) -> bool:
    return str(md.fmiVersion).startswith("3")


def _by_vr(md) -> dict[int, Any]:
    return {v.valueReference: v for v in md.modelVariables}


def array_size(md, sv, given: dict[str, Any] | None = None) -> int:
    """The number of entries of an FMI 3.0 array variable: its dimensions' fixed sizes or the
    values of the structural parameters they name (``given`` values first, else their starts)."""
    by_vr = _by_vr(md)
    n = 1
    for d in sv.dimensions:
        if d.start is not None:
            size = d.start
        else:
            p = by_vr.get(d.valueReference)
            size = (given or {}).get(p.name, p.start) if p is not None else None
        try:
            n *= int(size)
        except (TypeError, ValueError):
            raise FMUError(f"{md.modelName}: array {sv.name!r}: dimension of unknown size ({size!r})") from None
    return n


def number(fmi_type: str, text: Any) -> float:
    """A start value (XML text or a Python value) as the float it travels as; 0 when none."""
    if text is None or text == "":
        return 0.0
    if FMI_KIND.get(fmi_type) == "boolean":
        return 1.0 if str(text).strip().lower() in ("true", "1") else 0.0
    try:
        return float(text)
    except (TypeError, ValueError):
        return 0.0


def _starts(sv, n: int) -> tuple[float, ...] | float:
    if n == 1:
        return number(sv.type, sv.start)
    vals = str(sv.start).split() if sv.start not in (None, "") else []
    return tuple(number(sv.type, x) for x in vals) if len(vals) == n else 0.0


def fmu_variables(md, given: dict[str, Any] | None = None) -> tuple[list[Variable], dict[str, Any]]:
    """``(variables, parameters_by_name)``: the numeric inputs and outputs (vectors grouped), and
    every settable parameter. ``given`` parameter values fix the sizes of structural arrays."""
    groups: dict[tuple[str, Causality], dict[int, Any]] = {}  # causality: input or output (filtered above)
    params = {}
    out = []
    fmi3 = is_fmi3(md)
    for sv in md.modelVariables:
        if sv.causality in ("parameter", "structuralParameter"):
            params[sv.name] = sv
            continue
        if sv.causality not in ("input", "output"):
            continue
        if sv.type == "Clock":
            raise FMUError(
                f"{md.modelName}: variable {sv.name!r} is a Clock: clocked (scheduled or event-"
                "triggered) co-simulation is not supported by this fixed-step master"
            )
        kind = FMI_KIND.get(sv.type)
        if kind is None:
            raise FMUError(
                f"{md.modelName}: variable {sv.name!r} has type {sv.type!r}; supported: {', '.join(FMI_KIND)}"
            )
        if kind in ("string", "binary"):
            continue  # text_variables
        boolean = kind == "boolean"
        if fmi3 and sv.dimensions:
            n = array_size(md, sv, given)
            out.append(
                Variable(
                    sv.name, sv.causality, n, sv.unit or "", sv.description or "", _starts(sv, n), boolean, sv.type
                )
            )
            continue
        base, idx = vector_index(sv.name)
        groups.setdefault((base, sv.causality), {})[idx if idx is not None else -1] = sv
    for (base, causality), entries in groups.items():
        if -1 in entries:
            sv = entries[-1]
            out.append(
                Variable(
                    base,
                    causality,
                    1,
                    sv.unit or "",
                    sv.description or "",
                    number(sv.type, sv.start),
                    FMI_KIND[sv.type] == "boolean",
                    sv.type,
                )
            )
            continue
        n = max(entries) + 1
        if sorted(entries) != list(range(n)):
            raise FMUError(f"{md.modelName}: vector {base!r} has gaps in its indices {sorted(i + 1 for i in entries)}")
        svs = [entries[j] for j in range(n)]
        types = {s.type for s in svs}
        if len(types) > 1:
            raise FMUError(f"{md.modelName}: vector {base!r} mixes the types {sorted(types)}")
        out.append(
            Variable(
                base,
                causality,
                n,
                tuple(s.unit or "" for s in svs),
                svs[0].description or "",
                tuple(number(s.type, s.start) for s in svs),
                FMI_KIND[svs[0].type] == "boolean",
                svs[0].type,
            )
        )
    return out, params


def text_variables(md) -> dict[str, Any]:
    """String and Binary inputs and outputs by name (logged, set as parameters; never connected)."""
    return {
        sv.name: sv
        for sv in md.modelVariables
        if sv.causality in ("input", "output") and FMI_KIND.get(sv.type) in ("string", "binary")
    }


def _enum_items(md, sv) -> dict[str, int]:
    t = sv.declaredType
    return {i.name: int(i.value) for i in getattr(t, "items", None) or []}


def _value(md, sv, v: Any, where: str, key: str) -> Any:
    """``v`` as a value of ``sv``'s FMI type, or an error naming the parameter and what is allowed."""
    kind = FMI_KIND.get(sv.type)
    if kind is None:
        raise FMUError(f"{where}: parameter {key!r}: the FMU declares it {sv.type}; supported: {', '.join(FMI_KIND)}")
    if sv.type == "Enumeration" and isinstance(v, str):
        items = _enum_items(md, sv)
        if v in items:
            return items[v]
        raise FMUError(
            f"{where}: parameter {key!r} = {v!r}: allowed items are {', '.join(map(repr, items))} "
            "(or their integer values)"
        )
    if kind == "integer":
        choices = choices_in(sv.description)
        if choices is not None and isinstance(v, str):  # a choice travels as its index (Param.fmi_kind)
            if v not in choices:
                raise FMUError(
                    f"{where}: parameter {key!r} = {v!r}: allowed values are {', '.join(map(repr, choices))}"
                )
            return choices.index(v)
    if kind == "binary":
        if isinstance(v, (bytes, bytearray)):
            return bytes(v)
        if isinstance(v, str):
            try:
                return bytes.fromhex(v)
            except ValueError:
                pass
        raise FMUError(f'{where}: parameter {key!r} = {v!r}: the FMU declares it Binary; give hex digits ("666f6f")')
    if not _fits(kind, v):
        raise FMUError(f"{where}: parameter {key!r} = {v!r}: the FMU declares it {sv.type}")
    return {"real": float, "integer": int, "boolean": bool, "string": str}[kind](v)


def expand_parameters(md, given: dict[str, Any], where: str) -> list[tuple[Any, Any]]:
    """``(scalar_variable, value)`` for each given parameter (or input start), converted to its FMI type:
    a vector name (``eta0``) expands to its scalars ``eta0[1]..`` (a single value broadcasts), a scalar
    name (``eta0[2]``) is itself, an FMI 3.0 array takes a list (its value is that list)."""
    by_name = {sv.name: sv for sv in md.modelVariables}
    params = [sv.name for sv in md.modelVariables if sv.causality in SETTABLE]
    out = []
    for key, value in given.items():
        if key in by_name and getattr(by_name[key], "dimensions", None):  # an FMI 3.0 array
            sv = by_name[key]
            n = array_size(md, sv, given)
            vals = list(np.ravel(value)) if np.ndim(value) else [value] * n
            if len(vals) != n:
                raise FMUError(f"{where}: parameter {key!r} has {n} entries, got {len(vals)} values")
            out.append((sv, [_value(md, sv, x, where, key) for x in vals]))
            continue
        if key in by_name:
            items = [(key, value)]
        else:
            n = len([k for k in params if vector_index(k)[0] == key])
            if n == 0:
                names = sorted({vector_index(k)[0] for k in params})
                raise FMUError(f"{where}: no parameter {key!r}; parameters and inputs: {', '.join(names)}")
            if isinstance(value, str):
                vals = [value] * n
            else:
                arr = (
                    np.asarray(value, dtype=object).ravel() if np.ndim(value) else np.asarray([value] * n, dtype=object)
                )
                if arr.size != n:
                    raise FMUError(f"{where}: parameter {key!r} has {n} entries, got {arr.size} values")
                vals = list(arr)
            items = [(f"{key}[{j + 1}]", vals[j]) for j in range(n)]
        for scalar, v in items:
            sv = by_name[scalar]
            if sv.causality not in SETTABLE:
                raise FMUError(
                    f"{where}: {scalar!r} is a{'n' if sv.causality[0] in 'aeiou' else ''} "
                    f"{sv.causality}, not a parameter or an input"
                )
            if sv.variability == "constant":
                raise FMUError(f"{where}: {scalar!r} is a constant of the FMU; it cannot be set")
            out.append((sv, _value(md, sv, v, where, scalar)))
    return out


def _fits(kind: str | None, v: Any) -> bool:
    """Whether a value is one of an FMI kind (strictly: a string is never a number, a bool never a Real)."""
    if kind == "real":
        return isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, (bool, np.bool_))
    if kind == "integer":
        return isinstance(v, (int, np.integer)) and not isinstance(v, (bool, np.bool_))
    if kind == "boolean":
        return isinstance(v, (bool, np.bool_))
    return isinstance(v, str)

"""Replacing a component of a system description by an FMU from another tool.

A replacement is an edit of the one :class:`~cosim.core.system.SystemDescription`: the replaced
component's spec gives way to the FMU's (same name), and every connection that touched it is
rewritten into the FMU's own variable names, so the result is an ordinary description that every
backend, the wiring checks and the SSP export take as they are.

The *variable map* says which FMU variable stands for which of ours, FMU name first:
``{"u[1]": "tau[1]", ...}`` scalar by scalar, or ``{"u": "tau"}`` for a whole vector (FMU
scalars ``u[1]..u[k]`` to ``tau[1]..tau[k]``). An FMU variable with the name and causality of
one of ours maps to it without being listed (our own FMUs need no map). The map is checked
against both sides: names exist, an FMU output stands for one of our outputs and an input for an
input, sizes agree, and units agree where both sides declare one.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Mapping

from .errors import WiringError
from .system import ComponentSpec, Connection, SystemDescription
from .variables import Variable, vector_index


class ReplacementError(WiringError):
    """A replacement that cannot be made (names, causality, units, a needed output missing)."""


def _scalars(variables: list[Variable]) -> dict[str, tuple[Variable, int]]:
    """``scalar name -> (variable, 0-based entry)``."""
    return {s: (v, j) for v in variables for j, s in enumerate(v.scalar_names())}


@dataclass(frozen=True)
class ScalarMap:
    """Our scalar names to the FMU's, both ways, for inputs and outputs."""

    ours_to_theirs: Mapping[str, str]

    @property
    def theirs_to_ours(self) -> dict[str, str]:
        return {b: a for a, b in self.ours_to_theirs.items()}

    def theirs(self, ours: str) -> str | None:
        return self.ours_to_theirs.get(ours)


def expand_map(theirs: list[Variable], ours: list[Variable], given: Mapping[str, str], where: str) -> ScalarMap:
    """The scalar map of ``given`` (FMU name -> our name, scalars or whole vectors) plus the
    implicit identity of equal names with equal causality. Raises :class:`ReplacementError`."""
    t_sc, o_sc = _scalars(theirs), _scalars(ours)
    t_vec = {v.name: v for v in theirs}
    o_vec = {v.name: v for v in ours}
    out: dict[str, str] = {}  # ours -> theirs

    def add(t: str, o: str) -> None:
        (tv, tj), (ov, oj) = t_sc[t], o_sc[o]
        if tv.causality != ov.causality:
            raise ReplacementError(
                f"{where}: map {t!r} = {o!r}: the FMU's {t} is an {tv.causality}, our {o} "
                f"is an {ov.causality} (an FMU output must stand for an output)"
            )
        tu, ou = tv.unit_of(tj), ov.unit_of(oj)
        if tu and ou and tu != ou:
            raise ReplacementError(f"{where}: map {t!r} = {o!r}: unit {tu!r} -> {ou!r}")
        if o in out and out[o] != t:
            raise ReplacementError(f"{where}: map: {o!r} is mapped twice ({out[o]!r} and {t!r})")
        out[o] = t

    for t, o in given.items():
        if not isinstance(o, str):
            raise ReplacementError(f"{where}: map {t!r} = {o!r}: the value must be one of our variable names")
        if t in t_sc and o in o_sc:
            add(t, o)
            continue
        if t in t_vec and o in o_vec and t not in t_sc:  # whole vectors
            tv, ov = t_vec[t], o_vec[o]
            if tv.size != ov.size:
                raise ReplacementError(
                    f"{where}: map {t!r} = {o!r}: the FMU's {t} has {tv.size} entries, our {o} has {ov.size}"
                )
            for a, b in zip(tv.scalar_names(), ov.scalar_names()):
                add(a, b)
            continue
        if t not in t_sc and t not in t_vec:
            names = ", ".join(v.name for v in theirs)
            raise ReplacementError(
                f"{where}: map {t!r}: the FMU has no variable {t!r} (its inputs and outputs: {names})"
            )
        names = ", ".join(v.name for v in ours)
        raise ReplacementError(
            f"{where}: map {t!r} = {o!r}: the replaced component has no variable {o!r}"
            + (" of that size" if o in o_vec or o in o_sc else "")
            + f" (its variables: {names})"
        )
    mapped_theirs = set(out.values())
    for s, (tv, _) in t_sc.items():  # implicit identity
        if s in o_sc and s not in out and s not in mapped_theirs and o_sc[s][0].causality == tv.causality:
            add(s, s)
    return ScalarMap(out)


@dataclass
class Replacement:
    """What a replacement changed: the new description and what the FMU does not take or give."""

    description: SystemDescription
    name: str
    dropped_inputs: list[str] = field(default_factory=list)  # our inputs the FMU does not read
    missing_outputs: list[str] = field(default_factory=list)  # our outputs the FMU does not publish
    held_inputs: dict[str, float] = field(default_factory=dict)  # "comp.input" -> start (its source is gone)


def _vector_of(names: list[str]) -> str | None:
    """``["u[1]", .., "u[k]"]`` in order -> ``"u"`` (one vector connection), else None."""
    bases = {vector_index(s)[0] for s in names}
    if len(bases) != 1 or [vector_index(s)[1] for s in names] != list(range(len(names))):
        return None
    return bases.pop()


def replace_component(
    desc: SystemDescription,
    spec: ComponentSpec,
    theirs: list[Variable],
    ours: list[Variable],
    given_map: Mapping[str, str],
    absent_outputs: Mapping[str, float] | None = None,
    where: str = "",
) -> Replacement:
    """``desc`` with component ``spec.name`` replaced by ``spec`` (an FMU whose variables are ``theirs``;
    ``ours`` the replaced component's declared variables).

    Connections into the replaced component are rewritten to the FMU's inputs, or dropped where the
    FMU reads nothing for them. A connection out of it needs the FMU's output, except for the outputs
    in ``absent_outputs`` (name -> value): their destinations hold that value as a start instead.
    """
    name = spec.name
    where = where or f"replacing {name}"
    desc.component(name)  # the replaced component exists
    smap = expand_map(theirs, ours, given_map, where)
    o_vec = {v.name: v for v in ours}
    rep = Replacement(desc, name)

    def scalars_of(var: str) -> list[str]:
        base, idx = vector_index(var)
        if idx is None and base in o_vec:
            return o_vec[base].scalar_names()
        return [var]

    cons: list[Connection] = []
    fed_missing: dict[str, list[Connection]] = {}  # our outputs the FMU lacks -> the connections they fed
    for c in desc.connections:
        if c.dst == name:
            cons += _into_fmu(c, scalars_of(c.dst_var), smap, rep, where)
        elif c.src == name:
            out = _out_of_fmu(c, scalars_of(c.src_var), smap)
            if out is None:
                fed_missing.setdefault(c.src_var, []).append(c)
            else:
                cons += out
        else:
            cons.append(c)
    _hold_absent_outputs(fed_missing, dict(absent_outputs or {}), rep, where)
    rep.missing_outputs += [
        v.name for v in ours if v.causality == "output" and any(smap.theirs(s) is None for s in v.scalar_names())
    ]
    rep.description = _with_fmu(
        desc,
        replace(spec, replaced=desc.component(name), variable_map=dict(smap.ours_to_theirs)),
        rep.held_inputs,
        cons,
    )
    return rep


def _into_fmu(c: Connection, ours_s: list[str], smap: ScalarMap, rep: Replacement, where: str) -> list[Connection]:
    """A connection into the replaced component, to the FMU's inputs (``[]``: the FMU reads none of it,
    recorded as a dropped input); ``ours_s`` the scalars of our input it feeds."""
    theirs_s = [smap.theirs(s) for s in ours_s]
    if all(t is None for t in theirs_s):
        if c.dst_var not in rep.dropped_inputs:
            rep.dropped_inputs.append(c.dst_var)
        return []
    theirs = [t for t in theirs_s if t is not None]
    if len(theirs) < len(theirs_s):
        raise ReplacementError(
            f"{where}: the FMU reads only part of our input {c.dst_var} "
            f"({', '.join(s for s, t in zip(ours_s, theirs_s) if t)}); map all of it"
        )
    src_s = [c.src_var] if len(ours_s) == 1 else [f"{vector_index(c.src_var)[0]}[{j + 1}]" for j in range(len(ours_s))]
    vec = _vector_of(theirs)
    if vec is not None and len(theirs) > 1:
        return [Connection(c.src, c.src_var, c.dst, vec)]
    return [Connection(c.src, a, c.dst, b) for a, b in zip(src_s, theirs)]


def _out_of_fmu(c: Connection, ours_s: list[str], smap: ScalarMap) -> list[Connection] | None:
    """A connection out of the replaced component, from the FMU's outputs; None where the FMU lacks one."""
    theirs_s = [smap.theirs(s) for s in ours_s]
    theirs = [t for t in theirs_s if t is not None]
    if len(theirs) < len(theirs_s):
        return None
    dst_s = [c.dst_var] if len(ours_s) == 1 else [f"{vector_index(c.dst_var)[0]}[{j + 1}]" for j in range(len(ours_s))]
    vec = _vector_of(theirs)
    if vec is not None and len(theirs) > 1:
        return [Connection(c.src, vec, c.dst, c.dst_var)]
    return [Connection(c.src, a, c.dst, b) for a, b in zip(theirs, dst_s)]


def _hold_absent_outputs(
    fed_missing: dict[str, list[Connection]], absent: dict[str, float], rep: Replacement, where: str
) -> None:
    """Each of our outputs the FMU lacks: its destinations hold the value ``absent`` gives, else an error."""
    for var, lost in fed_missing.items():
        if var not in absent:
            feeds = ", ".join(f"{c.dst}.{c.dst_var}" for c in lost)
            raise ReplacementError(
                f"{where}: the FMU has no output for our {var}, which feeds {feeds}; map one of its outputs to {var!r}"
            )
        for c in lost:
            rep.held_inputs[f"{c.dst}.{c.dst_var}"] = absent[var]


def _with_fmu(
    desc: SystemDescription, spec: ComponentSpec, held_inputs: dict[str, float], cons: list[Connection]
) -> SystemDescription:
    """``desc`` with ``spec`` in place of the component of its name, the held inputs as starts, ``cons``."""
    held: dict[str, dict[str, float]] = {}
    for key, value in held_inputs.items():
        comp, var = key.split(".", 1)
        held.setdefault(comp, {})[var] = value
    comps = []
    for c in desc.components:
        if c.name == spec.name:
            c = spec
        if c.name in held:
            c = replace(c, input_starts={**c.input_starts, **held[c.name]})
        comps.append(c)
    return replace(desc, components=tuple(comps), connections=tuple(cons))

"""Platoon components replaced by FMUs from other tools (``[[fmu]] replaces = ...``).

Each replaced component of the described platoon gives way to the FMU through
:func:`cosim.core.replace.replace_component`: the FMU takes the replaced component's name, its
connections are rewritten into the FMU's variable names (through the ``map``), and the replaced
component's parameter values go to the FMU's parameters of the same (mapped) name unless
``inherit_parameters = false``. A plant or reference that publishes no ``valid`` flag is taken as
valid from the start (the flag's destinations hold 1). What the FMU does not read or publish is
collected here, said once at load time, and reported in the metrics (:mod:`cosim.platoon.running.views`
derives what it can for the monitor and the log).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from ...core.fmu import fmu_variables, open_fmu
from ...core.replace import Replacement, ReplacementError, replace_component
from ...core.system import ComponentSpec, SystemDescription
from ...core.variables import vector_index
from ..components import KINDS
from ..components.fmu_catalogue import builtin_model_description
from .model import FmuSection, Scenario

#: outputs a replacement may lack although they feed others: their destinations hold this value
ABSENT_OK = {"plant": {"valid": 1.0}, "reference": {"valid": 1.0}}


def kind_of(name: str) -> str:
    """``controller_3 -> controller``, ``network -> network``."""
    return name.rsplit("_", 1)[0] if name.startswith(("controller_", "plant_", "attitude_")) else name


def fmu_model(sc: Scenario, f: FmuSection):
    """``(source, model description)`` of an [[fmu]] (a builtin one is read from its sources)."""
    if f.path.startswith("builtin:"):
        return f.path, builtin_model_description(f.path.split(":", 1)[1], where=f"[[fmu]] {f.name}: path = {f.path!r}")
    path = sc.fmu_path(f)
    _, md = open_fmu(path)
    return str(path.resolve()), md


@dataclass
class ReplacementInfo:
    """What one replacement changed, for the load-time message, the metrics and the report."""

    name: str  # the replaced component (controller_3)
    kind: str  # its kind (controller)
    fmu: str  # the FMU file's name
    fmu_name: str  # the [[fmu]] entry's name
    dropped_inputs: list[str] = field(default_factory=list)
    missing_outputs: list[str] = field(default_factory=list)
    held_inputs: dict[str, float] = field(default_factory=dict)
    inherited: list[str] = field(default_factory=list)

    def as_dict(self) -> dict:
        return {
            "kind": self.kind,
            "fmu": self.fmu,
            "entry": self.fmu_name,
            "dropped_inputs": self.dropped_inputs,
            "missing_outputs": self.missing_outputs,
            "held_inputs": self.held_inputs,
            "inherited_parameters": self.inherited,
        }

    def message(self) -> str:
        out = f"{self.name} is {self.fmu} ([[fmu]] {self.fmu_name})"
        if self.missing_outputs:
            out += f"; it does not publish {', '.join(self.missing_outputs)}"
        if self.dropped_inputs:
            out += f"; it does not read {', '.join(self.dropped_inputs)}"
        if self.held_inputs:
            out += "; " + ", ".join(f"{k} held at {v:g}" for k, v in self.held_inputs.items())
        return out


def _parameter_map(f: FmuSection, params: dict) -> tuple[dict[str, str], dict[str, str]]:
    """The [[fmu]] map split into (variables, parameters): a key naming an FMU parameter (a scalar
    or a vector's base name) renames one of our parameters."""
    bases = {vector_index(k)[0] for k in params} | set(params)
    var_map = {k: v for k, v in f.map.items() if k not in bases}
    par_map = {k: v for k, v in f.map.items() if k in bases}
    return var_map, par_map


def apply_replacements(sc: Scenario, desc: SystemDescription) -> tuple[SystemDescription, list[ReplacementInfo]]:
    """``desc`` with every replacement of ``sc`` made; raises CosimError subclasses naming the entry."""
    infos = []
    for name, f in sc.replacements().items():
        kind = kind_of(name)
        old = desc.component(name)
        source, md = fmu_model(sc, f)
        theirs, fmu_params = fmu_variables(md)
        var_map, par_map = _parameter_map(f, fmu_params)
        fmu_bases = {vector_index(k)[0] for k in fmu_params} | set(fmu_params)
        ours_params = {p.name for p in KINDS[kind].params}
        for k, v in par_map.items():
            if v not in ours_params:
                raise ReplacementError(f"[[fmu]] {f.name}: map {k!r} = {v!r}: {name} has no parameter {v!r}")
        to_fmu = {v: k for k, v in par_map.items()}
        inherited = {}
        if f.inherit_parameters:
            for p, value in old.parameters.items():
                target = to_fmu.get(p, p)
                if target in fmu_bases:
                    inherited[target] = value
        params = {**inherited, **{k: (tuple(v) if isinstance(v, list) else v) for k, v in f.parameters.items()}}
        cls = KINDS[kind]
        spec = ComponentSpec(
            name,
            "fmu",
            params,
            source=source,
            sampled=cls.sampled if f.sampled is None else f.sampled,
            period=old.period,
        )
        rep: Replacement = replace_component(
            desc,
            spec,
            theirs,
            cls.declare(**old.structure),
            var_map,
            ABSENT_OK.get(kind),
            where=f"[[fmu]] {f.name} replacing {name}",
        )
        desc = rep.description
        fmu_file = f"{source.split(':', 1)[1]}.fmu" if source.startswith("builtin:") else Path(source).name
        infos.append(
            ReplacementInfo(
                name,
                kind,
                fmu_file,
                f.name,
                rep.dropped_inputs,
                rep.missing_outputs,
                rep.held_inputs,
                sorted(k for k in inherited if k not in f.parameters),
            )
        )
    return desc, infos

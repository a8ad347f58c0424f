"""Several runs of one shape stepped as one system: a sweep's runs batched across platoons.

The cost of a UAV-step falls with the platoon's size (the plants' RK4 and the law are one compiled
call per batch, whatever its length: ``cosim bench`` case (b)), so a sweep's runs that differ only
in their initial conditions are cheaper stepped together. :func:`run_together` builds each run's
platoon as usual, renames its components ``r{j}.{name}`` and puts all of them into one system,
interleaved so that the j-th plants (and controllers) of every run are neighbours: the orchestrator
then batches the plants and the controllers of every run into one plant batch and one controller
batch (they do not feed each other). Each run keeps its own reference, network and monitor, so its
metrics are its own, and the same numbers as the run alone (each member of a batch is computed as
on its own; ``tests/test_sweep.py`` holds the rows equal). One run that fails ends the system; the
caller then runs each alone (:func:`cosim.platoon.studies.sweep.run_group`).
"""

from __future__ import annotations

from dataclasses import replace

from ...core.orchestrator import Orchestrator, RunResult
from ...core.system import System
from ..scenario.description import describe_with_replacements
from ..scenario.model import Scenario
from .assembly import Platoon, build_platoon
from .monitor import Monitor
from .run import run_info_of


def why_not_together(scenarios: list[Scenario]) -> str | None:
    """Why ``scenarios`` cannot run as one system, or None: native components only (their time grids
    and masters must be one too: :func:`run_together` checks their descriptions)."""
    if any(sc.run.backend != "native" or sc.fmu for sc in scenarios):
        return "an FMU backend or FMUs in the system"
    return None


def merged(platoons: list[Platoon]) -> System:
    """One system of every platoon's components (renamed ``r{j}.{name}``), the j-th component of every
    platoon next to each other, and every platoon's connections."""
    system = System()
    parts = [list(p.system.components.values()) for p in platoons]
    for j, comps in enumerate(parts):
        for c in comps:
            c.name = f"r{j}.{c.name}"
    for pos in range(max(len(c) for c in parts)):
        for comps in parts:
            if pos < len(comps):
                system.add(comps[pos])
    for j, p in enumerate(platoons):
        for con in p.system.connections:
            system.connections.append(replace(con, src=f"r{j}.{con.src}", dst=f"r{j}.{con.dst}"))
    return system


def run_together(scenarios: list[Scenario]) -> tuple[RunResult, list[dict]]:
    """Step ``scenarios`` (of one :func:`shape`, no FMUs) as one system, no logs: the run's result
    and each scenario's metrics, in order."""
    why = why_not_together(scenarios)
    if why is not None:
        raise ValueError(f"these runs cannot be stepped together: {why}")
    platoons, monitors = [], []
    for sc in scenarios:
        desc, replacements = describe_with_replacements(sc)
        p = build_platoon(desc, sc.run.backend)
        p.replacements = replacements
        platoons.append(p)
        monitors.append(Monitor(p, sc.controller_params(), sc.network.safety_distance, run_info_of(sc, p), []))
    grids = {(p.description.t_start, p.description.t_stop, p.description.h, p.description.master) for p in platoons}
    if len(grids) > 1:
        raise ValueError(f"these runs cannot be stepped together: their time grids or masters differ ({sorted(grids)})")
    ((t_start, t_stop, h, master),) = grids
    orch = Orchestrator(merged(platoons), h, t_start, t_stop, master, monitors)
    result = orch.run()
    return result, [m.metrics() for m in monitors]

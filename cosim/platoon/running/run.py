"""Run a scenario: describe its system, build it with a backend, step it, collect metrics, log it."""

from __future__ import annotations

import re
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Callable

from ... import compiled_core as compiled
from ...core.live import LiveServer
from ...core.orchestrator import Orchestrator, RunResult
from ...core.progress import ProgressBar
from ...core.ssp_read import SspPackage, read_ssp
from ...core.system import instantiate
from ...core.timegrid import whole_steps
from ..errors import ScenarioError
from ..scenario.checks import check_scenario, master_warnings
from ..scenario.description import describe_with_replacements
from ..scenario.model import Scenario
from .assembly import Backend, Platoon, build_platoon, factory
from .monitor import Event, Monitor
from .provenance import overrides_hash, run_info, versions

if TYPE_CHECKING:
    from ..review.layout import SceneScale


@dataclass
class RunOutput:
    result: RunResult
    metrics: dict
    log_path: Path | None
    #: the log's topics and its JSON topics' schema fields, once it is finished (McapLogger.written)
    log_written: tuple[set[str], dict[str, set[str]]] | None = None
    #: the sizes its scene is drawn at (McapLogger.scale)
    log_scale: SceneScale | None = None


def default_log_path(sc: Scenario, preset: str | None = None, overrides: list[str] | None = None) -> Path:
    """``runs/<run.name>-<preset>[-<hash of the --set overrides>].mcap``."""
    suffix = f"-{overrides_hash(overrides)}" if overrides else ""
    return Path("runs") / f"{sc.run.name}-{preset or sc.preset}{suffix}.mcap"


def with_run_options(
    sc: Scenario, preset: str | None = None, backend: str | None = None, master: str | None = None
) -> Scenario:
    """``sc`` with the command line's ``--preset``, ``--backend`` and ``--master`` applied."""
    if preset is not None:
        sc = sc.model_copy(update={"controller": sc.controller.model_copy(update={"preset": preset})})
    run = {k: v for k, v in (("backend", backend), ("master", master)) if v is not None}
    if run:
        sc = sc.model_copy(update={"run": sc.run.model_copy(update=run)})
    return sc


def run_scenario(
    sc: Scenario,
    preset: str | None = None,
    log_path: Path | str | None = None,
    progress: bool = False,
    backend: str | None = None,
    master: str | None = None,
    check: bool = True,
    argv: list[str] | None = None,
    realtime: float | None = None,
    live: LiveServer | None = None,
    notes: Callable[[str], None] | None = None,
) -> RunOutput:
    """Check, describe, build and run ``sc``; ``notes`` gets one line per replaced component (what its
    FMU does not read or publish), said once before the run. ``log_path=None`` writes no MCAP (metrics only);
    ``realtime``: keep simulated time at that factor x wall time (:class:`~cosim.core.pacing.RealTimePacer`);
    ``live``: also serve the log's channels and messages to Foxglove while the run goes."""
    sc = with_run_options(sc, preset, backend, master)
    if check:
        problems = check_scenario(sc)
        if problems:
            raise ScenarioError("\n".join(problems))
    if notes is not None:
        for w in master_warnings(sc):
            notes(w)
    desc, replacements = describe_with_replacements(sc)
    for r in replacements:
        if notes is not None:
            notes(r.message())
    platoon = build_platoon(desc, sc.run.backend)
    platoon.replacements = replacements
    return run_platoon(sc, platoon, log_path, progress, argv, realtime, live)


def run_info_of(sc: Scenario, platoon: Platoon) -> dict:
    """What the metrics say of the run itself: scenario, preset, master, backend, dynamics path, n, h."""
    desc = platoon.description
    return {
        "scenario": sc.run.name,
        "preset": sc.preset,
        "master": desc.master,
        "backend": platoon.backend,
        "dynamics": "compiled" if compiled.AVAILABLE else "python",  # cosim/compiled_core/__init__.py
        "n": platoon.n,
        "h": desc.h,
    }


def run_platoon(
    sc: Scenario,
    platoon: Platoon,
    log_path: Path | str | None = None,
    progress: bool = False,
    argv: list[str] | None = None,
    realtime: float | None = None,
    live: LiveServer | None = None,
) -> RunOutput:
    """Run an already built platoon (any backend) of scenario ``sc``."""
    if live is not None and log_path is None:
        raise ValueError("a live view serves the log's messages: give a log path")
    desc = platoon.description
    params = sc.controller_params()
    info = run_info_of(sc, platoon)
    events: list[Event] = []
    views = None
    if any(s.replaced is not None for s in desc.components):
        from .views import PlatoonViews

        views = PlatoonViews(platoon, sc.network.range)
        for r in platoon.replacements:
            events.append(Event(desc.t_start, "INFO", "replacement", r.message()))
    monitor = Monitor(platoon, params, sc.network.safety_distance, info, events, views=views)
    observers: list = [monitor] if views is None else [views, monitor]
    pacer = None
    if realtime is not None:
        from ...core.pacing import RealTimePacer

        def overrun(t: float, late: float) -> None:
            events.append(Event(t, "WARNING", "overrun", f"{late * 1e3:.1f} ms behind real time (x{realtime:g})"))

        pacer = RealTimePacer(realtime, overrun)
    logger = None
    if log_path is not None:
        from ..review.layout import scene_scale
        from ..review.mcap_log import McapLogger

        attachments = {}
        if sc.source is not None and Path(sc.source).is_file() and Path(sc.source).suffix == ".toml":
            attachments[Path(sc.source).name] = Path(sc.source).read_bytes()
        for v in platoon.vehicles:
            attachments.setdefault(v.airframe.path.name, v.airframe.path.read_bytes())
        logger = McapLogger(
            log_path,
            platoon,
            monitor,
            every=sc.log.log_every,
            scene_every=sc.log.scene_every,
            safety_distance=sc.network.safety_distance,
            comm_range=sc.network.range,
            scenario_toml=sc.to_toml(),
            attachments=attachments,
            metadata=versions,  # looked up where the log is written (its process)
            run_info=run_info(argv),
            live=live,
            extra_metrics=lambda: _extra_metrics(pacer, views, platoon),
            views=views,
            scale=scene_scale(sc.initial_eta()[:, :3], [v.airframe for v in platoon.vehicles]),
        )
        observers.append(logger)
    if progress:
        observers.append(ProgressBar(sc.run.name))
    if pacer is not None:
        observers.insert(0, pacer)  # paces the others (finished first), reads and writes nothing of the system
    orch = Orchestrator(platoon.system, desc.h, desc.t_start, desc.t_stop, desc.master, observers)
    result = orch.run()
    metrics = {**monitor.metrics(), **_extra_metrics(pacer, views, platoon)}
    written = None if logger is None else logger.written
    scale = None if logger is None else logger.scale
    return RunOutput(result, metrics, Path(log_path) if log_path else None, written, scale)


def _extra_metrics(pacer, views, platoon: Platoon) -> dict:
    """Metrics beyond the monitor's: real-time pacing, and what each replacing FMU lacks."""
    out: dict = {}
    if pacer is not None:
        out["realtime"] = pacer.metrics()
    if views is not None:
        derived = views.report()
        out["replaced"] = {r.name: {**r.as_dict(), **derived.get(r.name, {})} for r in platoon.replacements}
    return out


def embedded_scenario(path: Path | str, resources: dict[str, bytes], desc) -> Scenario | None:
    """The platoon scenario a package written by ``cosim export-ssp`` carries (``resources/scenario.toml``),
    checked against the package's system; None for any other package, and for a platoon whose
    components FMUs replace (it runs as a generic system: the package keeps the FMUs' own variable
    names, not the scenario's variable maps). Raises :class:`ScenarioError` naming the resource."""
    from pydantic import ValidationError

    from ..scenario.model import _format_errors

    toml = resources.get("scenario.toml")
    if toml is None:
        return None
    where = f"{path}:resources/scenario.toml"
    try:
        raw = tomllib.loads(toml.decode("utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise ScenarioError(f"{where}: not valid TOML: {exc}") from None
    if any("replaces" in f for f in raw.get("fmu", [])):
        return None
    raw.pop("source", None)  # a package names no local file to read or attach
    raw.setdefault("run", {})["t_stop"] = desc.t_stop  # the monitor's horizon is the run's
    try:
        sc = Scenario.model_validate(raw)
    except ValidationError as exc:
        raise ScenarioError(_format_errors(where, exc)) from None
    plants = sum(1 for c in desc.components if re.fullmatch(r"plant_\d+", c.name))
    if sc.platoon.count != plants:
        raise ScenarioError(
            f"{where}: platoon.count = {sc.platoon.count}, but the package's system holds {plants} "
            f"plants (plant_1..plant_{plants}); the scenario is not this package's"
        )
    return sc


def package_notes(pkg: SspPackage) -> list[str]:
    """What a read package says beyond its components: each of its outputs (a top system output
    connector) and the component output it is, and what its reader noted."""
    return [f"package output {name} is {src} (in the log under /components)" for name, src in pkg.outputs.items()] + [
        *pkg.notes
    ]


def run_ssp(
    path: Path | str,
    log_path: Path | str | None = None,
    progress: bool = False,
    master: str | None = None,
    experiment: dict[str, float] | None = None,
    notes: Callable[[str], None] | None = None,
) -> RunOutput:
    """Run an SSP package with our orchestrator. A package written by ``cosim export-ssp`` carries its
    scenario, so it gets the platoon's metrics and log; any other SSP runs with a generic log of every
    component's outputs at every step. ``master`` and ``experiment`` (``t_start``, ``t_stop``, ``h``)
    override the package's experiment (and give it where the package has none). ``notes`` gets one
    line per thing read in a way worth saying (:func:`package_notes`)."""
    pkg = read_ssp(path, experiment)
    try:
        if notes is not None:
            for line in package_notes(pkg):
                notes(line)
        desc = pkg.description
        if master is not None:
            desc = desc.with_experiment(master=master)
        sc = embedded_scenario(path, pkg.resources, desc)
        if sc is not None:
            backend: Backend = "ssp"
            return run_platoon(sc, build_platoon(desc, backend, fmu_files=pkg.fmus), log_path, progress)
        system = instantiate(desc, factory(desc, "ssp", fmu_files=pkg.fmus))
        observers: list = []
        if log_path is not None:
            from ...core.outputs_log import OutputsLogger

            observers.append(OutputsLogger(log_path, every=1))
        if progress:
            observers.append(ProgressBar(desc.name))
        # a stop time off the grid is reached with a shorter last step (as a lone FMU's run: FMPy's way)
        off_grid = whole_steps(desc.t_stop - desc.t_start, desc.h) is None
        orch = Orchestrator(system, desc.h, desc.t_start, desc.t_stop, desc.master, observers, grid_steps=off_grid)
        result = orch.run()
        return RunOutput(
            result,
            {
                "status": result.status,
                "backend": "ssp",
                "steps": result.steps,
                "t_end": result.t_end,
                "wall_time_s": result.wall_time,
                "failure": str(result.failure or "") or None,
            },
            Path(log_path) if log_path else None,
        )
    finally:
        pkg.cleanup()

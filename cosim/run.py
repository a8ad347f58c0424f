"""Run a scenario: build its system, step it, collect metrics, write the MCAP log."""

from __future__ import annotations

from dataclasses import dataclass
from importlib.metadata import version
from pathlib import Path

from .metrics import Monitor
from .orchestrator import Orchestrator, RunResult
from .platoon import Platoon, build_native
from .scenario import Scenario, check_scenario
from .errors import ScenarioError


@dataclass
class RunOutput:
    result: RunResult
    metrics: dict
    log_path: Path | None


def default_log_path(sc: Scenario, preset: str | None) -> Path:
    return Path("runs") / f"{sc.run.name}-{preset or sc.preset}.mcap"


def run_scenario(sc: Scenario, preset: str | None = None, log_path: Path | str | None = None,
                 progress: bool = False, backend: str | None = None, master: str | None = None,
                 check: bool = True) -> RunOutput:
    """Check, build and run ``sc``. ``log_path=None`` writes no MCAP (metrics only)."""
    if preset is not None:
        sc = sc.model_copy(update={"controller": {**sc.controller, "preset": preset}})
    if master is not None:
        sc = sc.model_copy(update={"run": sc.run.model_copy(update={"master": master})})
    if backend is not None:
        sc = sc.model_copy(update={"run": sc.run.model_copy(update={"backend": backend})})
    if check:
        problems = check_scenario(sc)
        if problems:
            raise ScenarioError("\n".join(problems))
    if sc.run.backend == "fmu":
        from .fmu_backend import build_fmu

        platoon = build_fmu(sc)
    else:
        platoon = build_native(sc)
    return run_platoon(sc, platoon, log_path, progress)


def run_platoon(sc: Scenario, platoon, log_path: Path | str | None = None, progress: bool = False) -> RunOutput:
    """Run an already built platoon system (native, FMU, or loaded from an SSP) of scenario ``sc``."""
    params = sc.controller_params()
    info = {"scenario": sc.run.name, "preset": sc.preset, "master": sc.run.master, "backend": sc.run.backend,
            "n": sc.platoon.count, "h": sc.run.h}
    monitor = Monitor(sc.platoon.count, params, platoon.plant_dynamics, sc.network.safety_distance, info)
    observers: list = [monitor]
    if log_path is not None:
        from .mcap_log import McapLogger

        attachments = {}
        if sc.source is not None and Path(sc.source).is_file():
            attachments[Path(sc.source).name] = Path(sc.source).read_bytes()
        for p in dict.fromkeys(sc.vehicle_paths() + sc.vehicle_paths(nominal=True)):
            attachments[p.name] = p.read_bytes()
        observers.append(McapLogger(
            log_path, sc.platoon.count, [d.airframe for d in platoon.plant_dynamics], monitor,
            every=sc.log.log_every, scene_every=sc.log.scene_every, safety_distance=sc.network.safety_distance,
            comm_range=sc.network.range, scenario_toml=sc.to_toml(), attachments=attachments,
            metadata={p: version(p) for p in ("uav-platoon-cosim", "pin", "numpy", "mcap")}))
    orch = Orchestrator(platoon.system, sc.run.h, sc.run.t_start, sc.run.t_stop, sc.run.master, observers,
                        progress=progress)
    result = orch.run()
    return RunOutput(result, monitor.metrics(), Path(log_path) if log_path else None)


def run_ssp(path: Path | str, log_path: Path | str | None = None, progress: bool = False,
            master: str | None = None) -> RunOutput:
    """Run an SSP package with our orchestrator. A package written by ``cosim export-ssp`` carries its
    scenario, so it gets the platoon's metrics and log; any other SSP runs with a generic log."""
    import tomllib

    from .dynamics import InertiaOverride, VehicleDynamics
    from .scenario import Scenario
    from .ssp import cleanup, load_ssp

    ssp = load_ssp(path)
    try:
        if ssp.scenario_toml is not None:
            sc = Scenario.model_validate(tomllib.loads(ssp.scenario_toml))
            if master is not None:
                sc = sc.model_copy(update={"run": sc.run.model_copy(update={"master": master})})
            dyn = [VehicleDynamics(p, InertiaOverride(sc.plant.mass_scale)) for p in sc.vehicle_paths()]
            return run_platoon(sc, Platoon(ssp.system, sc.platoon.count, dyn), log_path, progress)
        if ssp.h is None or ssp.t_stop is None:
            raise ScenarioError(f"{path}: the SSP's DefaultExperiment needs stopTime and an osp:FixedStepAlgorithm "
                                "baseStepSize for a fixed-step run")
        observers = []
        if log_path is not None:
            from .mcap_log import OutputsLogger

            observers.append(OutputsLogger(log_path))
        orch = Orchestrator(ssp.system, ssp.h, ssp.t_start, ssp.t_stop, master or "jacobi", observers, progress)
        result = orch.run()
        return RunOutput(result, {"status": result.status, "steps": result.steps, "t_end": result.t_end,
                                  "wall_time_s": result.wall_time, "failure": str(result.failure or "") or None},
                         Path(log_path) if log_path else None)
    finally:
        cleanup(ssp)

"""``cosim engines``: a scenario's exported SSP run unchanged by every engine installed here,
each compared with our own Jacobi run of the same system.

Every engine runs in a fresh process (:func:`cosim.core.engines.run_in_subprocess`) and records
every output the native system and the package's FMUs share (:func:`shared_outputs`: every
component's, the network's and the controllers' as the plants') after each step; the reference is
the native Jacobi run (what a fixed-step engine's master is), recorded the same way. The table
gives per engine: whether it ran, its exit status (a crash while the process exits shows here even
when the run was complete), the largest ``|eta - eta_ours|`` over all steps and UAVs, the largest
difference over every shared output and where it is, the start-up (loading the package to the end
of the first step, where our FMUs import and compile their kernels) and the wall time per simulated second after it.
"""

from __future__ import annotations

import importlib.metadata
import tempfile
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Sequence

import numpy as np

from ...core.engines import ENGINES, _AfterEachStep, run_in_subprocess
from ...core.orchestrator import Orchestrator
from ..running.assembly import build_platoon
from ..scenario.description import describe
from ..scenario.model import Scenario
from .ssp_export import export_ssp

#: What each engine is and which package carries it.
PACKAGES = {"cosim": "uav-platoon-cosim", "libcosim": "libcosimpy", "ecos": "ecospy", "fmpy": "fmpy"}
LABELS = {
    "cosim": "ours (orchestrator on the SSP's FMUs)",
    "libcosim": "OSP libcosim",
    "ecos": "Ecos",
    "fmpy": "FMPy simulate_ssp",
}
#: Engines tried that do not install on this platform from the package index (Python 3.11, Linux x86_64).
NOT_INSTALLABLE = {
    "OMSimulator": "PyPI has a source archive only, whose build downloads the binaries from "
    "build.openmodelica.org (not reachable here)",
    "PyFMI": "PyPI has source archives only (newest 2.5); the build needs Cython and the FMI Library "
    "(FMIL), which neither PyPI nor Debian ships",
}


@dataclass
class EngineRow:
    engine: str
    version: str
    status: str  # "ok", "failed: ...", "unavailable: ..."
    exit_status: int | None
    steps: int
    max_eta_difference: float | None  # max |eta - eta_ours| over every step and UAV (m or rad)
    outputs: int  # the shared outputs compared
    max_output_difference: float | None  # max |y - y_ours| over every step and shared output
    worst_output: str | None  # "component.variable" where it is
    start_up_s: float | None  # loading, initialization and the first step (None: not timed apart)
    wall_per_simulated_s: float | None  # after start-up (EngineRun.wall_per_simulated_s)

    def as_dict(self) -> dict:
        return asdict(self)


def observed(n: int) -> list[str]:
    return [f"plant_{i}.eta[{j}]" for i in range(1, n + 1) for j in range(1, 7)]


def shared_outputs(sc: Scenario, ssp: Path) -> list[str]:
    """Every Real output, ``component.variable``, of the native system that the package's FMU of that
    component has too, in the system's order."""
    from ...core.fmu import fmu_variables, open_fmu
    from ...core.ssp_read import read_ssp

    pkg = read_ssp(ssp)
    try:
        have = {
            name: {s for v in fmu_variables(open_fmu(path)[1])[0] if v.causality == "output" for s in v.scalar_names()}
            for name, path in pkg.fmus.items()
        }
    finally:
        pkg.cleanup()
    system = build_platoon(describe(sc)).system
    return [
        f"{c.name}.{s}"
        for c in system.components.values()
        for v in c.of("output")
        for s in v.scalar_names()
        if s in have.get(c.name, set())
    ]


def ours(sc: Scenario, names: list[str] | None = None) -> tuple[np.ndarray, float]:
    """``names`` (default: every plant's eta) after each step of our native Jacobi run, (K, len(names)),
    and its wall time per simulated second after the first step."""
    import time

    names = observed(sc.platoon.count) if names is None else names
    rec = _AfterEachStep(names)
    res = Orchestrator(build_platoon(describe(sc)).system, sc.run.h, 0.0, sc.run.t_stop, "jacobi", [rec]).run()
    if res.status != "ok":
        raise RuntimeError(f"our Jacobi run {res.status}: {res.failure}")
    return np.array(rec.rows), (time.perf_counter() - rec.first) / (sc.run.t_stop - sc.run.h)


def _version(engine: str) -> str:
    try:
        return importlib.metadata.version(PACKAGES[engine])
    except importlib.metadata.PackageNotFoundError:
        return "-"


def compare(
    sc: Scenario, engines: Sequence[str] = tuple(ENGINES), workdir: Path | str | None = None
) -> tuple[list[EngineRow], float]:
    """Run ``sc``'s SSP in each engine; the rows, and our native Jacobi run's wall time per simulated s."""
    rows = []
    with tempfile.TemporaryDirectory(dir=workdir) as tmp:
        ssp = export_ssp(sc, Path(tmp) / f"{sc.run.name}.ssp")
        names = shared_outputs(sc, ssp)
        eta = [j for j, n in enumerate(names) if n.split(".", 1)[1].startswith("eta[")]
        reference, wall_ours = ours(sc, names)
        for engine in engines:
            code, run, err = run_in_subprocess(engine, ssp, names, Path(tmp) / f"{engine}.npz")
            last = (err.strip().splitlines() or [""])[-1][:300]
            if run is None:
                status = ("unavailable: " if "EngineUnavailable" in last else "failed: ") + last
                rows.append(
                    EngineRow(engine, _version(engine), status, code, 0, None, len(names), None, None, None, None)
                )
                continue
            d_eta = d_all = worst = None
            if run.values.shape == reference.shape:
                d = np.abs(run.values - reference)
                d_eta, d_all = float(np.max(d[:, eta])), float(np.max(d))
                worst = names[int(np.argmax(np.max(d, axis=0)))]
            status = "ok" if code == 0 else f"complete, then exit status {code}: {last}"
            rows.append(
                EngineRow(
                    engine,
                    _version(engine),
                    status,
                    code,
                    len(run.t),
                    d_eta,
                    len(names),
                    d_all,
                    worst,
                    run.wall_start,
                    run.wall_per_simulated_s(),
                )
            )
    return rows, wall_ours


def format_table(rows: list[EngineRow], wall_ours: float, t_stop: float) -> str:
    lines = [
        f"paper SSP, {t_stop:g} s; difference: max |eta - eta_ours| over every step and UAV against our "
        f"native Jacobi run ({wall_ours:.3f} s wall per simulated s)",
        "| engine | version | status | steps | max difference | every shared output | start-up s "
        "| wall s per simulated s |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        d = "-" if r.max_eta_difference is None else f"{r.max_eta_difference:.1e}"
        every = (
            "-"
            if r.max_output_difference is None
            else f"{r.max_output_difference:.1e} over {r.outputs} outputs (largest: {r.worst_output})"
        )
        s0 = "-" if r.start_up_s is None else f"{r.start_up_s:.1f}"
        w = "-" if r.wall_per_simulated_s is None else f"{r.wall_per_simulated_s:.2f}"
        w += "" if r.start_up_s is not None or r.wall_per_simulated_s is None else " (start-up included)"
        lines.append(
            f"| {LABELS.get(r.engine, r.engine)} | {r.version} | {r.status} | {r.steps} | {d} | {every} | {s0} | {w} |"
        )
    for name, why in NOT_INSTALLABLE.items():
        lines.append(f"| {name} | - | does not install here: {why} | - | - | - | - | - |")
    return "\n".join(lines)

"""Other co-simulation engines running an SSP package as exported: OSP libcosim, Ecos, FMPy.

Each runner loads the package the way that engine's own API does, steps it at the package's base
step to ``t_stop`` and records the observed variables after every step (what a last-value
observer sees), so runs of different engines line up row by row with ours. The only thing a
runner adds is what the engine needs to be told and cannot read from the SSP:

* Ecos applies a parameter set only when ``init`` names it: ``init(parameter_set=PARAMETER_SET)``;
* FMPy's ``simulate_ssp`` never applies the SSD's parameter bindings, only one set passed to it
  whose names are ``component.variable``: :func:`fmpy_parameter_set` builds it from the bindings.

The engines are optional imports (the ``test`` extra installs them); a missing one raises
:class:`EngineUnavailable` naming the package.
"""

from __future__ import annotations

import ctypes
import glob
import io
import os
import sys
import time
import xml.etree.ElementTree as ET
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Sequence

import numpy as np

from .errors import CosimError, SSPError
from .ssp import NS, PARAMETER_SET
from .variables import vector_index


class EngineUnavailable(CosimError):
    """The engine's Python package (or a library it needs) is not installed here."""


@dataclass
class EngineRun:
    """Observed variables after each of ``K`` steps of one engine."""

    engine: str
    t: np.ndarray  # (K,) time at the end of each step
    values: np.ndarray  # (K, m) observed variables, in the order of ``names``
    names: list[str]  # m names, "component.variable"
    wall: float  # s, from loading the package to the end of the last step
    wall_start: float | None = None  # s, from loading the package to the end of the first step

    def wall_per_simulated_s(self) -> float:
        """Stepping cost after start-up (loading, initialization and the first step, where the FMUs
        import and compile): ``(wall - wall_start) / (t_K - t_1)``; the whole wall time where the
        engine does not let the first step be timed apart."""
        if self.wall_start is None or len(self.t) < 2:
            return self.wall / self.t[-1]
        return (self.wall - self.wall_start) / (self.t[-1] - self.t[0])

    def column(self, name: str) -> np.ndarray:
        return self.values[:, self.names.index(name)]


def experiment(ssp: Path | str) -> tuple[float, float]:
    """``(base step h, stopTime)`` of the package's DefaultExperiment (osp:FixedStepAlgorithm)."""
    with zipfile.ZipFile(ssp) as z:
        root = ET.fromstring(z.read("SystemStructure.ssd"))
    exp = root.find("ssd:DefaultExperiment", NS)
    fs = None if exp is None else exp.find("ssd:Annotations/ssc:Annotation/osp:Algorithm/osp:FixedStepAlgorithm", NS)
    h = None if fs is None else fs.get("baseStepSize")
    t_stop = None if exp is None else exp.get("stopTime")
    if h is None or t_stop is None:
        raise SSPError(f"{ssp}: no DefaultExperiment stopTime and osp:FixedStepAlgorithm baseStepSize")
    return float(h), float(t_stop)


def _steps(t_stop: float, h: float) -> int:
    return int(round(t_stop / h))


def _split(name: str) -> tuple[str, str]:
    comp, _, var = name.partition(".")
    return comp, var


# --- OSP libcosim -----------------------------------------------------------------------------------
def run_libcosim(ssp: Path | str, observe: Sequence[str], t_stop: float | None = None) -> EngineRun:
    try:
        from libcosimpy.CosimExecution import CosimExecution
        from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
        from libcosimpy.CosimObserver import CosimObserver
    except ImportError as exc:
        raise EngineUnavailable(f"libcosim: {exc} (pip install libcosimpy)") from None
    h, stop = experiment(ssp)
    t_stop = stop if t_stop is None else t_stop
    log_output_level(CosimLogLevel.WARNING)
    t0 = time.perf_counter()
    ex = CosimExecution.from_ssp_file(str(ssp))
    obs = CosimObserver.create_last_value()
    ex.add_observer(obs)
    slaves = {s.name.decode(): s.index for s in ex.slave_infos()}
    refs: dict[int, list[int]] = {}
    for name in observe:
        comp, var = _split(name)
        if comp not in slaves:
            raise SSPError(f"{ssp}: libcosim has no component {comp!r}")
        idx = slaves[comp]
        vrefs = {v.name.decode(): v.reference for v in ex.slave_variables(idx)}
        refs.setdefault(idx, []).append(vrefs[var])
    K = _steps(t_stop, h)
    values = np.empty((K, len(observe)))
    for k in range(K):
        if not ex.step(1):
            raise CosimError(f"libcosim: step {k} (t = {k * h:.6f} s) failed")
        values[k] = np.concatenate([obs.last_real_values(idx, r) for idx, r in refs.items()])
        if k == 0:
            first = time.perf_counter() - t0
    wall = time.perf_counter() - t0
    # the observer's rows are grouped by slave; put them back in the order asked for
    order = [name for idx in refs for name in observe if slaves[_split(name)[0]] == idx]
    values = values[:, [order.index(n) for n in observe]]
    return EngineRun("libcosim", h * np.arange(1, K + 1), values, list(observe), wall, first)


# --- Ecos ---------------------------------------------------------------------------------------------
def _load_tbb() -> None:
    """Ecos's library links ``libtbb.so.12``, which the ``tbb`` wheel puts in ``<prefix>/lib``: a
    directory the loader does not search, so load it first by its path."""
    for prefix in dict.fromkeys((sys.prefix, sys.base_prefix)):
        for lib in glob.glob(os.path.join(prefix, "lib", "libtbb.so.12*")):
            ctypes.CDLL(lib, mode=ctypes.RTLD_GLOBAL)
            return


def run_ecos(ssp: Path | str, observe: Sequence[str], t_stop: float | None = None) -> EngineRun:
    if os.name != "nt":
        _load_tbb()
    try:
        from ecospy import EcosSimulation
    except (ImportError, OSError) as exc:
        raise EngineUnavailable(f"Ecos: {exc} (pip install ecospy tbb)") from None
    h, stop = experiment(ssp)
    t_stop = stop if t_stop is None else t_stop
    K = _steps(t_stop, h)
    ids = [f"{c}::{v}" for c, v in map(_split, observe)]
    values = np.empty((K, len(observe)))
    t0 = time.perf_counter()
    with EcosSimulation(ssp_path=str(ssp), step_size=h) as sim:
        sim.init(parameter_set=PARAMETER_SET)
        for k in range(K):
            sim.step(1)
            values[k] = [sim.get_real(i) for i in ids]
            if k == 0:
                first = time.perf_counter() - t0
        sim.terminate()
    wall = time.perf_counter() - t0
    return EngineRun("ecos", h * np.arange(1, K + 1), values, list(observe), wall, first)


# --- FMPy ---------------------------------------------------------------------------------------------
def fmpy_parameter_set(ssp: Path | str):
    """The SSD's inline parameter bindings as the one ``fmpy.ssp.ssd.ParameterSet`` that
    ``simulate_ssp(parameter_set=...)`` applies (names ``component.variable``, typed values: FMPy
    would turn the string ``"false"`` into ``True``)."""
    from fmpy.ssp.ssd import Parameter, ParameterSet, find_components, read_ssd

    conv: dict[str, Callable] = {"Real": float, "Integer": int, "Boolean": lambda s: str(s).lower() == "true"}
    out = ParameterSet(name=PARAMETER_SET)
    for comp in find_components(read_ssd(str(ssp)).system):
        starts = _string_starts(ssp, comp.source)
        for binding in comp.parameterBindings:
            for pset in binding.parameterValues:
                for p in pset.parameters:
                    if p.type == "String":  # FMPy's set_value has no String: fine only where it is the start
                        if starts.get(p.name) != p.value:
                            raise EngineUnavailable(
                                f"FMPy: {ssp}: component {comp.name!r}: String parameter {p.name}={p.value!r} "
                                f"differs from the FMU's start {starts.get(p.name)!r}, and simulate_ssp cannot "
                                "set String variables (only Real, Integer, Boolean)"
                            )
                        continue
                    q = Parameter(name=f"{comp.name}.{p.name}")
                    q.type = p.type
                    q.value = conv.get(p.type, str)(p.value)
                    out.parameters.append(q)
    return out


def _string_starts(ssp: Path | str, source: str) -> dict[str, str]:
    """Start values of the String variables in the modelDescription of the package's FMU ``source``."""
    with zipfile.ZipFile(ssp) as z, z.open(source) as f, zipfile.ZipFile(io.BytesIO(f.read())) as fmu:
        md = ET.fromstring(fmu.read("modelDescription.xml"))
    return {
        sv.get("name", ""): s.get("start", "")
        for sv in md.iter("ScalarVariable")
        if (s := sv.find("String")) is not None
    }


def run_fmpy(ssp: Path | str, observe: Sequence[str], t_stop: float | None = None) -> EngineRun:
    try:
        from fmpy.ssp.simulation import simulate_ssp
    except ImportError as exc:
        raise EngineUnavailable(f"FMPy: {exc} (pip install fmpy)") from None
    h, stop = experiment(ssp)
    t_stop = stop if t_stop is None else t_stop
    K = _steps(t_stop, h)
    t0 = time.perf_counter()
    # simulate_ssp steps while time < stop_time, with time accumulated by +h: half a step short of
    # K h gives exactly K steps; each row holds the outputs after that step
    rows = simulate_ssp(str(ssp), stop_time=(K - 0.5) * h, step_size=h, parameter_set=fmpy_parameter_set(ssp))
    wall = time.perf_counter() - t0
    if len(rows) != K:
        raise CosimError(f"FMPy: {len(rows)} steps instead of {K}")
    values = np.column_stack([rows[n] for n in observe]) if observe else np.empty((K, 0))
    return EngineRun("fmpy", h * np.arange(1, K + 1), values, list(observe), wall)


# --- ours, on the package's FMUs ------------------------------------------------------------------------
class _AfterEachStep:
    """Observer: the observed variables after every step, as an engine's last-value observer sees them
    (an FMI master's result file: row ``k`` at ``t_(k+1)`` holds every component's outputs after its
    ``doStep(t_k, h)``). Our master observes point ``k`` after the sampled components stepped from
    ``t_k`` and before the continuous ones did, so row ``k`` takes the sampled components' outputs
    from point ``k`` and the others' from point ``k + 1`` (the last from the run's end)."""

    every = 1

    def __init__(self, observe: Sequence[str]):
        self.observe_names = [(c, *vector_index(v)) for c, v in map(_split, observe)]
        self.rows: list[np.ndarray] = []

    def start(self, system, t0, h, n_steps):
        self.system = system
        self.sampled = np.array([system.components[c].sampled for c, _, _ in self.observe_names], dtype=bool)
        self._pending: np.ndarray | None = None  # the sampled outputs of the point before

    def _row(self) -> np.ndarray:
        c = self.system.components
        return np.array([c[comp].outputs[base][idx or 0] for comp, base, idx in self.observe_names])

    def _close_row(self, now: np.ndarray) -> None:
        if self._pending is not None:
            self.rows.append(np.where(self.sampled, self._pending, now))

    def observe(self, k, t, system):
        now = self._row()
        self._close_row(now)
        self._pending = now
        if k == 1:
            self.first = time.perf_counter()

    def finish(self, result):
        self._close_row(self._row())
        self._pending = None


def run_cosim(
    ssp: Path | str, observe: Sequence[str], t_stop: float | None = None, master: str = "jacobi"
) -> EngineRun:
    """Our orchestrator on the package's FMUs, every component an FMU (what ``cosim run X.ssp`` steps)."""
    from .fmu_component import fmu_component
    from .orchestrator import Orchestrator
    from .ssp_read import read_ssp
    from .system import instantiate
    from .timegrid import whole_steps

    t0 = time.perf_counter()
    pkg = read_ssp(ssp)
    try:
        desc = pkg.description.with_experiment(master=master, **({} if t_stop is None else {"t_stop": t_stop}))
        system = instantiate(
            desc,
            lambda spec: fmu_component(spec.name, pkg.fmus[spec.name], dict(spec.parameters), sampled=spec.sampled),
        )
        rec = _AfterEachStep(observe)
        off_grid = whole_steps(desc.t_stop - desc.t_start, desc.h) is None  # as cosim run X.ssp: a short last step
        result = Orchestrator(system, desc.h, desc.t_start, desc.t_stop, desc.master, [rec], grid_steps=off_grid).run()
        if result.status != "ok":
            raise CosimError(f"cosim: run {result.status}: {result.failure}")
    finally:
        pkg.cleanup()
    wall = time.perf_counter() - t0
    K = len(rec.rows)
    return EngineRun(
        "cosim",
        np.minimum(desc.h * np.arange(1, K + 1), desc.t_stop - desc.t_start),
        np.array(rec.rows).reshape(K, len(observe)),
        list(observe),
        wall,
        getattr(rec, "first", t0 + wall) - t0,
    )


ENGINES: dict[str, Callable[..., EngineRun]] = {
    "cosim": run_cosim,
    "libcosim": run_libcosim,
    "ecos": run_ecos,
    "fmpy": run_fmpy,
}


def run_in_subprocess(
    engine: str,
    ssp: Path | str,
    observe: Sequence[str],
    out: Path | str,
    t_stop: float | None = None,
    timeout: float = 3600.0,
) -> tuple[int, EngineRun | None, str]:
    """Run one engine in a fresh Python process (engines load our FMUs into their host process, and
    one process can hold only one build of our packages): ``(exit status, run or None, stderr)``.
    The run is read back from ``out`` (.npz) whenever the engine finished stepping, so an exit
    status other than 0 after a complete run (a crash while the process exits) is seen as such."""
    import subprocess

    out = Path(out)
    out.unlink(missing_ok=True)
    cmd = [sys.executable, "-m", "cosim.core.engines", engine, str(ssp), str(out), ",".join(observe)]
    if t_stop is not None:
        cmd.append(repr(float(t_stop)))
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
    run = None
    if out.is_file():
        with np.load(out) as z:
            start = float(z["wall_start"])
            run = EngineRun(
                engine, z["t"], z["values"], list(observe), float(z["wall"]), None if np.isnan(start) else start
            )
    return proc.returncode, run, proc.stderr


def _main(argv: list[str]) -> int:
    engine, ssp, out, names = argv[:4]
    t_stop = float(argv[4]) if len(argv) > 4 else None
    run = ENGINES[engine](ssp, names.split(",") if names else [], t_stop)
    tmp = Path(out).with_suffix(".partial.npz")
    np.savez(
        tmp, t=run.t, values=run.values, wall=run.wall, wall_start=np.nan if run.wall_start is None else run.wall_start
    )
    tmp.replace(out)
    sys.stdout.flush()
    return 0


if __name__ == "__main__":
    sys.exit(_main(sys.argv[1:]))

"""One FMU run alone on its default experiment, as FMPy's ``simulate_fmu`` runs it: its inputs from a
CSV table (or their starts), its outputs into the log (``/components/{name}``) and a CSV table."""

from __future__ import annotations

import csv
import io
import math
from pathlib import Path
from typing import Any

import numpy as np

from .component import Component
from .errors import FMUError, RunConfigError
from .fmu import FmuComponent, open_fmu
from .fmu_component import fmu_component
from .orchestrator import Orchestrator, RunResult
from .outputs import write_atomic
from .system import System
from .variables import Variable, scalar_names


def default_experiment(md) -> tuple[float, float, float]:
    """``(t_start, t_stop, h)`` of an FMU's DefaultExperiment, with FMPy's defaults where it has none
    (stop 1 s; step: its stepSize, else (stop - start) / 500)."""
    de = md.defaultExperiment
    t0 = float(de.startTime) if de is not None and de.startTime not in (None, "") else 0.0
    t1 = float(de.stopTime) if de is not None and de.stopTime not in (None, "") else t0 + 1.0
    h = float(de.stepSize) if de is not None and de.stepSize not in (None, "") else (t1 - t0) / 500
    return t0, t1, h


def capped_experiment(md, cap: float) -> dict[str, float]:
    """The ``experiment`` keys that run an FMU's DefaultExperiment to at most ``cap`` seconds (``{}``
    where it is shorter): its stop time capped, and where it gives no step size the one FMPy picks for
    the capped span (``fmpy.util.auto_interval``: 500 to 1000 steps)."""
    from fmpy.util import auto_interval

    t0, t1, _ = default_experiment(md)
    if t1 <= cap:
        return {}
    de = md.defaultExperiment
    out = {"t_stop": float(cap)}
    if de is None or de.stepSize in (None, ""):
        out["h"] = float(auto_interval(cap - t0))
    return out


class CsvInput(Component):
    """A table's columns as outputs (sampled): Real columns interpolated linearly, the others held
    from the previous row, as FMPy's ``Input`` does; before the first row the first, after the last the last."""

    sampled = True

    def __init__(self, name: str, path: str | Path, targets: list[Variable]):
        path = Path(path)
        try:
            text = path.read_text(encoding="utf-8")
        except OSError as exc:
            raise FMUError(f"--input {path}: cannot read it: {exc.strerror}") from None
        rows = list(csv.reader(io.StringIO(text)))
        if len(rows) < 2:
            raise FMUError(f"--input {path}: expected a header (time, input names) and at least one row")
        header = [h.strip().strip('"') for h in rows[0]]
        try:
            data = np.array([[float(x) for x in r] for r in rows[1:] if r], dtype=float)
        except ValueError as exc:
            raise FMUError(f"--input {path}: not a table of numbers: {exc}") from None
        if data.ndim != 2 or data.shape[1] != len(header):
            raise FMUError(f"--input {path}: every row needs {len(header)} values (the header's columns)")
        if not np.all(np.diff(data[:, 0]) >= 0):
            raise FMUError(f"--input {path}: the time column ({header[0]}) must not decrease")
        by_scalar = {s: (v, j) for v in targets for j, s in enumerate(scalar_names(v.name, v.size))}
        unknown = [h for h in header[1:] if h not in by_scalar]
        if unknown:
            raise FMUError(
                f"--input {path}: column(s) {unknown} name no input of the FMU; its inputs: "
                f"{', '.join(by_scalar) or 'none'}"
            )
        self.t = data[:, 0]
        self.columns = []  # (output name, entry, values, interpolate)
        used = {}
        for k, h in enumerate(header[1:], start=1):
            v, j = by_scalar[h]
            used[v.name] = v
            self.columns.append((v.name, j, data[:, k], v.kind == "real"))
        super().__init__(
            name,
            [
                Variable(v.name, "output", v.size, v.unit, v.description, v.start, v.boolean, v.fmi_type)
                for v in used.values()
            ],
        )

    def _at(self, t: float) -> None:
        for name, j, vals, interpolate in self.columns:
            if interpolate:
                x = float(np.interp(t, self.t, vals))
            else:
                i = max(0, int(np.searchsorted(self.t, t, side="right")) - 1)
                x = float(vals[i])
            self.outputs[name][j] = x

    def initialize(self, t0: float) -> None:
        self._at(t0)

    def do_step(self, t: float, h: float) -> None:
        self._at(t)  # held over [t, t + h): the FMU's inputs during its step from t


class CsvRecorder:
    """Every point's outputs of one component, as rows ``time, name[1], ...`` (and the end point)."""

    every = 1

    def __init__(self, component: Component, path: str | Path):
        self.c, self.path = component, Path(path)
        self.header = ["time"] + [s for v in component.of("output") for s in v.scalar_names()]
        self.rows: list[list[Any]] = []

    def start(self, system: System, t0: float, h: float, n_steps: int) -> None:
        pass

    def _row(self, t: float) -> None:
        row: list[Any] = [repr(t)]
        for v in self.c.of("output"):
            for x in self.c.outputs[v.name]:
                row.append(repr(float(x)) if v.kind == "real" else str(int(x)))
        self.rows.append(row)

    def observe(self, k: int, t: float, system: System) -> None:
        self._row(t)

    def finish(self, result: RunResult) -> None:
        if result.status == "ok" and (not self.rows or float(self.rows[-1][0]) < result.t_end):
            self._row(result.t_end)
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(self.header)
        w.writerows(self.rows)
        write_atomic(self.path, buf.getvalue())


def fmu_system(
    path: str | Path,
    parameters: dict[str, Any] | None = None,
    input_csv: str | Path | None = None,
    integration: dict[str, Any] | None = None,
) -> tuple[System, FmuComponent]:
    """The system of one FMU (named by its model) and, with ``input_csv``, the table feeding its inputs.
    ``integration``: ``interface`` (auto, cs, me), and for model exchange ``solver``, ``substeps``."""
    _, md = open_fmu(path)
    name = md.modelName if str(md.modelName).isidentifier() else "fmu"
    fmu = fmu_component(name, path, parameters, **(integration or {}))
    system = System()
    system.add(fmu)
    if input_csv is not None:
        table = system.add(CsvInput("input", input_csv, fmu.of("input")))
        for name_, j, _, _ in table.columns:
            v = table.variables[name_]
            var = name_ if v.size == 1 else f"{name_}[{j + 1}]"
            system.connect("input", var, fmu.name, var)
    return system, fmu


def run_fmu(
    path: str | Path,
    experiment: dict[str, float] | None = None,
    parameters: dict[str, Any] | None = None,
    input_csv: str | Path | None = None,
    observers: list | None = None,
    csv_path: str | Path | None = None,
    integration: dict[str, Any] | None = None,
) -> tuple[RunResult, FmuComponent]:
    """Run one FMU from ``t_start`` to ``t_stop`` at step ``h`` (``experiment`` keys; else its
    DefaultExperiment), its outputs recorded every step by ``observers`` (and into ``csv_path``);
    ``integration`` as :func:`fmu_system`'s."""
    system, fmu = fmu_system(path, parameters, input_csv, integration)
    t0, t1, h = fmu_experiment(path, fmu.md, experiment)
    obs = list(observers or [])
    if csv_path is not None:
        obs.append(CsvRecorder(fmu, csv_path))
    # steps between grid points, an off-grid stop time reached by a shorter one: as FMPy's simulate_fmu
    return Orchestrator(system, h, t0, t1, "gauss-seidel", obs, grid_steps=True).run(), fmu


def fmu_experiment(path: str | Path, md, experiment: dict[str, float] | None = None) -> tuple[float, float, float]:
    """``(t_start, t_stop, h)`` of a lone FMU's run: ``experiment``'s keys over its DefaultExperiment;
    at least one step (the last may be shorter than ``h``)."""
    t0, t1, h = default_experiment(md)
    ex = dict(experiment or {})
    t0, t1, h = ex.pop("t_start", t0), ex.pop("t_stop", t1), ex.pop("h", h)
    if ex:
        raise RunConfigError(f"unknown experiment keys {sorted(ex)}; allowed: run.t_start, run.t_stop, run.h")
    n = (t1 - t0) / h
    if not (math.isfinite(n) and n > 0):
        raise RunConfigError(f"{Path(path).name}: t_stop - t_start = {t1 - t0:g} s and h = {h:g} s make no step")
    return t0, t1, h

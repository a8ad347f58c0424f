"""``cosim sweep``: many runs of one base scenario on Dask, one row of metrics per run.

A sweep file (TOML) names a base scenario and what varies::

    [sweep]
    name = "predefined_time"
    base = "paper"                  # shipped scenario name or a TOML path (relative to this file)
    samples = 40                    # seeded draws per grid point
    seed = 1
    t_stop_after_T = 5.0            # optional: run.t_stop = controller.T + this, per run
    set = { "network.loss_probability" = 0.0 }    # fixed --set values of every run

    [grid]                          # every combination of these --set values
    "controller.T" = [4.0, 8.0, 16.0, 20.0]

    [random]                        # seeded draws of --set values, per run
    "plant.mass_scale" = { uniform = [0.7, 1.3] }

    [initial]                       # seeded perturbation of every UAV's initial eta (uniform, +-)
    position = 0.2                  # m, on x, y, z
    attitude = 0.1                  # rad, on phi, theta, psi

Every run is one Dask task (``dask.distributed``: a ``LocalCluster`` by default, a scheduler
address for a real cluster) returning its metrics; rows are appended to ``rows.jsonl`` in the
output folder as they finish, so a restarted sweep skips finished runs (a run's id is the hash
of the base scenario and its values: the same file and seed give the same ids and rows). A
sample the load-time checks refuse (outside Assumption 2) is a ``bad-input`` row, a run that
fails or diverges a ``failed`` row with its error; neither stops the sweep.
"""

from __future__ import annotations

import csv
import hashlib
import itertools
import json
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterable

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from ..errors import ScenarioError

SweepValue = bool | int | float | str | list[float]
SHIPPED = Path(__file__).resolve().parents[1] / "sweeps"
#: the platoon metrics every row carries (scalars of ``metrics["platoon"]``)
METRICS = (
    "max_funnel_ratio",
    "breach_events",
    "converged_after_s",
    "delta_norm_end",
    "max_abs_tau",
    "max_abs_tau_minus_G",
    "min_neighbour_distance",
    "max_neighbour_distance",
    "link_down_time_s",
    "saturated_time_s",
    "min_thrust_margin",
    "collisions",
)


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid")


class Uniform(_Strict):
    uniform: tuple[float, float]

    @field_validator("uniform")
    @classmethod
    def _ordered(cls, v):
        lo, hi = v
        if not (math.isfinite(lo) and math.isfinite(hi) and lo <= hi):
            raise ValueError(f"uniform = [{lo}, {hi}]: needs finite lo <= hi")
        return v


class Choice(_Strict):
    choice: list[SweepValue] = Field(min_length=1)


class Initial(_Strict):
    position: float = Field(0.0, ge=0.0, le=100.0)  # m
    attitude: float = Field(0.0, ge=0.0, le=1.5)  # rad
    velocity: float = Field(0.0, ge=0.0, le=100.0)  # m/s and rad/s, on eta'


class SweepSection(_Strict):
    name: str = Field("sweep", pattern=r"^[A-Za-z0-9][A-Za-z0-9_.-]{0,99}$")
    base: str = "paper"
    samples: int = Field(1, ge=1, le=100_000)
    seed: int = Field(0, ge=0)
    t_stop_after_T: float | None = Field(None, gt=0.0)
    set: dict[str, SweepValue] = {}


class SweepFile(_Strict):
    sweep: SweepSection
    grid: dict[str, list[SweepValue]] = {}
    random: dict[str, Uniform | Choice] = {}
    initial: Initial = Initial()

    @model_validator(mode="after")
    def _keys(self):
        for table in ("grid", "random"):
            for key, v in getattr(self, table).items():
                if key.count(".") != 1 or not all(key.split(".")):
                    raise ValueError(f"[{table}] key {key!r}: must be section.name, e.g. controller.T")
                if table == "grid" and not v:
                    raise ValueError(f"[grid] {key!r}: needs at least one value")
        both = set(self.grid) & set(self.random)
        if both:
            raise ValueError(f"key {sorted(both)[0]!r} is both in [grid] and [random]")
        return self


@dataclass
class Run:
    """One run of a sweep: its id, the values that vary, and its scenario (or why it has none)."""

    run_id: str
    values: dict[str, Any]
    toml: str | None = None
    error: str | None = None  # bad input: refused by the scenario's checks


@dataclass
class Sweep:
    spec: SweepFile
    path: Path
    base_path: Path
    runs: list[Run] = field(default_factory=list)

    @property
    def varied(self) -> list[str]:
        keys = list(self.spec.grid) + list(self.spec.random)
        if self.spec.initial.position or self.spec.initial.attitude or self.spec.initial.velocity:
            keys.append("initial_seed")
        if self.spec.sweep.t_stop_after_T is not None:
            keys.append("run.t_stop")
        return keys


def resolve_sweep(name: str | Path) -> Path:
    p = Path(name)
    if p.suffix == ".toml" or p.exists():
        return p
    shipped = SHIPPED / f"{name}.toml"
    if shipped.is_file():
        return shipped
    known = ", ".join(sorted(f.stem for f in SHIPPED.glob("*.toml")))
    raise ScenarioError(f"{name}: no such sweep file or shipped sweep (shipped: {known})")


def _one_line(path: Path, exc: ValidationError) -> str:
    e = exc.errors()[0]
    loc = ".".join(str(x) for x in e["loc"])
    msg = e["msg"].removeprefix("Value error, ")
    if e["type"] == "extra_forbidden":
        return f"{path}: unknown key {loc!r}"
    return f"{path}: {('key ' + repr(loc) + ': ') if loc else ''}{msg}"


def load_sweep(name: str | Path) -> Sweep:
    """Read and validate a sweep file and expand it into its runs (each validated as a scenario)."""
    from ..scenario.model import load_scenario, resolve_path

    path = resolve_sweep(name)
    try:
        raw = tomllib.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError) as exc:
        raise ScenarioError(f"{path}: cannot read: {exc}") from None
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{path}: not valid TOML: {exc}") from None
    try:
        spec = SweepFile.model_validate(raw)
    except ValidationError as exc:
        raise ScenarioError(_one_line(path, exc)) from None
    base = spec.sweep.base
    base_path = (path.parent / base) if base.endswith(".toml") else resolve_path(base)
    if not base_path.is_file():
        raise ScenarioError(f"{path}: key 'sweep.base' = {base!r}: no such scenario")
    sweep = Sweep(spec, path, base_path)
    # every varied and fixed key must be one a scenario has: try the first value of each on the base
    probe = [_override(k, v) for k, v in spec.sweep.set.items()]
    probe += [_override(k, v[0]) for k, v in spec.grid.items()]
    probe += [_override(k, d.uniform[0] if isinstance(d, Uniform) else d.choice[0]) for k, d in spec.random.items()]
    try:
        load_scenario(base_path, probe)
    except ScenarioError as exc:
        raise ScenarioError(f"{path}: {str(exc).splitlines()[-1].strip()}") from None
    sweep.runs = list(_expand(sweep))
    return sweep


def spread(runs: list[Run], n: int) -> list[Run]:
    """``n`` of ``runs`` spread evenly over their order, first and last included (all if fewer)."""
    if n >= len(runs):
        return list(runs)
    if n == 1:
        return [runs[0]]
    picks = sorted({round(k * (len(runs) - 1) / (n - 1)) for k in range(n)})
    return [runs[k] for k in picks]


def _override(key: str, value: Any) -> str:
    return f"{key}={json.dumps(value)}"


def _expand(sweep: Sweep) -> Iterable[Run]:
    from ..scenario.checks import check_scenario
    from ..scenario.model import load_scenario

    spec = sweep.spec
    base_text = sweep.base_path.read_text(encoding="utf-8")
    rng = np.random.default_rng(spec.sweep.seed)
    grid_keys = list(spec.grid)
    for combo in itertools.product(*(spec.grid[k] for k in grid_keys)) if grid_keys else [()]:
        for _ in range(spec.sweep.samples):
            values: dict[str, Any] = dict(zip(grid_keys, combo))
            for key, d in spec.random.items():  # one draw per key and run, in file order: reproducible
                if isinstance(d, Uniform):
                    values[key] = float(rng.uniform(*d.uniform))
                else:
                    values[key] = d.choice[int(rng.integers(len(d.choice)))]
            init_seed = int(rng.integers(2**31))
            overrides = [_override(k, v) for k, v in {**spec.sweep.set, **values}.items()]
            sc = load_scenario(sweep.base_path, overrides)
            extra: dict[str, Any] = {}
            ini = spec.initial
            if ini.position or ini.attitude or ini.velocity:
                values["initial_seed"] = init_seed
                r = np.random.default_rng(init_seed)
                n = sc.platoon.count
                eta = sc.initial_eta() + np.hstack(
                    [r.uniform(-ini.position, ini.position, (n, 3)), r.uniform(-ini.attitude, ini.attitude, (n, 3))]
                )
                extra["platoon.initial_eta"] = eta.tolist()
                if ini.velocity:
                    extra["platoon.initial_eta_dot"] = r.uniform(-ini.velocity, ini.velocity, (n, 6)).tolist()
            if spec.sweep.t_stop_after_T is not None:
                t_stop = float(sc.controller.T) + spec.sweep.t_stop_after_T
                values["run.t_stop"] = t_stop
                extra["run.t_stop"] = t_stop
            overrides += [_override(k, v) for k, v in extra.items()]
            run_id = hashlib.sha256(json.dumps([base_text, sorted(overrides)]).encode()).hexdigest()[:16]
            try:
                sc = load_scenario(sweep.base_path, overrides)
                problems = check_scenario(sc)
            except ScenarioError as exc:
                problems = [str(exc)]
            if problems:
                yield Run(run_id, values, error="; ".join(p.strip() for p in problems)[:500])
            else:
                yield Run(run_id, values, sc.to_toml())


# --- one run, or a group of runs: what a Dask worker executes -----------------------------------
#: how many runs that differ only in their initial conditions are stepped as one system (``--batch``)
BATCH = 10


def _row(run_id: str, m: dict, wall: float, batch: int = 1) -> dict[str, Any]:
    """A run's row from its metrics."""
    row: dict[str, Any] = {"run_id": run_id}
    row["status"] = "ok" if m["status"] == "ok" else "failed"
    row["error"] = m.get("failure") or ""
    p = m.get("platoon", {})
    for k in METRICS:
        row[k] = p.get(k)
    row["T"] = p.get("T")
    row["wall_s"] = wall
    row["batch"] = batch
    return row


def run_task(run_id: str, toml: str, log_dir: str | None = None) -> dict[str, Any]:
    """Run one scenario given as TOML text; never raises: a failure is a row with its error."""
    import time

    from ..running.run import run_scenario
    from ..scenario.model import Scenario

    t0 = time.perf_counter()
    try:
        sc = Scenario.model_validate(tomllib.loads(toml))
        log = None if log_dir is None else Path(log_dir) / f"{run_id}.mcap"
        out = run_scenario(sc, log_path=log, check=False)
        return _row(run_id, out.metrics, time.perf_counter() - t0)
    except Exception as exc:  # a crashed run is a row, never a crashed sweep
        row = {"run_id": run_id, "status": "failed", "error": f"{type(exc).__name__}: {exc}"[:500]}
        return {**row, "wall_s": time.perf_counter() - t0, "batch": 1}


def run_group(items: list[tuple[str, str]], log_dir: str | None = None) -> list[dict[str, Any]]:
    """Rows of runs ``(run_id, toml)`` that differ only in their initial conditions, stepped as one
    system (:func:`~cosim.platoon.running.together.run_together`: the same numbers as each alone,
    cheaper per run); each alone when there is one, when logs are written, or when the system did not
    run to its end (one run failing ends them all: alone, each says what it says). Never raises."""
    import time

    from ..running.together import run_together, why_not_together
    from ..scenario.model import Scenario

    if len(items) > 1 and log_dir is None:
        t0 = time.perf_counter()
        try:
            scs = [Scenario.model_validate(tomllib.loads(toml)) for _, toml in items]
            if why_not_together(scs) is None:
                result, metrics = run_together(scs)
                if result.status == "ok":
                    wall = (time.perf_counter() - t0) / len(items)
                    return [_row(run_id, m, wall, len(items)) for (run_id, _), m in zip(items, metrics)]
        except Exception:  # whatever it was, each run alone reports its own failure
            pass
    return [run_task(run_id, toml, log_dir) for run_id, toml in items]


def groups(runs: list[Run], batch: int) -> list[list[Run]]:
    """``runs`` in groups of at most ``batch`` that differ only in their initial conditions (their
    values but ``initial_seed`` equal), the longest runs first (so the last to finish are short)."""
    by: dict[str, list[Run]] = {}
    for r in runs:
        key = json.dumps({k: v for k, v in r.values.items() if k != "initial_seed"}, sort_keys=True, default=str)
        by.setdefault(key, []).append(r)
    out = [g[i : i + batch] for g in by.values() for i in range(0, len(g), max(1, batch))]
    return sorted(out, key=lambda g: -float(g[0].values.get("run.t_stop", 0.0) or 0.0))


def claim_holds(row: dict[str, Any]) -> bool:
    """The predefined-time claim for one run: it ran, never left its funnel, and every |delta| was
    inside lambda1 rho(T) from some time <= T on."""
    conv, T = row.get("converged_after_s"), row.get("T")
    return (
        row.get("status") == "ok" and row.get("breach_events") == 0 and conv is not None and T is not None and conv <= T
    )


# --- the sweep ----------------------------------------------------------------------------------
def _done(rows_file: Path) -> dict[str, dict]:
    rows = {}
    if rows_file.is_file():
        for line in rows_file.read_text().splitlines():
            try:
                row = json.loads(line)
            except ValueError:  # a line cut short by a kill: that run runs again
                continue
            rows[row["run_id"]] = row
    return rows


def run_sweep(
    sweep: Sweep,
    out_dir: Path | str,
    scheduler: str | None = None,
    workers: int = 2,
    logs: bool = False,
    progress: bool = False,
    on_row: Callable[[dict], None] | None = None,
    batch: int = BATCH,
) -> list[dict]:
    """Run every run not yet in ``out_dir/rows.jsonl``; returns every row, in the sweep's order.
    ``workers = 0`` runs serially in this process (no Dask); ``batch``: up to that many runs that
    differ only in their initial conditions stepped as one system (1: each alone; :func:`run_group`)."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    rows_file = out / "rows.jsonl"
    done = _done(rows_file)
    log_dir = None
    if logs:
        (out / "logs").mkdir(exist_ok=True)
        log_dir = str((out / "logs").resolve())

    def record(row: dict) -> None:
        done[row["run_id"]] = row
        with rows_file.open("a") as fh:
            fh.write(json.dumps(row) + "\n")
        if on_row:
            on_row(row)

    for r in sweep.runs:
        if r.error is not None and r.run_id not in done:
            record({"run_id": r.run_id, "status": "bad-input", "error": r.error})
    todo = [
        [(r.run_id, r.toml) for r in g if r.toml is not None]
        for g in groups(
            [r for r in sweep.runs if r.error is None and r.toml is not None and r.run_id not in done],
            1 if logs else batch,
        )
    ]
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=sum(len(g) for g in todo), desc=sweep.spec.sweep.name, unit="run")
    try:
        if workers == 0 and scheduler is None:
            for group in todo:
                for row in run_group(group, log_dir):
                    record(row)
                    bar and bar.update()
        elif todo:
            from dask.distributed import Client, LocalCluster, as_completed

            cluster = None
            if scheduler is None:
                cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None)
            try:
                with Client(cluster if cluster is not None else scheduler, timeout="20s") as client:
                    if cluster is not None:
                        from .quiet_close import QuietClose

                        client.register_plugin(QuietClose())
                    futures = [  # in order, longest first: the scheduler runs them about in that order
                        client.submit(run_group, group, log_dir, key=f"runs-{group[0][0]}", pure=False)
                        for group in todo
                    ]
                    for fut in as_completed(futures):
                        for row in fut.result():
                            record(row)
                            bar and bar.update()
            finally:
                if cluster is not None:
                    cluster.close()
    finally:
        if bar is not None:
            bar.close()
    rows = []
    for r in sweep.runs:
        row = dict(done[r.run_id])
        row.update({k: r.values.get(k) for k in sweep.varied})
        row["claim"] = claim_holds(row)
        rows.append(row)
    write_table(rows, sweep.varied, out / "results.csv")
    return rows


def columns(varied: list[str]) -> list[str]:
    return ["run_id", "status", "claim", *varied, "T", *METRICS, "wall_s", "batch", "error"]


def write_table(rows: list[dict], varied: list[str], path: Path) -> Path:
    import io

    from ...core.outputs import write_atomic

    text = io.StringIO()
    w = csv.DictWriter(text, fieldnames=columns(varied), extrasaction="ignore", lineterminator="\n")
    w.writeheader()
    for row in rows:
        w.writerow({k: ("" if row.get(k) is None else row.get(k)) for k in columns(varied)})
    return write_atomic(path, text.getvalue())


# --- plots ----------------------------------------------------------------------------------------
#: a run "saturated" when its rotors sat at their thrust limits longer than this, all UAVs together [s]
#: (more than a first command's few steps: the Crazyflie platoon's UAV 1 saturates 15 ms at the start)
SATURATED_S = 0.1


def _saturated(row: dict[str, Any]) -> bool:
    """The run's rotors sat at their thrust limits longer than :data:`SATURATED_S`."""
    sat = row.get("saturated_time_s")
    return sat is not None and sat > SATURATED_S


def plot_sweep(rows: list[dict], varied: list[str], out_dir: Path | str) -> list[Path]:
    """The summary figures: convergence time against T (with t = T), the funnel ratio's
    distribution, max |tau - G| against T (Remark 6), and where the claim fails."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ...core.outputs import save_figure

    out = Path(out_dir)
    ran = [r for r in rows if r.get("status") == "ok"]
    files = []

    def save(fig, name):
        save_figure(fig, out / name, dpi=110, bbox_inches="tight")
        plt.close(fig)
        files.append(out / name)

    T = np.array([r["T"] for r in ran], dtype=float)
    fig, ax = plt.subplots(1, 3, figsize=(14, 4))
    conv = np.array([np.nan if r.get("converged_after_s") is None else r["converged_after_s"] for r in ran])
    ok = np.array([claim_holds(r) for r in ran], dtype=bool)
    if ran:
        ax[0].scatter(T[ok], conv[ok], s=10, c="tab:blue", label="claim holds")
        ax[0].scatter(
            T[~ok],
            np.where(np.isnan(conv[~ok]), T[~ok] * 1.5, conv[~ok]),
            s=14,
            c="tab:red",
            marker="x",
            label="claim fails (not converged: drawn at 1.5 T)",
        )
        t = np.linspace(0, max(T.max(), 1.0), 10)
        ax[0].plot(t, t, "k--", lw=1, label="t = T")
    ax[0].set(xlabel="predefined time T [s]", ylabel="convergence time [s]", title="convergence time against T")
    ax[0].legend(fontsize=8)
    ratio = [r["max_funnel_ratio"] for r in ran if r.get("max_funnel_ratio") is not None]
    ax[1].hist(ratio, bins=30, color="tab:green")
    ax[1].axvline(1.0, color="k", ls="--", lw=1)
    ax[1].set(xlabel="max |s| over the run (1: funnel edge)", ylabel="runs", title="funnel ratio")
    tg = np.array([r.get("max_abs_tau_minus_G") or np.nan for r in ran], dtype=float)
    ax[2].scatter(T, tg, s=10, c=np.where(ok, "tab:blue", "tab:red"))
    ax[2].set(
        xlabel="predefined time T [s]",
        ylabel="max |tau - G| [N, N.m]",
        yscale="log",
        title="input cost against T (Remark 6)",
    )
    fig.subplots_adjust(wspace=0.35)
    fig.suptitle(
        f"{len(rows)} runs: {sum(r.get('claim', False) for r in rows)} hold the claim, "
        f"{sum(r.get('status') == 'failed' for r in rows)} failed, "
        f"{sum(r.get('status') == 'bad-input' for r in rows)} bad input"
    )
    save(fig, "summary.png")
    numeric = [
        k
        for k in varied
        if k not in ("initial_seed", "run.t_stop")
        and all(isinstance(r.get(k), (int, float)) and not isinstance(r.get(k), bool) for r in rows)
    ]
    if numeric:  # convergence time against each varied value
        keys = numeric[:4]
        fig, axes = plt.subplots(1, len(keys), figsize=(4.2 * len(keys), 3.6), squeeze=False)
        for ax, key in zip(axes[0], keys):
            x = np.array([r[key] for r in ran], dtype=float)
            ax.scatter(x, conv, s=10, c=np.where(ok, "tab:blue", "tab:red"))
            ax.set(xlabel=key, ylabel="convergence time [s]")
        fig.subplots_adjust(wspace=0.35)
        fig.suptitle("convergence time against each varied value (red: the claim fails)")
        save(fig, "sensitivity.png")
    if len(numeric) == 1:  # the share of runs that hold the claim at each value
        a = numeric[0]
        xs = sorted({r[a] for r in rows})
        share = [np.mean([bool(r.get("claim")) for r in rows if r[a] == x]) for x in xs]
        share = [np.mean([_saturated(r) for r in rows if r[a] == x]) for x in xs]
        fig, ax = plt.subplots(figsize=(5.5, 4))
        pos = np.arange(len(xs))
        ax.bar(pos - 0.2, share, width=0.4, color="tab:blue", label="hold the claim")
        if any(share):  # rotor-actuated runs: where the thrust limits were reached
            ax.bar(pos + 0.2, share, width=0.4, color="tab:orange", label=f"rotors saturated > {SATURATED_S:g} s")
            ax.legend(fontsize=8)
        ax.set_xticks(pos, [str(x) for x in xs])
        ax.set(xlabel=a, ylabel="share of runs", ylim=(0, 1.05), title="where the claim fails")
        save(fig, "failure_map.png")
    elif len(numeric) >= 2:
        a, b = numeric[0], numeric[1]
        fig, ax = plt.subplots(figsize=(5.5, 4.5))
        hold = np.array([r.get("claim", False) for r in rows])
        xa = np.array([r[a] for r in rows], dtype=float)
        xb = np.array([r[b] for r in rows], dtype=float)
        sat = np.array([_saturated(r) for r in rows], dtype=bool)
        ax.scatter(xa[hold], xb[hold], s=12, c="tab:blue", label="claim holds")
        ax.scatter(xa[~hold & ~sat], xb[~hold & ~sat], s=16, c="tab:red", marker="x", label="claim fails or run failed")
        if (~hold & sat).any():
            ax.scatter(
                xa[~hold & sat],
                xb[~hold & sat],
                s=22,
                c="tab:orange",
                marker="^",
                label="claim fails, rotors saturated",
            )
        ax.set(xlabel=a, ylabel=b, title="where the claim fails")
        ax.legend(fontsize=8)
        save(fig, "failure_map.png")
    return files

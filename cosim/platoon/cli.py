"""The ``cosim`` command line: run, check and list scenarios; list vehicles."""

from __future__ import annotations

import argparse
import math
import os
import sys
from pathlib import Path

from controllers.params import PRESETS as LAW_PRESETS

from .. import __version__
from ..core import signals
from ..core.live import DEFAULT_ADDRESS, LiveServer, parse_address
from ..core.outputs import in_place, partial_path, write_atomic
from ..core.system import MASTERS
from ..errors import CosimError
from .errors import ScenarioError
from .scenario.backends import BACKENDS

EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT = 0, 1, 2


def describe_vehicle(path: Path) -> list[str]:
    """What ``cosim vehicles PATH`` says of one URDF: mass properties, rotors and their limits, the
    allocation's rank, the hover thrust fraction, and what was imported, locked or ignored."""
    import numpy as np

    from ..vehicle.allocation import allocation_matrix
    from ..vehicle.dynamics import VehicleDynamics

    dyn = VehicleDynamics(path)
    a = dyn.airframe
    lines = [f"{path}: {a.name}", f"  mass {dyn.mass:.6g} kg, centre of mass {np.round(dyn.com, 6).tolist()} m "
             "(root link frame)", f"  inertia about the centre of mass [kg m^2]: "
             f"{np.round(dyn.inertia_com, 9).tolist()}"]
    if a.rotors:
        A = allocation_matrix(a.rotors)
        rank = int(np.linalg.matrix_rank(A))
        lift = sum(float(r.thrust_max * r.axis[2]) for r in a.rotors)
        lines.append(f"  {len(a.rotors)} rotors, allocation rank {rank} of 6"
                     + (" (fully actuated)" if rank == 6 else " (under-actuated: thrust along the body axis)"))
        for r in a.rotors:
            lines.append(f"    {r.link}: at {np.round(r.position, 4).tolist()} m, axis {np.round(r.axis, 3).tolist()}, "
                         f"spin {'+' if r.direction > 0 else '-'}, thrust <= {r.thrust_max:.4g} N, "
                         f"k_f {r.thrust_coefficient:.4g} N s^2/rad^2, k_m {r.torque_coefficient:.4g} m")
        weight = dyn.mass * 9.81
        lines.append(f"  hover thrust fraction {weight / lift:.3f} (weight {weight:.4g} N, "
                     f"upward thrust <= {lift:.4g} N)" if lift > 0 else "  no rotor thrusts upward: it cannot hover")
    else:
        lines.append("  no rotors (generalized actuation only)")
    lines += [f"  note: {n}" for n in a.notes] + [f"  warning: {w}" for w in a.warnings]
    return lines


def _cmd_vehicles(args: argparse.Namespace) -> int:
    import robots

    from ..vehicle.dynamics import VehicleDynamics

    if args.urdf:
        for p in args.urdf:
            print("\n".join(describe_vehicle(Path(p))))
        return EXIT_OK
    for name in robots.available():
        dyn = VehicleDynamics(robots.path(name))
        print(f"{name:12s} mass {dyn.mass:6.3f} kg  inertia diag {dyn.inertia_com.diagonal().round(5).tolist()}"
              f"  rotors {len(dyn.airframe.rotors)}")
    return EXIT_OK


def _cmd_scenarios(args: argparse.Namespace) -> int:
    from .scenario.model import load_scenario, shipped_scenarios

    for name, path in sorted(shipped_scenarios().items()):
        sc = load_scenario(path)
        print(f"{name:16s} {sc.run.description}")
    return EXIT_OK


def _checked_scenario(args: argparse.Namespace):
    """The scenario of ``args`` with its load-time checks run: ``(scenario, None)`` or ``(None, exit code)``."""
    from .scenario.checks import check_scenario, scenario_warnings
    from .scenario.model import load_scenario

    sc = load_scenario(args.scenario, args.set, args.preset)
    problems = check_scenario(sc)
    for p in problems:
        print(p, file=sys.stderr)
    if not problems:
        for w in scenario_warnings(sc):
            print(f"{sc.source}: warning: {w}", file=sys.stderr)
    return (None, EXIT_BAD_INPUT) if problems else (sc, None)


def _cmd_check(args: argparse.Namespace) -> int:
    if args.scenario and str(args.scenario).endswith(".ssp"):
        return _check_ssp(Path(args.scenario))
    sc, code = _checked_scenario(args)
    if sc is None:
        return code
    print(f"{sc.source}: ok ({sc.platoon.count} UAVs, preset {sc.preset}, {sc.run.t_stop - sc.run.t_start:g} s "
          f"at h = {sc.run.h:g} s)")
    return EXIT_OK


def _check_ssp(path: Path) -> int:
    """An SSP package as a run would read it (its SSD, parameters, FMUs, and the scenario an exported
    package carries, against its system); nothing is instantiated."""
    from ..core.ssp_read import read_ssp
    from .running.run import embedded_scenario

    pkg = read_ssp(path)
    try:
        desc = pkg.description
        sc = embedded_scenario(path, pkg.resources, desc)
    finally:
        pkg.cleanup()
    what = f"a platoon of {sc.platoon.count} UAVs, " if sc is not None else ""
    print(f"{path}: ok ({what}{len(desc.components)} components, {len(desc.connections)} connections, "
          f"{desc.t_stop - desc.t_start:g} s at h = {desc.h:g} s)")
    return EXIT_OK


def _free_path(p: Path) -> Path:
    """``p``, or ``p`` with ``.2``, ``.3``, ... before the suffix: the first name not taken."""
    k = 2
    q = p
    while q.exists():
        q = p.with_name(f"{p.stem}.{k}{p.suffix}")
        k += 1
    return q


def _check_output(p: Path, what: str, inputs: list[Path]) -> None:
    """An output path must not be an input, a folder, or in a folder that cannot be written or created
    (the folders are made here, before any work); one that exists and is not a regular file is
    written in place (:class:`~cosim.core.outputs.AtomicFile`)."""
    rp = p.resolve()
    for i in inputs:
        if i.exists() and rp == i.resolve():
            raise ScenarioError(f"{what} {p}: that is an input of this run ({i}); choose another file")
    try:
        if in_place(p):  # a device, FIFO or standard output: written in place, as it is (never renamed over)
            if not os.access(p, os.W_OK):
                raise ScenarioError(f"{what} {p}: cannot be written (not a regular file, and not writable)")
            return
    except IsADirectoryError:
        raise ScenarioError(f"{what} {p}: is a folder; give a file name") from None
    parent = rp.parent
    while not parent.exists():
        parent = parent.parent
    if not os.access(parent, os.W_OK):
        raise ScenarioError(f"{what} {p}: {parent} is not writable")
    if not rp.parent.exists():  # the folders the output needs: made now, or refused before any work
        try:
            rp.parent.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise ScenarioError(f"{what} {p}: cannot create the folder {rp.parent}: {exc.strerror}") from None
    if rp.parent.exists():  # try it: permissions say little to root, a read-only file system says no
        probe = partial_path(rp)
        try:
            probe.open("xb").close()
            probe.unlink()
        except OSError as exc:
            raise ScenarioError(f"{what} {p}: cannot write there: {exc.strerror}") from None


def _log_path(args: argparse.Namespace, default: Path) -> Path:
    """Where the log goes: ``-o`` (refused if it exists, unless ``--force``) or the default name (a
    free variant of it if taken, unless ``--force``); either way the choice is said. Never onto an
    input (the scenario, an SSP) and never onto the ``--metrics-json`` file."""
    inputs = [Path(args.scenario)] if args.scenario and Path(args.scenario).exists() else []
    if args.metrics_json:
        m = Path(args.metrics_json)
        _check_output(m, "--metrics-json", inputs)
        if args.output and m.resolve() == Path(args.output).resolve():
            raise ScenarioError(f"--metrics-json {m}: the same file as -o; two outputs cannot share one path")
    if args.output:
        p = Path(args.output)
        _check_output(p, "-o", inputs)
        if p.exists() and not args.force:
            raise ScenarioError(f"-o {p}: the file exists; use --force to replace it, or another -o")
        return p
    _check_output(default, "the log", inputs)
    if default.exists() and not args.force:
        free = _free_path(default)
        print(f"{default} exists: writing {free} (--force replaces it)", file=sys.stderr)
        return free
    return default


def layout_path(log: Path) -> Path:
    return log.with_name(log.stem + ".layout.json")


#: What ``--set`` may change in an SSP package or a lone FMU's run: the experiment, not the system.
EXPERIMENT_KEYS = ("run.t_start", "run.t_stop", "run.h")


def experiment_overrides(overrides: list[str], what: str, parameters: bool = False) -> tuple[dict, dict]:
    """``({t_start, t_stop, h}, {parameter: value})`` of ``--set`` items for an SSP package (experiment
    only) or one FMU (``parameters``: any other key is one of its parameters or inputs)."""
    from .scenario.model import _parse_value

    experiment, params = {}, {}
    for item in overrides:
        key, sep, value = item.partition("=")
        key = key.strip()
        if not sep or not key:
            raise ScenarioError(f"--set {item!r}: expected KEY=VALUE, e.g. run.t_stop=10")
        v = _parse_value(value.strip())
        if key in EXPERIMENT_KEYS:
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or (
                    key != "run.t_start" and v <= 0):
                raise ScenarioError(f"--set {item!r}: {key} must be a{' positive' if key != 'run.t_start' else ''} "
                                    "number of seconds")
            experiment[key.split(".", 1)[1]] = float(v)
        elif parameters and not key.startswith("run."):
            params[key] = v
        else:
            raise ScenarioError(f"--set {item!r}: {what} takes {', '.join(EXPERIMENT_KEYS)}"
                                + (" and its parameters and inputs by name" if parameters else
                                   " (its components and values are fixed; export the scenario again to change them)"))
    return experiment, params


def _cmd_run_fmu(args: argparse.Namespace) -> int:
    """``cosim run MODEL.fmu``: the FMU alone, like FMPy's simulate_fmu."""
    from ..core.fmu_run import run_fmu
    from ..core.outputs_log import OutputsLogger
    from ..core.progress import ProgressBar

    for flag, given in (("--preset", args.preset), ("--backend", args.backend), ("--master", args.master),
                        ("--live", args.live), ("--realtime", args.realtime)):
        if given is not None:
            raise ScenarioError(f"{flag} does not apply to one FMU run alone")
    experiment, params = experiment_overrides(args.set or [], "an FMU run", parameters=True)
    path = Path(args.scenario)
    out = _log_path(args, Path("runs") / f"{path.stem}.mcap")
    if args.csv:
        _check_output(Path(args.csv), "--csv", [path, out])
    observers: list = [OutputsLogger(out)]
    if not args.quiet and sys.stderr.isatty():
        observers.append(ProgressBar(path.stem))
    result, fmu = run_fmu(path, experiment, params, args.input, observers, args.csv)
    metrics = {"status": result.status, "steps": result.steps, "t_end": result.t_end, "wall_time_s": result.wall_time,
               "terminated_by": result.terminated_by, "failure": str(result.failure) if result.failure else None,
               "outputs": {k: v.tolist() for k, v in fmu.outputs.items()}}
    if args.metrics_json:
        import json

        write_atomic(args.metrics_json, json.dumps(metrics, indent=2))
    if not args.quiet:
        end = f"terminated by {result.terminated_by}" if result.terminated_by else result.status
        print(f"{path.name}: {end} at t = {result.t_end:g} s after {result.steps} steps; log: {out}"
              + (f"; table: {args.csv}" if args.csv else ""))
    if result.status != "ok":
        print(f"run {result.status}: {result.failure or result.status} (log closed and valid: {out})", file=sys.stderr)
        return EXIT_FAILED
    return EXIT_OK


def _cmd_run(args: argparse.Namespace) -> int:
    from .review.layout import write_layout
    from .running.monitor import format_table, to_json
    from .running.run import default_log_path, run_scenario
    from .scenario.model import load_scenario

    progress = not args.quiet and sys.stderr.isatty()
    signals.sigterm_interrupts()
    if args.realtime is not None and not (math.isfinite(args.realtime) and args.realtime > 0):
        raise ScenarioError(f"--realtime {args.realtime!r}: the factor must be a number > 0 (1: wall-clock speed)")
    if args.realtime is not None and (args.preset == "all" or str(args.scenario or "").endswith(".ssp")):
        raise ScenarioError("--realtime paces one scenario run (not --preset all, not an SSP package)")
    if not (math.isfinite(args.live_wait) and 0 <= args.live_wait <= 3600):
        raise ScenarioError(f"--live-wait {args.live_wait!r}: allowed 0 to 3600 seconds")
    if args.live_wait and args.live is None:
        raise ScenarioError("--live-wait applies only with --live")
    if args.live is not None and (args.preset == "all" or str(args.scenario or "").endswith(".ssp")):
        raise ScenarioError("--live serves one scenario run (not --preset all, not an SSP package)")
    if args.live is not None:
        parse_address(args.live)  # a bad address fails before anything is built
    if args.scenario and str(args.scenario).endswith(".fmu"):
        return _cmd_run_fmu(args)
    if args.csv or args.input:
        raise ScenarioError("--csv and --input apply to one FMU run alone (cosim run MODEL.fmu)")
    if args.preset == "all":
        return _run_all(args)
    if args.scenario and str(args.scenario).endswith(".ssp"):
        from .running.run import run_ssp

        if args.preset or args.backend:
            raise ScenarioError("--preset and --backend do not apply to an SSP package (its FMUs are fixed)")
        out = _log_path(args, Path("runs") / f"{Path(args.scenario).stem}-ssp.mcap")
        res = run_ssp(args.scenario, out, progress=progress, master=args.master,
                      experiment=experiment_overrides(args.set or [], "an SSP package")[0])
    else:
        sc = load_scenario(args.scenario, args.set, args.preset)
        out = _log_path(args, default_log_path(sc, args.preset, args.set))
        live = None
        if args.live is not None:
            live = LiveServer(args.live, name=f"cosim {sc.run.name}", wait=args.live_wait)
            print(f"live view: {live.url} (Foxglove: Open connection, Foxglove WebSocket)"
                  + (f"; waiting up to {args.live_wait:g} s for a client" if args.live_wait else ""), flush=True)
        try:
            res = run_scenario(sc, args.preset, out, progress=progress, backend=args.backend, master=args.master,
                               argv=sys.argv[1:], realtime=args.realtime, live=live,
                               notes=lambda m: print(f"note: {m}", file=sys.stderr))
        finally:
            if live is not None:
                live.close()
    if res.result.status == "interrupted":  # the user asked to stop: a second Ctrl-C changes nothing now
        signals.ignore()
    m = res.metrics
    if not args.quiet:
        print(format_table(m) if "platoon" in m else f"status {m['status']}, {m['steps']} steps, t = {m['t_end']:g} s")
        if "realtime" in m:
            rt = m["realtime"]
            print(f"real time x{rt['factor']:g}: {rt['wall_s']:.2f} s of wall time, {rt['overruns']} overruns "
                  f"(steps more than one macro step late; the latest {rt['max_late_s'] * 1e3:.1f} ms)")
        print(f"log: {out}")
    if "platoon" in m and out.is_file():
        lay = write_layout(out, layout_path(out))
        if not args.quiet:
            print(f"Foxglove layout: {lay}")
    if args.metrics_json:
        write_atomic(args.metrics_json, to_json(m))
    if res.result.status != "ok":
        why = str(res.result.failure) if res.result.failure else res.result.status
        partials = sorted(out.parent.glob(f"{out.name}.*.partial")) if out.parent.exists() else []
        if out.is_file() and not partials:
            where = f"log closed and valid: {out}"
        else:  # e.g. the disk filled up: what was written stays, for cosim recover
            where = f"the log could not be finished; what was written is in {partials[-1] if partials else out} " \
                    "(cosim recover saves it)"
        print(f"run {res.result.status}: {why} ({where})", file=sys.stderr)
        return EXIT_FAILED
    return EXIT_OK


PRESETS = tuple(LAW_PRESETS)


def _run_one(scenario: str | None, overrides: list[str], preset: str, out: str, backend: str | None,
             master: str | None) -> tuple[str, str, str | None]:
    """One preset of ``cosim run --preset all``, in its own process: ``(preset, status, failure)``."""
    from .review.layout import write_layout
    from .running.run import run_scenario
    from .scenario.model import load_scenario

    sc = load_scenario(scenario, overrides, preset)
    res = run_scenario(sc, preset, out, backend=backend, master=master,
                       argv=[*sys.argv[1:], f"(preset {preset} of --preset all)"])
    write_layout(out, layout_path(Path(out)))
    return preset, res.result.status, str(res.result.failure) if res.result.failure else None


def _run_all(args: argparse.Namespace) -> int:
    """The four presets of the paper's Section 5, in parallel processes, then compared."""
    import os
    from concurrent.futures import ProcessPoolExecutor

    from .review.report import compare
    from .running.provenance import overrides_hash
    from .running.run import default_log_path
    from .scenario.model import load_scenario

    if args.metrics_json:
        raise ScenarioError("--metrics-json does not apply to --preset all (each log holds its metrics)")
    sc = load_scenario(args.scenario, args.set)
    folder = Path(args.output) if args.output else Path("runs")
    outs = {}
    for p in PRESETS:
        default = folder / default_log_path(sc, p, args.set).name
        outs[p] = default if args.force else _free_path(default)
    cmp_dir = folder / (f"{sc.run.name}-compare" + (f"-{overrides_hash(args.set)}" if args.set else ""))
    workers = max(1, min(len(PRESETS), os.cpu_count() or 1))
    print(f"running {', '.join(PRESETS)} in {workers} processes", file=sys.stderr)
    with ProcessPoolExecutor(max_workers=workers) as pool:
        futures = [pool.submit(_run_one, args.scenario, list(args.set), p, str(outs[p]), args.backend, args.master)
                   for p in PRESETS]
        results = [f.result() for f in futures]
    files = compare([outs[p] for p in PRESETS], cmp_dir)
    if not args.quiet:
        print((cmp_dir / "compare.md").read_text())
    for p, status, failure in results:
        print(f"{p:9s} {status:11s} log: {outs[p]}" + (f"  ({failure})" if failure else ""))
    print(f"comparison: {', '.join(str(f) for f in files)}")
    return EXIT_OK if all(r[1] == "ok" for r in results) else EXIT_FAILED


def _cmd_report(args: argparse.Namespace) -> int:
    from .review.report import report

    out = Path(args.output) if args.output else Path(args.log).with_name(Path(args.log).stem + "-report")
    written, missing = report(args.log, out)
    for w in written:
        print(f"wrote {w}")
    if missing:
        print(f"missing from the log: {', '.join(missing)}")
    return EXIT_OK


def _cmd_compare(args: argparse.Namespace) -> int:
    from .review.report import compare

    out = Path(args.output) if args.output else Path("runs") / "compare"
    files = compare(args.logs, out)
    print((out / "compare.md").read_text())
    print(f"wrote {', '.join(str(f) for f in files)}")
    return EXIT_OK


def _cmd_conformance(args: argparse.Namespace) -> int:
    from .interop.conformance import conformance, features_markdown, markdown, ssp_features, wired

    folder = Path(args.folder)
    if not folder.is_dir():
        raise ScenarioError(f"{folder}: no such folder (give one holding .fmu files, or fmi2/ and fmi3/ folders)")
    results = Path(args.results) if args.results else (folder / "results" if (folder / "results").is_dir() else None)
    rows = conformance(folder, results, engines=not args.no_engines) + wired(folder, engines=not args.no_engines)
    text = markdown(rows)
    if not args.no_engines:  # each SSP feature in a package of its own, in every engine installed here
        text += "\n" + features_markdown(ssp_features())
    print(text, end="")
    if args.output:
        write_atomic(args.output, text)
        print(f"wrote {args.output}")
    return EXIT_OK


def _cmd_layout(args: argparse.Namespace) -> int:
    from .review.layout import write_layout

    print(f"wrote {write_layout(args.log, args.output or layout_path(Path(args.log)))}")
    return EXIT_OK


def _cmd_export_ssp(args: argparse.Namespace) -> int:
    from .interop.ssp_export import export_ssp

    sc, code = _checked_scenario(args)
    if sc is None:
        return code
    _check_output(Path(args.output), "-o", [sc.source] if sc.source else [])
    out = export_ssp(sc, args.output)
    added = sum(1 for f in sc.fmu if f.replaces is None)
    print(f"wrote {out} ({added + 2 + 2 * sc.platoon.count} components, h = {sc.run.h:g} s)")
    return EXIT_OK


def _cmd_engines(args: argparse.Namespace) -> int:
    from ..core.engines import ENGINES
    from .interop.engine_comparison import compare, format_table

    unknown = [e for e in args.engine or [] if e not in ENGINES]
    if unknown:
        raise ScenarioError(f"--engine {unknown[0]!r}: known engines are {', '.join(ENGINES)}")
    sc, code = _checked_scenario(args)
    if sc is None:
        return code
    rows, wall_ours = compare(sc, args.engine or tuple(ENGINES))
    print(format_table(rows, wall_ours, sc.run.t_stop))
    if args.json:
        import json

        write_atomic(args.json, json.dumps({"t_stop": sc.run.t_stop, "ours_wall_per_simulated_s": wall_ours,
                                            "engines": [r.as_dict() for r in rows]}, indent=2))
    return EXIT_OK if all(r.status == "ok" for r in rows) else EXIT_FAILED


def _cmd_sweep(args: argparse.Namespace) -> int:
    import time

    from .studies.sweep import load_sweep, plot_sweep, run_sweep, spread

    if args.workers is not None and not 0 <= args.workers <= 256:
        raise ScenarioError(f"--workers {args.workers}: allowed 0 (serial, no Dask) to 256")
    sweep = load_sweep(args.sweep)
    out = Path(args.output or Path("runs") / f"sweep-{sweep.spec.sweep.name}")
    if args.limit is not None:
        if args.limit < 1:
            raise ScenarioError(f"--limit {args.limit}: give at least 1 run")
        sweep.runs = spread(sweep.runs, args.limit)
    if args.dry_run:
        for r in sweep.runs:
            values = ", ".join(f"{k} = {v}" for k, v in r.values.items())
            print(f"{r.run_id}  {values}" + (f"  (bad input: {r.error})" if r.error else ""))
        print(f"{sweep.spec.sweep.name}: {len(sweep.runs)} runs (dry run: nothing ran)")
        return EXIT_OK
    bad = sum(r.error is not None for r in sweep.runs)
    print(f"{sweep.spec.sweep.name}: {len(sweep.runs)} runs ({bad} refused as bad input), results in {out}")
    t0 = time.perf_counter()
    rows = run_sweep(sweep, out, scheduler=args.scheduler, workers=2 if args.workers is None else args.workers,
                     logs=args.logs, progress=not args.quiet and sys.stderr.isatty())
    wall = time.perf_counter() - t0
    plots = plot_sweep(rows, sweep.varied, out)
    counts = {s: sum(r.get("status") == s for r in rows) for s in ("ok", "failed", "bad-input")}
    print(f"{counts['ok']} ok, {counts['failed']} failed, {counts['bad-input']} bad input; the claim holds in "
          f"{sum(bool(r.get('claim')) for r in rows)} of {len(rows)}; {wall:.1f} s")
    print(f"table: {out / 'results.csv'}; figures: {', '.join(str(p) for p in plots)}")
    return EXIT_OK


def _cmd_plot(args: argparse.Namespace) -> int:
    from .review.plot import plot_run

    print(f"wrote {plot_run(args.log, args.output)}")
    return EXIT_OK


def _cmd_build_fmus(args: argparse.Namespace) -> int:
    from .running.fmu_backend import ensure_fmus

    sizes = []
    for x in args.network_sizes.split(","):
        if not x.strip().isdigit() or not 1 <= int(x) <= 1000:
            raise ScenarioError(f"--network-sizes {args.network_sizes!r}: {x!r} is not a platoon size "
                                "(comma-separated integers in [1, 1000], e.g. 5,3)")
        sizes.append(int(x))
    built = ensure_fmus(tuple(sizes), args.output, force=args.force, log=print, fmi3=args.fmi3)
    for name, path in built.items():
        print(f"{name:16s} {path}")
    return EXIT_OK


def _cmd_recover(args: argparse.Namespace) -> int:
    from ..core.recover import recover

    src = Path(args.partial)
    base = Path(src.name.rsplit(".", 2)[0]) if src.name.endswith(".partial") else Path(src.name)  # drop .<pid>.partial
    default = src.with_name(base.stem + ".recovered.mcap")
    out = Path(args.output) if args.output else default
    if out.exists() and not args.force:
        raise ScenarioError(f"-o {out}: the file exists; use --force to replace it, or another -o")
    if out.resolve() == src.resolve():
        raise ScenarioError(f"-o {out}: that is the file being recovered; choose another")
    counts = recover(src, out)
    print(f"wrote {out}: " + ", ".join(f"{v} {k}" for k, v in counts.items()))
    return EXIT_OK


def _cmd_bench(args: argparse.Namespace) -> int:
    from .studies.bench import main as bench

    print(f"cosim bench{' --quick' if args.quick else ''} ({__version__})")
    return bench(args.quick, args.json)


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="cosim", description="UAV platoon co-simulation (Pinocchio plants, "
                                "predefined-time prescribed-performance controllers, FMUs, MCAP logs).")
    p.add_argument("--version", action="version", version=f"cosim {__version__}")
    sub = p.add_subparsers(dest="command", metavar="COMMAND")

    def scenario_args(sp):
        sp.add_argument("scenario", nargs="?", default=None,
                        help="scenario TOML file, shipped scenario name (default: paper), or (run) an .ssp "
                             "package or one .fmu")
        is_run = sp.prog.endswith(" run")
        sp.add_argument("--preset", choices=PRESETS + (("all",) if is_run else ()),
                        help="controller preset" + (" (all: the four side by side)" if is_run else ""))
        sp.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                        help="override a scenario value, e.g. --set controller.T=15 (repeatable)")

    r = sub.add_parser("run", help="run a scenario (default: the paper's platoon) and write an MCAP log")
    scenario_args(r)
    r.add_argument("-o", "--output", help="MCAP log path (default runs/<scenario>-<preset>[-<hash of --set>].mcap; "
                   "with --preset all: the folder)")
    r.add_argument("--force", action="store_true", help="replace an existing log")
    r.add_argument("--metrics-json", metavar="FILE", help="also write the metrics as JSON")
    r.add_argument("--backend", choices=BACKENDS, help="override run.backend")
    r.add_argument("--master", choices=MASTERS, help="override run.master")
    r.add_argument("--realtime", nargs="?", const=1.0, type=float, metavar="FACTOR",
                   help="keep simulated time at FACTOR x wall time (default 1); late steps are counted as overruns")
    r.add_argument("--live", nargs="?", const=DEFAULT_ADDRESS, metavar="HOST:PORT",
                   help=f"serve the log's topics to Foxglove over WebSocket while the run goes "
                   f"(default {DEFAULT_ADDRESS}; port 0: any free port); the MCAP log is still written")
    r.add_argument("--live-wait", type=float, default=0.0, metavar="SECONDS",
                   help="with --live: wait up to SECONDS for a Foxglove client to subscribe before stepping")
    r.add_argument("--input", metavar="FILE.csv", help="with MODEL.fmu: its inputs over time (columns: time, "
                   "input names; Real inputs interpolated, others held)")
    r.add_argument("--csv", metavar="FILE", help="with MODEL.fmu: also write its outputs at every step as CSV")
    r.add_argument("--quiet", action="store_true", help="no progress bar, no table")
    r.set_defaults(func=_cmd_run)
    c = sub.add_parser("check", help="validate a scenario (exit 2 with the problems)")
    scenario_args(c)
    c.set_defaults(func=_cmd_check)
    e = sub.add_parser("export-ssp", help="write a scenario as an SSP 1.0 package (FMUs inside) for other engines")
    scenario_args(e)
    e.add_argument("-o", "--output", required=True, help="the .ssp file to write")
    e.set_defaults(func=_cmd_export_ssp)
    en = sub.add_parser("engines", help="run a scenario's SSP in every engine installed here (libcosim, Ecos, "
                        "FMPy, ours) and compare each with our Jacobi run")
    scenario_args(en)
    en.add_argument("--engine", action="append", help="only this engine (repeatable); default: all")
    en.add_argument("--json", help="also write the table as JSON to this file")
    en.set_defaults(func=_cmd_engines)
    sw = sub.add_parser("sweep", help="many runs of a base scenario on Dask (grids, seeded draws), one row each")
    sw.add_argument("sweep", help="sweep TOML file or shipped sweep name (crazyflie, predefined_time, robustness)")
    sw.add_argument("--scheduler", help="address of a Dask scheduler (default: a local cluster)")
    sw.add_argument("--workers", type=int, help="local cluster workers (default 2; 0: serial, no Dask)")
    sw.add_argument("-o", "--output", help="results folder (default runs/sweep-<name>); a rerun skips finished runs")
    sw.add_argument("--logs", action="store_true", help="also write every run's MCAP log into OUTPUT/logs")
    sw.add_argument("--quiet", action="store_true", help="no progress bar")
    sw.add_argument("--limit", type=int, metavar="N", help="run only N of the runs, spread evenly over the sweep's "
                    "order (the grid's ends included): try a sweep in a minute; a later full run skips them")
    sw.add_argument("--dry-run", action="store_true", help="list the runs (id and values) and run none")
    sw.set_defaults(func=_cmd_sweep)
    pl = sub.add_parser("plot", help="plot a run's spacing errors, funnels, distances and Gamma from its MCAP log")
    pl.add_argument("log", help="MCAP log of a platoon run")
    pl.add_argument("-o", "--output", required=True, help="image file (PNG, SVG, PDF)")
    pl.set_defaults(func=_cmd_plot)
    rp = sub.add_parser("report", help="the paper's figures and the metrics of a run, from its MCAP log (PNG + HTML)")
    rp.add_argument("log", help="MCAP log of a run")
    rp.add_argument("-o", "--output", help="folder (default <log>-report next to the log)")
    rp.set_defaults(func=_cmd_report)
    cf = sub.add_parser("conformance", help="run every FMU of a folder in every mode (alone, in the paper run, "
                        "wired, in an SSP) against FMPy, its reference results and libcosim: a Markdown table")
    cf.add_argument("folder", help="folder of .fmu files, or of fmi2/ and fmi3/ folders (the Reference FMUs)")
    cf.add_argument("--results", help="folder of <Model>_out.csv reference results (default FOLDER/results)")
    cf.add_argument("--no-engines", action="store_true", help="skip the SSP runs (ours, libcosim, Ecos, FMPy) and "
                    "the table of SSP features")
    cf.add_argument("-o", "--output", help="also write the table to this Markdown file")
    cf.set_defaults(func=_cmd_conformance)
    cp = sub.add_parser("compare", help="runs side by side: overlaid figures and a table (Markdown, CSV)")
    cp.add_argument("logs", nargs="+", help="two or more MCAP logs")
    cp.add_argument("-o", "--output", help="folder (default runs/compare)")
    cp.set_defaults(func=_cmd_compare)
    la = sub.add_parser("layout", help="a Foxglove layout made for a log (its UAVs and topics)")
    la.add_argument("log", help="MCAP log of a run")
    la.add_argument("-o", "--output", help="layout JSON (default <log>.layout.json)")
    la.set_defaults(func=_cmd_layout)
    rc = sub.add_parser("recover", help="save the finished chunks of a killed run's <log>.<pid>.partial file")
    rc.add_argument("partial", help="the .partial file a killed run left (or any truncated MCAP)")
    rc.add_argument("-o", "--output", help="the recovered log (default <name>.recovered.mcap)")
    rc.add_argument("--force", action="store_true", help="replace an existing output")
    rc.set_defaults(func=_cmd_recover)
    bn = sub.add_parser("bench", help="what the main job costs, side by side with the bare Pinocchio floor")
    bn.add_argument("--quick", action="store_true", help="short horizons (under a minute)")
    bn.add_argument("--json", metavar="FILE", help="also write the results as JSON")
    bn.set_defaults(func=_cmd_bench)
    s = sub.add_parser("scenarios", help="list the shipped scenarios")
    s.set_defaults(func=_cmd_scenarios)
    b = sub.add_parser("build-fmus", help="build every FMU (plant, controller, network, reference, gust)")
    b.add_argument("-o", "--output", default="build/fmus", help="build folder (default build/fmus)")
    b.add_argument("--network-sizes", default="5", metavar="N,N", help="platoon sizes for the network FMU")
    b.add_argument("--force", action="store_true", help="rebuild even if up to date")
    b.add_argument("--fmi3", action="store_true", help="also FMI 3.0 FMUs (UavPlantFmi3, ...; vectors as arrays)")
    b.set_defaults(func=_cmd_build_fmus)
    v = sub.add_parser("vehicles", help="list the shipped vehicle URDFs with their mass and inertia, or describe "
                       "any URDF (mass properties, rotors, allocation rank, hover thrust, what was imported)")
    v.add_argument("urdf", nargs="*", help="URDF files to describe (default: the shipped ones, listed)")
    v.set_defaults(func=_cmd_vehicles)
    return p


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return EXIT_OK
    saved = sys.stdout
    if saved is not None and not isinstance(saved, _NamedStdout):
        sys.stdout = _NamedStdout(saved)
    try:
        return _main(args)
    finally:
        if isinstance(sys.stdout, _NamedStdout):  # (after a failed write it is os.devnull: left so)
            sys.stdout = saved


def _main(args: argparse.Namespace) -> int:
    try:
        code = int(args.func(args))
    except CosimError as exc:
        print(f"cosim {args.command}: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return EXIT_FAILED
    except OSError as exc:  # an output that could not be written (every file output names its path)
        return _write_failed(args, exc.filename if exc.filename is not None else "an output", exc)
    try:  # a standard output that cannot take what was printed fails here, not at exit
        sys.stdout.flush()
    except OSError as exc:
        return _write_failed(args, "standard output", exc)
    return code


class _NamedStdout:
    """Standard output whose write errors name it (a failed print names no file of its own)."""

    def __init__(self, stream):
        self._stream = stream

    def _call(self, name: str, *a):
        try:
            return getattr(self._stream, name)(*a)
        except OSError as exc:
            if exc.filename is not None:
                raise
            raise OSError(exc.errno, exc.strerror, "standard output") from None

    def write(self, text: str) -> int:
        return self._call("write", text)

    def flush(self) -> None:
        self._call("flush")

    def __getattr__(self, name: str):
        return getattr(self._stream, name)


def _write_failed(args: argparse.Namespace, where: str, exc: OSError) -> int:
    """One line naming the output and the reason; exit 1 (what could not be flushed is not tried again)."""
    print(f"cosim {args.command}: cannot write {where}: {exc.strerror or exc}", file=sys.stderr)
    try:
        sys.stdout = open(os.devnull, "w")
    except OSError:
        pass
    return EXIT_FAILED


if __name__ == "__main__":
    sys.exit(main())

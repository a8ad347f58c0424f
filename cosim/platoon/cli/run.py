"""``cosim run``: a scenario, an SSP package, one FMU alone, or the four presets side by side (processes)."""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

from controllers.params import PRESETS as LAW_PRESETS

from ...core import signals
from ...core.live import LiveServer, parse_address
from ...core.outputs import write_atomic
from ..collector import collector_off
from ..errors import ScenarioError
from .codes import EXIT_FAILED, EXIT_OK
from .outputs import check_output, free_path, layout_path, log_path

#: What ``--set`` may change in an SSP package or a lone FMU's run: the experiment, not the system.
EXPERIMENT_KEYS = ("run.t_start", "run.t_stop", "run.h")


#: What ``--set`` may choose of how a lone FMU is run: its interface (a model-exchange FMU's integration)
INTEGRATION_KEYS = {"run.interface": ("auto", "cs", "me"), "run.solver": ("rk4", "euler"), "run.substeps": None}


def integration_overrides(overrides: list[str]) -> tuple[list[str], dict]:
    """``(the other --set items, {interface, solver, substeps})`` of a lone FMU's ``--set``."""
    from ..scenario.model import _parse_value

    rest, out = [], {}
    for item in overrides:
        key, sep, value = item.partition("=")
        key = key.strip()
        if key not in INTEGRATION_KEYS:
            rest.append(item)
            continue
        v = _parse_value(value.strip())
        allowed = INTEGRATION_KEYS[key]
        if allowed is None:  # run.substeps
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise ScenarioError(f"--set {item!r}: run.substeps is a whole number >= 1 (integration steps a step)")
        elif v not in allowed:
            raise ScenarioError(f"--set {item!r}: {key} is one of {', '.join(allowed)}")
        out[key.split(".", 1)[1]] = v
    return rest, out


def experiment_overrides(overrides: list[str], what: str, parameters: bool = False) -> tuple[dict, dict]:
    """``({t_start, t_stop, h}, {parameter: value})`` of ``--set`` items for an SSP package (experiment
    only) or one FMU (``parameters``: any other key is one of its parameters or inputs)."""
    from ..scenario.model import _parse_value

    experiment, params = {}, {}
    for item in overrides:
        key, sep, value = item.partition("=")
        key = key.strip()
        if not sep or not key:
            raise ScenarioError(f"--set {item!r}: expected KEY=VALUE, e.g. run.t_stop=10")
        v = _parse_value(value.strip())
        if key in EXPERIMENT_KEYS:
            if (
                isinstance(v, bool)
                or not isinstance(v, (int, float))
                or not math.isfinite(v)
                or (key != "run.t_start" and v <= 0)
            ):
                raise ScenarioError(
                    f"--set {item!r}: {key} must be a{' positive' if key != 'run.t_start' else ''} number of seconds"
                )
            experiment[key.split(".", 1)[1]] = float(v)
        elif parameters and not key.startswith("run."):
            params[key] = v
        else:
            raise ScenarioError(
                f"--set {item!r}: {what} takes {', '.join(EXPERIMENT_KEYS)}"
                + (
                    " and its parameters and inputs by name"
                    if parameters
                    else " (its components and values are fixed; export the scenario again to change them)"
                )
            )
    return experiment, params


def cmd_run_fmu(args: argparse.Namespace) -> int:
    """``cosim run MODEL.fmu``: the FMU alone, like FMPy's simulate_fmu."""
    from ...core.fmu_run import run_fmu
    from ...core.outputs_log import OutputsLogger
    from ...core.progress import ProgressBar

    for flag, given in (
        ("--preset", args.preset),
        ("--backend", args.backend),
        ("--master", args.master),
        ("--live", args.live),
        ("--realtime", args.realtime),
    ):
        if given is not None:
            raise ScenarioError(f"{flag} does not apply to one FMU run alone")
    items, integration = integration_overrides(args.set or [])
    experiment, params = experiment_overrides(items, "an FMU run", parameters=True)
    path = Path(args.scenario)
    out = log_path(args, Path("runs") / f"{path.stem}.mcap")
    if args.csv:
        check_output(Path(args.csv), "--csv", [path, out])
    observers: list = [OutputsLogger(out)]
    if not args.quiet and sys.stderr.isatty():
        observers.append(ProgressBar(path.stem))
    result, fmu = run_fmu(path, experiment, params, args.input, observers, args.csv, integration)
    metrics = {
        "status": result.status,
        "steps": result.steps,
        "t_end": result.t_end,
        "wall_time_s": result.wall_time,
        "terminated_by": result.terminated_by,
        "failure": str(result.failure) if result.failure else None,
        "outputs": {k: v.tolist() for k, v in fmu.outputs.items()},
    }
    if args.metrics_json:
        import json

        write_atomic(args.metrics_json, json.dumps(metrics, indent=2))
    if out.is_file():
        from ..review.layout import write_layout

        lay = write_layout(out, layout_path(out))
        if not args.quiet:
            print(f"Foxglove layout: {lay}")
    if not args.quiet:
        end = f"terminated by {result.terminated_by}" if result.terminated_by else result.status
        print(
            f"{path.name}: {end} at t = {result.t_end:g} s after {result.steps} steps; log: {out}"
            + (f"; table: {args.csv}" if args.csv else "")
        )
    if result.status != "ok":
        print(f"run {result.status}: {result.failure or result.status} (log closed and valid: {out})", file=sys.stderr)
        return EXIT_FAILED
    return EXIT_OK


def cmd_run(args: argparse.Namespace) -> int:
    with collector_off(freeze=True):  # the run's modules: objects that live as long as the process
        from ..review.layout import write_layout, write_layout_for
        from ..review.mcap_log import McapLogger  # noqa: F401  # run_platoon's, with the rest
        from ..running.monitor import format_table, to_json
        from ..running.run import default_log_path, run_scenario
        from ..scenario.model import load_scenario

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
        return cmd_run_fmu(args)
    if args.csv or args.input:
        raise ScenarioError("--csv and --input apply to one FMU run alone (cosim run MODEL.fmu)")
    if args.preset == "all":
        return run_all(args)
    if args.scenario and str(args.scenario).endswith(".ssp"):
        from ..running.run import run_ssp

        if args.preset or args.backend:
            raise ScenarioError("--preset and --backend do not apply to an SSP package (its FMUs are fixed)")
        out = log_path(args, Path("runs") / f"{Path(args.scenario).stem}-ssp.mcap")
        res = run_ssp(
            args.scenario,
            out,
            progress=progress,
            master=args.master,
            experiment=experiment_overrides(args.set or [], "an SSP package")[0],
            notes=lambda m: print(f"note: {m}", file=sys.stderr),
        )
    else:
        sc = load_scenario(args.scenario, args.set, args.preset)
        out = log_path(args, default_log_path(sc, args.preset, args.set))
        live = None
        if args.live is not None:
            live = LiveServer(args.live, name=f"cosim {sc.run.name}", wait=args.live_wait)
            print(
                f"live view: {live.url} (Foxglove: Open connection, Foxglove WebSocket)"
                + (f"; waiting up to {args.live_wait:g} s for a client" if args.live_wait else ""),
                flush=True,
            )
        try:
            res = run_scenario(
                sc,
                args.preset,
                out,
                progress=progress,
                backend=args.backend,
                master=args.master,
                argv=sys.argv[1:],
                realtime=args.realtime,
                live=live,
                notes=lambda m: print(f"note: {m}", file=sys.stderr),
            )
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
            print(
                f"real time x{rt['factor']:g}: {rt['wall_s']:.2f} s of wall time, {rt['overruns']} overruns "
                f"(steps more than one macro step late; the latest {rt['max_late_s'] * 1e3:.1f} ms)"
            )
        print(f"log: {out}")
    if out.is_file():
        written = res.log_written  # what the log holds, from its writer (None: read it back)
        if written is None:
            lay = write_layout(out, layout_path(out))
        else:
            lay = write_layout_for(written[0], written[1], layout_path(out), res.log_scale)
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
            where = (
                f"the log could not be finished; what was written is in {partials[-1] if partials else out} "
                "(cosim recover saves it)"
            )
        print(f"run {res.result.status}: {why} ({where})", file=sys.stderr)
        return EXIT_FAILED
    return EXIT_OK


PRESETS = tuple(LAW_PRESETS)


def run_one(
    scenario: str | None, overrides: list[str], preset: str, out: str, backend: str | None, master: str | None
) -> tuple[str, str, str | None]:
    """One preset of ``cosim run --preset all``, in its own process: ``(preset, status, failure)``."""
    from ..review.layout import write_layout
    from ..running.run import run_scenario
    from ..scenario.model import load_scenario

    sc = load_scenario(scenario, overrides, preset)
    res = run_scenario(
        sc, preset, out, backend=backend, master=master, argv=[*sys.argv[1:], f"(preset {preset} of --preset all)"]
    )
    write_layout(out, layout_path(Path(out)))
    return preset, res.result.status, str(res.result.failure) if res.result.failure else None


def run_all(args: argparse.Namespace) -> int:
    """The four presets of the paper's Section 5, in parallel processes, then compared."""
    import os
    from concurrent.futures import ProcessPoolExecutor

    from ..review.report import compare
    from ..running.provenance import overrides_hash
    from ..running.run import default_log_path
    from ..scenario.model import load_scenario

    if args.metrics_json:
        raise ScenarioError("--metrics-json does not apply to --preset all (each log holds its metrics)")
    sc = load_scenario(args.scenario, args.set)
    folder = Path(args.output) if args.output else Path("runs")
    outs = {}
    for p in PRESETS:
        default = folder / default_log_path(sc, p, args.set).name
        outs[p] = default if args.force else free_path(default)
    cmp_dir = folder / (f"{sc.run.name}-compare" + (f"-{overrides_hash(args.set)}" if args.set else ""))
    workers = max(1, min(len(PRESETS), os.cpu_count() or 1))
    print(f"running {', '.join(PRESETS)} in {workers} processes", file=sys.stderr)
    with ProcessPoolExecutor(max_workers=workers) as pool:
        futures = [
            pool.submit(run_one, args.scenario, list(args.set), p, str(outs[p]), args.backend, args.master)
            for p in PRESETS
        ]
        results = [f.result() for f in futures]
    files = compare([outs[p] for p in PRESETS], cmp_dir)
    if not args.quiet:
        print((cmp_dir / "compare.md").read_text())
    for p, status, failure in results:
        print(f"{p:9s} {status:11s} log: {outs[p]}" + (f"  ({failure})" if failure else ""))
    print(f"comparison: {', '.join(str(f) for f in files)}")
    return EXIT_OK if all(r[1] == "ok" for r in results) else EXIT_FAILED

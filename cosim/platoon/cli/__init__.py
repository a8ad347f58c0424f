"""The ``cosim`` command line: the parser and the one place that turns errors into exit statuses.

Each group of commands is a module of this package: ``check`` (check, scenarios, vehicles), ``run``,
``review`` (report, compare, layout, plot, recover), ``interop`` (conformance, export-ssp, engines,
build-fmus), ``studies`` (sweep, bench); ``outputs`` is where they write, ``codes`` their exit statuses.
"""

from __future__ import annotations

import argparse
import gc
import os
import signal
import sys

from ... import __version__
from ...core.live import DEFAULT_ADDRESS
from ...core.system import MASTERS
from ...errors import CosimError
from ..scenario.backends import BACKENDS
from .check import cmd_check, cmd_scenarios, cmd_vehicles
from .codes import EXIT_BAD_INPUT, EXIT_FAILED, EXIT_OK
from .interop import cmd_build_fmus, cmd_conformance, cmd_engines, cmd_export_ssp
from .review import VIEWER_ENV, cmd_compare, cmd_layout, cmd_plot, cmd_recover, cmd_report, cmd_view
from .run import PRESETS, cmd_run
from .studies import cmd_bench, cmd_sweep


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="cosim",
        description="UAV platoon co-simulation (Pinocchio plants, "
        "predefined-time prescribed-performance controllers, FMUs, MCAP logs).",
    )
    p.add_argument("--version", action="version", version=f"cosim {__version__}")
    sub = p.add_subparsers(dest="command", metavar="COMMAND")

    def scenario_args(sp):
        sp.add_argument(
            "scenario",
            nargs="?",
            default=None,
            help="scenario TOML file, shipped scenario name (default: paper), or (run) an .ssp package or one .fmu",
        )
        is_run = sp.prog.endswith(" run")
        sp.add_argument(
            "--preset",
            choices=PRESETS + (("all",) if is_run else ()),
            help="controller preset" + (" (all: the four side by side)" if is_run else ""),
        )
        sp.add_argument(
            "--set",
            action="append",
            default=[],
            metavar="KEY=VALUE",
            help="override a scenario value, e.g. --set controller.T=15 (repeatable)",
        )

    r = sub.add_parser("run", help="run a scenario (default: the paper's platoon) and write an MCAP log")
    scenario_args(r)
    r.add_argument(
        "-o",
        "--output",
        help="MCAP log path (default runs/<scenario>-<preset>[-<hash of --set>].mcap; with --preset all: the folder)",
    )
    r.add_argument("--force", action="store_true", help="replace an existing log")
    r.add_argument("--metrics-json", metavar="FILE", help="also write the metrics as JSON")
    r.add_argument("--backend", choices=BACKENDS, help="override run.backend")
    r.add_argument("--master", choices=MASTERS, help="override run.master")
    r.add_argument(
        "--realtime",
        nargs="?",
        const=1.0,
        type=float,
        metavar="FACTOR",
        help="keep simulated time at FACTOR x wall time (default 1); late steps are counted as overruns",
    )
    r.add_argument(
        "--live",
        nargs="?",
        const=DEFAULT_ADDRESS,
        metavar="HOST:PORT",
        help=f"serve the log's topics to Foxglove over WebSocket while the run goes "
        f"(default {DEFAULT_ADDRESS}; port 0: any free port); the MCAP log is still written",
    )
    r.add_argument(
        "--live-wait",
        type=float,
        default=0.0,
        metavar="SECONDS",
        help="with --live: wait up to SECONDS for a Foxglove client to subscribe before stepping",
    )
    r.add_argument(
        "--input",
        metavar="FILE.csv",
        help="with MODEL.fmu: its inputs over time (columns: time, input names; Real inputs interpolated, others held)",
    )
    r.add_argument("--csv", metavar="FILE", help="with MODEL.fmu: also write its outputs at every step as CSV")
    r.add_argument("--quiet", action="store_true", help="no progress bar, no table")
    r.set_defaults(func=cmd_run)
    c = sub.add_parser("check", help="validate a scenario (exit 2 with the problems)")
    scenario_args(c)
    c.set_defaults(func=cmd_check)
    e = sub.add_parser("export-ssp", help="write a scenario as an SSP 1.0 package (FMUs inside) for other engines")
    scenario_args(e)
    e.add_argument("-o", "--output", required=True, help="the .ssp file to write")
    e.set_defaults(func=cmd_export_ssp)
    en = sub.add_parser(
        "engines",
        help="run a scenario's SSP in every engine installed here (libcosim, Ecos, "
        "FMPy, ours) and compare each with our Jacobi run",
    )
    scenario_args(en)
    en.add_argument("--engine", action="append", help="only this engine (repeatable); default: all")
    en.add_argument("--json", help="also write the table as JSON to this file")
    en.set_defaults(func=cmd_engines)
    sw = sub.add_parser("sweep", help="many runs of a base scenario on Dask (grids, seeded draws), one row each")
    sw.add_argument("sweep", help="sweep TOML file or shipped sweep name (crazyflie, predefined_time, robustness)")
    sw.add_argument("--scheduler", help="address of a Dask scheduler (default: a local cluster)")
    sw.add_argument("--workers", type=int, help="local cluster workers (default 2; 0: serial, no Dask)")
    sw.add_argument("-o", "--output", help="results folder (default runs/sweep-<name>); a rerun skips finished runs")
    sw.add_argument("--logs", action="store_true", help="also write every run's MCAP log into OUTPUT/logs")
    sw.add_argument(
        "--batch",
        type=int,
        metavar="N",
        help="step up to N runs that differ only in their initial conditions as one system "
        "(default 10; the same rows, cheaper per run; 1: each run alone; --logs: each alone)",
    )
    sw.add_argument("--quiet", action="store_true", help="no progress bar")
    sw.add_argument(
        "--limit",
        type=int,
        metavar="N",
        help="run only N of the runs, spread evenly over the sweep's "
        "order (the grid's ends included): try a sweep in a minute; a later full run skips them",
    )
    sw.add_argument("--dry-run", action="store_true", help="list the runs (id and values) and run none")
    sw.set_defaults(func=cmd_sweep)
    pl = sub.add_parser("plot", help="plot a run's spacing errors, funnels, distances and Gamma from its MCAP log")
    pl.add_argument("log", help="MCAP log of a platoon run")
    pl.add_argument("-o", "--output", required=True, help="image file (PNG, SVG, PDF)")
    pl.set_defaults(func=cmd_plot)
    rp = sub.add_parser("report", help="the paper's figures and the metrics of a run, from its MCAP log (PNG + HTML)")
    rp.add_argument("log", help="MCAP log of a run")
    rp.add_argument("-o", "--output", help="folder (default <log>-report next to the log)")
    rp.set_defaults(func=cmd_report)
    cf = sub.add_parser(
        "conformance",
        help="run every FMU of a folder in every mode (alone, in the paper run, "
        "wired, in an SSP) against FMPy, its reference results and libcosim: a Markdown table",
    )
    cf.add_argument("folder", help="folder of .fmu files, or of fmi2/ and fmi3/ folders (the Reference FMUs)")
    cf.add_argument("--results", help="folder of <Model>_out.csv reference results (default FOLDER/results)")
    cf.add_argument(
        "--no-engines",
        action="store_true",
        help="skip the SSP runs (ours, libcosim, Ecos, FMPy) and the table of SSP features",
    )
    cf.add_argument("-o", "--output", help="also write the table to this Markdown file")
    cf.set_defaults(func=cmd_conformance)
    cp = sub.add_parser("compare", help="runs side by side: overlaid figures and a table (Markdown, CSV)")
    cp.add_argument("logs", nargs="+", help="two or more MCAP logs")
    cp.add_argument("-o", "--output", help="folder (default runs/compare)")
    cp.set_defaults(func=cmd_compare)
    la = sub.add_parser("layout", help="a Foxglove layout made for a log (its UAVs and topics)")
    la.add_argument("log", help="MCAP log of a run")
    la.add_argument("-o", "--output", help="layout JSON (default <log>.layout.json)")
    la.set_defaults(func=cmd_layout)
    vw = sub.add_parser("view", help="serve a log and its layout on loopback for a web viewer (Lichtblick, Foxglove)")
    vw.add_argument("log", help="MCAP log of a run")
    vw.add_argument("--viewer", metavar="DIR", help=f"a web viewer's build to serve too (default ${VIEWER_ENV})")
    vw.add_argument("--host", default="127.0.0.1", help="address to serve on (default 127.0.0.1, loopback)")
    vw.add_argument("--port", type=int, default=0, help="port of the log's server (default: any free port)")
    vw.add_argument("--time", type=float, help="open the log at this time [s]")
    vw.add_argument("--open", action="store_true", help="open the viewer's URL in the default browser")
    vw.set_defaults(func=cmd_view)
    rc = sub.add_parser("recover", help="save the finished chunks of a killed run's <log>.<pid>.partial file")
    rc.add_argument("partial", help="the .partial file a killed run left (or any truncated MCAP)")
    rc.add_argument("-o", "--output", help="the recovered log (default <name>.recovered.mcap)")
    rc.add_argument("--force", action="store_true", help="replace an existing output")
    rc.set_defaults(func=cmd_recover)
    bn = sub.add_parser("bench", help="what the main job costs, side by side with the bare Pinocchio floor")
    bn.add_argument("--quick", action="store_true", help="short horizons (under a minute)")
    bn.add_argument("--json", metavar="FILE", help="also write the results as JSON")
    bn.set_defaults(func=cmd_bench)
    s = sub.add_parser("scenarios", help="list the shipped scenarios")
    s.set_defaults(func=cmd_scenarios)
    b = sub.add_parser("build-fmus", help="build every FMU (plant, controller, network, reference, gust)")
    b.add_argument("-o", "--output", default="build/fmus", help="build folder (default build/fmus)")
    b.add_argument("--network-sizes", default="5", metavar="N,N", help="platoon sizes for the network FMU")
    b.add_argument("--force", action="store_true", help="rebuild even if up to date")
    b.add_argument("--fmi3", action="store_true", help="also FMI 3.0 FMUs (UavPlantFmi3, ...; vectors as arrays)")
    b.add_argument(
        "--native",
        action="store_true",
        help="also the native FMUs: the compiled core behind the FMI 2.0 and 3.0 C API, no Python on the host "
        "(UavPlantNative, UavAttitudeNative, UavNetwork<n>Native, each with ...Fmi3; needs a C++17 compiler)",
    )
    b.set_defaults(func=cmd_build_fmus)
    v = sub.add_parser(
        "vehicles",
        help="list the shipped vehicle URDFs with their mass and inertia, or describe "
        "any URDF (mass properties, rotors, allocation rank, hover thrust, what was imported)",
    )
    v.add_argument("urdf", nargs="*", help="URDF files to describe (default: the shipped ones, listed)")
    v.add_argument(
        "--fmu-data",
        metavar="FOLDER",
        help="write each vehicle's file for the native plant FMU (its mass, inertia, gravity, rotors) into "
        "FOLDER as <name>.txt; give its path as the FMU's vehicle parameter",
    )
    v.set_defaults(func=cmd_vehicles)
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


def console() -> None:
    """The ``cosim`` executable: :func:`main`, then the process's exit. What the imports made (numpy's,
    pydantic's, Pinocchio's objects, which live as long as the process) is frozen first (``gc.freeze``):
    the collector's passes over every object, one of them at each run's start, then pass over what the
    command makes. Every output is closed at the end; a second ``gc.freeze`` spares the shutdown's
    pass over them."""
    argv = sys.argv[1:]
    gc.freeze()
    code = main(argv)
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the outcome is decided and every output closed: the exit finishes
    gc.freeze()
    sys.exit(code)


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

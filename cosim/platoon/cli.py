"""The ``cosim`` command line: run, check and list scenarios; list vehicles."""

from __future__ import annotations

import argparse
import signal
import sys
from pathlib import Path

from controllers.params import ParameterError as LawParameterError

from .. import __version__
from ..errors import CosimError
from .errors import ScenarioError

EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT = 0, 1, 2


def _cmd_vehicles(args: argparse.Namespace) -> int:
    import robots

    from ..vehicle.dynamics import VehicleDynamics

    for name in robots.available():
        dyn = VehicleDynamics(robots.path(name))
        print(f"{name:12s} mass {dyn.mass:6.3f} kg  inertia diag {dyn.inertia_com.diagonal().round(5).tolist()}"
              f"  rotors {len(dyn.airframe.rotors)}")
    return EXIT_OK


def _cmd_scenarios(args: argparse.Namespace) -> int:
    from .scenario import load_scenario, shipped_scenarios

    for name, path in sorted(shipped_scenarios().items()):
        sc = load_scenario(path)
        print(f"{name:16s} {sc.run.description}")
    return EXIT_OK


def _checked_scenario(args: argparse.Namespace):
    """The scenario of ``args`` with its load-time checks run: ``(scenario, None)`` or ``(None, exit code)``."""
    from .checks import check_scenario
    from .scenario import load_scenario

    sc = load_scenario(args.scenario, args.set, args.preset)
    problems = check_scenario(sc)
    for p in problems:
        print(p, file=sys.stderr)
    return (None, EXIT_BAD_INPUT) if problems else (sc, None)


def _cmd_check(args: argparse.Namespace) -> int:
    sc, code = _checked_scenario(args)
    if sc is None:
        return code
    print(f"{sc.source}: ok ({sc.platoon.count} UAVs, preset {sc.preset}, {sc.run.t_stop - sc.run.t_start:g} s "
          f"at h = {sc.run.h:g} s)")
    return EXIT_OK


def _raise_interrupt(signum, frame):
    raise KeyboardInterrupt


def _cmd_run(args: argparse.Namespace) -> int:
    from .monitor import format_table, to_json
    from .run import default_log_path, run_scenario
    from .scenario import load_scenario

    progress = not args.quiet and sys.stderr.isatty()
    signal.signal(signal.SIGTERM, _raise_interrupt)
    if args.scenario and str(args.scenario).endswith(".ssp"):
        from .run import run_ssp

        if args.set or args.preset or args.backend:
            raise ScenarioError("--set, --preset and --backend do not apply to an SSP package (it is fixed)")
        out = Path(args.output) if args.output else Path("runs") / f"{Path(args.scenario).stem}-ssp.mcap"
        res = run_ssp(args.scenario, out, progress=progress, master=args.master)
    else:
        sc = load_scenario(args.scenario, args.set, args.preset)
        out = Path(args.output) if args.output else default_log_path(sc, args.preset)
        res = run_scenario(sc, args.preset, out, progress=progress, backend=args.backend, master=args.master)
    m = res.metrics
    if not args.quiet:
        print(format_table(m) if "platoon" in m else f"status {m['status']}, {m['steps']} steps, t = {m['t_end']:g} s")
        print(f"log: {out}")
    if args.metrics_json:
        Path(args.metrics_json).write_text(to_json(m))
    if res.result.status != "ok":
        why = str(res.result.failure) if res.result.failure else res.result.status
        print(f"run {res.result.status}: {why} (log closed and valid: {out})", file=sys.stderr)
        return EXIT_FAILED
    return EXIT_OK


def _cmd_export_ssp(args: argparse.Namespace) -> int:
    from .export import export_ssp

    sc, code = _checked_scenario(args)
    if sc is None:
        return code
    out = export_ssp(sc, args.output)
    print(f"wrote {out} ({len(sc.fmu) + 2 + 2 * sc.platoon.count} components, h = {sc.run.h:g} s)")
    return EXIT_OK


def _cmd_plot(args: argparse.Namespace) -> int:
    from .plot import plot_run

    print(f"wrote {plot_run(args.log, args.output)}")
    return EXIT_OK


def _cmd_build_fmus(args: argparse.Namespace) -> int:
    from .fmu_backend import ensure_fmus

    sizes = []
    for x in args.network_sizes.split(","):
        if not x.strip().isdigit() or not 1 <= int(x) <= 1000:
            raise ScenarioError(f"--network-sizes {args.network_sizes!r}: {x!r} is not a platoon size "
                                "(comma-separated integers in [1, 1000], e.g. 5,3)")
        sizes.append(int(x))
    built = ensure_fmus(tuple(sizes), args.output, force=args.force, log=print)
    for name, path in built.items():
        print(f"{name:16s} {path}")
    return EXIT_OK


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="cosim", description="UAV platoon co-simulation (Pinocchio plants, "
                                "predefined-time prescribed-performance controllers, FMUs, MCAP logs).")
    p.add_argument("--version", action="version", version=f"cosim {__version__}")
    sub = p.add_subparsers(dest="command", metavar="COMMAND")

    def scenario_args(sp):
        sp.add_argument("scenario", nargs="?", default=None,
                        help="scenario TOML file, shipped scenario name (default: paper), or (run) an .ssp package")
        sp.add_argument("--preset", choices=("baseline", "ppc", "pt", "ppc_pt"), help="controller preset")
        sp.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                        help="override a scenario value, e.g. --set controller.T=15 (repeatable)")

    r = sub.add_parser("run", help="run a scenario (default: the paper's platoon) and write an MCAP log")
    scenario_args(r)
    r.add_argument("-o", "--output", help="MCAP log path (default runs/<scenario>-<preset>.mcap)")
    r.add_argument("--metrics-json", metavar="FILE", help="also write the metrics as JSON")
    r.add_argument("--backend", choices=("native", "fmu"), help="override run.backend")
    r.add_argument("--master", choices=("gauss-seidel", "jacobi"), help="override run.master")
    r.add_argument("--quiet", action="store_true", help="no progress bar, no table")
    r.set_defaults(func=_cmd_run)
    c = sub.add_parser("check", help="validate a scenario (exit 2 with the problems)")
    scenario_args(c)
    c.set_defaults(func=_cmd_check)
    e = sub.add_parser("export-ssp", help="write a scenario as an SSP 1.0 package (FMUs inside) for other engines")
    scenario_args(e)
    e.add_argument("-o", "--output", required=True, help="the .ssp file to write")
    e.set_defaults(func=_cmd_export_ssp)
    pl = sub.add_parser("plot", help="plot a run's spacing errors, funnels, distances and Gamma from its MCAP log")
    pl.add_argument("log", help="MCAP log of a platoon run")
    pl.add_argument("-o", "--output", required=True, help="image file (PNG, SVG, PDF)")
    pl.set_defaults(func=_cmd_plot)
    s = sub.add_parser("scenarios", help="list the shipped scenarios")
    s.set_defaults(func=_cmd_scenarios)
    b = sub.add_parser("build-fmus", help="build every FMU (plant, controller, network, reference, gust)")
    b.add_argument("-o", "--output", default="build/fmus", help="build folder (default build/fmus)")
    b.add_argument("--network-sizes", default="5", metavar="N,N", help="platoon sizes for the network FMU")
    b.add_argument("--force", action="store_true", help="rebuild even if up to date")
    b.set_defaults(func=_cmd_build_fmus)
    v = sub.add_parser("vehicles", help="list the shipped vehicle URDFs with their mass and inertia")
    v.set_defaults(func=_cmd_vehicles)
    return p


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return EXIT_OK
    try:
        return int(args.func(args))
    except (CosimError, LawParameterError) as exc:
        print(f"cosim {args.command}: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return EXIT_FAILED


if __name__ == "__main__":
    sys.exit(main())

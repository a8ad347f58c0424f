"""``cosim conformance``, ``export-ssp``, ``engines``, ``build-fmus``: other tools and our FMUs."""

from __future__ import annotations

import argparse
from pathlib import Path

from ...core.outputs import write_atomic
from ..errors import ScenarioError
from .check import checked_scenario
from .codes import EXIT_FAILED, EXIT_OK
from .outputs import check_output


def cmd_conformance(args: argparse.Namespace) -> int:
    from ..interop.conformance import conformance, features_markdown, markdown, ssp_features, wired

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


def cmd_export_ssp(args: argparse.Namespace) -> int:
    from ..interop.ssp_export import export_ssp

    sc, code = checked_scenario(args)
    if sc is None:
        return code
    check_output(Path(args.output), "-o", [sc.source] if sc.source else [])
    out = export_ssp(sc, args.output)
    added = sum(1 for f in sc.fmu if f.replaces is None)
    print(f"wrote {out} ({added + 2 + 2 * sc.platoon.count} components, h = {sc.run.h:g} s)")
    return EXIT_OK


def cmd_engines(args: argparse.Namespace) -> int:
    from ...core.engines import ENGINES
    from ..interop.engine_comparison import compare, format_table

    unknown = [e for e in args.engine or [] if e not in ENGINES]
    if unknown:
        raise ScenarioError(f"--engine {unknown[0]!r}: known engines are {', '.join(ENGINES)}")
    sc, code = checked_scenario(args)
    if sc is None:
        return code
    rows, wall_ours = compare(sc, args.engine or tuple(ENGINES))
    print(format_table(rows, wall_ours, sc.run.t_stop))
    if args.json:
        import json

        write_atomic(
            args.json,
            json.dumps(
                {
                    "t_stop": sc.run.t_stop,
                    "ours_wall_per_simulated_s": wall_ours,
                    "engines": [r.as_dict() for r in rows],
                },
                indent=2,
            ),
        )
    return EXIT_OK if all(r.status == "ok" for r in rows) else EXIT_FAILED


def cmd_build_fmus(args: argparse.Namespace) -> int:
    from ..components.fmu_catalogue import ensure_fmus, ensure_native_fmus

    sizes = []
    for x in args.network_sizes.split(","):
        if not x.strip().isdigit() or not 1 <= int(x) <= 1000:
            raise ScenarioError(
                f"--network-sizes {args.network_sizes!r}: {x!r} is not a platoon size "
                "(comma-separated integers in [1, 1000], e.g. 5,3)"
            )
        sizes.append(int(x))
    built = ensure_fmus(tuple(sizes), args.output, force=args.force, log=print, fmi3=args.fmi3)
    if args.native:
        built.update(ensure_native_fmus(args.output, force=args.force, log=print, network_sizes=tuple(sizes)))
    for name, path in built.items():
        print(f"{name:16s} {path}")
    return EXIT_OK

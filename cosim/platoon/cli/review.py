"""``cosim report``, ``compare``, ``layout``, ``plot``, ``recover``: reviewing logs."""

from __future__ import annotations

import argparse
from pathlib import Path

from ..errors import ScenarioError
from .codes import EXIT_OK
from .outputs import layout_path


def cmd_report(args: argparse.Namespace) -> int:
    from ..review.report import report

    out = Path(args.output) if args.output else Path(args.log).with_name(Path(args.log).stem + "-report")
    written, missing = report(args.log, out)
    for w in written:
        print(f"wrote {w}")
    if missing:
        print(f"missing from the log: {', '.join(missing)}")
    return EXIT_OK


def cmd_compare(args: argparse.Namespace) -> int:
    from ..review.report import compare

    out = Path(args.output) if args.output else Path("runs") / "compare"
    files = compare(args.logs, out)
    print((out / "compare.md").read_text())
    print(f"wrote {', '.join(str(f) for f in files)}")
    return EXIT_OK


def cmd_layout(args: argparse.Namespace) -> int:
    from ..review.layout import write_layout

    print(f"wrote {write_layout(args.log, args.output or layout_path(Path(args.log)))}")
    return EXIT_OK


def cmd_plot(args: argparse.Namespace) -> int:
    from ..review.plot import plot_run

    print(f"wrote {plot_run(args.log, args.output)}")
    return EXIT_OK


def cmd_recover(args: argparse.Namespace) -> int:
    from ...core.recover import recover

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

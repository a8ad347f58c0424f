"""``cosim report``, ``compare``, ``layout``, ``plot``, ``recover``, ``view``: reviewing logs."""

from __future__ import annotations

import argparse
import sys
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


#: where ``cosim view`` looks for a web viewer's build when ``--viewer`` is not given
VIEWER_ENV = "COSIM_VIEWER"
#: the Foxglove web app, which opens a remote file from a URL (``ds=remote-file``)
FOXGLOVE_APP = "https://app.foxglove.dev"


def cmd_view(args: argparse.Namespace) -> int:
    """Serve a log and its layout on loopback until Ctrl-C, with the URLs that open them in a viewer."""
    import os
    import threading
    import webbrowser

    from ...core import signals
    from ..review.layout import write_layout
    from ..review.logread import log_channels
    from ..review.serve import Served, viewer_folder, viewer_url

    log = Path(args.log)
    log_channels(log)  # not a readable log: one line, exit 2
    viewer = viewer_folder(args.viewer or os.environ.get(VIEWER_ENV))
    layout = layout_path(log)
    if not layout.is_file():
        print(f"wrote {write_layout(log, layout)}")
    signals.sigterm_interrupts()
    with Served(args.host) as served:
        data = served.files({log.name: log, layout.name: layout}, args.port)
        log_url, layout_url = f"{data}/{log.name}", f"{data}/{layout.name}"
        print(f"serving {log} and {layout} at {data} (Ctrl-C stops)")
        foxglove = viewer_url(FOXGLOVE_APP, log_url, time=args.time)
        url = foxglove if viewer is None else viewer_url(served.folder(viewer), log_url, layout_url, args.time)
        if viewer is not None:
            print(f"viewer: {url}")
        print(f"Foxglove: {foxglove} (then import the layout {layout})")
        if args.open:
            webbrowser.open(url)
        sys.stdout.flush()
        try:
            threading.Event().wait()  # until Ctrl-C or SIGTERM
        except KeyboardInterrupt:
            print("stopped")
    return EXIT_OK

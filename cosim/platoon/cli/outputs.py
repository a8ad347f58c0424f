"""Where a command writes: ``-o`` or a default name, a free variant of a taken default, never onto an
input or a folder, folders made (or refused) before any work."""

from __future__ import annotations

import argparse
import os
import stat
import sys
from pathlib import Path

from ...core.outputs import in_place, partial_path
from ..errors import ScenarioError


def free_path(p: Path) -> Path:
    """``p``, or ``p`` with ``.2``, ``.3``, ... before the suffix: the first name not taken."""
    k = 2
    q = p
    while q.exists():
        q = p.with_name(f"{p.stem}.{k}{p.suffix}")
        k += 1
    return q


def check_output(p: Path, what: str, inputs: list[Path]) -> None:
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


def _stream(p: Path) -> bool:
    """``p`` is (or names, through a symlink such as /dev/stdout) a pipe, FIFO or socket: no seeks."""
    try:
        mode = os.stat(p).st_mode
    except OSError:
        return False
    return stat.S_ISFIFO(mode) or stat.S_ISSOCK(mode)


def log_path(args: argparse.Namespace, default: Path) -> Path:
    """Where the log goes: ``-o`` (refused if it exists, unless ``--force``) or the default name (a
    free variant of it if taken, unless ``--force``); either way the choice is said. Never onto an
    input (the scenario, an SSP) and never onto the ``--metrics-json`` file."""
    inputs = [Path(args.scenario)] if args.scenario and Path(args.scenario).exists() else []
    if args.metrics_json:
        m = Path(args.metrics_json)
        check_output(m, "--metrics-json", inputs)
        if args.output and m.resolve() == Path(args.output).resolve():
            raise ScenarioError(f"--metrics-json {m}: the same file as -o; two outputs cannot share one path")
    if args.output:
        p = Path(args.output)
        check_output(p, "-o", inputs)
        if _stream(p):
            raise ScenarioError(
                f"-o {p}: is a pipe or FIFO; an MCAP log is written with seeks (each chunk's length is "
                "patched in place): give a file, or /dev/null"
            )
        if p.exists() and not args.force:
            raise ScenarioError(f"-o {p}: the file exists; use --force to replace it, or another -o")
        return p
    check_output(default, "the log", inputs)
    if default.exists() and not args.force:
        free = free_path(default)
        print(f"{default} exists: writing {free} (--force replaces it)", file=sys.stderr)
        return free
    return default


def layout_path(log: Path) -> Path:
    return log.with_name(log.stem + ".layout.json")

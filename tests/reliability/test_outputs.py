"""Outputs and the destinations they meet (coreutils' install and rsync --inplace as the model): a
path that is not a regular file is written in place, never renamed over; a symlink is followed and
stays; a destination that cannot take the output ends the command with one line naming it."""

from __future__ import annotations

import json
import os
import stat
import subprocess
import sys
import threading
from pathlib import Path

import pytest


def _cosim(cwd: Path, *args: str, **kw) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "cosim.platoon.cli", *args], cwd=cwd, capture_output=True, text=True, **kw
    )


def _one_line(r: subprocess.CompletedProcess, code: int, *needles: str) -> None:
    err = r.stderr.strip()
    assert r.returncode == code, (r.returncode, r.stderr)
    assert "Traceback" not in err and len(err.splitlines()) == 1, err
    for n in needles:
        assert n in err, err


SHORT = ("--set", "run.t_stop=0.02", "--quiet")


def test_metrics_into_a_fifo_are_written_in_place(tmp_path):
    fifo = tmp_path / "metrics.fifo"
    os.mkfifo(fifo)
    got: list[bytes] = []
    reader = threading.Thread(target=lambda: got.append(fifo.read_bytes()), daemon=True)
    reader.start()
    r = _cosim(tmp_path, "run", *SHORT, "-o", "r.mcap", "--metrics-json", str(fifo))
    reader.join(timeout=60)
    assert r.returncode == 0, r.stderr
    assert stat.S_ISFIFO(os.stat(fifo).st_mode)  # still the FIFO, not a file renamed over it
    assert json.loads(got[0])["status"] == "ok"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["metrics.fifo", "r.layout.json", "r.mcap"]


def test_a_symlink_is_followed_and_stays(tmp_path):
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    (elsewhere / "m.json").write_text("old")
    (elsewhere / "other").write_text("untouched")
    link = tmp_path / "m.json"
    link.symlink_to(elsewhere / "m.json")
    r = _cosim(tmp_path, "run", *SHORT, "-o", "r.mcap", "--metrics-json", "m.json")
    assert r.returncode == 0, r.stderr
    assert link.is_symlink() and os.readlink(link) == str(elsewhere / "m.json")
    assert json.loads((elsewhere / "m.json").read_text())["status"] == "ok"
    assert sorted(p.name for p in elsewhere.iterdir()) == ["m.json", "other"]  # no partial left there
    assert (elsewhere / "other").read_text() == "untouched"


def test_a_log_into_a_fifo_is_refused_before_the_run(tmp_path):
    """An MCAP log is written with seeks (foxglove-sdk's writer patches each chunk's length): a FIFO
    cannot take one, so ``-o FIFO`` ends with one line naming it, before any work (it failed at step
    440 with "Illegal seek" when the writer first sought), and the FIFO stays as it was."""
    fifo = tmp_path / "log.fifo"
    os.mkfifo(fifo)
    r = _cosim(tmp_path, "run", *SHORT, "-o", str(fifo), "--force")
    _one_line(r, 2, str(fifo), "pipe or FIFO")
    assert stat.S_ISFIFO(os.stat(fifo).st_mode)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["log.fifo"]


def test_a_log_into_dev_null_is_written_through(tmp_path):
    """/dev/null can seek: a log into it runs the whole way and leaves nothing behind."""
    r = _cosim(tmp_path, "run", *SHORT, "-o", "/dev/null", "--force")
    assert r.returncode == 0, r.stderr
    assert stat.S_ISCHR(os.stat("/dev/null").st_mode)


def test_metrics_to_standard_output(tmp_path):
    r = _cosim(tmp_path, "run", *SHORT, "-o", "r.mcap", "--metrics-json", "/dev/stdout")
    assert r.returncode == 0, r.stderr
    start = r.stdout.index("{")
    assert json.loads(r.stdout[start : r.stdout.rindex("}") + 1])["status"] == "ok"


@pytest.mark.skipif(not os.access("/dev/full", os.W_OK), reason="/dev/full cannot be written here")
def test_a_full_device_is_an_error_and_stays_a_device(tmp_path):
    r = _cosim(tmp_path, "run", *SHORT, "-o", "r.mcap", "--metrics-json", "/dev/full")
    _one_line(r, 1, "/dev/full", "No space left on device")
    assert stat.S_ISCHR(os.stat("/dev/full").st_mode)
    r = _cosim(tmp_path, "export-ssp", "-o", "/dev/full", "--set", "run.t_stop=0.05")
    _one_line(r, 1, "/dev/full", "No space left on device")
    assert stat.S_ISCHR(os.stat("/dev/full").st_mode)
    with open("/dev/full", "w") as full:  # standard output that cannot take a listing
        r = subprocess.run(
            [sys.executable, "-m", "cosim.platoon.cli", "vehicles"],
            cwd=tmp_path,
            stdout=full,
            stderr=subprocess.PIPE,
            text=True,
        )
    _one_line(r, 1, "standard output", "No space left on device")


def test_an_uncreatable_folder_is_refused_before_the_run(tmp_path):
    r = _cosim(tmp_path, "run", "-o", "/proc/nosuch/run.mcap")
    _one_line(r, 2, "/proc/nosuch/run.mcap")
    assert "failed at t" not in r.stderr


def test_an_unknown_image_format_is_refused_in_one_line(tmp_path):
    r = _cosim(tmp_path, "run", *SHORT, "-o", "r.mcap")
    assert r.returncode == 0, r.stderr
    r = _cosim(tmp_path, "plot", "r.mcap", "-o", "p.nosuchext")
    _one_line(r, 2, "p.nosuchext", "png")
    assert not (tmp_path / "p.nosuchext").exists()


def test_every_other_output_that_cannot_be_written_is_one_line(tmp_path):
    """layout, report, compare and build-fmus into a destination that cannot take them: non-zero exit,
    one line naming the path and the reason, no traceback."""
    r = _cosim(tmp_path, "run", *SHORT, "-o", "r.mcap")
    assert r.returncode == 0, r.stderr
    cases = [
        (["report", "r.mcap", "-o", "/proc/nosuch/rep"], "/proc/nosuch"),
        (["compare", "r.mcap", "r.mcap", "-o", "/proc/nosuch/cmp"], "/proc/nosuch"),
        (["build-fmus", "-o", "/proc/nosuch/fmus"], "/proc/nosuch"),
    ]
    if os.access("/dev/full", os.W_OK):
        cases.append((["layout", "r.mcap", "-o", "/dev/full"], "/dev/full"))
    for args, where in cases:
        r = _cosim(tmp_path, *args)
        err = r.stderr.strip()
        assert r.returncode != 0 and "Traceback" not in err and len(err.splitlines()) == 1, (args, err)
        assert where in err and ("No such file" in err or "No space left" in err), (args, err)


@pytest.mark.skipif(not os.access("/dev/full", os.W_OK), reason="needs a writable /dev/full")
def test_figures_and_tables_that_cannot_be_written_are_one_line(tmp_path):
    """A sweep's table and figures, a report's figure, a plot: each into a symlink to /dev/full (a
    destination that takes nothing): exit 1, one line naming the path and the reason, the link kept."""
    from ..test_sweep import tiny

    sweep = tiny(tmp_path)
    r = _cosim(tmp_path, "run", *SHORT, "-o", "r.mcap")
    assert r.returncode == 0, r.stderr
    cases = [
        (["sweep", str(sweep), "--limit", "1", "-o", "s1"], "s1/results.csv"),
        (["sweep", str(sweep), "--limit", "1", "-o", "s2"], "s2/failure_map.png"),
        (["report", "r.mcap", "-o", "rep"], "rep/disturbance.png"),
        (["plot", "r.mcap", "-o", "p.png"], "p.png"),
    ]
    for args, full in cases:
        (tmp_path / full).parent.mkdir(exist_ok=True)
        (tmp_path / full).symlink_to("/dev/full")
        r = _cosim(tmp_path, *args)
        out = r.stderr.strip().splitlines()
        assert r.returncode == 1 and "Traceback" not in r.stderr, (args, r.stderr)
        assert len(out) == 1 and full in out[0] and "No space left" in out[0], (args, r.stderr)
        assert (tmp_path / full).is_symlink() and os.readlink(tmp_path / full) == "/dev/full"
        assert not list((tmp_path / full).parent.glob("*.partial")), args

"""Outputs are never half-written, and what a killed run wrote can be saved; logs are deterministic."""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

from mcap.exceptions import McapError
from mcap.reader import make_reader

from cosim.platoon.running.run import run_scenario
from cosim.platoon.scenario.model import load_scenario


def _cosim(cwd: Path, *args: str, **kw):
    return subprocess.Popen(
        [sys.executable, "-m", "cosim.platoon.cli", *args],
        cwd=cwd,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        **kw,
    )


def _messages(path: Path) -> list[tuple[str, int, bytes]]:
    with open(path, "rb") as f:
        return [(ch.topic, m.log_time, m.data) for _, ch, m in make_reader(f).iter_messages()]


def test_sigkill_leaves_a_partial_log_that_recover_saves(tmp_path):
    p = _cosim(tmp_path, "run", "--quiet", "--set", "run.t_stop=30", "--set", "log.log_every=1", "-o", "out.mcap")
    partial = None
    deadline = time.time() + 120
    while time.time() < deadline:  # wait until a few chunks (1 MiB each) are on disk
        found = list(tmp_path.glob("out.mcap.*.partial"))
        if found and found[0].stat().st_size > 3_000_000:
            partial = found[0]
            break
        time.sleep(0.2)
    os.kill(p.pid, signal.SIGKILL)
    p.wait()
    assert partial is not None and p.returncode == -signal.SIGKILL
    assert not (tmp_path / "out.mcap").exists()  # never a half-written file under the log's name
    with open(partial, "rb") as f:  # unfinished: no summary, no index, no footer
        try:
            summary = make_reader(f).get_summary()
        except McapError:
            summary = None
        assert summary is None
    r = subprocess.run(
        [sys.executable, "-m", "cosim.platoon.cli", "recover", str(partial), "-o", "rec.mcap"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0, r.stderr
    with open(tmp_path / "rec.mcap", "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        meta = {m.name: m.metadata for m in reader.iter_metadata()}
    assert summary is not None and summary.statistics.message_count > 1000
    assert meta["recovered"]["truncated"] == "true"
    states = [json.loads(d) for topic, _, d in _messages(tmp_path / "rec.mcap") if topic == "/uav1/state"]
    times = [s["t"] for s in states]
    assert len(times) > 100 and times == sorted(times) and times[0] == 0.0


def test_finished_and_failed_runs_leave_no_partial_file(tmp_path):
    sc = load_scenario("paper", ["run.t_stop=0.05"])
    assert run_scenario(sc, log_path=tmp_path / "ok.mcap").result.status == "ok"
    eta = [[1.5 * i, 0, 0, 0, 1.56 if i == 2 else 0.0, 0] for i in range(5)]  # UAV 3 at the singularity
    bad = load_scenario("paper", ["run.t_stop=0.5", f"platoon.initial_eta={eta}"])
    out = run_scenario(bad, log_path=tmp_path / "failed.mcap", check=False)
    assert out.result.status == "failed"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["failed.mcap", "ok.mcap"]
    with open(tmp_path / "failed.mcap", "rb") as f:
        assert make_reader(f).get_summary() is not None


def test_two_runs_onto_one_output_leave_one_complete_log(tmp_path):
    args = ("run", "--quiet", "--set", "run.t_stop=0.3", "-o", "same.mcap", "--force")
    a, b = _cosim(tmp_path, *args), _cosim(tmp_path, *args)
    assert a.wait() == 0 and b.wait() == 0, (a.stderr.read(), b.stderr.read())
    with open(tmp_path / "same.mcap", "rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None and summary.statistics.message_count > 0
    assert [p.name for p in tmp_path.iterdir() if p.suffix == ".partial"] == []


def test_native_and_fmu_logs_carry_the_same_bytes(tmp_path):
    """Wall-clock facts are metadata only: the messages of one scenario are byte-identical, run to run
    and between the native and the FMU backend."""
    sc = load_scenario("paper", ["run.t_stop=0.2"])
    logs = {}
    for name, backend in (("native", "native"), ("again", "native"), ("fmu", "fmu")):
        assert run_scenario(sc, backend=backend, log_path=tmp_path / f"{name}.mcap").result.status == "ok"
        logs[name] = _messages(tmp_path / f"{name}.mcap")
    assert len(logs["native"]) > 100
    assert logs["again"] == logs["native"]
    assert logs["fmu"] == logs["native"]


def test_an_observer_that_raises_ends_the_run_with_valid_logs(tmp_path):
    from cosim.core.orchestrator import Orchestrator
    from cosim.platoon.review.mcap_log import McapLogger
    from cosim.platoon.running.monitor import Monitor

    from ..scenario_helpers import build

    class Broken:
        every = 1

        def start(self, *a):
            pass

        def observe(self, k, t, system):
            if k == 7:
                raise RuntimeError("observer bug")

        def finish(self, result):
            pass

    sc = load_scenario("paper", ["run.t_stop=0.05"])
    pl = build(sc)
    mon = Monitor(pl, sc.controller_params(), 0.05, {})
    log = McapLogger(tmp_path / "o.mcap", pl, mon, every=1, scene_every=10, safety_distance=0.05, comm_range=10.0)
    res = Orchestrator(pl.system, sc.run.h, 0.0, 0.05, observers=[mon, Broken(), log]).run()
    assert res.status == "failed" and res.steps == 7 and "observer bug" in str(res.failure)
    with open(tmp_path / "o.mcap", "rb") as f:
        reader = make_reader(f)
        assert reader.get_summary() is not None
        meta = {m.name: m.metadata for m in reader.iter_metadata()}
    assert json.loads(meta["metrics"]["json"])["status"] == "failed"


def test_an_observer_that_cannot_finish_fails_an_ok_run_after_the_others_finish(tmp_path):
    """A log that fails only at its end (its own process met a full disk after the run's last hand-off):
    the run's result is failed, naming it, and every other observer is still finished."""
    from cosim.core.orchestrator import Orchestrator
    from cosim.platoon.review.mcap_log import McapLogger
    from cosim.platoon.running.monitor import Monitor

    from ..scenario_helpers import build

    class FailsAtEnd:
        every = 1

        def start(self, *a):
            pass

        def observe(self, k, t, system):
            pass

        def finish(self, result):
            raise OSError(27, "File too large")

    sc = load_scenario("paper", ["run.t_stop=0.05"])
    pl = build(sc)
    mon = Monitor(pl, sc.controller_params(), 0.05, {})
    log = McapLogger(tmp_path / "o.mcap", pl, mon, every=1, scene_every=10, safety_distance=0.05, comm_range=10.0)
    res = Orchestrator(pl.system, sc.run.h, 0.0, 0.05, observers=[mon, FailsAtEnd(), log]).run()
    assert res.status == "failed" and res.steps == 50 and "File too large" in str(res.failure)
    assert "FailsAtEnd" in str(res.failure)
    with open(tmp_path / "o.mcap", "rb") as f:  # the log after it was finished all the same
        assert make_reader(f).get_summary() is not None


#: a traceback frame in a file of our packages: a line of ours was running
OUR_FRAME = r'File "[^"]*/(cosim|controllers|robots|fmus)/[^"]*\.py"'


def test_ctrl_c_at_any_moment_is_one_line_and_exit_1_or_130(tmp_path):
    """SIGINT from the first imports to the run's end (the installed ``cosim`` executable, as a shell
    starts it): while the command works it stops cleanly (exit 1, the log closed), before it began
    or once it is done, exit 130; one line either way, never a traceback. (Before the first line of
    ours, the interpreter's own first milliseconds, longer on a loaded machine, a signal is Python's:
    its traceback shows no frame of ours.)"""
    exe = Path(sys.executable).with_name("cosim")
    if not exe.is_file():
        import pytest

        pytest.skip(f"no installed cosim executable beside {sys.executable}")
    checked = 0
    for delay in (0.06, 0.15, 0.3, 0.45, 0.6, 0.8, 1.1, 1.6):
        p = subprocess.Popen(
            [str(exe), "run", "--quiet", "-o", f"run-{delay}.mcap"],
            cwd=tmp_path,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        time.sleep(delay)
        p.send_signal(signal.SIGINT)
        _, err = p.communicate(timeout=60)
        if p.returncode == -signal.SIGINT and not err:
            continue  # before the interpreter installed its handler: the default action, as for any program
        if "Fatal Python error: init_import_site" in err or ("Traceback" in err and not re.search(OUR_FRAME, err)):
            continue  # the signal came before a line of ours ran (the site module, the import machinery)
        lines = err.strip().splitlines()
        assert p.returncode in (1, 130) and len(lines) == 1 and "Traceback" not in err, (delay, p.returncode, err)
        assert "interrupted" in lines[0], (delay, err)
        checked += 1
    assert checked >= 4, f"only {checked} of 8 signals reached a line of ours: the delays no longer cover the command"

"""The log written by a process of its own (cosim/core/log_process.py): the same bytes as a log
written in the run's process, and its failures raised where the run sees them."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader

from cosim.core.log_process import LogProcess, LogProcessError, unsafe_reason

ROOT = str(Path(__file__).resolve().parents[1])
FORKS = hasattr(os, "fork") and hasattr(os, "sched_getaffinity") and len(os.sched_getaffinity(0)) >= 2
needs_fork = pytest.mark.skipif(not FORKS, reason="the log's process needs fork and two CPUs")


def _read(path):
    with open(path, "rb") as f:
        reader = make_reader(f)
        messages = [(ch.topic, m.log_time, m.data) for _, ch, m in reader.iter_messages()]
        f.seek(0)
        metadata = {m.name: m.metadata for m in make_reader(f).iter_metadata()}
        f.seek(0)
        attachments = {a.name: a.data for a in make_reader(f).iter_attachments()}
    return messages, metadata, attachments


@needs_fork
@pytest.mark.parametrize(
    "scenario, master, status",
    [("paper", "gauss-seidel", "ok"), ("crazyflie", "jacobi", "failed")],  # the second fails: events
)
def test_a_log_written_by_its_own_process_has_the_same_bytes(tmp_path, scenario, master, status):
    logs = {}
    for flag in ("1", "0"):
        r = subprocess.run(
            [sys.executable, "-m", "cosim.platoon.cli", "run", scenario, "--master", master, "--quiet"]
            + ["--set", "run.t_stop=2", "-o", f"{flag}.mcap", "--metrics-json", f"{flag}.json"],
            cwd=tmp_path,
            env={**os.environ, "COSIM_LOG_PROCESS": flag, "PYTHONPATH": ROOT},  # this tree, as pytest imports it
            capture_output=True,
            text=True,
        )
        assert r.returncode == (0 if status == "ok" else 1), r.stderr
        logs[flag] = _read(tmp_path / f"{flag}.mcap")
    (m1, meta1, att1), (m0, meta0, att0) = logs["1"], logs["0"]
    assert meta1["run"]["log_writer"] == "process"
    assert meta0["run"]["log_writer"] == "this process (COSIM_LOG_PROCESS=0)"
    assert len(m1) > 1000 and m1 == m0  # every message, its topic and log time
    events = [d for topic, _, d in m1 if topic == "/events"]
    assert len(events) >= (3 if status == "failed" else 1)
    assert att1 == att0 and meta1["scenario"] == meta0["scenario"] and meta1["versions"] == meta0["versions"]
    wall = ("wall_time_s", "setup_time_s", "real_time_factor", "started_perf_counter_s")
    metrics = [{k: v for k, v in json.loads(m["metrics"]["json"]).items() if k not in wall} for m in (meta1, meta0)]
    assert metrics[0] == metrics[1] and metrics[0]["status"] == status
    # the monitor ran in the log's process: the run's own metrics are the ones it sent back
    printed = [
        {k: v for k, v in json.loads((tmp_path / f"{f}.json").read_text()).items() if k not in wall} for f in "10"
    ]
    assert printed[0] == printed[1] == metrics[0]


@needs_fork
def test_events_of_the_run_s_process_reach_the_log_s_process(tmp_path):
    """A pacer's overruns are events of the run's process (the monitor's are the log's process's):
    they are sent with the points and logged in order with the others."""
    r = subprocess.run(
        [sys.executable, "-m", "cosim.platoon.cli", "run", "--quiet", "--realtime", "1000"]
        + ["--set", "run.t_stop=0.3", "-o", "rt.mcap", "--metrics-json", "rt.json"],
        cwd=tmp_path,
        env={**os.environ, "PYTHONPATH": ROOT},
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0, r.stderr
    messages, meta, _ = _read(tmp_path / "rt.mcap")
    assert meta["run"]["log_writer"] == "process"
    from mcap_protobuf.decoder import DecoderFactory

    with open(tmp_path / "rt.mcap", "rb") as f:
        decoded = [
            m.decoded_message
            for m in make_reader(f, decoder_factories=[DecoderFactory()]).iter_decoded_messages("/events")
        ]
    names = [e.name for e in decoded]
    assert "overrun" in names and names[-1] == "run_end"  # 1000x real time cannot be kept here
    stamps = [e.timestamp.seconds + 1e-9 * e.timestamp.nanos for e in decoded]
    assert stamps == sorted(stamps)
    assert json.loads((tmp_path / "rt.json").read_text())["realtime"]["overruns"] >= names.count("overrun") >= 1


@needs_fork
@pytest.mark.parametrize(
    "changes, safety, slots",
    [
        ({"network": {"latency_steps": 3}}, 1.7, None),  # collisions while the spacing closes
        ({"network": {"range": 1.55}}, 0.05, 4),  # a link going down; a ring of 4 slots: the run waits
        ({"network": {"range": 1.2}}, 0.05, None),  # links down from the start: breaches, then a failure
    ],
)
def test_a_log_handed_off_in_compiled_runs_is_the_loops(tmp_path, monkeypatch, changes, safety, slots):
    """In compiled runs the log's snapshots are taken by its part (``SnapshotPart``) and their points sent
    at the returns to Python, each with the events the monitor made up to it: every message, the
    metrics and the attachments are those of the loop, which sends each point from Python."""
    from cosim.core import log_process
    from cosim.core.orchestrator import Orchestrator
    from cosim.platoon.review.mcap_log import McapLogger
    from cosim.platoon.running.monitor import Monitor

    from .scenario_helpers import build, scenario

    if slots is not None:
        monkeypatch.setattr(log_process, "SLOTS", slots)
    t_stop = 0.7  # more than one segment of 512 points
    sc = scenario(tmp_path, {"run": {"t_stop": t_stop}, "controller": {"T": 0.3}, **changes})
    logs, results = {}, {}
    for compiled in (False, True):
        pl = build(sc)
        mon = Monitor(pl, sc.controller_params(), safety, {})
        path = tmp_path / f"{compiled}.mcap"
        log = McapLogger(
            path, pl, mon, every=sc.log.log_every, scene_every=sc.log.scene_every, safety_distance=safety,
            comm_range=sc.network.range,
        )  # fmt: skip
        orch = Orchestrator(pl.system, sc.run.h, 0.0, t_stop, observers=[mon, log], compiled_run=compiled)
        results[compiled] = orch.run()
        assert log.writer == "process" and orch.stepped_by == ("compiled runs" if compiled else "loop")
        logs[compiled] = _read(path)
    assert results[True].status == results[False].status and results[True].steps == results[False].steps
    (m1, meta1, att1), (m0, meta0, att0) = logs[True], logs[False]
    assert len(m1) > 30 and m1 == m0  # (the failing run ends in its first steps)
    assert att1 == att0
    wall = ("wall_time_s", "setup_time_s", "real_time_factor", "started_perf_counter_s")
    metrics = [{k: v for k, v in json.loads(m["metrics"]["json"]).items() if k not in wall} for m in (meta1, meta0)]
    assert metrics[0] == metrics[1]
    from mcap_protobuf.decoder import DecoderFactory

    with open(tmp_path / "True.mcap", "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        names = {m.decoded_message.name for m in reader.iter_decoded_messages("/events")}
    want = {"collision"} if safety > 1 else {"link_down"}
    if changes["network"].get("range") == 1.2:
        want = {"funnel_breach", "component_failure"}
        assert results[True].status == "failed"
    assert want <= names, names  # the events that made the compiled call return, in the log


# --- the process itself, with a toy log: a text file of what the child saw ---------------------
def _toy(tmp_path, buffer, fail_at=None, start_fails=False, slots=4):
    out = tmp_path / "toy.txt"

    def start():
        if start_fails:
            raise ValueError("no such directory")
        out.write_text("start\n")

    def point(k, t, extra):
        if k == fail_at:
            raise OSError(28, "No space left on device")
        with out.open("a") as f:
            f.write(f"{k} {t!r} {buffer.tolist()} {extra}\n")

    def finish(extra):
        with out.open("a") as f:
            f.write(f"end {buffer.tolist()} {extra}\n")

    return out, LogProcess(buffer, "toy.mcap", start, point, finish, slots=slots)


@needs_fork
def test_the_log_process_sees_every_point_s_numbers_in_order(tmp_path):
    buf = np.zeros(3)
    out, p = _toy(tmp_path, buf)
    for k in range(50):  # more points than slots: the parent waits for the child to free one
        buf[:] = (k, 0.5 * k, -k)
        p.point(k, 0.001 * k, {"k": k} if k % 7 == 0 else None)
    buf[:] = 9.0
    p.finish("done")
    lines = out.read_text().splitlines()
    want = [
        f"{k} {0.001 * k!r} {[float(k), 0.5 * k, float(-k)]} { ({'k': k} if k % 7 == 0 else None) }" for k in range(50)
    ]
    assert lines == ["start", *want, "end [9.0, 9.0, 9.0] done"]


@needs_fork
def test_the_log_process_acknowledges_a_bunch_of_points_with_one_write():
    """The child acks every point it has read before it waits for more, in one write: about one write
    a bunch (16 points), not one a point; the parent's credits follow (64 points through 64 slots, the
    parent waiting for acks between bunches once the ring is full)."""
    from cosim.core import log_process

    buf = np.zeros(1)
    writes: list[int] = []

    def start():  # in the child: count its writes to the ack pipe
        write = os.write

        def counted(fd, data):
            writes.append(len(data))
            return write(fd, data)

        log_process.os.write = counted  # type: ignore[attr-defined]

    def finish(extra):
        return writes

    p = LogProcess(buf, "toy.mcap", start, lambda k, t, extra: None, finish, slots=32)
    points = 160
    for k in range(points):
        buf[0] = k
        p.point(k, 0.001 * k)
    acked = p.finish()
    # "S", then the acks of the points read before the end (the last ones go with the reply, not counted)
    assert acked[0] == 1 and points - 2 * log_process.BUNCH <= sum(acked[1:]) <= points
    assert len(acked) <= points // log_process.BUNCH + 2, acked


@needs_fork
def test_the_time_the_run_waits_for_a_slower_log_process_is_counted():
    """``waited``: the seconds the run spent blocked for a free slot, what ``cosim bench`` reports as the
    log's process pacing the run. A child slower than the run (2 ms a point, 4 slots) makes it wait
    about that long a point; the run's own pace leaves it at 0 while the ring has slots."""
    import time

    buf = np.zeros(1)
    slow = LogProcess(buf, "toy.mcap", lambda: None, lambda k, t, extra: time.sleep(0.002), lambda e: None, slots=4)
    for k in range(40):
        slow.point(k, 0.001 * k)
    waited = slow.waited
    slow.finish()
    assert 0.04 < waited < 2.0  # 36 points beyond the ring's 4, each about 2 ms of the child's
    fast = LogProcess(buf, "toy.mcap", lambda: None, lambda k, t, extra: None, lambda e: None, slots=64)
    for k in range(10):  # fewer points than slots: never a wait
        fast.point(k, 0.001 * k)
    assert fast.waited == 0.0
    fast.finish()


class _Inherited(list):
    """An object of the run's process, made before the fork."""


@needs_fork
def test_the_log_process_s_collector_leaves_what_it_inherited_alone():
    """The child's cyclic collector does not traverse the objects it inherited from the run's process
    (a full collection over the whole heap of the run's process paused the child about 0.1 s, which the
    run waited for); it still collects the cycles the child itself makes."""
    import gc

    inherited = _Inherited([1, 2, 3])

    def finish(extra):
        cycle: list = []
        cycle.append(cycle)
        del cycle
        seen = any(type(o) is _Inherited for o in gc.get_objects())
        return seen, gc.collect(), gc.get_freeze_count()

    p = LogProcess(np.zeros(1), "toy.mcap", lambda: None, lambda k, t, extra: None, finish)
    p.point(0, 0.0)
    seen, collected, frozen = p.finish()
    assert not seen and collected >= 1 and frozen > 1000
    assert any(type(o) is _Inherited for o in gc.get_objects()) and inherited  # the run's collector: unchanged


@needs_fork
def test_a_log_process_that_cannot_start_raises_when_waited_for(tmp_path):
    """The fork does not wait for the child's start (the run readies its components meanwhile): its
    failure is raised by wait_started, which the run calls before its first step, and at the first
    read of the child's acks at the latest (a slot, the end)."""
    for end in ("wait_started", "finish"):
        _, p = _toy(tmp_path, np.zeros(2), start_fails=True)
        with pytest.raises(LogProcessError, match="toy.mcap: ValueError: no such directory"):
            getattr(p, end)()
    _, p = _toy(tmp_path, np.zeros(2), start_fails=True, slots=2)
    with pytest.raises(LogProcessError, match="toy.mcap: ValueError: no such directory"):
        for k in range(3):  # the third waits for a slot
            p.point(k, 0.001 * k)


@needs_fork
def test_a_run_whose_log_cannot_start_fails_before_its_first_step(tmp_path):
    """The log's file is opened by its process (a path under a regular file cannot be): the run fails
    in its setup, no step taken, naming the log, and leaves no file."""
    from cosim.platoon.running.run import run_scenario
    from cosim.platoon.scenario.model import load_scenario

    (tmp_path / "plain").write_text("not a folder")
    path = tmp_path / "plain" / "run.mcap"
    out = run_scenario(load_scenario("paper", ["run.t_stop=0.05"]), log_path=path)
    r = out.result
    assert r.status == "failed" and r.steps == 0, r
    assert "run.mcap" in str(r.failure) and "LogProcessError" in str(r.failure), r.failure
    assert sorted(p.name for p in tmp_path.iterdir()) == ["plain"]


@needs_fork
def test_a_write_that_fails_in_the_log_process_is_raised_in_the_run_naming_the_log(tmp_path):
    buf = np.zeros(2)
    out, p = _toy(tmp_path, buf, fail_at=5)
    with pytest.raises(LogProcessError, match=r"toy.mcap: OSError: \[Errno 28\] No space left on device"):
        for k in range(10_000):  # raised at a later point, once the child has ended
            p.point(k, 0.001 * k)
    assert k >= 5
    with pytest.raises(LogProcessError, match="already ended"):
        p.finish()
    assert out.read_text().splitlines()[-1].startswith("4 ")  # what it wrote before stays


@needs_fork
def test_a_killed_log_process_is_raised_in_the_run(tmp_path):
    buf = np.zeros(2)
    out, p = _toy(tmp_path, buf)
    p.point(0, 0.0)
    os.kill(p.pid, signal.SIGKILL)
    killed = f"toy.mcap: the log's process ended \\(killed by signal {signal.SIGKILL}\\)"
    with pytest.raises(LogProcessError, match=killed):
        for k in range(1, 10_000):
            p.point(k, 0.001 * k)


@needs_fork
def test_a_log_process_whose_run_is_gone_leaves_its_file_unfinished(tmp_path):
    buf = np.zeros(2)
    out, p = _toy(tmp_path, buf)
    for k in range(3):
        p.point(k, 0.001 * k)
    p.abandon()  # the run's ends of the pipes closed, as when it is killed: returns once the child has ended
    lines = out.read_text().splitlines()
    assert lines[0] == "start" and 1 <= len(lines) <= 4 and not any(x.startswith("end") for x in lines)


@needs_fork
def test_what_keeps_a_log_in_the_run_s_process(monkeypatch):
    buf = np.zeros(4)
    assert unsafe_reason(buf, [np.zeros(2)]) == "outputs outside the output buffer"
    assert unsafe_reason(None, []) == "no flat output buffer"
    threads = [f"{n} Python threads in the process" for n in range(2, 99)]  # pytest's own, if any
    assert unsafe_reason(buf, [buf[0:2], buf[2:4]]) in (None, *threads)
    monkeypatch.setenv("COSIM_LOG_PROCESS", "0")
    assert unsafe_reason(buf, [buf[0:2]]) == "COSIM_LOG_PROCESS=0"


_IMPORTED = (
    "import sys, types; from cosim.platoon.cli import main; "
    "code = main(['run', '--set', 'run.t_stop=0.05', '-o', 'run.mcap', '--quiet']); "
    "names = ('foxglove_schemas_protobuf', 'google.protobuf', 'mcap_protobuf', 'foxglove', 'mcap.reader'); "
    "print(code, *(type(sys.modules.get(n)) is types.ModuleType for n in names))"
)


@needs_fork
@pytest.mark.parametrize("writer", ["1", "0"])
def test_the_run_s_process_imports_no_log_writing_library_when_the_log_has_its_own(tmp_path, writer):
    """The log's protobuf types, foxglove-sdk's writer and the MCAP reader are imported where the log
    is written: in its own process, not the run's (its layout from what the writer wrote, not read
    back); written in the run's process, there."""
    env = {**os.environ, "COSIM_LOG_PROCESS": writer, "PYTHONPATH": ROOT}
    out = subprocess.run([sys.executable, "-c", _IMPORTED], cwd=tmp_path, env=env, capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    imported = out.stdout.split()
    assert imported[0] == "0" and (tmp_path / "run.mcap").is_file() and (tmp_path / "run.layout.json").is_file()
    want = "False" if writer == "1" else "True"
    assert imported[1:5] == [want] * 4 and imported[5] == "False", imported

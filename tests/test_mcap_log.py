"""The MCAP log: every topic of the contract decodes with the schema stored in the file."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from collections import defaultdict

import jsonschema
import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory

from cosim.core.outputs_log import LOG_TIMES
from cosim.platoon.components.fmu_catalogue import BUILD_DIR, ensure_fmus
from cosim.platoon.running.run import run_scenario

from .scenario_helpers import scenario, write_scenario

N = 3


@pytest.fixture(scope="module")
def log(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("mcap")
    sc = scenario(tmp, {"run": {"t_stop": 0.5}, "platoon": {"count": N}, "log": {"log_every": 10, "scene_every": 50}})
    path = tmp / "run.mcap"
    out = run_scenario(sc, log_path=path)
    assert out.result.status == "ok"
    return path


def _read(path):
    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        msgs = defaultdict(list)
        f.seek(0)
        reader = make_reader(f)
        for schema, channel, message in reader.iter_messages():
            msgs[channel.topic].append((schema, channel, message))
        f.seek(0)
        reader = make_reader(f)
        metadata = {m.name: m.metadata for m in reader.iter_metadata()}
        f.seek(0)
        reader = make_reader(f)
        attachments = {a.name: a.data for a in reader.iter_attachments()}
    return summary, msgs, metadata, attachments


def test_topic_contract(log):
    summary, msgs, metadata, attachments = _read(log)
    assert summary is not None and summary.statistics.message_count > 0
    expected = {"/tf", "/scene", "/events", "/platoon/links"} | {
        f"/uav{i}/{k}" for i in range(1, N + 1) for k in ("state", "control", "error")
    }
    assert expected <= set(msgs)
    factory = DecoderFactory()
    for topic, items in msgs.items():
        schema, channel, _ = items[0]
        if channel.message_encoding == "json":
            assert schema.encoding == "jsonschema"
            js = json.loads(schema.data)
            for _, _, m in items:
                jsonschema.validate(json.loads(m.data), js)
        elif channel.message_encoding == "cdr":  # the URDF topics (tests/test_review.py decodes them)
            assert schema.encoding == "ros2msg" and topic.endswith("/robot_description")
        else:
            assert channel.message_encoding == "protobuf" and schema.encoding == "protobuf"
            decode = factory.decoder_for("protobuf", schema)
            for _, _, m in items:
                decode(m.data)


def test_log_times_are_simulation_time(log):
    _, msgs, _, _ = _read(log)
    times = [m.log_time for _, _, m in msgs["/uav1/state"]]
    assert times[0] == 0 and times == sorted(times)
    assert times[1] == 10_000_000  # log_every = 10 steps of 1 ms
    t_json = [json.loads(m.data)["t"] for _, _, m in msgs["/uav1/state"]]
    np.testing.assert_allclose(np.array(times) * 1e-9, t_json, atol=1e-12)


def test_tf_scene_and_events_content(log):
    _, msgs, _, _ = _read(log)
    factory = DecoderFactory()
    schema, _, m = msgs["/tf"][0]
    tf = factory.decoder_for("protobuf", schema)(m.data)
    body = [t for t in tf.transforms if t.parent_frame_id == "world"]
    assert [t.child_frame_id for t in body] == [f"uav{i}" for i in range(1, N + 1)]
    root = [(t.parent_frame_id, t.child_frame_id) for t in tf.transforms if t.parent_frame_id != "world"]
    assert root == [(f"uav{i}", f"uav{i}/base_link") for i in range(1, N + 1)]  # the URDF layer's frames
    schema, _, m = msgs["/scene"][0]
    scene = factory.decoder_for("protobuf", schema)(m.data)
    assert [e.frame_id for e in scene.entities] == [f"uav{i}" for i in range(1, N + 1)] + ["world"]
    assert len(scene.entities[0].cubes) == 3  # paper_uav.urdf: body and two arms
    assert scene.entities[-1].id == "links" and len(scene.entities[-1].lines) == N - 1
    schema, _, _ = msgs["/events"][0]
    events = [factory.decoder_for("protobuf", schema)(x.data) for _, _, x in msgs["/events"]]
    assert events[-1].name == "run_end" and "run ok" in events[-1].message


def test_metadata_and_attachments(log):
    _, msgs, metadata, attachments = _read(log)
    assert "[controller]" in metadata["scenario"]["toml"]
    assert set(metadata["versions"]) >= {"uav-platoon-cosim", "pin", "numpy", "scipy", "fmpy", "mcap", "python"}
    assert "command_line" in metadata["run"] and float(metadata["run"]["wall_time_s"]) > 0
    assert metadata["run"]["log_times"] == LOG_TIMES  # what a time means, in every log
    metrics = json.loads(metadata["metrics"]["json"])
    assert metrics["status"] == "ok" and len(metrics["per_uav"]) == N
    assert "test.toml" in attachments and "paper_uav.urdf" in attachments
    assert b"<robot" in attachments["paper_uav.urdf"]
    link = json.loads(msgs["/platoon/links"][0][2].data)
    assert len(link["distance"]) == N and link["min_distance"] == pytest.approx(1.5)


@pytest.mark.parametrize(
    "sig, twice, backend",
    [
        (signal.SIGINT, False, "native"),
        (signal.SIGTERM, False, "native"),
        (signal.SIGINT, True, "native"),
        (signal.SIGINT, False, "fmu"),
        (signal.SIGTERM, False, "fmu"),
    ],
    ids=["SIGINT", "SIGTERM", "SIGINT-twice", "SIGINT-fmu", "SIGTERM-fmu"],
)
def test_interrupted_run_leaves_a_valid_log(tmp_path, sig, twice, backend):
    """Also with FMUs, whose Python code the signal interrupts (cosim.core.signals.SignalGate)."""
    if backend == "fmu":
        ensure_fmus((5,), BUILD_DIR)
    path = write_scenario(tmp_path, {"run": {"t_stop": 60.0}})
    out = tmp_path / "killed.mcap"
    proc = subprocess.Popen(
        [sys.executable, "-m", "cosim.platoon.cli", "run", str(path), "-o", str(out), "--quiet", "--backend", backend],
        stderr=subprocess.PIPE,
        text=True,
        env={**os.environ, "PYTHONUNBUFFERED": "1"},
    )
    deadline = time.time() + 120
    while not list(tmp_path.glob("killed.mcap.*.partial")) and time.time() < deadline:  # being written
        time.sleep(0.2)
    time.sleep(1.5)
    proc.send_signal(sig)
    if twice:  # a second Ctrl-C while the first one is closing the log
        time.sleep(0.03)
        proc.send_signal(sig)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 1, err
    assert "interrupted" in err
    summary, msgs, metadata, _ = _read(out)
    assert summary is not None
    assert msgs["/uav1/state"], "no state messages"
    factory = DecoderFactory()
    schema, _, _ = msgs["/events"][0]
    last = factory.decoder_for("protobuf", schema)(msgs["/events"][-1][2].data)
    assert last.name == "run_end" and "interrupted" in last.message
    assert json.loads(metadata["metrics"]["json"])["status"] == "interrupted"


def test_component_failure_is_logged(tmp_path):
    """A plant driven into the Euler singularity stops the run; the log is valid and says why."""
    sc = scenario(
        tmp_path,
        {
            "run": {"t_stop": 2.0},
            "platoon": {"count": 1, "initial_spacing": None, "initial_eta": [[0, 0, 0, 0, 1.565, 0]]},
        },
    )
    out = run_scenario(sc, log_path=tmp_path / "fail.mcap", check=False)
    assert out.result.status == "failed"
    assert out.result.failure.component == "plant_1" and "pitch" in str(out.result.failure)
    _, msgs, metadata, _ = _read(tmp_path / "fail.mcap")
    factory = DecoderFactory()
    schema = msgs["/events"][0][0]
    events = [factory.decoder_for("protobuf", schema)(m.data) for _, _, m in msgs["/events"]]
    assert [e.name for e in events][-2:] == ["component_failure", "run_end"]
    assert "plant_1" in events[-2].message
    assert json.loads(metadata["metrics"]["json"])["status"] == "failed"


def test_plot_from_log(log, tmp_path, capsys):
    from cosim.platoon.cli import main

    out = tmp_path / "fig.png"
    assert main(["plot", str(log), "-o", str(out)]) == 0
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and out.stat().st_size > 10_000
    bad = tmp_path / "empty.mcap"
    from mcap.writer import Writer

    with open(bad, "wb") as f:
        w = Writer(f)
        w.start()
        w.finish()
    assert main(["plot", str(bad), "-o", str(tmp_path / "x.png")]) == 2
    assert "no platoon topics and no /components topics: nothing to plot" in capsys.readouterr().err

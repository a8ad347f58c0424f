"""Live view: a ``cosim run --live`` serves the MCAP log's channels and messages over Foxglove's
WebSocket protocol. The client is Foxglove's own ``@foxglove/ws-protocol`` (tests/js, installed by
the README's test command), so what it decodes is what the Foxglove app receives."""

from __future__ import annotations

import base64
import json
import shutil
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
from hypothesis import example, given
from hypothesis import strategies as st
from mcap.reader import make_reader

from cosim.core.live import LiveError, LiveServer, parse_address

JS = Path(__file__).parent / "js"
CLIENT = JS / "live_client.js"


def _client(url: str, topics: list[str], seconds: float) -> subprocess.Popen:
    if shutil.which("node") is None or not (JS / "node_modules" / "@foxglove" / "ws-protocol").is_dir():
        pytest.fail(
            "node and tests/js/node_modules are needed: run the README's test command "
            "(it runs npm ci --prefix tests/js)"
        )
    return subprocess.Popen(
        ["node", str(CLIENT), url, "foxglove.sdk.v1", ",".join(topics), str(seconds)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def _events(proc: subprocess.Popen, timeout: float) -> list[dict]:
    out, err = proc.communicate(timeout=timeout)
    assert proc.returncode == 0, err
    return [json.loads(line) for line in out.splitlines()]


def _mcap(path: Path):
    channels, messages = {}, []
    with open(path, "rb") as f:
        for schema, channel, message in make_reader(f).iter_messages():
            channels[channel.topic] = (channel.message_encoding, schema.name, schema.encoding, schema.data)
            messages.append((channel.topic, message.log_time, message.data))
    return channels, messages


def test_live_run_serves_the_logs_channels_and_messages(tmp_path):
    log = tmp_path / "live.mcap"
    run = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "cosim.platoon.cli",
            "run",
            "--live",
            "127.0.0.1:0",
            "--live-wait",
            "60",
            "--realtime",
            "--set",
            "run.t_stop=3",
            "-o",
            str(log),
            "--quiet",
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    first = run.stdout.readline()
    assert first.startswith("live view: ws://127.0.0.1:"), first + run.stderr.read()
    url = first.split()[2]
    watcher = _client(url, ["/uav1/state", "/tf", "/events"], 60)
    # the run waits for the first subscriber, then flies 3 s in real time: the second client joins 1 s
    # after the first message reached the first one (not after a fixed delay from its start, which a
    # slow client start-up or a loaded machine eats into)
    a = []
    while not a or a[-1]["event"] != "message":
        line = watcher.stdout.readline()
        assert line, watcher.stderr.read()
        a.append(json.loads(line))
    joined = time.monotonic()
    # the rest of the first client's events, drained as they come (a client blocked on a full pipe
    # would lose what node still holds when it exits), through the same buffered reader (communicate()
    # would read the pipe underneath it and lose what readline had buffered)
    rest: list[str] = []
    drain = threading.Thread(target=lambda: rest.append(watcher.stdout.read()), daemon=True)
    drain.start()
    time.sleep(1.0)
    late = _client(url, ["/uav2/robot_description", "/uav1/state"], 60)
    b = _events(late, 90)
    drain.join(timeout=90)
    a += [json.loads(line) for line in rest[0].splitlines()]
    assert watcher.wait(timeout=90) == 0, watcher.stderr.read()
    rest, err = run.communicate(timeout=60)
    assert run.returncode == 0, err

    channels, messages = _mcap(log)
    # the same channels with the same schemas
    adv = {e["topic"]: e for e in a if e["event"] == "advertise"}
    assert set(adv) == set(channels)
    for topic, (enc, name, schema_enc, data) in channels.items():
        e = adv[topic]
        assert (e["encoding"], e["schemaName"], e["schemaEncoding"]) == (enc, name, schema_enc)
        sent = base64.b64decode(e["schema"]) if schema_enc == "protobuf" else e["schema"].encode()
        assert sent == data, topic
    assert a[0]["event"] == "open" and a[0]["protocol"] == "foxglove.sdk.v1"
    assert any(e["event"] == "serverInfo" and "time" in e["capabilities"] for e in a)

    # the first client subscribed before the first step: it gets every /uav1/state message of the log,
    # the same bytes at the same log time, whose values are the log's
    got = [(e["topic"], int(e["logTime"]), base64.b64decode(e["data"])) for e in a if e["event"] == "message"]
    for topic in ("/uav1/state", "/tf"):
        want = [m for m in messages if m[0] == topic]
        have = [m for m in got if m[0] == topic]
        assert have == want, topic
    states = [json.loads(m[2]) for m in got if m[0] == "/uav1/state"]
    logged = [json.loads(m[2]) for m in messages if m[0] == "/uav1/state"]
    assert states == logged and len(states) > 250 and states[-1]["t"] == 3.0
    assert max(abs(x) for s in states for x in s["eta"]) > 0.1  # the platoon flew: not a row of zeros
    times = [int(e["timestamp"]) for e in a if e["event"] == "time"]
    assert times == sorted(times) and times[-1] >= 2_990_000_000  # the app's clock follows simulated time

    # a client that joins 1.5 s later still gets the airframe (latched) and the state from then on
    urdf = [e for e in b if e["event"] == "message" and e["topic"] == "/uav2/robot_description"]
    want = [m for m in messages if m[0] == "/uav2/robot_description"]
    assert len(urdf) == 1 and base64.b64decode(urdf[0]["data"]) == want[0][2]
    late_states = [int(e["logTime"]) for e in b if e["event"] == "message" and e["topic"] == "/uav1/state"]
    # joined mid-run, 1 s (wall) after the first message: at wall-clock speed, about 1 s of simulated time
    # later (its own start-up adds a little)
    assert late_states and 0.5e9 < late_states[0] < 2.5e9, (late_states[:3], time.monotonic() - joined)


def _run_exit(args: list[str]):
    return subprocess.run(
        [sys.executable, "-m", "cosim.platoon.cli", "run", *args, "--quiet", "--set", "run.t_stop=0.01"],
        capture_output=True,
        text=True,
        timeout=120,
    )


def test_port_in_use_and_bad_addresses_exit_2_with_one_line(tmp_path):
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        port = s.getsockname()[1]
        r = _run_exit(["--live", f"127.0.0.1:{port}", "-o", str(tmp_path / "a.mcap")])
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert f"127.0.0.1:{port}" in r.stderr and "in use" in r.stderr
    assert not (tmp_path / "a.mcap").exists()
    for bad, says in [
        ("127.0.0.1:99999", "port"),
        ("host.invalid:8765", "host.invalid"),
        ("::1", "brackets"),
        ("[nonsense]:1", "IPv6"),
    ]:
        r = _run_exit(["--live", bad, "-o", str(tmp_path / "b.mcap")])
        assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1, (bad, r.stderr)
        assert bad in r.stderr and says in r.stderr, (bad, r.stderr)
    r = _run_exit(["--live-wait", "5", "-o", str(tmp_path / "c.mcap")])
    assert r.returncode == 2 and "--live-wait" in r.stderr


@pytest.mark.parametrize(
    "text, expected",
    [
        ("127.0.0.1:8765", ("127.0.0.1", 8765)),
        ("localhost", ("localhost", 8765)),
        (":0", ("127.0.0.1", 0)),
        ("[::1]:9000", ("::1", 9000)),
        ("0.0.0.0:1", ("0.0.0.0", 1)),
    ],
)
def test_parse_address(text, expected):
    assert parse_address(text) == expected


@pytest.mark.parametrize("text", ["a:b", "h:-1", "h:65536", "[::1", "::1:80", "", "h :1"])
def test_parse_address_rejects(text):
    with pytest.raises(LiveError, match="--live"):
        parse_address(text)


def test_server_closes_its_port():
    srv = LiveServer("127.0.0.1:0")
    port = srv.port
    srv.close()
    again = LiveServer(f"127.0.0.1:{port}")  # the port is free again once a run's server is closed
    again.close()


def test_a_burst_logged_just_before_the_close_reaches_the_client():
    """What is queued for a subscribed client when the server closes still reaches it: foxglove-sdk's
    ``stop`` drops a client's queue (measured here: 381 of these 900 messages arrived before
    :attr:`LiveServer.LINGER_S`), and a Node client that exits on the close drops what its stdout has
    not written yet (none of 50 small ones arrived)."""
    n, pad = 900, "x" * 20_000  # 18 MB, still being sent when close() is called; under the 1024 backlog
    srv = LiveServer("127.0.0.1:0", wait=60)
    try:
        srv.channel(1, "/burst", "json", "burst", "jsonschema", b'{"type": "object"}')
        client = _client(srv.url, ["/burst"], 60)
        assert srv.ready(), "no subscription within 60 s"
        for i in range(n):
            srv.log(1, json.dumps({"i": i, "pad": pad}).encode(), i)
    finally:
        srv.close()
    got = [json.loads(base64.b64decode(e["data"]))["i"] for e in _events(client, 90) if e["event"] == "message"]
    assert got == list(range(n))


@given(st.text(max_size=40))
@example(":¹")  # a superscript digit: str.isdigit is true, int() refuses it (hypothesis found it)
@example("localhost:\u0663")  # an Arabic-Indic digit, which int() would take as 3
def test_parse_address_takes_any_text_without_surprises(text):
    """Any text is an address with a port in 0..65535, or a LiveError naming it; never another error."""
    try:
        host, port = parse_address(text)
    except LiveError as exc:
        assert "--live" in str(exc)
        return
    assert host and 0 <= port <= 65535 and not any(c.isspace() for c in host)

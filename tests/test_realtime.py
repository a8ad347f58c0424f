"""Real-time pacing: a paced run lasts its simulated time and logs what an unpaced run logs."""

from __future__ import annotations

import json
import subprocess
import sys
import time

import pytest
from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory

from cosim.core.pacing import RealTimePacer
from cosim.platoon.cli import main


def _messages(path):
    """Every message (topic, log time, bytes), the overrun events left out, and those events."""
    decode = DecoderFactory()
    out, overruns = [], []
    with open(path, "rb") as f:
        for schema, channel, message in make_reader(f).iter_messages():
            if channel.topic == "/events":
                ev = decode.decoder_for("protobuf", schema)(message.data)
                if ev.name == "overrun":
                    overruns.append(ev)
                    continue
            out.append((channel.topic, message.log_time, message.data))
    return out, overruns


def test_realtime_run_takes_its_simulated_time_and_logs_the_same_messages(tmp_path):
    T = 2.0
    paced, unpaced = tmp_path / "paced.mcap", tmp_path / "unpaced.mcap"
    args = [sys.executable, "-m", "cosim.platoon.cli", "run", "--set", f"run.t_stop={T}", "--quiet"]
    t0 = time.perf_counter()
    r = subprocess.run(
        [*args, "--realtime", "-o", str(paced), "--metrics-json", str(tmp_path / "m.json")],
        capture_output=True,
        text=True,
    )
    whole = time.perf_counter() - t0
    assert r.returncode == 0, r.stderr
    rt = json.loads((tmp_path / "m.json").read_text())["realtime"]
    assert rt["factor"] == 1.0 and abs(rt["wall_s"] - T) <= 0.1 * T, rt  # from its first step to its end
    assert whole >= T
    assert subprocess.run([*args, "-o", str(unpaced)], capture_output=True).returncode == 0
    a, overruns = _messages(paced)
    b, none = _messages(unpaced)
    assert a == b and not none  # pacing only waits: the same messages, byte for byte
    assert len(overruns) <= rt["overruns"]  # one event per late stretch
    with open(paced, "rb") as f:  # the log's metrics carry the pacing too (cosim report reads them)
        meta = {m.name: m.metadata for m in make_reader(f).iter_metadata()}
    assert json.loads(meta["metrics"]["json"])["realtime"] == rt


def test_faster_than_real_time_factor():
    pacer = RealTimePacer(4.0)
    pacer.start(None, 0.0, 0.01, 100)
    t0 = time.perf_counter()
    for k in range(100):
        pacer.observe(k, k * 0.01, None)

    class R:
        t_end = 1.0

    pacer.finish(R())
    assert abs((time.perf_counter() - t0) - 0.25) < 0.05 and pacer.overruns == 0


@pytest.mark.parametrize("arg", ["0", "-1", "nan"])
def test_bad_realtime_factor_exits_2(capsys, arg):
    assert main(["run", "--realtime", arg, "--set", "run.t_stop=0.01"]) == 2
    err = capsys.readouterr().err.strip()
    assert "--realtime" in err and len(err.splitlines()) == 1

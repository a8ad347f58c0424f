"""The log's JSON messages encoded together (``cosim/core/json_batch.py``): byte for byte what
``orjson.dumps`` gives each readable dict, for every kind of field and every kind of float64, and
the platoon's whole log the same with the batch and without it."""

from __future__ import annotations

import numpy as np
import orjson
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from mcap.reader import make_reader

from cosim.core.json_batch import TIME, Extra, Flags, JsonBatch, Numbers, positions

SPECIALS = np.array(
    [np.nan, -np.nan, np.inf, -np.inf, 0.0, -0.0, 5e-324, -5e-324, 2.2250738585072014e-308]
    + [1.7976931348623157e308, -1.7976931348623157e308, 1e16, 1e-7, 1e-6, 0.1, 123456789012345678.0, 0.5]
)


def _buffer(rng: np.random.Generator, n: int) -> np.ndarray:
    """Normal numbers over 80 decades, a fifth of them special (NaN payloads and signs among them),
    some exactly 0.5 and 1 (the flags' edge), and any bit pattern at all."""
    x = rng.normal(size=n) * 10.0 ** rng.integers(-40, 40, n)
    pick = rng.random(n)
    x = np.where(pick < 0.2, SPECIALS[rng.integers(0, SPECIALS.size, n)], x)
    x = np.where((pick > 0.9) & (pick < 0.95), rng.choice([0.5, 1.0, 0.0, np.nextafter(0.5, 1)], n), x)
    bits = rng.integers(0, 2**64, n, dtype=np.uint64, endpoint=False).view(np.float64)  # either sign
    return np.where(pick > 0.97, bits, x)


def _readable(buffer: np.ndarray, fields: list, t: float, extra: list[float]) -> bytes:
    """The message as a dict of Python floats and bools, through ``orjson``: the reference."""
    msg: dict = {}
    for key, f in fields:
        if f is TIME:
            msg[key] = t
        elif isinstance(f, Extra):
            msg[key] = extra[f.index]
        elif isinstance(f, Numbers):
            vals = [float(buffer[i]) for i in f.at]
            msg[key] = vals[0] if f.single else vals
        else:
            flags = [bool(buffer[g].max() > 0.5) for g in f.groups]
            msg[key] = flags[0] if f.single else flags
    return orjson.dumps(msg)


def _random_messages(rng: np.random.Generator, n: int, n_extra: int) -> list[list]:
    keys = ["t", "eta", "x", 'quo"te', "back\\slash", "ünï", "a},b", "{", "new\nline", "", "tab\t"]
    messages = []
    for _ in range(rng.integers(1, 12)):
        fields: list = []
        for j in range(rng.integers(0, 9)):
            key = f"{keys[rng.integers(len(keys))]}{j}"
            kind = rng.integers(0, 7)
            if kind == 0:
                fields.append((key, TIME))
            elif kind == 1 and n_extra:
                fields.append((key, Extra(int(rng.integers(n_extra)))))
            elif kind == 2:
                fields.append((key, Numbers(rng.integers(0, n, 1), single=True)))
            elif kind == 3:  # a run of entries, as an output's view
                a = int(rng.integers(0, n))
                fields.append((key, Numbers(np.arange(a, min(n, a + int(rng.integers(0, 9)))))))
            elif kind == 4:  # scattered entries, repeats among them
                fields.append((key, Numbers(rng.integers(0, n, int(rng.integers(0, 7))))))
            elif kind == 5:
                fields.append((key, Flags([rng.integers(0, n, int(rng.integers(1, 7)))], single=True)))
            else:
                groups = [rng.integers(0, n, int(rng.integers(1, 4))) for _ in range(rng.integers(0, 6))]
                fields.append((key, Flags(groups)))
        messages.append(fields)
    return messages


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), t=st.floats(width=64), n_extra=st.integers(0, 3))
def test_every_message_is_orjsons_text_of_the_readable_dict(seed, t, n_extra):
    rng = np.random.default_rng(seed)
    buffer = _buffer(rng, int(rng.integers(1, 60)))
    messages = _random_messages(rng, buffer.size, n_extra)
    batch = JsonBatch(buffer, n_extra=n_extra)
    assert [batch.message(m) for m in messages] == list(range(len(messages)))
    for _ in range(3):  # the buffer changes between points; the batch reads it anew
        extra = [float(x) for x in _buffer(rng, n_extra)]
        got = batch.encode(t, extra)
        assert got == [_readable(buffer, m, t, extra) for m in messages]
        buffer[:] = _buffer(rng, buffer.size)


def test_a_batch_reads_views_of_its_buffer_where_they_are():
    buffer = np.arange(20.0)
    assert positions(buffer, buffer[3:7]).tolist() == [3, 4, 5, 6]
    assert positions(buffer, buffer[2:12:3]).tolist() == [2, 5, 8, 11]
    assert positions(buffer, buffer[::-4]).tolist() == [19, 15, 11, 7, 3]
    assert positions(buffer, buffer[5:5]).tolist() == []
    for a in (buffer[3:7].copy(), np.arange(20, dtype=np.float32), buffer.reshape(4, 5)):
        with pytest.raises(ValueError, match="view of the output buffer"):
            positions(buffer, a)


def test_a_batch_refuses_what_it_cannot_encode():
    buffer = np.zeros(4)
    batch = JsonBatch(buffer, n_extra=1)
    with pytest.raises(ValueError, match="outside the buffer of 4"):
        batch.message([("x", Numbers(np.array([4])))])
    with pytest.raises(ValueError, match="outside the buffer of 4"):
        batch.message([("x", Flags([np.array([-1])]))])
    with pytest.raises(ValueError, match=r"Extra\(1\) outside the batch's 1 extra"):
        batch.message([("x", Extra(1))])
    with pytest.raises(TypeError, match="not a field"):
        batch.message([("x", 1.0)])  # type: ignore[list-item]  # the error a wrong field gets
    with pytest.raises(ValueError, match="a single number from 2"):
        Numbers(np.array([0, 1]), single=True)
    with pytest.raises(ValueError, match="a flag of no entries"):
        Flags([np.array([], dtype=np.intp)])
    with pytest.raises(ValueError, match="flat, contiguous float64"):
        JsonBatch(np.zeros((2, 2)))
    batch.message([("t", TIME), ("m", Extra(0))])
    with pytest.raises(ValueError, match="1 extra numbers expected, got 0"):
        batch.encode(0.0)
    assert batch.encode(0.25, [2.0]) == [b'{"t":0.25,"m":2.0}']
    assert JsonBatch(buffer).encode(1.0) == []


def test_the_component_topics_in_a_batch_are_the_readable_messages():
    """A system bound by the orchestrator (outputs views of its buffer): every component's message from
    the batch is :func:`cosim.core.outputs_log.message`'s, special numbers among the outputs; a
    component with a text output is written the readable way."""
    from cosim.core.orchestrator import Orchestrator
    from cosim.core.outputs_log import message, output_buffer

    from .test_fast_paths import _log_system, recorded_channels

    system = _log_system()
    orch = Orchestrator(system, 0.01, 0.0, 0.01)
    texted = list(system.components.values())[2]
    texted.text_outputs["label"] = "not a number"
    assert output_buffer(system) is orch.outbuf
    rng = np.random.default_rng(7)
    cc, got, names = recorded_channels(system)
    batch = JsonBatch(orch.outbuf)
    cc.join(batch)
    assert cc._in_batch.count(None) == 1 and len(cc._in_batch) >= 10
    for t in (0.0, 0.125, 1e-300):
        orch.outbuf[:] = _buffer(rng, orch.outbuf.size)
        cc.write(t, batch.encode(t))
        for ch, data in got.items():
            assert data == message(system.components[names[ch]], t), names[ch]


@pytest.mark.parametrize(
    "scenario, writer", [("paper", "process"), ("paper", "this process"), ("mixed", "this process")]
)
def test_the_platoon_log_is_the_same_with_the_batch_and_without(tmp_path, monkeypatch, scenario, writer):
    """The paper platoon (every JSON message in the batch; by the log's process and by the run's) and
    the mixed one (foreign FMUs, whose missing outputs a view computes: those messages are encoded
    alone): every message of the log the same bytes at the same time as with each encoded alone."""
    from cosim.platoon.review.mcap_log import McapLogger
    from cosim.platoon.running.run import run_scenario
    from cosim.platoon.scenario.model import load_scenario

    def messages(path):
        with open(path, "rb") as f:
            reader = make_reader(f)
            meta = {m.name: m.metadata for m in reader.iter_metadata()}
        with open(path, "rb") as f:
            got = [(c.topic, m.log_time, m.data) for _, c, m in make_reader(f).iter_messages(log_time_order=False)]
        return got, meta["run"]["log_writer"]

    if writer != "process":
        monkeypatch.setenv("COSIM_LOG_PROCESS", "0")
    sc = load_scenario(scenario, ["run.t_stop=0.3"])
    used = tmp_path / "used"  # written where the log is, the log's process or this one
    real = McapLogger._json_batch

    def spy(self, system):
        batch = real(self, system)
        alone = list(self._in_batch.values()).count(None) if batch is not None else -1
        used.write_text(f"{0 if batch is None else len(batch._messages)} {alone}")
        return batch

    monkeypatch.setattr(McapLogger, "_json_batch", spy)
    run_scenario(sc, log_path=tmp_path / "batch.mcap")
    n_batch, n_alone = map(int, used.read_text().split())
    monkeypatch.setattr(McapLogger, "_json_batch", lambda self, system: None)  # each message alone
    run_scenario(sc, log_path=tmp_path / "alone.mcap")
    (a, wa), (b, wb) = messages(tmp_path / "batch.mcap"), messages(tmp_path / "alone.mcap")
    assert wa.startswith(writer) and wb.startswith(writer)
    assert len(a) == len(b) > 500
    for x, y in zip(a, b):
        assert x == y
    # the paper's 5 UAVs: 5 states, 12 components, 10 controls and errors, the links
    assert n_batch == 28 if scenario == "paper" else n_batch > 10
    assert n_alone == 0 if scenario == "paper" else 0 < n_alone < 16

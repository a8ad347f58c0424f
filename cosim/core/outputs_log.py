"""Every component's outputs in a log: one JSON topic ``/components/{name}`` per component, with a
JSON schema listing exactly its outputs (numbers, integers, booleans, strings; vectors as arrays).

:class:`ComponentChannels` writes them into any MCAP writer (the platoon log has them beside its
own topics); :class:`OutputsLogger` is the whole log of a system that has no platoon topics (a
foreign SSP, one FMU run alone). Both log every ``every``-th point and the point where the run ended.
"""

from __future__ import annotations

import json
from itertools import repeat
from pathlib import Path
from typing import Any, Callable

import numpy as np
import orjson

from .component import Component
from .json_batch import TIME, JsonBatch, Numbers, positions
from .mcap_writer import McapWriter
from .orchestrator import RunResult
from .outputs import AtomicFile
from .system import System

TOPIC = "/components/{name}"
_JSON = {"real": "number", "integer": "integer", "boolean": "boolean"}


def _kind(v) -> str:
    """How an output is written: an FMU's declared Integer/Boolean as JSON integers/booleans; a
    native variable (a float, 0/1 for flags) as a number, so that a native run and the same run of
    our FMUs (whose flags are FMI Reals) log the same bytes."""
    return v.kind if v.fmi_type is not None else "real"


def _outputs(c: Component) -> list:
    """The outputs in name order: a component's log does not depend on the order its FMU declares them in."""
    return sorted(c.of("output"), key=lambda v: v.name)


def component_schema(c: Component) -> dict:
    """The JSON schema of one component's message: ``t`` and every output by name."""
    props: dict[str, Any] = {"t": {"type": "number"}}
    for v in _outputs(c):
        item: dict[str, Any] = {"type": _JSON[_kind(v)]}
        props[v.name] = (
            item if v.size == 1 else {"type": "array", "items": item, "minItems": v.size, "maxItems": v.size}
        )
    for name in sorted(c.text_outputs):  # String as text, Binary as hex digits
        # one type: Foxglove's and Lichtblick's JSON-schema reader drops a topic whose field has a list of
        # types (["string", "null"]: "Received message on channel ... without prior channel info")
        props[name] = {"type": "string"}
    return {"type": "object", "title": c.name, "properties": props, "required": list(props)}


Converter = Callable[[np.ndarray], Any]
#: an output's JSON value by how it is written (_kind): (of a scalar, of a vector)
_CONVERTERS: dict[str, tuple[Converter, Converter]] = {
    "real": (lambda a: float(a[0]), lambda a: a.tolist()),
    "integer": (lambda a: int(a[0]), lambda a: [int(x) for x in a]),
    "boolean": (lambda a: bool(a[0] != 0), lambda a: [bool(x != 0) for x in a]),
}


def _converters(c: Component) -> list[tuple[str, Converter]]:
    out = []
    for v in _outputs(c):
        scalar, vector = _CONVERTERS[_kind(v)]
        out.append((v.name, scalar if v.size == 1 else vector))
    return out


def _text(x) -> str:
    """A String output as it is, a Binary one as hex digits; one not read yet (None) as ""."""
    return x.hex() if isinstance(x, (bytes, bytearray)) else "" if x is None else x


def message(c: Component, t: float, convs: list[tuple[str, Converter]] | None = None) -> bytes:
    """One component's message at ``t``: ``{"t": t, output: value, ...}`` in name order (the readable
    form; :class:`ComponentChannels` writes the same bytes for all-number components from their arrays)."""
    msg: dict = {"t": t}
    for name, conv in convs if convs is not None else _converters(c):
        msg[name] = conv(c.outputs[name])
    for name in sorted(c.text_outputs):
        msg[name] = _text(c.text_outputs[name])
    return orjson.dumps(msg)


class ComponentChannels:
    """The ``/components/{name}`` topics of a system, written through ``channel(topic, schema_name,
    schema) -> id`` and ``put(id, t, data)`` (a log's own registration, so a live view gets them too).

    A component whose outputs are all numbers (every native one, and every FMU's Reals) is written
    from its arrays as they are: one ``orjson`` call on ``{"t": t, name: array, ...}`` (a size-1 output
    as its element), which formats a float64 array's numbers and a float64 element as it formats
    Python floats. The others, and the readable form, are :func:`message`; a test holds the two to
    the same bytes."""

    def __init__(
        self, system: System, channel: Callable[[str, str, dict], int], put: Callable[[int, float, bytes], None]
    ):
        self._put = put
        # per component, in the system's order: (channel, component, layout, True) when written from its
        # arrays (layout: (name, is a single number) in name order), else (channel, component, converters,
        # False) for message()
        self._rows: list[tuple[int, Component, Any, bool]] = []
        for name, c in system.components.items():
            ch = channel(TOPIC.format(name=name), f"cosim.components.{name}", component_schema(c))
            if c.text_outputs or any(_kind(v) != "real" for v in _outputs(c)):
                self._rows.append((ch, c, _converters(c), False))
            else:
                self._rows.append((ch, c, [(v.name, v.size == 1) for v in _outputs(c)], True))

    def join(self, batch: JsonBatch) -> None:
        """Add to ``batch`` the messages of the components written from their arrays whose outputs are
        views of its buffer, for :meth:`write` with the batch's messages (the others are written alone)."""
        self._in_batch: list[int | None] = []
        for _, c, b, arrays in self._rows:
            j = None
            if arrays:  # b: the layout
                try:
                    j = batch.message(
                        [("t", TIME)] + [(n, Numbers(positions(batch.buffer, c.outputs[n]), one)) for n, one in b]
                    )
                except ValueError:  # an output that is not a view of the buffer
                    pass
            self._in_batch.append(j)

    def messages(self, t: float, encoded: list[bytes] | None = None) -> list[tuple[int, bytes]]:
        """Every component's ``(channel, message)`` at ``t``; ``encoded``: the messages of the batch
        :meth:`join` added to, encoded at ``t`` (the same bytes as written from the arrays)."""
        out = []
        for (ch, c, b, arrays), j in zip(self._rows, self._in_batch if encoded is not None else repeat(None)):
            if j is not None and encoded is not None:
                out.append((ch, encoded[j]))
            elif arrays:  # b: the layout; read through the outputs dict every time (a rebind may replace arrays)
                o = c.outputs
                msg: dict = {"t": t}
                for name, single in b:
                    a = o[name]
                    msg[name] = a[0] if single else a
                out.append((ch, orjson.dumps(msg, option=orjson.OPT_SERIALIZE_NUMPY, default=_numbers)))
            else:  # b: its converters
                out.append((ch, message(c, t, b)))
        return out

    def write(self, t: float, encoded: list[bytes] | None = None) -> None:
        """Write :meth:`messages` at ``t``."""
        for ch, data in self.messages(t, encoded):
            self._put(ch, t, data)


def output_buffer(system: System) -> np.ndarray | None:
    """The flat float64 buffer the components' outputs are views of (the orchestrator's), or None."""
    for c in system.components.values():
        for a in c.outputs.values():
            b = a.base
            if isinstance(b, np.ndarray) and b.dtype == np.float64 and b.ndim == 1 and b.flags.c_contiguous:
                return b
    return None


def _numbers(x: Any) -> Any:
    """What ``orjson`` does not take as it is, as Python floats (the readable form's values): a
    non-contiguous array (a strided view). The outputs are views of the float64 exchange buffer, so
    every other array and element is float64, which ``orjson`` formats as Python floats."""
    if isinstance(x, np.ndarray):
        return x.astype(float).tolist()
    if isinstance(x, np.generic):
        return float(x)
    raise TypeError(f"cannot log a {type(x).__name__}")


#: what a time in every log means, in its ``run`` metadata (docs/interop.md, "Log times")
LOG_TIMES = (
    "a continuous component's outputs (a plant's, any FMU's that is not sampled) at t_k are those after its "
    "step to t_k, as an FMI master's result file has them; a sampled component's (the network's, the "
    "controllers') at t_k are those of its step from t_k, computed from the inputs at t_k, which an FMI "
    "master's result file puts at t_(k+1)"
)


def run_metadata(result: RunResult) -> dict[str, str]:
    """What every log says of how its run ended (status, time reached, the failure or who terminated
    it) and what its times mean (:data:`LOG_TIMES`)."""
    out = {
        "log_times": LOG_TIMES,
        "status": result.status,
        "t_end": repr(result.t_end),
        "steps": str(result.steps),
        "wall_time_s": repr(result.wall_time),
    }
    if result.failure is not None:
        out["failure"] = str(result.failure)
    if result.terminated_by is not None:
        out["terminated_by"] = result.terminated_by
    return out


class OutputsLogger:
    """Generic log of any system: ``/components/{name}`` for every component, every ``every``-th point
    and at the end; the FMUs' warnings on ``/events`` as JSON; the run's end in the metadata."""

    def __init__(self, path: str | Path, every: int = 1, metadata: dict[str, dict[str, str]] | None = None):
        self.path, self.every = Path(path), every
        self.metadata = metadata or {}
        self._started = False  # start() opened the file and its writer; finish() closes them once

    def start(self, system: System, t0: float, h: float, n_steps: int) -> None:
        self._atomic = AtomicFile(self.path)
        self._file = self._atomic.open()
        self._writer = McapWriter(self._file)
        self._started = True
        self._system = system
        self._channels = ComponentChannels(system, self._channel, self._put)
        buffer = output_buffer(system)
        self._batch = None if buffer is None else JsonBatch(buffer)
        if self._batch is not None:  # the components' messages encoded at once, the same bytes
            self._channels.join(self._batch)
        self._t_last: float | None = None

    def _channel(self, topic: str, schema_name: str, schema: dict) -> int:
        return self._writer.channel(topic, "json", schema_name, "jsonschema", json.dumps(schema).encode())

    def _put(self, ch: int, t: float, data: bytes) -> None:
        ns = int(round(t * 1e9))
        self._writer.message(ch, ns, data)

    def _write_events(self, events: list[tuple[float, str, str, str]]) -> None:
        """``/events`` as ``foxglove.Log`` (what the Log panel of Foxglove and Lichtblick shows)."""
        from foxglove_schemas_protobuf.Log_pb2 import Log
        from mcap_protobuf.schema import build_file_descriptor_set

        fds = build_file_descriptor_set(Log).SerializeToString()
        ch = self._writer.channel("/events", "protobuf", Log.DESCRIPTOR.full_name, "protobuf", fds)
        for t, level, component, text in sorted(events, key=lambda e: e[0]):
            log = Log(level=Log.Level.Value(level), message=text, name=component, file=component, line=0)
            ns = int(round(t * 1e9))
            log.timestamp.FromNanoseconds(ns)
            self._writer.message(ch, ns, log.SerializeToString())

    def observe(self, k: int, t: float, system: System) -> None:
        self._channels.write(t, None if self._batch is None else self._batch.encode(t))
        self._t_last = t

    def finish(self, result: RunResult) -> None:
        if not self._started:
            return
        try:
            if result.status == "ok" and (self._t_last is None or result.t_end > self._t_last):
                self._channels.write(result.t_end)  # the point where the run ended (t_stop or a terminate)
            self._write_events(fmu_events(self._system) + [run_end_event(result)])
            for name, values in self.metadata.items():
                self._writer.metadata(name, values)
            self._writer.metadata("run", run_metadata(result))
            self._writer.finish()
            self._file.close()
            self._atomic.commit()
        finally:
            if not self._file.closed:
                self._file.close()
            self._started = False


def run_end_event(result: RunResult) -> tuple[float, str, str, str]:
    """How the run ended, as an event at its end: ``(t, level, "run", message)``."""
    how = f"terminated by {result.terminated_by}" if result.terminated_by else result.status
    text = f"run {how} at t = {result.t_end:g} s after {result.steps} steps"
    if result.failure is not None:
        text += f": {result.failure}"
    return result.t_end, "INFO" if result.status == "ok" else "ERROR", "run", text


def fmu_events(system: System) -> list[tuple[float, str, str, str]]:
    """``(t, level, component, message)`` of what the FMUs logged as warnings, by time."""
    out = [(t, "WARNING", name, msg) for name, c in system.components.items() for t, msg in getattr(c, "warnings", [])]
    return sorted(out, key=lambda e: e[0])

"""MCAP log of a platoon run, readable by Foxglove without ROS (docs/architecture.md, "Logs"; the
topic contract is in the README).

Foxglove types (``/tf``, ``/scene``, ``/events``) are protobuf with their file descriptor sets as
schemas; our own topics are JSON with a JSON schema, so Foxglove's Plot panel can plot
``/uav1/error.delta[0]``. Log times are simulation time [ns]. The writer is finished in every
case (``finish`` is called by the orchestrator even when a run fails or is interrupted), so the
file always has its summary and index.

Seeking: Foxglove restores the latest message of each topic before the seek time, so every
``/scene`` message carries every airframe (and the links), and each UAV's URDF is on
``/uav{i}/robot_description`` (``std_msgs/msg/String``, ROS 2 CDR: what Foxglove's URDF layer
reads), written once at the start with the frame prefix ``uav{i}/`` and its meshes embedded as
``data:`` URLs (so the URDF layer shows them on any machine); ``/tf`` carries
``uav{i} -> uav{i}/<root link>`` so the URDF layer's frames hang below the moving body frame.

Live view: given a :class:`~cosim.core.live.LiveServer`, every channel is also advertised there and
every message sent there, the same bytes at the same log time (``cosim run --live``); the robot
descriptions are latched, so a Foxglove client that connects later still gets its airframes.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable

import numpy as np
import orjson

from ...core.json_batch import TIME, Extra, Field, Flags, JsonBatch, Numbers, positions
from ...core.live import LiveServer
from ...core.log_process import LogProcess, LogProcessError, unsafe_reason
from ...core.mcap_writer import McapWriter
from ...core.orchestrator import RunResult
from ...core.outputs import AtomicFile
from ...core.outputs_log import ComponentChannels, run_metadata
from ...core.system import System
from ...vehicle.urdf import Airframe, self_contained_description
from ..running.assembly import Platoon
from ..running.monitor import Event, Monitor
from ..running.views import PlatoonViews
from .layout import SceneScale, scene_scale

if TYPE_CHECKING:  # the functions import it where they use it: where the log is written (its own process,
    # where it has one), so that the run's process does not import protobuf's types for nothing
    from . import foxglove_messages as fm

VEC = {"type": "array", "items": {"type": "number"}}


def _vec(n: int) -> dict:
    return {**VEC, "minItems": n, "maxItems": n}


def _object(props: dict) -> dict:
    return {"type": "object", "properties": props, "required": list(props)}


#: JSON schemas of our topics (``{n}``: platoon size); other tools and tests rely on these.
def topic_schemas(n: int) -> dict[str, tuple[str, dict]]:
    num = {"type": "number"}
    return {
        "state": (
            "cosim.UavState",
            _object({"t": num, "eta": _vec(6), "eta_dot": _vec(6), "eta_ddot": _vec(6), "tau_dist": _vec(6)}),
        ),
        "control": (
            "cosim.UavControl",
            _object({"t": num, "tau": _vec(6), "gamma": num, "tau_hat": _vec(6), "w_hat_norm": num}),
        ),
        "error": (
            "cosim.UavError",
            _object(
                {
                    "t": num,
                    "delta": _vec(6),
                    "lower": _vec(6),
                    "upper": _vec(6),
                    "s": _vec(6),
                    "zeta": _vec(6),
                    "eps": _vec(6),
                    "breach": {"type": "boolean"},
                }
            ),
        ),
        "links": (
            "cosim.PlatoonLinks",
            _object(
                {
                    "t": num,
                    "distance": _vec(n),
                    "link_up": {"type": "array", "items": {"type": "boolean"}, "minItems": n, "maxItems": n},
                    "min_distance": num,
                }
            ),
        ),
    }


def _tolist(x):
    if isinstance(x, np.ndarray):  # a non-contiguous view
        return x.tolist()
    raise TypeError(f"cannot log a {type(x).__name__}")


def _ts(t: float) -> fm.Timestamp:
    from . import foxglove_messages as fm

    ns = int(round(t * 1e9))
    return fm.Timestamp(seconds=ns // 1_000_000_000, nanos=ns % 1_000_000_000)


def _color(rgba) -> fm.Color:
    from . import foxglove_messages as fm

    return fm.Color(r=float(rgba[0]), g=float(rgba[1]), b=float(rgba[2]), a=float(rgba[3]))


def _pose(xyz, R=None) -> fm.Pose:
    from . import foxglove_messages as fm

    if R is None:
        q = (0.0, 0.0, 0.0, 1.0)
    else:  # Pinocchio's quaternion of a rotation matrix (scipy's Rotation costs 0.24 s of start-up)
        import pinocchio as pin

        pq = pin.Quaternion(np.asarray(R, dtype=float))
        q = (pq.x, pq.y, pq.z, pq.w)
    return fm.Pose(
        position=fm.Vector3(x=float(xyz[0]), y=float(xyz[1]), z=float(xyz[2])),
        orientation=fm.Quaternion(x=float(q[0]), y=float(q[1]), z=float(q[2]), w=float(q[3])),
    )


def airframe_entity(i: int, airframe: Airframe, t0: float, safety_distance: float) -> fm.SceneEntity:
    """The URDF visuals of UAV ``i`` in its body frame ``uav{i}`` (frame-locked, so it moves with /tf)."""
    from . import foxglove_messages as fm

    e = fm.SceneEntity(timestamp=_ts(t0), frame_id=f"uav{i}", id=f"uav{i}", frame_locked=True)
    for v in airframe.visuals:
        pose = _pose(v.pose.xyz, v.pose.R)
        if v.shape == "box":
            e.cubes.append(
                fm.CubePrimitive(
                    pose=pose, size=fm.Vector3(x=v.size[0], y=v.size[1], z=v.size[2]), color=_color(v.rgba)
                )
            )
        elif v.shape == "cylinder":
            d = 2 * v.size[0]
            e.cylinders.append(
                fm.CylinderPrimitive(
                    pose=pose, size=fm.Vector3(x=d, y=d, z=v.size[1]), bottom_scale=1, top_scale=1, color=_color(v.rgba)
                )
            )
        elif v.shape == "sphere":
            d = 2 * v.size[0]
            e.spheres.append(fm.SpherePrimitive(pose=pose, size=fm.Vector3(x=d, y=d, z=d), color=_color(v.rgba)))
    # safety sphere: two UAVs collide when their spheres of diameter kappa_a touch
    e.spheres.append(
        fm.SpherePrimitive(
            pose=_pose((0, 0, 0)),
            size=fm.Vector3(x=safety_distance, y=safety_distance, z=safety_distance),
            color=fm.Color(r=1, g=0.2, b=0.2, a=0.3),
        )
    )
    return e


def mesh_entity(i: int, airframe: Airframe, t0: float) -> fm.SceneEntity | None:
    """The mesh visuals of UAV ``i`` (``foxglove.ModelPrimitive`` with the file's bytes and media type),
    frame-locked to ``uav{i}``; None when it has none. Written once, on ``/airframes``: a mesh can be
    large (the Crazyflie's is 0.5 MB), and ``/scene`` repeats every airframe in every message."""
    from . import foxglove_messages as fm

    models = [
        fm.ModelPrimitive(
            pose=_pose(v.pose.xyz, v.pose.R),
            scale=fm.Vector3(x=v.size[0], y=v.size[1], z=v.size[2]),
            color=_color(v.rgba),
            override_color=False,
            media_type=v.media_type,
            data=v.mesh.read_bytes(),
        )
        for v in airframe.visuals
        if v.shape == "mesh" and v.mesh is not None
    ]
    if not models:
        return None
    return fm.SceneEntity(timestamp=_ts(t0), frame_id=f"uav{i}", id=f"uav{i}/mesh", frame_locked=True, models=models)


#: ROS 2 ``std_msgs/msg/String`` (schema encoding ``ros2msg``), what Foxglove's URDF layer subscribes to
ROS2_STRING = ("std_msgs/msg/String", "string data")


def cdr_string(text: str) -> bytes:
    """A ``std_msgs/msg/String`` in CDR (little endian): encapsulation header, uint32 length with the
    terminating NUL, the UTF-8 bytes, NUL."""
    data = text.encode("utf-8") + b"\0"
    return b"\x00\x01\x00\x00" + len(data).to_bytes(4, "little") + data


def link_color(d: float, up: bool, safety: float, rng: float) -> fm.Color:
    """Green with a wide margin to both limits, through yellow, to red at the limit; grey when down."""
    from . import foxglove_messages as fm

    if not up:
        return fm.Color(r=0.5, g=0.5, b=0.5, a=0.8)
    margin = min(d - safety, rng - d) / max(1e-9, 0.5 * (rng - safety))
    m = float(np.clip(margin, 0.0, 1.0))
    return fm.Color(r=min(1.0, 2 * (1 - m)), g=min(1.0, 2 * m), b=0.0, a=1.0)


#: message fields that are one number (from a size-1 output) or a flag (any entry set)
_SCALAR = {"gamma", "w_hat_norm"}


def _message(t: float, out, fields: list[str]) -> dict:
    """One JSON message of ``fields`` (``t`` first) from a component's outputs in our names."""
    msg: dict = {"t": t}
    for k in fields[1:]:
        x = out[k]
        msg[k] = float(x[0]) if k in _SCALAR else bool(x.max() > 0.5) if k == "breach" else x
    return msg


def _batch_fields(buffer: np.ndarray, out, fields: list[str]) -> list[tuple[str, Field]]:
    """:func:`_message`'s message as a :class:`JsonBatch` reads it from ``buffer`` (the outputs are
    views of it; ValueError if one is not)."""
    at = lambda x: positions(buffer, x)  # noqa: E731
    return [("t", TIME)] + [
        (
            k,
            Numbers(at(out[k][:1]), True)
            if k in _SCALAR
            else Flags([at(out[k])], True)
            if k == "breach"
            else Numbers(at(out[k])),
        )
        for k in fields[1:]
    ]


class McapLogger:
    """Observer writing the topic contract; ``every`` = the scenario's ``log.log_every``."""

    def __init__(
        self,
        path: str | Path,
        platoon: Platoon,
        monitor: Monitor,
        *,
        every: int,
        scene_every: int,
        safety_distance: float,
        comm_range: float,
        scenario_toml: str = "",
        attachments: dict[str, bytes] | None = None,
        metadata: dict[str, str] | Callable[[], dict[str, str]] | None = None,
        run_info: dict[str, str] | None = None,
        live: LiveServer | None = None,
        extra_metrics: Callable[[], dict] | None = None,
        views: PlatoonViews | None = None,
        own_process: bool = True,
        scale: SceneScale | None = None,
    ):
        self.path = Path(path)
        self.platoon, self.monitor = platoon, monitor
        self.n = platoon.n
        self.airframes: list[Airframe] = [v.airframe for v in platoon.vehicles]
        self.every, self.scene_every = every, scene_every
        self.safety, self.range = safety_distance, comm_range
        self.scenario_toml = scenario_toml
        self.attachments = attachments or {}
        #: the log's "versions" metadata, or what gives it, called where the log is written, at its start
        #: (in the log's process: the versions of the libraries looked up while the run readies the rest)
        self.metadata = metadata or {}
        self.run_info = run_info or {}  # command line, commit, wall-clock facts: metadata, never messages
        self.views = views  # the UAVs' outputs in our names (replaced components included); None: ours
        self.live = live  # the same channels and messages, served to Foxglove while the run goes
        self.extra_metrics = extra_metrics  # more metrics for the log's metadata (real-time pacing)
        self._events_written = 0
        self._started = False  # start() opened the file and its writer; finish() closes them once
        self.own_process = own_process  # False: always written in the run's process
        #: the sizes the scene and the layout's 3D view are drawn at (the log's ``scene`` metadata)
        self.scale = scale or scene_scale(np.zeros((self.n, 3)), self.airframes)
        self._proc: LogProcess | None = None  # the process writing the log, when not this one
        self._part = False  # compiled_part() handed its points off in a compiled run
        self._events_at_return = 0  # the monitor's events at the compiled run's last return to Python
        self.writer = ""  # where the log is written: "process", or "this process (<why>)"
        #: once finished, the log's topics and each JSON topic's schema fields, as
        #: :func:`~cosim.platoon.review.logread.log_channels` and ``log_fields`` read them from the file
        self.written: tuple[set[str], dict[str, set[str]]] | None = None

    # --- channels -----------------------------------------------------------------------------------
    def _channel(
        self, topic: str, message_encoding: str, schema_name: str, schema_encoding: str, schema_data: bytes
    ) -> int:
        """One channel of the log, and the same one on the live server."""
        ch = self._writer.channel(topic, message_encoding, schema_name, schema_encoding, schema_data)
        self._topics.add(topic)
        self._logs.append(self._writer.logger(ch))
        if self.live is not None:
            self.live.channel(ch, topic, message_encoding, schema_name, schema_encoding, schema_data)
        return ch

    def _proto_channel(self, topic: str, cls) -> int:
        from . import foxglove_messages as fm

        fds = fm.build_file_descriptor_set(cls)
        return self._channel(topic, "protobuf", cls.DESCRIPTOR.full_name, "protobuf", fds.SerializeToString())

    def _json_channel(self, topic: str, name: str, schema: dict) -> int:
        self._schema_fields[topic] = set(schema.get("properties", {}))
        return self._channel(topic, "json", name, "jsonschema", json.dumps(schema).encode())

    def _reads(self, system: System) -> tuple[np.ndarray | None, list[np.ndarray]]:
        """The output buffer and every array the log's messages read (text outputs: none)."""
        v = self.views
        rows = [c.outputs for c in system.components.values()]
        if v is not None:
            rows += [*v.plants, *v.controllers, v.network]
        reads = [a for r in rows for a in r.values()]
        if any(c.text_outputs for c in system.components.values()) or not reads:
            return None, reads
        return reads[0].base, reads

    def start(self, system: System, t0: float, h: float, n_steps: int) -> None:
        self._atomic = AtomicFile(self.path)  # written as <name>.<pid>.partial, renamed when finished
        buffer, reads = self._reads(system)
        why = (
            "live view"
            if self.live is not None
            else "own_process=False"
            if not self.own_process
            else "the monitor is not started before the log"
            if not self.monitor.started
            else unsafe_reason(buffer, reads)
        )
        if why is not None or buffer is None:
            self.writer = f"this process ({why})"
            self._start_here(system, t0)
            return
        # written by a forked process from snapshots of the output buffer at the logged points
        # (cosim/core/log_process.py); the monitor stays in this process, and its events go with them
        self.writer = "process"
        self._proc = LogProcess(
            buffer,
            str(self.path),
            start=self._open_here,
            begin=lambda: self._begin_here(system, t0),
            point=lambda k, t, events: self._point_there(k, t, system, events),
            finish=self._finish_there,
        )
        self._events_sent = 0
        self._started = True

    def ready(self) -> None:
        """Before the run's first step: the log's process has opened its file and written the log's
        header, or why not is raised (it started at :meth:`start`, while the run readied the rest)."""
        if self._proc is not None and self._started:
            try:
                self._proc.wait_started()
            except LogProcessError:
                self._started = False  # nothing was written: nothing to finish
                raise

    #: where its compiled part hands the points off, its :meth:`resume` runs at every return of the
    #: compiled run to Python (cosim/core/compiled_run.py), after the monitor's
    resume_at_every_return = True

    def compiled_part(self) -> Any:
        """:meth:`observe`'s hand-off to the log's process as a part of a compiled run of steps
        (:meth:`~cosim.core.log_process.LogProcess.snapshot_part`: the snapshots taken in compiled code, the
        points sent at the returns to Python by :meth:`resume`); None where this process writes the log."""
        if self._proc is None:
            return None
        self._events_at_return = len(self.monitor.events)
        self._part = True
        return self._proc.snapshot_part(self.every)

    def resume(self, k: int, t: float, system: System) -> None:
        """At a return of the compiled run to Python at point ``k``: the points its part took since the
        last, to the log's process (:meth:`_send_part_points`)."""
        self._send_part_points(k)

    def _send_part_points(self, k: int | None) -> None:
        """The points the compiled part took since the last return, each with the events :meth:`observe`
        would have sent with it: an event goes with the first logged point at or after its own. Events are
        made at the returns to Python only (the monitor's :meth:`~Monitor.resume` before this, observers
        after it) and at the end: those made before this return go with the first of these points, those
        of this return (at point ``k``) with its last if that is ``k``, else with a later point (``k``
        None: the end, where they go with the log's finish)."""
        assert self._proc is not None
        events = self.monitor.events
        before, now = self._events_at_return, len(events)
        points = []
        for kh, th, slot in self._proc.part_heads():
            upto = now if kh == k else before
            new = None
            if upto > self._events_sent:
                new, self._events_sent = events[self._events_sent : upto], upto
            points.append((kh, th, slot, new))
        self._proc.part_points(points)
        self._events_at_return = now

    def _new_events(self) -> list[Event] | None:
        """The monitor's events (a pacer's overruns among them) not yet sent to the log's process."""
        events = self.monitor.events
        if len(events) == self._events_sent:  # nearly every point: nothing to send
            return None
        new = events[self._events_sent :]
        self._events_sent = len(events)
        return new

    def _point_there(self, k: int, t: float, system: System, events: list[Event] | None) -> None:
        """In the log's process, at a logged point: the run's monitor's new events, then the log's observe."""
        if events:
            self.monitor.events.extend(events)
        self._observe_here(k, t, system)

    def _start_here(self, system: System, t0: float) -> None:
        self._open_here()
        self._begin_here(system, t0)

    def _open_here(self) -> None:
        """The log's file opened (where a bad path fails)."""
        self._file = self._atomic.open()

    def _begin_here(self, system: System, t0: float) -> None:
        """The log's writer, channels and first messages, in the open file."""
        from . import foxglove_messages as fm

        if callable(self.metadata):
            self.metadata = self.metadata()
        self._writer = McapWriter(self._file)
        self._topics: set[str] = set()
        self._schema_fields: dict[str, set[str]] = {}
        self._logs: list[Callable[[bytes, int], None]] = []  # by channel id: its log(data, log_time_ns)
        self._started = True
        self._ch_tf = self._proto_channel("/tf", fm.FrameTransforms)
        self._ch_scene = self._proto_channel("/scene", fm.SceneUpdate)
        self._ch_events = self._proto_channel("/events", fm.Log)
        schemas = topic_schemas(self.n)
        v = self.views
        self._plants = v.plants if v else [c.outputs for c in self.platoon.plants]
        self._ctrls = v.controllers if v else [c.outputs for c in self.platoon.controllers]
        net = v.network if v else self.platoon.network.outputs
        # per UAV, the fields its components publish (a foreign controller has no zeta, tau_hat, ...)
        have = {"state": self._plants, "control": self._ctrls, "error": self._ctrls}
        self._fields = {}
        self._ch = {}
        for i in range(1, self.n + 1):
            for kind in ("state", "control", "error"):
                name, schema = schemas[kind]
                out = have[kind][i - 1]
                fields = [k for k in schema["properties"] if k == "t" or k in out]
                self._fields[(i, kind)] = fields
                if len(fields) < len(schema["properties"]):
                    schema = {**schema, "properties": {k: schema["properties"][k] for k in fields}, "required": fields}
                self._ch[(i, kind)] = self._json_channel(f"/uav{i}/{kind}", name, schema)
        self._ch_links = self._json_channel("/platoon/links", *schemas["links"])
        self._ch_urdf = [
            self._channel(f"/uav{i}/robot_description", "cdr", ROS2_STRING[0], "ros2msg", ROS2_STRING[1].encode())
            for i in range(1, self.n + 1)
        ]
        self._dist = [net[f"distance_{i}"] for i in range(1, self.n + 1)]
        self._up = [net[f"link_up_{i}"] for i in range(1, self.n + 1)]
        self._frames = [airframe_entity(i, a, t0, self.safety) for i, a in enumerate(self.airframes, start=1)]
        self._tf = fm.FrameTransforms()
        for i, a in enumerate(self.airframes, start=1):
            self._tf.transforms.append(fm.FrameTransform(parent_frame_id="world", child_frame_id=f"uav{i}"))
            # the URDF layer's root frame (frame prefix uav{i}/) hangs below the body frame
            self._tf.transforms.append(
                fm.FrameTransform(
                    parent_frame_id=f"uav{i}",
                    child_frame_id=f"uav{i}/{a.root}",
                    translation=fm.Vector3(x=0.0, y=0.0, z=0.0),
                    rotation=fm.Quaternion(x=0.0, y=0.0, z=0.0, w=1.0),
                )
            )
        for ch, a in zip(self._ch_urdf, self.airframes):  # once: latched for live clients that join later
            self._put(ch, t0, cdr_string(self_contained_description(a)), latch=True)
        meshes = [m for i, a in enumerate(self.airframes, start=1) if (m := mesh_entity(i, a, t0)) is not None]
        if meshes:  # once, latched: the airframes' meshes (they move with /tf)
            self._put(
                self._proto_channel("/airframes", fm.SceneUpdate),
                t0,
                fm.SceneUpdate(entities=meshes).SerializeToString(),
                latch=True,
            )
        # every component's outputs, ours or an FMU's, under /components/{name}
        self._components = ComponentChannels(system, self._json_channel, self._put)
        self._batch = self._json_batch(system)
        self._t_last = t0
        if self.live is not None:
            self.live.time(int(round(t0 * 1e9)))
            self.live.ready()

    def _json_batch(self, system: System) -> JsonBatch | None:
        """The JSON messages of a logged point that read the one output buffer (in the log's process,
        all of them) in one :class:`JsonBatch`, or None if there is no such buffer. Sets ``_in_batch``:
        per ``(uav, kind)`` and ``"links"``, its message in the batch or None (encoded alone)."""
        buffer, _ = self._reads(system)
        if buffer is None or buffer.dtype != np.float64 or buffer.ndim != 1 or not buffer.flags.c_contiguous:
            return None
        batch = JsonBatch(buffer, n_extra=1)

        def add(fields: Callable[[], list]) -> int | None:
            try:
                return batch.message(fields())
            except ValueError:  # an output outside the buffer (a value a view computes)
                return None

        kinds = {"state": self._plants, "control": self._ctrls, "error": self._ctrls}
        self._in_batch: dict = {
            (i, kind): add(lambda: _batch_fields(buffer, kinds[kind][i - 1], self._fields[(i, kind)]))
            for i in range(1, self.n + 1)
            for kind in ("state", "control", "error")
        }
        self._in_batch["links"] = add(
            lambda: [
                ("t", TIME),
                ("distance", Numbers(np.concatenate([positions(buffer, d[:1]) for d in self._dist]))),
                ("link_up", Flags([positions(buffer, u[:1]) for u in self._up])),
                ("min_distance", Extra(0)),
            ]
        )
        self._components.join(batch)
        return batch

    def _put(self, channel: int, t: float, data: bytes, latch: bool = False) -> None:
        ns = int(round(t * 1e9))
        self._logs[channel](data, ns)
        if self.live is not None:
            self.live.log(channel, data, ns, latch)

    def _flush_events(self) -> None:
        events = self.monitor.events
        for ev in events[self._events_written :]:
            self.write_event(ev)
        self._events_written = len(events)

    def write_event(self, ev: Event) -> None:
        from . import foxglove_messages as fm

        log = fm.Log(
            timestamp=_ts(ev.t),
            level=fm.Log.Level.Value(ev.level),
            message=ev.message,
            name=ev.kind,
            file=f"uav{ev.uav}" if ev.uav else "platoon",
            line=0,
        )
        self._put(self._ch_events, ev.t, log.SerializeToString())

    def _put_all(self, t: float, messages: list[tuple[int, bytes]]) -> None:
        """``(channel, data)`` messages at ``t``, in order (one logged point's)."""
        ns = int(round(t * 1e9))
        self._writer.log_many(messages, ns)
        if self.live is not None:
            for ch, data in messages:
                self.live.log(ch, data, ns, False)

    def _json_message(self, key: tuple[int, str], t: float, out, encoded: list[bytes] | None) -> tuple[int, bytes]:
        """UAV ``key[0]``'s message of kind ``key[1]`` from ``out``: the batch's where it has it."""
        j = None if encoded is None else self._in_batch[key]
        if j is not None and encoded is not None:
            return self._ch[key], encoded[j]
        msg = _message(t, out, self._fields[key])
        return self._ch[key], orjson.dumps(msg, option=orjson.OPT_SERIALIZE_NUMPY, default=_tolist)

    def _tf_and_states(self, t: float, encoded: list[bytes] | None = None) -> list[tuple[int, bytes]]:
        """Each UAV's state, then ``/tf``; ``encoded``: the batch's messages at ``t``."""
        tf = self._tf
        ts = _ts(t)
        out = []
        for i, p in enumerate(self._plants):  # the message is built once; its fields are updated in place
            body, root = tf.transforms[2 * i], tf.transforms[2 * i + 1]
            pos, q = p["position"], p["quaternion"]
            body.timestamp.CopyFrom(ts)
            root.timestamp.CopyFrom(ts)
            tr, rot = body.translation, body.rotation
            tr.x, tr.y, tr.z = float(pos[0]), float(pos[1]), float(pos[2])
            rot.x, rot.y, rot.z, rot.w = float(q[0]), float(q[1]), float(q[2]), float(q[3])
            out.append(self._json_message((i + 1, "state"), t, p, encoded))
        out.append((self._ch_tf, tf.SerializeToString()))
        return out

    def observe(self, k: int, t: float, system: System) -> None:
        if self._proc is not None:  # the log's process observes this point, from a snapshot of the buffer
            self._proc.point(k, t, self._new_events())
            return
        self._observe_here(k, t, system)

    def _observe_here(self, k: int, t: float, system: System) -> None:
        if self.live is not None:
            self.live.time(int(round(t * 1e9)))
        self._flush_events()
        dist = [float(d[0]) for d in self._dist]
        up = [bool(u[0] > 0.5) for u in self._up]
        min_distance = min(dist[1:]) if self.n > 1 else dist[0]
        # the JSON messages that read the output buffer all at once (the same bytes as one by one)
        encoded = None if self._batch is None else self._batch.encode(t, (min_distance,))
        messages = self._tf_and_states(t, encoded) + self._components.messages(t, encoded)
        for i, c in enumerate(self._ctrls, start=1):
            messages.append(self._json_message((i, "control"), t, c, encoded))
            messages.append(self._json_message((i, "error"), t, c, encoded))
        j = None if encoded is None else self._in_batch["links"]
        if j is not None and encoded is not None:
            messages.append((self._ch_links, encoded[j]))
        else:
            links = {"t": t, "distance": dist, "link_up": up, "min_distance": min_distance}
            messages.append((self._ch_links, orjson.dumps(links)))
        self._put_all(t, messages)
        self._t_last = t
        if (k // self.every) % max(1, self.scene_every // self.every) == 0:
            self._write_scene(t, dist, up)

    def _write_scene(self, t: float, dist: list[float], up: list[bool]) -> None:
        """Every airframe and the links: the latest ``/scene`` message always holds the whole scene."""
        from . import foxglove_messages as fm

        e = fm.SceneEntity(timestamp=_ts(t), frame_id="world", id="links", lifetime=fm.Duration(seconds=0, nanos=0))
        for i in range(1, self.n):
            a, b = self._plants[i - 1]["position"], self._plants[i]["position"]
            e.lines.append(
                fm.LinePrimitive(
                    type=fm.LinePrimitive.Type.LINE_LIST,
                    thickness=0.1 * self.scale.body,  # a tenth of a vehicle's half-span
                    scale_invariant=False,
                    points=[fm.Point3(x=a[0], y=a[1], z=a[2]), fm.Point3(x=b[0], y=b[1], z=b[2])],
                    color=link_color(dist[i], up[i], self.safety, self.range),
                )
            )
        for f in self._frames:  # built once (the geometry never changes), stamped per message
            f.timestamp.CopyFrom(_ts(t))
        self._put(self._ch_scene, t, fm.SceneUpdate(entities=self._frames + [e]).SerializeToString())

    def finish(self, result: RunResult) -> None:
        if not self._started:
            return
        extra = {} if self.extra_metrics is None else self.extra_metrics()
        run = {**self.run_info, **run_metadata(result), "log_writer": self.writer}
        if self._proc is not None:  # the monitor (finished before the log) gives its end's events and metrics
            self._started = False
            if self._part:  # the points its compiled part took since the last return, first
                self._part = False
                self._send_part_points(None)
            ended = (result.status, result.t_end, self._new_events(), self._metrics_entry(extra), run)
            error, self.written = self._proc.finish(ended)
            if error:
                raise LogProcessError(f"{self.path}: {error}")
            return
        self._finish_here(result.status, result.t_end, self._metrics_entry(extra), run)

    def _metrics_entry(self, extra: dict) -> dict[str, str]:
        try:
            metrics = self.monitor.metrics()
            metrics.update(extra)
            return {"json": json.dumps(metrics, default=str)}
        except Exception as exc:  # metrics of a run that failed before its first point
            return {"error": str(exc)}

    def _finish_there(self, ended) -> tuple[str | None, tuple[set[str], dict[str, set[str]]] | None]:
        """In the log's process: the monitor's last events, then the log's finish; the log's failure, if
        it failed, for the run's process to raise, and what it wrote (:attr:`written`)."""
        status, t_end, events, metrics, run = ended
        if events:
            self.monitor.events.extend(events)
        try:
            self._finish_here(status, t_end, metrics, run)
        except Exception as exc:  # the file failed: the run's process raises it
            return f"{type(exc).__name__}: {exc}", None
        return None, self.written

    def _finish_here(self, status: str, t_end: float, metrics: dict[str, str], run: dict[str, str]) -> None:
        try:
            final = all(np.isfinite(p[q]).all() for p in self._plants for q in ("eta", "eta_dot", "eta_ddot"))
            if status == "ok" and t_end > self._t_last and final:
                # the state at t_stop (or where the run ended)
                self._put_all(t_end, self._tf_and_states(t_end) + self._components.messages(t_end))
            self._flush_events()
            w = self._writer
            w.metadata("scenario", {"toml": self.scenario_toml})
            w.metadata("metrics", metrics)
            w.metadata("versions", dict(self.metadata) if isinstance(self.metadata, dict) else self.metadata())
            w.metadata("run", run)
            w.metadata("scene", self.scale.metadata())
            for name, data in self.attachments.items():
                w.attachment(name, "application/xml" if name.endswith(".urdf") else "application/toml", data)
            w.finish()
            self._file.close()
            self._atomic.commit()
            self.written = (self._topics, self._schema_fields)
        finally:
            if not self._file.closed:  # finishing failed (a full disk): the partial file stays for recover
                self._file.close()
            self._started = False

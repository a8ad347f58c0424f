"""Reading a run back from its MCAP log alone (no simulation objects): what report, compare,
layout and plot use. A file that is not a readable MCAP log is one :class:`LogError` line."""

from __future__ import annotations

import json
import re
import tomllib
from collections import defaultdict
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import LogError

MAGIC = b"\x89MCAP0\r\n"
PLATOON_TOPICS = ("state", "control", "error")


def _open(path: str | Path):
    path = Path(path)
    if not path.is_file():
        raise LogError(f"{path}: no such file")
    with open(path, "rb") as f:
        head = f.read(len(MAGIC))
    if head != MAGIC:
        raise LogError(f"{path}: not an MCAP file (it does not start with the MCAP magic bytes)")
    return path


def log_schemas(path: str | Path) -> dict[str, dict]:
    """Per JSON topic, its JSON schema (a schema that is not JSON is left out)."""
    from mcap.reader import make_reader

    path = _open(path)
    with open(path, "rb") as f:
        summary = make_reader(f).get_summary()
    out: dict[str, dict] = {}
    channels = summary.channels.values() if summary is not None else ()
    schemas = summary.schemas if summary is not None else {}
    for c in channels:
        schema = schemas.get(c.schema_id)
        if schema is not None and schema.encoding == "jsonschema":
            try:
                out[c.topic] = json.loads(schema.data)
            except ValueError:
                continue
    return out


def log_fields(path: str | Path) -> dict[str, set[str]]:
    """Per JSON topic, the fields its schema declares (``properties``): what a plot of it can show."""
    return {topic: set(schema.get("properties", {})) for topic, schema in log_schemas(path).items()}


def log_metadata(path: str | Path) -> dict[str, dict[str, str]]:
    """The log's metadata records by name."""
    from mcap.reader import make_reader

    path = _open(path)
    with open(path, "rb") as f:
        return {m.name: dict(m.metadata) for m in make_reader(f).iter_metadata()}


def log_channels(path: str | Path) -> tuple[set[str], int]:
    """The topics of a log and its number of UAVs (from ``/uav{i}/...`` topics)."""
    from mcap.reader import make_reader

    path = _open(path)
    try:
        with open(path, "rb") as f:
            summary = make_reader(f).get_summary()
            if summary is None:
                raise LogError(f"{path}: the MCAP file has no summary (was the run killed? try `cosim recover`)")
            topics = {c.topic for c in summary.channels.values()}
    except LogError:
        raise
    except Exception as exc:
        raise LogError(f"{path}: not a readable MCAP log: {type(exc).__name__}: {exc}") from None
    return topics, uav_count(topics)


def uav_count(topics: set[str]) -> int:
    """The number of UAVs of a log with ``topics`` (the largest ``i`` of its ``/uav{i}/...`` topics)."""
    return max([int(m.group(1)) for t in topics if (m := re.match(r"^/uav(\d+)/", t))] or [0])


@dataclass
class RunLog:
    """A run as logged. Arrays are (n, K, 6) per UAV and time point unless stated; a topic the log
    lacks leaves its arrays ``None`` and is named in ``missing``."""

    path: Path
    n: int
    topics: set[str]
    metrics: dict
    scenario: dict
    messages: dict[str, list[dict]] = field(repr=False, default_factory=dict)
    missing: list[str] = field(default_factory=list)

    def series(self, kind: str, key: str) -> tuple[np.ndarray, np.ndarray] | None:
        """``(t (K,), values (n, K, ...))`` of ``/uav{i}/{kind}.{key}`` for every UAV, or None.

        A UAV whose messages lack ``key`` (a foreign controller publishes no ``tau_hat``) gets NaN
        rows; None when no UAV has it."""
        if self.n == 0 or any(f"/uav{i}/{kind}" not in self.topics for i in range(1, self.n + 1)):
            return None
        msgs = [self.messages.get(f"/uav{i}/{kind}", []) for i in range(1, self.n + 1)]
        k = min(len(m) for m in msgs)
        if k == 0:
            return None
        have = [key in mm[0] for mm in msgs]
        if not any(have):
            return None
        t = np.array([m["t"] for m in msgs[0][:k]])
        shape = np.shape(msgs[have.index(True)][0][key])
        return t, np.array(
            [[m[key] for m in mm[:k]] if h else np.full((k, *shape), np.nan) for mm, h in zip(msgs, have)], dtype=float
        )

    def lacking(self, kind: str, key: str) -> list[int]:
        """The UAVs (1-based) whose ``/uav{i}/{kind}`` messages have no ``key``."""
        return [i for i in range(1, self.n + 1) if (m := self.messages.get(f"/uav{i}/{kind}")) and key not in m[0]]

    def links(self) -> tuple[np.ndarray, np.ndarray] | None:
        """``(t (K,), distance (K, n))`` from ``/platoon/links``."""
        msgs = self.messages.get("/platoon/links")
        if not msgs:
            return None
        return np.array([m["t"] for m in msgs]), np.array([m["distance"] for m in msgs], dtype=float)

    @property
    def label(self) -> str:
        return str(self.metrics.get("preset") or self.path.stem)

    def scenario_value(self, section: str, key: str, default=None):
        return (self.scenario.get(section) or {}).get(key, default)


def read_log(path: str | Path) -> RunLog:
    """Every JSON topic of a log, its metrics and its scenario (from the metadata)."""
    from mcap.reader import make_reader

    topics, n = log_channels(path)
    path = Path(path)
    msgs: dict[str, list[dict]] = defaultdict(list)
    try:
        with open(path, "rb") as f:
            reader = make_reader(f)
            for _, channel, message in reader.iter_messages():
                if channel.message_encoding == "json":
                    msgs[channel.topic].append(json.loads(message.data))
            meta = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
    except Exception as exc:
        raise LogError(f"{path}: not a readable MCAP log: {type(exc).__name__}: {exc}") from None
    try:
        metrics = json.loads(meta.get("metrics", {}).get("json", "{}") or "{}")
    except json.JSONDecodeError:
        metrics = {}
    try:
        scenario = tomllib.loads(meta.get("scenario", {}).get("toml", "") or "")
    except tomllib.TOMLDecodeError:
        scenario = {}
    missing = [f"/uav{{i}}/{k}" for k in PLATOON_TOPICS if n == 0 or f"/uav1/{k}" not in topics]
    if "/platoon/links" not in topics:
        missing.append("/platoon/links")
    if not metrics:
        missing.append("metadata 'metrics'")
    return RunLog(path, n, topics, metrics, scenario, dict(msgs), missing)

"""A Foxglove layout made for one log: a series per UAV that the log has, separate plots for
quantities of different scale, the position and attitude funnels, the 3D view with each UAV's URDF.

``cosim layout LOG.mcap -o layout.json`` writes it; ``cosim run`` writes one next to every log.
Import it in Foxglove with Layout menu, *Import from file*.
"""

from __future__ import annotations

import json
from pathlib import Path

from ...core.outputs import write_atomic
from ...vehicle.eta import AXES
from .logread import log_channels, log_fields, uav_count

UNITS = ("m", "m", "m", "rad", "rad", "rad")


def _series(topic: str, field: str, label: str) -> dict:
    return {"value": f"{topic}.{field}", "enabled": True, "timestampMethod": "receiveTime", "label": label}


def _holds(fields: dict[str, set[str]] | None, topic: str, field: str) -> bool:
    """The topic's schema declares the field (``tau_hat[0]``: ``tau_hat``); no schemas given: yes."""
    return fields is None or topic not in fields or field.split("[", 1)[0] in fields[topic]


def _plot(title: str, paths: list[dict]) -> dict:
    return {
        "title": title,
        "paths": paths,
        "showLegend": True,
        "legendDisplay": "floating",
        "xAxisVal": "timestamp",
        "isSynced": True,
    }


def layout_for(topics: set[str], n: int, fields: dict[str, set[str]] | None = None) -> dict:
    """The layout of a log with these ``topics`` and ``n`` UAVs: only paths on topics that exist, and
    (``fields``: each JSON topic's schema fields) on fields those topics hold (a foreign controller
    publishes no ``gamma``: no empty series for it)."""
    uavs = range(1, n + 1)
    cfg: dict[str, dict] = {}
    layers = {"grid": {"layerId": "foxglove.Grid", "visible": True, "frameId": "world", "size": 20, "divisions": 20}}
    for i in uavs:
        if f"/uav{i}/robot_description" in topics:
            layers[f"urdf-uav{i}"] = {
                "layerId": "foxglove.Urdf",
                "instanceId": f"urdf-uav{i}",
                "visible": True,
                "label": f"UAV {i}",
                "sourceType": "topic",
                "topic": f"/uav{i}/robot_description",
                "framePrefix": f"uav{i}/",
                "displayMode": "auto",
            }
    cfg["3D!platoon"] = {
        "followMode": "follow-none",
        "followTf": "world",
        "topics": {t: {"visible": True} for t in ("/scene",) if t in topics},
        "layers": layers,
        "cameraState": {
            "distance": 12 + 2 * n,
            "targetOffset": [2.0 * (n - 1) / 2, 0, 0],
            "phi": 60,
            "thetaOffset": 45,
        },
    }
    error = [i for i in uavs if f"/uav{i}/error" in topics]
    for j, (axis, unit) in enumerate(zip(AXES, UNITS)):
        paths = [_series(f"/uav{i}/error", f"delta[{j}]", f"UAV {i}") for i in error]
        if error:  # the enforced funnel is the same for every UAV (one controller parameter set)
            paths += [
                _series(f"/uav{error[0]}/error", f"lower[{j}]", "funnel lower"),
                _series(f"/uav{error[0]}/error", f"upper[{j}]", "funnel upper"),
            ]
        if paths:
            cfg[f"Plot!delta_{axis}"] = _plot(f"delta_{axis} [{unit}] in its funnel", paths)
    control = [i for i in uavs if f"/uav{i}/control" in topics]
    state = [i for i in uavs if f"/uav{i}/state" in topics]
    if control:
        cfg["Plot!gamma"] = _plot(
            "Gamma(t) (eq. 25)", [_series(f"/uav{i}/control", "gamma", f"UAV {i}") for i in control]
        )
        cfg["Plot!w_hat"] = _plot("|W_hat|", [_series(f"/uav{i}/control", "w_hat_norm", f"UAV {i}") for i in control])
        cfg["Plot!tau_z"] = _plot("tau_z [N]", [_series(f"/uav{i}/control", "tau[2]", f"UAV {i}") for i in control])
        paths = [_series(f"/uav{i}/control", "tau_hat[0]", f"tau_hat UAV {i}") for i in control]
        if state:
            paths.append(_series(f"/uav{state[0]}/state", "tau_dist[0]", "true tau_dist"))
        cfg["Plot!tau_hat_x"] = _plot("tau_hat_x against the true disturbance [N]", paths)
    if "/platoon/links" in topics and n > 1:
        cfg["Plot!distances"] = _plot(
            "neighbour distance [m]",
            [_series("/platoon/links", f"distance[{i}]", f"UAV {i}-{i + 1}") for i in range(1, n)],
        )
    if "/events" in topics:
        cfg["RosOut!events"] = {"topicToRender": "/events", "searchTerms": [], "minLogLevel": 1}
    for key in [k for k in cfg if k.startswith("Plot!")]:  # only series the log's schemas hold
        kept = [p for p in cfg[key]["paths"] if _holds(fields, *p["value"].rsplit(".", 1))]
        if kept and any(not p["label"].startswith(("funnel", "true")) for p in kept):
            cfg[key]["paths"] = kept
        else:
            del cfg[key]
    plots = [k for k in cfg if k.startswith("Plot!")]
    columns = [plots[i::3] for i in range(3)]

    def stack(ids: list[str], direction: str = "column"):
        if not ids:
            return None
        if len(ids) == 1:
            return ids[0]
        half = len(ids) // 2
        return {
            "first": stack(ids[:half], direction),
            "second": stack(ids[half:], direction),
            "direction": direction,
            "splitPercentage": 100 * half / len(ids),
        }

    right = stack([c for c in (stack(col) for col in columns) if c is not None], "row")
    left: object = "3D!platoon"
    if "RosOut!events" in cfg:
        left = {"first": "3D!platoon", "second": "RosOut!events", "direction": "column", "splitPercentage": 75}
    tree = left if right is None else {"first": left, "second": right, "direction": "row", "splitPercentage": 35}
    return {"configById": cfg, "globalVariables": {}, "userNodes": {}, "playbackConfig": {"speed": 1.0}, "layout": tree}


def write_layout(log: str | Path, out: str | Path) -> Path:
    """The layout of the log ``log``, written to ``out``."""
    topics, n = log_channels(log)
    return write_layout_for(topics, log_fields(log), out)


def write_layout_for(topics: set[str], fields: dict[str, set[str]], out: str | Path) -> Path:
    """The layout of a log with ``topics`` and, per JSON topic, its schema's ``fields``, written to
    ``out``: what :func:`write_layout` reads from a log, given by what wrote it (``cosim run``: no
    reading the log back, and none of the MCAP reader's imports)."""
    layout = layout_for(topics, uav_count(topics), fields)
    return write_atomic(out, json.dumps(layout, indent=2) + "\n")

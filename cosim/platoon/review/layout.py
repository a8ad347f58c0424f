"""A Foxglove layout made for one log: a series per UAV that the log has, separate plots for
quantities of different scale, the position and attitude funnels, the 3D view with each UAV's URDF
at the platoon's scale; for a log with no platoon (an SSP package, one FMU alone), a plot of each
component's outputs.

``cosim layout LOG.mcap -o layout.json`` writes it; ``cosim run`` writes one next to every log.
Import it in Foxglove with Layout menu, *Import from file* (``cosim view`` serves both to a viewer).
Panels are titled for Foxglove (``foxglovePanelTitle``) and Lichtblick (``lichtblickPanelTitle``);
legends sit beside their plot, never over it.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ...core.outputs import write_atomic
from ...vehicle.eta import AXES
from ...vehicle.urdf import Airframe
from ..errors import LogError
from .logread import log_channels, log_fields, log_metadata, log_schemas, uav_count

UNITS = ("m", "m", "m", "rad", "rad", "rad")
#: the funnel's bounds: one dark, thin colour, so that they read as limits beside the UAVs' series
BOUND_COLOR = "#303030"
#: at most this many series in one plot of a component's outputs (a vector's first entries)
MAX_SERIES = 12


@dataclass(frozen=True)
class SceneScale:
    """The sizes a 3D view is drawn at: the platoon's ``centre`` (3,) and ``length`` [m] at the start,
    and one vehicle's ``body`` size [m] (its half-span)."""

    centre: tuple[float, float, float]
    length: float
    body: float

    def metadata(self) -> dict[str, str]:
        """As a log's ``scene`` metadata record (its values are strings)."""
        return {
            "centre": " ".join(f"{x:.6g}" for x in self.centre),
            "length": f"{self.length:.6g}",
            "body": f"{self.body:.6g}",
        }

    @staticmethod
    def of_metadata(record: dict[str, str]) -> "SceneScale":
        """From a log's ``scene`` record (ValueError if it is not one)."""
        centre = tuple(float(x) for x in record["centre"].split())
        if len(centre) != 3:
            raise ValueError(f"scene centre {record['centre']!r}: not three numbers")
        return SceneScale((centre[0], centre[1], centre[2]), float(record["length"]), float(record["body"]))


def body_size(airframe: Airframe) -> float:
    """The half-span of a vehicle [m]: the farthest of its links, rotors and primitive visuals from
    its root (a mesh's extent is unknown here: its link's position counts)."""
    reach = [float(np.linalg.norm(p.xyz)) for p in airframe.link_poses.values()]
    reach += [float(np.linalg.norm(r.position)) for r in airframe.rotors]
    for v in airframe.visuals:
        half = max(v.size) if v.shape == "box" else v.size[0] if v.shape in ("cylinder", "sphere") else 0.0
        reach.append(float(np.linalg.norm(v.pose.xyz)) + (half / 2 if v.shape == "box" else half))
    return max([x for x in reach if math.isfinite(x)] + [0.01])


def scene_scale(positions: np.ndarray, airframes: list[Airframe]) -> SceneScale:
    """The scale of a platoon whose UAVs start at ``positions`` (n, 3) [m]."""
    p = np.asarray(positions, dtype=float).reshape(-1, 3)
    centre = (p.min(axis=0) + p.max(axis=0)) / 2
    length = float(np.linalg.norm(p.max(axis=0) - p.min(axis=0)))
    body = max(body_size(a) for a in airframes)
    return SceneScale((float(centre[0]), float(centre[1]), float(centre[2])), length, body)


def _nice(x: float) -> float:
    """The smallest of 1, 2, 5 times a power of ten that is at least ``x``."""
    e = 10 ** math.floor(math.log10(x))
    return next(m * e for m in (1, 2, 5, 10) if m * e >= x * (1 - 1e-9))


def _series(topic: str, field: str, label: str, color: str | None = None) -> dict:
    s = {"value": f"{topic}.{field}", "enabled": True, "timestampMethod": "receiveTime", "label": label}
    if color is not None:
        s.update(color=color, lineSize=1)
    return s


def _holds(fields: dict[str, set[str]] | None, topic: str, field: str) -> bool:
    """The topic's schema declares the field (``tau_hat[0]``: ``tau_hat``); no schemas given: yes."""
    return fields is None or topic not in fields or field.split("[", 1)[0] in fields[topic]


def _titled(title: str, config: dict) -> dict:
    """A panel's config with its title where Foxglove and Lichtblick each read it."""
    return {**config, "foxglovePanelTitle": title, "lichtblickPanelTitle": title}


def _plot(title: str, paths: list[dict]) -> dict:
    return _titled(
        title,
        {
            "title": title,
            "paths": paths,
            "showLegend": True,
            "legendDisplay": "left",  # beside the plot: a floating legend covers half of a small one
            "sidebarDimension": 120,
            "showPlotValuesInLegend": False,
            "xAxisVal": "timestamp",
            "isSynced": True,
        },
    )


def _three_d(topics: set[str], uavs: range, scale: SceneScale | None) -> dict:
    """The 3D panel: the grid, each UAV's URDF, ``/scene`` and ``/airframes``, the camera on the platoon."""
    s = scale or SceneScale((2.0 * (len(uavs) - 1), 0.0, 0.0), 2.0 * (len(uavs) - 1), 0.3)
    span = max(s.length, 8 * s.body)  # what the view must hold
    grid = _nice(2.5 * span)
    layers: dict[str, dict] = {
        "grid": {
            "layerId": "foxglove.Grid",
            "visible": True,
            "frameId": "world",
            "size": grid,
            "divisions": 20,
            "lineWidth": 1,
            "position": [s.centre[0], s.centre[1], 0.0],
        }
    }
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
    return _titled(
        "platoon (3D)",
        {
            "followMode": "follow-none",
            "followTf": "world",
            "topics": {t: {"visible": True} for t in ("/scene", "/airframes") if t in topics},
            "layers": layers,
            # each frame's axes and name at the vehicle's size (the default: 1 m axes, large labels)
            "scene": {"transforms": {"showLabel": False, "axisScale": 2 * s.body, "lineWidth": 1}},
            "cameraState": {
                "distance": 1.4 * span,
                "perspective": True,
                "targetOffset": list(s.centre),
                "phi": 60,
                "thetaOffset": 45,
                "fovy": 45,
                "near": 0.01 * s.body,
                "far": 100 * span,
            },
        },
    )


def _funnel_plots(topics: set[str], uavs: range) -> dict[str, dict]:
    error = [i for i in uavs if f"/uav{i}/error" in topics]
    cfg = {}
    for j, (axis, unit) in enumerate(zip(AXES, UNITS)):
        paths = [_series(f"/uav{i}/error", f"delta[{j}]", f"UAV {i}") for i in error]
        if error:  # the enforced funnel is the same for every UAV (one controller parameter set)
            paths += [
                _series(f"/uav{error[0]}/error", f"lower[{j}]", "funnel lower", BOUND_COLOR),
                _series(f"/uav{error[0]}/error", f"upper[{j}]", "funnel upper", BOUND_COLOR),
            ]
            cfg[f"Plot!delta_{axis}"] = _plot(f"delta_{axis} [{unit}] in its funnel", paths)
    return cfg


def _control_plots(topics: set[str], uavs: range, n: int) -> dict[str, dict]:
    control = [i for i in uavs if f"/uav{i}/control" in topics]
    state = [i for i in uavs if f"/uav{i}/state" in topics]
    cfg = {}
    if control:
        per_uav = lambda field: [_series(f"/uav{i}/control", field, f"UAV {i}") for i in control]  # noqa: E731
        cfg["Plot!gamma"] = _plot("Gamma(t) (eq. 25)", per_uav("gamma"))
        cfg["Plot!w_hat"] = _plot("|W_hat|", per_uav("w_hat_norm"))
        cfg["Plot!tau_z"] = _plot("tau_z [N]", per_uav("tau[2]"))
        paths = [_series(f"/uav{i}/control", "tau_hat[0]", f"UAV {i}") for i in control]
        if state:
            paths.append(_series(f"/uav{state[0]}/state", "tau_dist[0]", "true tau_dist", BOUND_COLOR))
        cfg["Plot!tau_hat_x"] = _plot("tau_hat_x against the true disturbance [N]", paths)
    if "/platoon/links" in topics and n > 1:
        cfg["Plot!distances"] = _plot(
            "neighbour distance [m]",
            [_series("/platoon/links", f"distance[{i}]", f"UAV {i}-{i + 1}") for i in range(1, n)],
        )
    return cfg


def _kept(cfg: dict[str, dict], fields: dict[str, set[str]] | None) -> dict[str, dict]:
    """The plots with only the series the log's schemas hold; a plot left with no series of its own
    (only bounds or a reference) is dropped."""
    out = {}
    for key, c in cfg.items():
        kept = [p for p in c["paths"] if _holds(fields, *p["value"].rsplit(".", 1))]
        if any(not p["label"].startswith(("funnel", "true")) for p in kept):
            out[key] = {**c, "paths": kept}
    return out


def _component_fields(schema: dict) -> list[str]:
    """A component's numeric outputs as plot fields (``x``, ``v[0]``, ...), at most :data:`MAX_SERIES`."""
    out: list[str] = []
    for name, prop in schema.get("properties", {}).items():
        if name == "t":
            continue
        kind = prop.get("type")
        if kind in ("number", "integer", "boolean"):
            out.append(name)
        elif kind == "array" and prop.get("items", {}).get("type") in ("number", "integer", "boolean"):
            out += [f"{name}[{k}]" for k in range(int(prop.get("maxItems", 1)))]
    return out[:MAX_SERIES]


def component_plots(schemas: dict[str, dict]) -> dict[str, dict]:
    """One plot of each ``/components/{name}`` topic's numeric outputs (``schemas``: topic -> JSON schema)."""
    cfg = {}
    for topic in sorted(t for t in schemas if t.startswith("/components/")):
        fields = _component_fields(schemas[topic])
        if fields:
            name = topic.removeprefix("/components/")
            key = "Plot!" + "".join(c if c.isalnum() else "_" for c in name)
            cfg[key] = _plot(f"{name}: outputs", [_series(topic, f, f) for f in fields])
    return cfg


Tree = str | dict[str, object]  # a mosaic layout: a panel's id, or a split of two trees


def _stack(ids: list[Tree], direction: str = "column") -> Tree | None:
    """A mosaic tree of the panels (or trees) ``ids``, split evenly along ``direction``."""
    if not ids:
        return None
    if len(ids) == 1:
        return ids[0]
    half = len(ids) // 2
    return {
        "first": _stack(ids[:half], direction),
        "second": _stack(ids[half:], direction),
        "direction": direction,
        "splitPercentage": 100 * half / len(ids),
    }


def _tree(cfg: dict[str, dict]) -> Tree | None:
    """The 3D panel above the Log panel on the left, the plots in two columns on the right (wide
    enough for a legend beside each)."""
    plots: list[Tree] = [k for k in cfg if k.startswith("Plot!")]
    columns = [c for c in (_stack(plots[i::2]) for i in range(min(2, len(plots)))) if c is not None]
    right = _stack(columns, "row")
    left = [k for k in ("3D!platoon", "RosOut!events") if k in cfg]
    left_tree: Tree | None = None
    if len(left) == 2:
        left_tree = {"first": left[0], "second": left[1], "direction": "column", "splitPercentage": 75}
    elif left:
        left_tree = left[0]
    if left_tree is None or right is None:
        return left_tree if right is None else right
    return {"first": left_tree, "second": right, "direction": "row", "splitPercentage": 35}


def layout_for(
    topics: set[str],
    n: int,
    fields: dict[str, set[str]] | None = None,
    scale: SceneScale | None = None,
    schemas: dict[str, dict] | None = None,
) -> dict:
    """The layout of a log with these ``topics`` and ``n`` UAVs: only paths on topics that exist, and
    (``fields``: each JSON topic's schema fields) on fields those topics hold (a foreign controller
    publishes no ``gamma``: no empty series for it). ``scale``: the 3D view's (default: the paper's
    platoon). A log with no UAV gets a plot of each component's outputs (``schemas``: its JSON
    topics' schemas)."""
    uavs = range(1, n + 1)
    cfg: dict[str, dict] = {}
    if n > 0:
        cfg["3D!platoon"] = _three_d(topics, uavs, scale)
        cfg.update(_kept({**_funnel_plots(topics, uavs), **_control_plots(topics, uavs, n)}, fields))
    else:
        cfg.update(component_plots(schemas or {}))
    if "/events" in topics:
        cfg["RosOut!events"] = _titled("events", {"topicToRender": "/events", "searchTerms": [], "minLogLevel": 1})
    return {
        "configById": cfg,
        "globalVariables": {},
        "userNodes": {},
        "playbackConfig": {"speed": 1.0},
        "layout": _tree(cfg),
    }


def write_layout(log: str | Path, out: str | Path) -> Path:
    """The layout of the log ``log``, written to ``out``."""
    topics, n = log_channels(log)
    record = log_metadata(log).get("scene")
    try:
        scale = SceneScale.of_metadata(record) if record else None
    except (KeyError, ValueError) as exc:  # a log written or edited elsewhere
        raise LogError(
            f"{log}: its 'scene' metadata {record} is not a scene scale (centre: three numbers, length, body): {exc}"
        ) from None
    schemas = log_schemas(log) if n == 0 else None
    layout = layout_for(topics, n, log_fields(log), scale, schemas)
    return write_atomic(out, json.dumps(layout, indent=2) + "\n")


def write_layout_for(
    topics: set[str], fields: dict[str, set[str]], out: str | Path, scale: SceneScale | None = None
) -> Path:
    """The layout of a log with ``topics``, per JSON topic its schema's ``fields``, and the 3D view's
    ``scale``, written to ``out``: what :func:`write_layout` reads from a log, given by what wrote it
    (``cosim run``: no reading the log back, and none of the MCAP reader's imports)."""
    layout = layout_for(topics, uav_count(topics), fields, scale)
    return write_atomic(out, json.dumps(layout, indent=2) + "\n")

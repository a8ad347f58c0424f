"""Reviewing results from the log alone: report, compare, the Foxglove layout, the URDF topic and a
scene that survives a seek, provenance and log names."""

from __future__ import annotations

import csv
import json
import re
import struct
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory as ProtobufDecoders
from mcap_ros2.decoder import DecoderFactory as Ros2Decoders

import robots
from cosim.platoon.cli import main
from cosim.platoon.review.layout import BOUND_COLOR, SceneScale, layout_for, scene_scale, write_layout
from cosim.platoon.review.logread import log_channels
from cosim.platoon.review.report import DPI, FIGURES, SIZE, compare, metrics_rows, report
from cosim.platoon.running.run import run_scenario

from .scenario_helpers import scenario


def _run(tmp, n: int, preset: str = "ppc_pt", name: str = "run.mcap"):
    sc = scenario(
        tmp,
        {
            "run": {"t_stop": 2.0},
            "platoon": {"count": n},
            "controller": {"T": 1.5},
            "log": {"log_every": 10, "scene_every": 100},
        },
        preset=preset,
    )
    path = tmp / name
    out = run_scenario(sc, log_path=path)
    assert out.result.status == "ok"
    return path, out.metrics


@pytest.fixture(scope="module")
def run3(tmp_path_factory):
    return _run(tmp_path_factory.mktemp("r3"), 3)


@pytest.fixture(scope="module")
def run5(tmp_path_factory):
    return _run(tmp_path_factory.mktemp("r5"), 5, preset="ppc")


def _png_size(path: Path) -> tuple[int, int]:
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n", path
    return struct.unpack(">II", data[16:24])


def test_report_writes_every_figure_and_the_run_metrics(run3, tmp_path):
    log, metrics = run3
    written, missing = report(log, tmp_path / "rep")
    pngs = [p for p in written if p.suffix == ".png"]
    assert sorted(p.name for p in pngs) == sorted(name for name, _ in FIGURES)
    for p in pngs:
        assert _png_size(p) == (int(SIZE[0] * DPI), int(SIZE[1] * DPI)) and p.stat().st_size > 20_000, p
    assert missing == []
    page = (tmp_path / "rep" / "index.html").read_text()
    assert page.count("data:image/png;base64,") == len(FIGURES)  # self-contained
    cells = dict(re.findall(r"<tr><th>(.*?)</th><td>(.*?)</td></tr>", page))
    for name, value in metrics_rows(metrics):  # the table is the run's own metrics
        assert cells[name.replace("|", "|").replace("<", "&lt;")] == value, name
    assert metrics["platoon"]["delta_norm_at_T"] is not None


def test_report_of_a_log_without_platoon_topics_says_what_is_missing(tmp_path):
    from mcap.writer import Writer

    p = tmp_path / "foreign.mcap"
    with open(p, "wb") as f:
        w = Writer(f)
        w.start()
        w.add_metadata("metrics", {"json": json.dumps({"status": "ok", "platoon": {"delta_norm_end": 0.5}})})
        w.finish()
    written, missing = report(p, tmp_path / "rep")
    assert [w.name for w in written] == ["index.html"]
    assert "/uav{i}/error" in missing and any("position_errors.png" in m for m in missing)
    assert "Missing from this log" in written[0].read_text()


def test_compare_gives_one_column_per_run(run3, tmp_path):
    log_a, m_a = run3
    log_b, m_b = _run(tmp_path, 3, preset="ppc", name="b.mcap")
    files = compare([log_a, log_b], tmp_path / "cmp")
    assert {f.name for f in files} == {"compare.png", "compare.md", "compare.csv"}
    assert _png_size(tmp_path / "cmp" / "compare.png") == (int(SIZE[0] * DPI), int(SIZE[1] * DPI))
    rows = list(csv.reader(open(tmp_path / "cmp" / "compare.csv")))
    assert rows[0] == ["metric", "ppc_pt", "ppc"]
    table = {r[0]: r[1:] for r in rows[1:]}
    for (name, va), (_, vb) in zip(metrics_rows(m_a), metrics_rows(m_b)):
        assert table[name] == [va, vb]
    md = (tmp_path / "cmp" / "compare.md").read_text().splitlines()
    assert md[0] == "| metric | ppc_pt | ppc |" and len(md) == 2 + len(rows) - 1
    # rendered by a Markdown parser (GFM tables): one table, every row three cells, "|delta|" kept whole
    from markdown_it import MarkdownIt

    tokens = MarkdownIt("commonmark").enable("table").parse((tmp_path / "cmp" / "compare.md").read_text())
    assert sum(t.type == "table_open" for t in tokens) == 1
    cells, row = [], []
    for t in tokens:
        if t.type == "tr_open":
            row = []
        elif t.type == "inline":
            row.append(t.content)
        elif t.type == "tr_close":
            cells.append(row)
    assert len(cells) == len(rows) and all(len(r) == 3 for r in cells), cells
    assert [r[0] for r in cells] == [r[0] for r in rows]  # "|delta| at T" is one cell, as in the CSV


def _first_messages(log: Path) -> dict[str, dict]:
    out = {}
    with open(log, "rb") as f:
        for _, ch, m in make_reader(f).iter_messages():
            if ch.message_encoding == "json" and ch.topic not in out:
                out[ch.topic] = json.loads(m.data)
    return out


def _path_exists(msg: dict, field: str) -> bool:
    name, _, idx = field.partition("[")
    if name not in msg:
        return False
    if not idx:
        return True
    return isinstance(msg[name], list) and int(idx.rstrip("]")) < len(msg[name])


@pytest.mark.parametrize("which", ["run3", "run5"])
def test_layout_is_made_for_its_log(which, request, tmp_path):
    log, _ = request.getfixturevalue(which)
    out = write_layout(log, tmp_path / "layout.json")
    layout = json.loads(out.read_text())
    topics, n = log_channels(log)
    assert n == int(which[-1])
    first = _first_messages(log)
    seen = 0
    for pid, cfg in layout["configById"].items():
        for p in cfg.get("paths", []):
            topic, field = p["value"].split(".", 1)
            assert topic in topics and _path_exists(first[topic], field), (pid, p["value"])
            seen += 1
        for t in cfg.get("topics", {}):
            assert t in topics, t
        for layer in cfg.get("layers", {}).values():
            if layer["layerId"] == "foxglove.Urdf":
                assert layer["sourceType"] == "topic" and layer["topic"] in topics
        if "topicToRender" in cfg:
            assert cfg["topicToRender"] in topics
    delta_x = layout["configById"]["Plot!delta_x"]["paths"]
    assert [p["label"] for p in delta_x][:n] == [f"UAV {i}" for i in range(1, n + 1)]  # one series per UAV
    assert "Plot!delta_theta" in layout["configById"]  # attitude funnels too
    assert "Plot!gamma" in layout["configById"] and "Plot!w_hat" in layout["configById"]  # separate axes
    assert seen > 6 * n

    def ids(node):
        return [node] if isinstance(node, str) else ids(node["first"]) + ids(node["second"])

    assert sorted(ids(layout["layout"])) == sorted(layout["configById"])  # every panel is placed


@pytest.mark.parametrize("writer", ["1", "0"])  # the log's own process, the run's process
def test_the_log_s_writer_gives_the_topics_and_fields_read_back_from_it(writer, tmp_path, monkeypatch):
    """``cosim run`` makes the layout from what its log's writer says it wrote (no reading back): the
    topics and the JSON schemas' fields that reading the finished log gives, so the same layout."""
    from cosim.platoon.review.layout import write_layout_for
    from cosim.platoon.review.logread import log_fields
    from cosim.platoon.running.run import run_scenario
    from cosim.platoon.scenario.model import load_scenario

    monkeypatch.setenv("COSIM_LOG_PROCESS", writer)
    log = tmp_path / "run.mcap"
    out = run_scenario(load_scenario("paper", ["run.t_stop=0.05"]), log_path=log)
    assert out.result.status == "ok"
    topics, _ = log_channels(log)
    fields = log_fields(log)
    assert out.log_written == (topics, fields)
    assert len(topics) > 20 and fields["/uav1/error"] >= {"delta", "zeta"}
    mine = write_layout_for(*out.log_written, tmp_path / "a.json", out.log_scale)
    assert mine.read_text() == write_layout(log, tmp_path / "b.json").read_text()


def test_every_panel_is_titled_for_both_apps_and_no_legend_floats(run5):
    log, _ = run5
    layout = json.loads(write_layout(log, log.with_name("t.layout.json")).read_text())
    for pid, cfg in layout["configById"].items():
        assert cfg["foxglovePanelTitle"] == cfg["lichtblickPanelTitle"] and cfg["lichtblickPanelTitle"], pid
        if pid.startswith("Plot!"):
            assert cfg["legendDisplay"] != "floating", pid
            bounds = [p for p in cfg["paths"] if p["label"].startswith("funnel")]
            assert all(p["color"] == BOUND_COLOR for p in bounds), pid  # the bounds drawn apart from the UAVs


def test_the_3d_view_is_drawn_at_the_vehicle_s_scale():
    """A Crazyflie platoon (1.2 m, 4 cm arms) is framed and gridded four to seven times closer than the paper's
    (8 m), its frames' axes at its own size."""
    from cosim.vehicle.urdf import load_airframe

    def three_d(urdf: str, spacing: float):
        positions = np.array([[spacing * i, 0.0, 1.0] for i in range(5)])
        scale = scene_scale(positions, [load_airframe(robots.path(urdf))])
        assert SceneScale.of_metadata(scale.metadata()) == SceneScale(
            *[tuple(float(f"{x:.6g}") for x in scale.centre), float(f"{scale.length:.6g}"), float(f"{scale.body:.6g}")]
        )
        topics = {"/uav1/robot_description", "/scene"}
        return scale, layout_for(topics, 1, None, scale)["configById"]["3D!platoon"]

    paper, paper_view = three_d("paper_uav.urdf", 2.0)
    cf, cf_view = three_d("cf2x.urdf", 0.3)
    assert paper.length == pytest.approx(8.0) and cf.length == pytest.approx(1.2)
    assert 0.02 < cf.body < 0.1 < paper.body
    assert cf_view["layers"]["grid"]["size"] <= 0.25 * paper_view["layers"]["grid"]["size"]
    assert cf_view["cameraState"]["distance"] <= 0.2 * paper_view["cameraState"]["distance"]
    assert cf_view["scene"]["transforms"]["axisScale"] < 0.2 * paper_view["scene"]["transforms"]["axisScale"]
    assert cf_view["cameraState"]["targetOffset"] == pytest.approx([0.6, 0.0, 1.0])


def test_a_log_with_no_platoon_gets_a_plot_of_each_component_s_outputs():
    schemas = {
        "/components/ball": {"properties": {"t": {"type": "number"}, "h": {"type": "number"}, "v": {"type": "number"}}},
        "/components/vec": {
            "properties": {"t": {}, "x": {"type": "array", "items": {"type": "number"}, "maxItems": 3}, "s": {}}
        },
    }
    cfg = layout_for({"/components/ball", "/components/vec", "/events"}, 0, schemas=schemas)["configById"]
    assert sorted(cfg) == ["Plot!ball", "Plot!vec", "RosOut!events"]
    assert [p["value"] for p in cfg["Plot!vec"]["paths"]] == [
        "/components/vec.x[0]",
        "/components/vec.x[1]",
        "/components/vec.x[2]",
    ]
    assert cfg["Plot!ball"]["lichtblickPanelTitle"] == "ball: outputs"


def test_layout_leaves_out_what_a_log_lacks():
    lay = layout_for({"/tf", "/scene", "/uav1/state"}, 1)
    assert set(lay["configById"]) == {"3D!platoon"}


def test_urdf_topic_decodes_to_the_loaded_urdf(run3):
    log, _ = run3
    decoders = Ros2Decoders()
    found = {}
    with open(log, "rb") as f:
        for schema, ch, m in make_reader(f).iter_messages():
            if ch.topic.endswith("/robot_description"):
                assert (schema.name, schema.encoding, ch.message_encoding) == ("std_msgs/msg/String", "ros2msg", "cdr")
                found[ch.topic] = decoders.decoder_for("cdr", schema)(m.data).data
    urdf = robots.path("paper_uav").read_text()
    assert found == {f"/uav{i}/robot_description": urdf for i in (1, 2, 3)}


def test_latest_scene_at_any_time_holds_every_airframe(run3):
    log, _ = run3
    decoders = ProtobufDecoders()
    scenes = []
    with open(log, "rb") as f:
        for schema, ch, m in make_reader(f).iter_messages(topics=["/scene"]):
            scenes.append((m.log_time, {e.id for e in decoders.decoder_for("protobuf", schema)(m.data).entities}))
    assert scenes[0][0] == 0
    t_end = 2_000_000_000
    for t in range(0, t_end + 1, 37_000_000):  # read up to t: the latest message at or before t
        latest = [ids for lt, ids in scenes if lt <= t][-1]
        assert {"uav1", "uav2", "uav3", "links"} <= latest, t


def test_the_state_at_t_stop_is_logged(run3):
    log, _ = run3
    with open(log, "rb") as f:
        times = [json.loads(m.data)["t"] for _, _, m in make_reader(f).iter_messages(topics=["/uav1/state"])]
    assert times[-1] == pytest.approx(2.0) and times[-2] == pytest.approx(1.99)


def test_not_an_mcap_file_is_one_line_and_exit_2(tmp_path, capsys):
    bad = tmp_path / "notes.txt"
    bad.write_text("hello")
    trunc = tmp_path / "cut.mcap"
    trunc.write_bytes(b"\x89MCAP0\r\n" + b"\x00" * 40)
    for cmd in (
        ["report", str(bad)],
        ["compare", str(bad), str(bad)],
        ["layout", str(bad)],
        ["plot", str(bad), "-o", str(tmp_path / "x.png")],
        ["report", str(trunc)],
        ["report", str(tmp_path / "missing.mcap")],
    ):
        assert main(cmd) == 2, cmd
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and "Traceback" not in err, (cmd, err)


def _cosim(cwd: Path, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "cosim.platoon.cli", *args], cwd=cwd, capture_output=True, text=True)


def test_log_names_carry_preset_and_overrides_and_never_replace_silently(tmp_path):
    r = _cosim(tmp_path, "run", "--set", "run.t_stop=0.05", "--quiet")
    assert r.returncode == 0, r.stderr
    first = sorted((tmp_path / "runs").glob("*.mcap"))
    assert [p.name for p in first] == [f"paper-ppc_pt-{_hash(['run.t_stop=0.05'])}.mcap"]
    assert (tmp_path / "runs" / f"{first[0].stem}.layout.json").is_file()  # the run writes its layout
    before = first[0].read_bytes()
    r = _cosim(tmp_path, "run", "--set", "run.t_stop=0.05", "--quiet")
    assert r.returncode == 0 and "exists: writing" in r.stderr
    assert first[0].read_bytes() == before and len(list((tmp_path / "runs").glob("*.mcap"))) == 2
    r = _cosim(tmp_path, "run", "--set", "run.t_stop=0.05", "--quiet", "--preset", "ppc")
    assert (tmp_path / "runs" / f"paper-ppc-{_hash(['run.t_stop=0.05'])}.mcap").is_file()
    r = _cosim(tmp_path, "run", "--set", "run.t_stop=0.05", "--quiet", "-o", str(first[0]))
    assert r.returncode == 2 and "exists" in r.stderr and "--force" in r.stderr
    r = _cosim(tmp_path, "run", "--set", "run.t_stop=0.06", "--quiet", "-o", str(first[0]), "--force")
    assert r.returncode == 0 and first[0].read_bytes() != before


def _hash(overrides):
    from cosim.platoon.running.provenance import overrides_hash

    return overrides_hash(overrides)


def test_run_preset_all_compares_the_four(tmp_path):
    r = _cosim(tmp_path, "run", "--preset", "all", "--set", "run.t_stop=0.3", "-o", "out")
    assert r.returncode == 0, r.stderr
    h = _hash(["run.t_stop=0.3"])
    for p in ("baseline", "ppc", "pt", "ppc_pt"):
        assert (tmp_path / "out" / f"paper-{p}-{h}.mcap").is_file()
    md = (tmp_path / "out" / f"paper-compare-{h}" / "compare.md").read_text()
    assert md.splitlines()[0] == "| metric | baseline | ppc | pt | ppc_pt |"


def test_a_log_whose_scene_metadata_is_not_a_scale_is_refused_by_name(tmp_path):
    from mcap.writer import Writer

    from cosim.platoon.errors import LogError

    log = tmp_path / "edited.mcap"
    with open(log, "wb") as f:
        w = Writer(f)
        w.start()
        w.add_metadata("scene", {"centre": "1 2", "length": "8", "body": "0.3"})
        w.finish()
    with pytest.raises(LogError, match=r"edited\.mcap: its 'scene' metadata .* not a scene scale"):
        write_layout(log, tmp_path / "l.json")

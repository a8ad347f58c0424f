"""Logs opened in the real viewer (Lichtblick in headless Chromium, tests/viewer.py), as a user opens
them: the paper run, the crazyflie run (its Collada mesh), the mixed run (a PD UAV without the
law's fields), a Reference FMU run alone, an SSP package's run, and a live run. Each page must show
no console or page error, every panel of the layout titled and with data, the events in the Log
panel, and the models moved by a seek. Screenshots go to build/test-artifacts.
"""

from __future__ import annotations

import json
import re
import signal
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest
from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory

from tests import viewer as v

WHY = v.missing()
pytestmark = pytest.mark.skipif(WHY is not None, reason=f"viewer tests: {WHY}")
REF = v.SHARED / "reference-fmus" / "fmi2"


def _cosim(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    p = subprocess.run([sys.executable, "-m", "cosim.platoon.cli", *args], cwd=cwd, capture_output=True, text=True)
    assert p.returncode == 0, p.stderr[-2000:]
    return p


@pytest.fixture(scope="module")
def viewer():
    b = v.Viewer()
    yield b
    b.close()


@pytest.fixture(scope="module")
def runs(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("viewer-runs")


def _events(log: Path) -> list[tuple[float, str]]:
    with open(log, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        return [(m.message.log_time * 1e-9, m.decoded_message.message) for m in reader.iter_decoded_messages("/events")]


def _plots(layout: dict) -> list[str]:
    return [k for k in layout["configById"] if k.startswith("Plot!")]


def _looks_right(o: v.Opened, log: Path, seek_to: float) -> None:
    """What every log must show in the viewer (the module's docstring)."""
    cfg = o.layout["configById"]
    for pid in cfg:  # every panel there, titled as its layout says (Lichtblick's key)
        o.wait_for(f"panel {pid} titled", lambda: o.title(pid) == cfg[pid]["lichtblickPanelTitle"], timeout=180)
    plots = _plots(o.layout)
    for pid in plots:  # each plot: its series in the legend, drawn
        labels = [p["label"] for p in cfg[pid]["paths"]]
        o.wait_for(f"{pid}'s legend", lambda: o.legend(pid) == labels, timeout=60)
    drawn = o.wait_for("every plot drawn", v.settled(lambda: o.canvases(plots), 0.002), timeout=180, every=0.5)
    three_d = "3D!platoon" in cfg
    if three_d:
        o.wait_for("the 3D view drawn", lambda: v.coloured(o.canvas("3D!platoon")) > 0.001)
        before = o.canvas("3D!platoon")
    o.shot("opened")
    t_end = o.seek(1.0)
    at = o.seek(seek_to / t_end)
    assert abs(at - seek_to) < 0.05 * t_end, f"the seek to {seek_to} s shows {at} s"
    if three_d:  # the scene and transforms survive the seek: the models are drawn, elsewhere
        o.wait_for("the 3D view after the seek", lambda: v.changed(before, o.canvas("3D!platoon")) > 0.0005)
        assert v.coloured(o.canvas("3D!platoon")) > 0.001
    # the series still drawn, once redrawn (a playhead line added, nothing taken away)
    blank = lambda: [p for p, c in o.canvases(plots).items() if v.coloured(c) <= 0.5 * drawn[p]]  # noqa: E731
    o.wait_for("every plot drawn after the seek", lambda: not blank(), timeout=60, every=0.5)
    o.shot("seek")
    events = _events(log)
    assert events, f"{log}: no events to show"
    if "RosOut!events" in cfg:
        # a seek shows the latest message of each topic before it (Foxglove's and Lichtblick's backfill)
        earlier = [text for t, text in events if t <= at]
        if earlier:
            o.wait_for("the latest event in the Log panel", lambda: earlier[-1] in o.log_text(), timeout=60)
        o.seek(1.0)
        o.page.locator('[data-testid="seek-forward-button"]').click()  # type: ignore[attr-defined]
        o.wait_for("the run's end in the Log panel", lambda: events[-1][1] in o.log_text(), timeout=60)
    assert not o.problems, o.problems


def _view(viewer: v.Viewer, name: str, log: Path, seek_to: float) -> None:
    o = viewer.open_log(name, log, log.with_suffix(".layout.json"))
    try:
        _looks_right(o, log, seek_to)
    finally:
        o.page.close()  # type: ignore[attr-defined]


#: the platoon's logs at 10 Hz (the default is 100 Hz): what the page shows is the same, and it loads
#: a 30 s log in half the time, which keeps the viewer tests near five minutes of CI
TEN_HZ = ("--set", "log.log_every=100")


def test_the_paper_run(viewer, runs):
    _cosim("run", *TEN_HZ, "-o", "paper.mcap", "--quiet", cwd=runs)
    _view(viewer, "paper", runs / "paper.mcap", 20.0)


def test_the_crazyflie_run_at_its_own_scale(viewer, runs):
    _cosim("run", "crazyflie", "--set", "run.t_stop=2", "-o", "crazyflie.mcap", "--quiet", cwd=runs)
    layout = json.loads((runs / "crazyflie.layout.json").read_text())
    three_d = layout["configById"]["3D!platoon"]
    assert "/airframes" in three_d["topics"] and all(f"urdf-uav{i}" in three_d["layers"] for i in range(1, 6))
    assert three_d["layers"]["grid"]["size"] <= 5 and three_d["cameraState"]["distance"] < 3  # a 1.2 m platoon
    _view(viewer, "crazyflie", runs / "crazyflie.mcap", 1.5)


def _first_position(log: Path, frame: str) -> list[float]:
    """``frame``'s first translation in the log's ``/tf`` [m]."""
    with open(log, "rb") as f:
        for m in make_reader(f, decoder_factories=[DecoderFactory()]).iter_decoded_messages("/tf"):
            for tf in m.decoded_message.transforms:
                if tf.child_frame_id == frame:
                    return [tf.translation.x, tf.translation.y, tf.translation.z]
    raise AssertionError(f"{log}: no transform of {frame}")


def _mesh_views(layout: Path, log: Path) -> Path:
    """Three 3D panels close on UAV 1: the Collada mesh through the scene's ModelPrimitive
    (``/airframes`` alone), through the URDF layer (its ``data:`` URLs alone), and neither."""
    d = json.loads(layout.read_text())
    base = d["configById"]["3D!platoon"]
    body = float(base["scene"]["transforms"]["axisScale"]) / 2
    camera = {**base["cameraState"], "distance": 8 * body, "targetOffset": _first_position(log, "uav1")}
    grid = {"grid": base["layers"]["grid"]}
    urdf = {k: v for k, v in base["layers"].items() if k.startswith("urdf-")}
    panels = {
        "3D!scene": {**base, "topics": {"/airframes": {"visible": True}}, "layers": grid},
        "3D!urdf": {**base, "topics": {}, "layers": {**grid, **urdf}},
        "3D!bare": {**base, "topics": {}, "layers": grid},
    }
    d["configById"] = {k: {**v, "cameraState": camera} for k, v in panels.items()}
    d["layout"] = {"direction": "row", "first": "3D!scene", "second": {"direction": "row", "first": "3D!urdf",
                   "second": "3D!bare", "splitPercentage": 50}, "splitPercentage": 33}  # fmt: skip
    out = layout.with_name("crazyflie.mesh.json")
    out.write_text(json.dumps(d))
    return out


def test_the_crazyflie_mesh_is_drawn_by_the_scene_and_by_the_urdf_layer(viewer, runs):
    log = runs / "crazyflie.mcap"
    if not log.is_file():
        _cosim("run", "crazyflie", "--set", "run.t_stop=2", "-o", "crazyflie.mcap", "--quiet", cwd=runs)
    o = viewer.open_log("crazyflie-mesh", log, _mesh_views(log.with_suffix(".layout.json"), log))
    try:
        grid = lambda pid: v.coloured(o.canvas(pid)) > 0.001  # noqa: E731  # the view is up (its blue grid)
        for pid in ("3D!scene", "3D!urdf", "3D!bare"):
            o.wait_for(f"{pid} drawn", lambda: grid(pid), timeout=180)
        o.wait_for("the mesh from /airframes", lambda: v.grey(o.canvas("3D!scene")) > 0.02, timeout=120)
        o.wait_for("the mesh from the URDF layer", lambda: v.grey(o.canvas("3D!urdf")) > 0.02, timeout=120)
        o.shot("meshes")
        assert v.grey(o.canvas("3D!bare")) < 0.005, "grey pixels with no model shown: the measure sees something else"
        assert not o.problems, o.problems
    finally:
        o.page.close()  # type: ignore[attr-defined]


def test_the_mixed_run(viewer, runs):
    _cosim("run", "mixed", *TEN_HZ, "--set", "run.t_stop=22", "-o", "mixed.mcap", "--quiet", cwd=runs)
    _view(viewer, "mixed", runs / "mixed.mcap", 20.0)


@pytest.mark.skipif(not REF.is_dir(), reason=f"no Reference FMUs at {REF}")
def test_a_reference_fmu_alone(viewer, runs):
    _cosim("run", str(REF / "VanDerPol.fmu"), "--set", "run.t_stop=25", "-o", "vdp.mcap", "--quiet", cwd=runs)
    _view(viewer, "vanderpol", runs / "vdp.mcap", 20.0)


SSD = """<?xml version="1.0" encoding="UTF-8"?>
<ssd:SystemStructureDescription xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription"
    xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon" version="1.0" name="pair">
  <ssd:System name="top">
    <ssd:Elements>
      <ssd:Component name="vdp" source="resources/VanDerPol.fmu">
        <ssd:Connectors><ssd:Connector name="x0" kind="output"><ssc:Real/></ssd:Connector></ssd:Connectors>
      </ssd:Component>
      <ssd:Component name="feed" source="resources/Feedthrough.fmu">
        <ssd:Connectors><ssd:Connector name="Float64_continuous_input" kind="input"><ssc:Real/></ssd:Connector>
        </ssd:Connectors>
      </ssd:Component>
    </ssd:Elements>
    <ssd:Connections>
      <ssd:Connection startElement="vdp" startConnector="x0" endElement="feed" endConnector="Float64_continuous_input"/>
    </ssd:Connections>
  </ssd:System>
  <ssd:DefaultExperiment startTime="0" stopTime="25"/>
</ssd:SystemStructureDescription>"""


@pytest.mark.skipif(not REF.is_dir(), reason=f"no Reference FMUs at {REF}")
def test_an_ssp_package(viewer, runs):
    pkg = runs / "pair.ssp"
    with zipfile.ZipFile(pkg, "w") as z:
        z.writestr("SystemStructure.ssd", SSD)
        for name in ("VanDerPol", "Feedthrough"):
            z.write(REF / f"{name}.fmu", f"resources/{name}.fmu")
    _cosim("run", str(pkg), "--set", "run.h=0.01", "-o", "pair.mcap", "--quiet", cwd=runs)
    _view(viewer, "ssp", runs / "pair.mcap", 20.0)


LIVE_PAGE = (960, 600)


def _only(layout: Path, first: str, second: str) -> Path:
    """The layout file's two panels ``first`` and ``second`` side by side, as a new layout file."""
    d = json.loads(layout.read_text())
    d["configById"] = {k: d["configById"][k] for k in (first, second)}
    d["layout"] = {"direction": "row", "first": first, "second": second, "splitPercentage": 60}
    out = layout.with_name(f"{layout.stem}.two.json")
    out.write_text(json.dumps(d))
    return out


def test_the_live_view(viewer, runs):
    """A ``--live`` run through Lichtblick's Foxglove WebSocket source: the 3D view and a plot update
    while it runs, and a page that joins late still gets the airframes. The reference goes round a
    circle so that the platoon keeps moving (the paper's constant one is still after a few seconds),
    logged at 10 Hz. The page holds the 3D view and one plot of the layout: software WebGL redraws
    every panel at each message, and with all seventeen a page on two cores takes minutes to show one."""
    circle = ["--set", "reference.kind=circle", "--set", "reference.speed=0.5", "--set", "log.log_every=100"]
    _cosim("run", *circle, "--set", "run.t_stop=0.01", "-o", "live.mcap", "--quiet", cwd=runs)
    layout = _only(runs / "live.layout.json", "3D!platoon", "Plot!distances")
    run = subprocess.Popen(
        [sys.executable, "-m", "cosim.platoon.cli", "run", *circle, "--live", "127.0.0.1:0", "--live-wait", "120",
         "--realtime", "1", "--set", "run.t_stop=900", "-o", "live-run.mcap", "--quiet", "--force"],
        cwd=runs, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    try:
        said = run.stdout.readline()  # type: ignore[union-attr]  # once its server listens
        m = re.match(r"live view: (ws://127\.0\.0\.1:\d+)", said)
        assert m, said + run.stderr.read()  # type: ignore[union-attr]
        source = {"ds": "foxglove-websocket", "ds.url": m.group(1)}
        first = viewer.open("live", source, layout, LIVE_PAGE)
        first.wait_for("the 3D view drawn", lambda: v.coloured(first.canvas("3D!platoon")) > 0.001, timeout=180)
        first.wait_for("Plot!distances drawn", lambda: v.coloured(first.canvas("Plot!distances")) > 0.002)
        a, t_a = first.canvas("3D!platoon"), first.live_clock()
        plot_a = first.canvas("Plot!distances")
        first.wait_for("the clock going on", lambda: first.live_clock() > t_a + 1, timeout=60)
        first.wait_for("the 3D view moving with the run", lambda: v.changed(a, first.canvas("3D!platoon")) > 0.002)
        first.wait_for("the plot updating", lambda: v.changed(plot_a, first.canvas("Plot!distances")) > 0.001)
        first.shot("live")
        first.page.close()  # type: ignore[attr-defined]
        late = viewer.open("live-late", source, layout, LIVE_PAGE)
        assert v.reddish(a) > 0.0005, "no UAV body in the live 3D view"
        late.wait_for("the airframes for a late client", lambda: v.reddish(late.canvas("3D!platoon")) > 0.0005)
        late.shot("live-late")
        late.page.close()  # type: ignore[attr-defined]
        assert run.poll() is None, "the run ended before the pages had seen it"
        assert not first.problems and not late.problems, first.problems + late.problems
    finally:
        run.send_signal(signal.SIGINT)
        run.wait(timeout=60)


def test_cosim_view_serves_a_log_for_the_viewer_and_stops_on_ctrl_c(viewer, runs):
    log = runs / "paper.mcap"
    if not log.is_file():
        _cosim("run", "--set", "run.t_stop=2", "-o", "paper.mcap", "--quiet", cwd=runs)
    p = subprocess.Popen(
        [sys.executable, "-m", "cosim.platoon.cli", "view", str(log), "--viewer", str(v.LICHTBLICK)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    try:
        lines = [p.stdout.readline() for _ in range(3)]  # type: ignore[union-attr]
        url = next(line.split(" ", 1)[1].strip() for line in lines if line.startswith("viewer: "))
        assert any(line.startswith("Foxglove: https://app.foxglove.dev/?ds=remote-file&ds.url=") for line in lines)
        page = viewer.browser.new_page(viewport={"width": 1280, "height": 800})
        page.goto(url)
        o = v.Opened(page, json.loads(log.with_suffix(".layout.json").read_text()), "cosim-view")
        o.wait_for("the layout's 3D panel", lambda: o.title("3D!platoon") == "platoon (3D)", timeout=180)
        o.shot("cosim-view")
        page.close()
    finally:
        p.send_signal(signal.SIGINT)
        out, err = p.communicate(timeout=30)
    assert p.returncode == 0 and out.strip().endswith("stopped") and "Traceback" not in err, (out, err)

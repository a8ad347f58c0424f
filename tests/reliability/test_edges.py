"""Edges a new user and an operator meet (issue: outputs, messages, foreign tools' first runs), beside
test_outputs.py and test_inputs.py: the C FMUs' own default experiments in FMPy, a divergence
reported at the step that first left its bounds, a layout that plots only what a log holds, a
sweep tried in a minute."""

from __future__ import annotations

import json

import numpy as np
import pytest

from cosim.platoon.cli import main
from cosim.platoon.components.fmu_catalogue import BUILD_DIR, ensure_fmus
from cosim.platoon.studies.sweep import load_sweep, run_sweep

from ..test_sweep import tiny


@pytest.fixture(scope="module")
def fmus():
    return ensure_fmus((5,), BUILD_DIR)


@pytest.mark.parametrize("name", ["Gust", "PdController", "RigidBody", "Conformance"])
def test_the_c_fmus_run_their_own_default_experiments_in_fmpy(fmus, name):
    """Each C FMU as a foreign tool first meets it: FMPy's simulate_fmu with nothing but the file, to the
    end of its DefaultExperiment (RigidBody: a fall under drag from rest, no disturbance by default)."""
    from fmpy import read_model_description, simulate_fmu

    stop = read_model_description(str(fmus[name])).defaultExperiment.stopTime
    r = simulate_fmu(str(fmus[name]))
    assert r["time"][-1] == pytest.approx(float(stop)) and np.isfinite(r[r.dtype.names[1]]).all()


@pytest.mark.parametrize("name", ["Gust", "PdController", "RigidBody", "Conformance"])
def test_the_c_fmus_defaults_are_their_xml_start_values(fmus, name):
    """What ties each C FMU's defaults (set in C at fmi2Instantiate) to its modelDescription.xml: in
    initialization mode, with nothing set, every parameter and input reads back its XML start value."""
    import shutil

    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    md = read_model_description(str(fmus[name]))
    unzipped = extract(str(fmus[name]))
    try:
        fmu = FMU2Slave(
            guid=md.guid,
            unzipDirectory=unzipped,
            modelIdentifier=md.coSimulation.modelIdentifier,
            instanceName="defaults",
        )
        fmu.instantiate()
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        checked = 0
        for v in md.modelVariables:
            if v.causality not in ("parameter", "input") or v.start is None:
                continue
            get = {
                "Real": fmu.getReal,
                "Integer": fmu.getInteger,
                "Enumeration": fmu.getInteger,
                "Boolean": fmu.getBoolean,
            }.get(v.type)
            if get is None:  # String: not compared here
                continue
            parse = {"Real": float, "Integer": int, "Enumeration": int}.get(v.type, lambda x: x in ("true", "1"))
            start = parse(v.start)
            assert get([v.valueReference])[0] == start, (name, v.name, get([v.valueReference])[0], v.start)
            checked += 1
        assert checked > 0
        fmu.exitInitializationMode()
        fmu.terminate()
        fmu.freeInstance()
    finally:
        shutil.rmtree(unzipped, ignore_errors=True)


def test_rigidbody_reports_the_step_that_first_left_its_bounds(fmus):
    """Under the paper's disturbance and no input it tumbles: the error names the step where pitch first
    came within 0.05 rad of +-pi/2, with the finite state before it (not a NaN later)."""
    from fmpy import simulate_fmu

    messages = []
    with pytest.raises(Exception):
        simulate_fmu(
            str(fmus["RigidBody"]),
            start_values={"disturbance_scale": 1.0},
            logger=lambda *a: messages.append(a[-1].decode() if isinstance(a[-1], bytes) else str(a[-1])),
            debug_logging=False,
        )
    text = " ".join(messages)
    assert "pitch came within 0.05 rad of +-pi/2" in text and "before it q = [" in text and "nan" not in text, text


def test_the_layout_of_mixed_plots_only_fields_the_schemas_hold(tmp_path):
    """mixed: UAV 3's PD controller FMU publishes no gamma, w_hat_norm or tau_hat; the layout plots no
    series of them, and every series it has names a field its topic's schema declares."""
    from cosim.platoon.review.layout import layout_for
    from cosim.platoon.review.logread import log_channels, log_fields
    from cosim.platoon.running.run import run_scenario
    from cosim.platoon.scenario.model import load_scenario

    log = tmp_path / "mixed.mcap"
    run_scenario(load_scenario("mixed", ["run.t_stop=0.1"]), log_path=log)
    topics, n = log_channels(log)
    fields = log_fields(log)
    assert "gamma" not in fields["/uav3/control"] and "gamma" in fields["/uav1/control"]
    lay = layout_for(topics, n, fields)
    values = [p["value"] for k, c in lay["configById"].items() if k.startswith("Plot!") for p in c["paths"]]
    assert "/uav1/control.gamma" in values and not any(
        v.startswith("/uav3/control.") and "tau[" not in v for v in values
    )
    for v in values:
        topic, field = v.rsplit(".", 1)
        assert field.split("[")[0] in fields[topic], v


def test_dry_run_lists_and_limit_spreads(tmp_path, capsys):
    """``--dry-run`` lists the runs and runs none; ``--limit N`` runs N of them spread over the sweep
    (first and last included), and a later full run skips those."""
    path = tiny(tmp_path)
    assert main(["sweep", str(path), "--dry-run", "-o", str(tmp_path / "out")]) == 0
    out = capsys.readouterr().out.splitlines()
    ids = [r.run_id for r in load_sweep(path).runs]
    assert [line.split()[0] for line in out[:-1]] == ids and "controller.T = 4.0" in out[0]
    assert out[-1] == "tiny: 4 runs (dry run: nothing ran)" and not (tmp_path / "out").exists()
    assert main(["sweep", str(path), "--limit", "2", "--workers", "0", "--quiet", "-o", str(tmp_path / "out")]) == 0
    rows = [json.loads(line) for line in (tmp_path / "out" / "rows.jsonl").read_text().splitlines()]
    assert [r["run_id"] for r in rows] == [ids[0], ids[-1]]
    rows = run_sweep(load_sweep(path), tmp_path / "out", workers=0)
    lines = (tmp_path / "out" / "rows.jsonl").read_text().splitlines()
    assert [r["run_id"] for r in rows] == ids and len(lines) == 4  # the two limited runs did not run again


def _gfm_rows(text: str) -> list[list[str]]:
    """Every row of every GFM table in ``text`` as markdown-it-py parses it (inline text per cell)."""
    from markdown_it import MarkdownIt

    rows, row = [], []
    for t in MarkdownIt("commonmark").enable("table").parse(text):
        if t.type == "tr_open":
            row = []
        elif t.type in ("th_open", "td_open"):
            row.append("")
        elif t.type == "inline":
            row[-1] = "".join(c.content for c in t.children)  # as rendered: escapes undone, <br> kept
        elif t.type == "tr_close":
            rows.append(row)
    return rows


def test_the_markdown_tables_the_tools_write_parse_cell_for_cell():
    """The table ``cosim compare`` writes and the two conformance tables (``cosim conformance``) through
    a Markdown parser: a cell with pipes, backslashes and a line break stays one cell, its text whole,
    and every row keeps its column count."""
    from cosim.platoon.interop import conformance
    from cosim.platoon.review.markdown import table

    nasty = "|delta| at T \\ x|y\nsecond line"
    rows = _gfm_rows(table(["metric", "a|b"], [[nasty, "1"], ["plain", ""]]))
    assert rows == [["metric", "a|b"], ["|delta| at T \\ x|y<br>second line", "1"], ["plain", ""]]
    r = conformance.Row("2.0", "Feed|through", alone="ok | 0", notes=["a|b", "line\nbreak"])
    rows = _gfm_rows(conformance.markdown([r, conformance.Row("3.0", "BouncingBall")]))
    assert len(rows) == 3 and {len(x) for x in rows} == {8}  # with the model-exchange column
    assert rows[1][0] == "2.0/Feed|through (a|b; line<br>break)" and rows[1][1] == "ok | 0"
    rows = _gfm_rows(conformance.features_markdown([("units | ssc:Unit", {"cosim": "applied", "fmpy": "fails:\nx|y"})]))
    assert rows == [["SSP feature", "ours", "FMPy simulate_ssp"], ["units | ssc:Unit", "applied", "fails:<br>x|y"]]

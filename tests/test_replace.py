"""Bring your own component: platoon components replaced by FMUs from "another tool" (our C FMUs
RigidBody and PdController, written against the FMI 2.0 headers with their own variable names)."""

from __future__ import annotations

import json
import tomllib
from pathlib import Path

import jsonschema
import numpy as np
import pytest
import tomli_w
from mcap.reader import make_reader

from cosim.core.engines import run_in_subprocess
from cosim.core.fmu import FmuComponent
from cosim.core.replace import ReplacementError, expand_map, replace_component
from cosim.core.system import ComponentSpec, Connection, SystemDescription
from cosim.core.variables import Variable
from cosim.platoon.cli import main
from cosim.platoon.components import PlantComponent
from cosim.platoon.components.fmu_catalogue import builtin_path, ensure_fmus
from cosim.platoon.interop.ssp_export import export_ssp
from cosim.platoon.review.report import report
from cosim.platoon.running.run import run_scenario
from cosim.platoon.scenario.model import load_scenario, resolve_path

from .scenario_helpers import paper_raw


def _messages(path: Path, skip_events: bool = True):
    out = []
    with open(path, "rb") as f:
        for schema, channel, message in make_reader(f).iter_messages():
            if skip_events and channel.topic == "/events":
                continue
            out.append((channel.topic, message.log_time, message.data))
    return out


def test_foreign_c_plant_matches_the_pinocchio_plant():
    """RigidBody.fmu (Newton-Euler in ZYX Euler angles, written out by hand, one RK4 step per step) against
    our Pinocchio plant (RK4, substeps 1) on the paper's drag and disturbance, a tumbling start and a
    varying force, over 2 s at h = 1 ms."""
    h, T = 1e-3, 2.0
    eta0, v0 = [0.3, -0.2, 1.0, 0.1, -0.15, 0.4], [0.5, 0.1, -0.2, 0.3, -0.2, 0.5]
    ours = PlantComponent("plant", {"eta0": eta0, "eta_dot0": v0})
    theirs = FmuComponent("body", builtin_path("RigidBody"), {"q0": eta0, "qd0": v0, "disturbance_scale": 1.0})
    G = np.array([0.0, 0.0, 5.0 * 9.81, 0.0, 0.0, 0.0])

    def tau(t):
        return G + np.array(
            [
                np.sin(3 * t),
                np.cos(2 * t),
                0.5 * np.sin(t),
                0.1 * np.sin(5 * t),
                0.05 * np.cos(4 * t),
                0.08 * np.sin(2 * t),
            ]
        )

    try:
        for c in (ours, theirs):
            c.setup(0.0)
        ours.inputs["tau"][:] = theirs.inputs["u"][:] = tau(0.0)
        ours.initialize(0.0)
        theirs.initialize(0.0)
        ours.exit_initialization(0.0)
        theirs.exit_initialization(0.0)
        worst = 0.0
        for k in range(int(round(T / h))):
            t = k * h
            ours.inputs["tau"][:] = theirs.inputs["u"][:] = tau(t)
            ours.do_step(t, h)
            theirs.do_step(t, h)
            for a, b in (("eta", "q"), ("eta_dot", "qd"), ("eta_ddot", "qdd")):
                worst = max(worst, float(np.abs(ours.outputs[a] - theirs.outputs[b]).max()))
        assert abs(ours.outputs["eta"][3]) > 1.0  # it tumbled: the rotational terms were exercised
        assert worst < 1e-6, worst  # measured 3.9e-12: the same equations, rounded differently
    finally:
        theirs.terminate()


def _paper_with(tmp_path: Path, fmu: list[dict], t_stop: float, name: str = "r.toml") -> Path:
    raw = paper_raw()
    raw["run"]["t_stop"] = t_stop
    raw["fmu"] = fmu
    p = tmp_path / name
    p.write_text(tomli_w.dumps(raw))
    return p


def test_our_fmus_replacing_every_component_equal_the_fmu_backend(tmp_path):
    """Every controller, every plant, the network and the reference replaced by our own FMUs through
    ``replaces`` (identity maps, inherited parameters): the FMU backend's log, byte for byte."""
    fm = ensure_fmus((5,))
    entries = [
        {"name": f"ours_{k}", "path": str(fm[ident].resolve()), "replaces": target}
        for k, (ident, target) in enumerate(
            [
                ("UavController", "controller_*"),
                ("UavPlant", "plant_*"),
                ("UavNetwork5", "network"),
                ("UavReference", "reference"),
            ]
        )
    ]
    sc = load_scenario(_paper_with(tmp_path, entries, 0.3))
    notes = []
    a = run_scenario(sc, log_path=tmp_path / "replaced.mcap", notes=notes.append)
    assert a.result.status == "ok" and len(notes) == 12
    assert all(r["missing"] == [] and r["derived"] == [] for r in a.metrics["replaced"].values())
    run_scenario(
        load_scenario(_paper_with(tmp_path, [], 0.3, "plain.toml")), backend="fmu", log_path=tmp_path / "fmu.mcap"
    )
    ma, mb = _messages(tmp_path / "replaced.mcap"), _messages(tmp_path / "fmu.mcap")
    assert len(ma) > 300 and ma == mb  # every message, byte for byte


def test_fmi3_plants_in_an_fmi2_platoon(tmp_path):
    """Mixed FMI versions: every plant an FMI 3.0 FMU (pythonfmu3, arrays) under the native controllers
    and the FMI 2.0 network: the native run's log, byte for byte."""
    fm = ensure_fmus((5,), fmi3=True)
    entry = {"name": "plants3", "path": str(fm["UavPlantFmi3"].resolve()), "replaces": "plant_*"}
    a = run_scenario(load_scenario(_paper_with(tmp_path, [entry], 0.3)), log_path=tmp_path / "fmi3.mcap")
    b = run_scenario(load_scenario(_paper_with(tmp_path, [], 0.3, "plain.toml")), log_path=tmp_path / "native.mcap")
    assert a.result.status == b.result.status == "ok"
    assert _messages(tmp_path / "fmi3.mcap") == _messages(tmp_path / "native.mcap")


def test_mixed_platoon_native_and_fmu_backends_agree(tmp_path):
    raw = tomllib.loads(resolve_path("mixed").read_text())
    raw["run"]["t_stop"] = 0.5
    p = tmp_path / "mixed.toml"
    p.write_text(tomli_w.dumps(raw))
    a = run_scenario(load_scenario(p), log_path=tmp_path / "n.mcap")
    b = run_scenario(load_scenario(p), backend="fmu", log_path=tmp_path / "f.mcap")
    assert a.result.status == b.result.status == "ok"
    assert _messages(tmp_path / "n.mcap") == _messages(tmp_path / "f.mcap")


def test_mixed_scenario_runs_to_the_end_and_reports_what_the_foreign_controller_lacks(tmp_path):
    log = tmp_path / "mixed.mcap"
    out = run_scenario(load_scenario("mixed"), log_path=log)
    m = out.metrics
    assert out.result.status == "ok" and m["t_end"] == pytest.approx(30.0)
    assert [u["uav"] for u in m["per_uav"]] == [1, 2, 3, 4, 5]
    for u in m["per_uav"]:  # every UAV has its funnel metrics, the foreign-controlled one too
        assert all(np.isfinite(u["max_funnel_ratio"])) and all(np.isfinite(u["delta_end"]))
    r3 = m["replaced"]["controller_3"]
    assert r3["fmu"] == "PdController.fmu" and {"tau_hat", "zeta", "gamma"} <= set(r3["missing"])
    assert set(r3["derived"]) == {"delta", "s", "lower", "upper", "breach"}
    assert "link_up" in r3["dropped_inputs"]
    r2 = m["replaced"]["plant_2"]
    assert r2["fmu"] == "RigidBody.fmu" and r2["held_inputs"] == {"network.valid_2": 1.0, "controller_2.valid": 1.0}
    assert set(r2["derived"]) == {"position", "quaternion", "saturated"} and "tau_dist" in r2["missing"]
    assert {"q0", "qd0", "d_lin", "d_quad", "disturbance_scale"} <= set(r2["inherited_parameters"])
    # ppc_pt still drives UAVs 1, 2, 4 and 5 into the funnel; the PD law on UAV 3 leaves it
    assert all(m["per_uav"][i]["breach_events"] == [0] * 6 for i in (0, 1, 3, 4))

    # the log: UAV 3's messages carry what exists, each valid against its own channel's schema
    with open(log, "rb") as f:
        seen = {}
        for schema, channel, message in make_reader(f).iter_messages():
            if channel.message_encoding == "json" and channel.topic not in seen:
                seen[channel.topic] = json.loads(message.data)
                jsonschema.validate(seen[channel.topic], json.loads(schema.data))
    assert set(seen["/uav3/control"]) == {"t", "tau"}
    assert set(seen["/uav3/error"]) == {"t", "delta", "lower", "upper", "s", "breach"}
    assert "tau_hat" in seen["/uav4/control"] and "tau_dist" not in seen["/uav2/state"]

    files, missing = report(log, tmp_path / "report")
    page = (tmp_path / "report" / "index.html").read_text()
    assert "controller_3 is PdController.fmu" in page and "tau_hat" in page
    assert "plant_2 is RigidBody.fmu" in page
    assert any(p.name == "disturbance.png" for p in files)  # drawn for the UAVs that estimate it


def _bad(tmp_path: Path, entry: dict, capsys, extra: list[dict] | None = None) -> str:
    base = {
        "name": "pd",
        "path": "builtin:PdController",
        "replaces": "controller_3",
        "map": {"x": "eta", "v": "eta_dot", "xp": "pred_eta", "vp": "pred_eta_dot", "u": "tau"},
    }
    path = _paper_with(tmp_path, [{**base, **entry}] + (extra or []), 0.1)
    capsys.readouterr()
    code = main(["run", str(path), "-o", str(tmp_path / "bad.mcap"), "--quiet"])
    err = capsys.readouterr().err.strip()
    assert code == 2 and len(err.splitlines()) == 1, err
    assert not (tmp_path / "bad.mcap").exists()
    return err


def test_bad_replacements_exit_2_with_one_line(tmp_path, capsys):
    assert "unknown component" in _bad(tmp_path, {"replaces": "controller_9"}, capsys)
    assert "'zz'" in _bad(tmp_path, {"map": {"x": "eta", "u": "tau", "zz": "eta"}}, capsys)  # no such FMU variable
    err = _bad(tmp_path, {"map": {"x": "eta", "u": "tau", "v": "no_such"}}, capsys)
    assert "no variable 'no_such'" in err
    err = _bad(tmp_path, {"map": {"u": "eta_dot"}}, capsys)
    assert "is an output" in err and "is an input" in err
    err = _bad(tmp_path, {"map": {"x": "pred_eta_dot", "u": "tau"}}, capsys)
    assert "unit 'm' -> 'm/s'" in err
    err = _bad(tmp_path, {}, capsys, [{"name": "pd2", "path": "builtin:PdController", "replaces": "controller_*"}])
    assert "already replaces" in err
    err = _bad(tmp_path, {"map": {"x": "eta"}}, capsys)  # nothing feeds the plant's tau
    assert "no output for our tau" in err and "plant_3.tau" in err


def test_scalar_and_vector_maps_rewrite_the_connections():
    """The core edit on a small description: a vector rule and a scalar-by-scalar map."""
    ours = [Variable("y", "input", 3, "m"), Variable("u", "output", 3, "N"), Variable("extra", "output")]
    theirs = [Variable("pos", "input", 3, "m")] + [Variable(f"F{a}", "output", 1, "N") for a in "xyz"]
    desc = SystemDescription(
        "s",
        (ComponentSpec("src", "k"), ComponentSpec("c", "k"), ComponentSpec("dst", "k")),
        (Connection("src", "y", "c", "y"), Connection("c", "u", "dst", "f")),
        0.0,
        1.0,
        0.1,
    )
    given = {"pos": "y", "Fx": "u[1]", "Fy": "u[2]", "Fz": "u[3]"}
    m = expand_map(theirs, ours, given, "test")
    assert m.ours_to_theirs == {
        "y[1]": "pos[1]",
        "y[2]": "pos[2]",
        "y[3]": "pos[3]",
        "u[1]": "Fx",
        "u[2]": "Fy",
        "u[3]": "Fz",
    }
    rep = replace_component(desc, ComponentSpec("c", "fmu", source="x.fmu"), theirs, ours, given)
    assert rep.description.connections == (
        Connection("src", "y", "c", "pos"),
        Connection("c", "Fx", "dst", "f[1]"),
        Connection("c", "Fy", "dst", "f[2]"),
        Connection("c", "Fz", "dst", "f[3]"),
    )
    assert rep.missing_outputs == ["extra"] and rep.description.component("c").replaced.kind == "k"
    with pytest.raises(ReplacementError, match="has 3 entries, our"):
        expand_map([Variable("pos", "input", 3)], [Variable("y", "input", 2)], {"pos": "y"}, "test")
    with pytest.raises(ReplacementError, match="only part of our input y"):
        replace_component(
            desc, ComponentSpec("c", "fmu"), theirs, ours, {"Fx": "u[1]", "Fy": "u[2]", "Fz": "u[3]", "pos[1]": "y[1]"}
        )


def test_ssp_with_replacements_runs_in_libcosim(tmp_path):
    raw = tomllib.loads(resolve_path("mixed").read_text())
    raw["run"]["t_stop"] = 1.0
    (tmp_path / "mixed.toml").write_text(tomli_w.dumps(raw))
    ssp = export_ssp(load_scenario(tmp_path / "mixed.toml"), tmp_path / "mixed.ssp")
    observe = [f"plant_{i}.eta[{j}]" if i != 2 else f"plant_2.q[{j}]" for i in range(1, 6) for j in range(1, 7)]
    runs = {}
    for engine in ("libcosim", "cosim"):
        code, run, err = run_in_subprocess(engine, ssp, observe, tmp_path / f"{engine}.npz")
        assert code == 0 and run is not None, err[-2000:]
        runs[engine] = run.values
    assert runs["libcosim"].shape == (1000, 30) and np.isfinite(runs["libcosim"]).all()
    assert np.abs(runs["libcosim"] - runs["cosim"]).max() < 1e-9  # ours: Jacobi, as libcosim

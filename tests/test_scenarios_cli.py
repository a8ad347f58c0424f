"""Scenario files and the cosim command line: validation messages, exit codes, the shipped scenario."""

from __future__ import annotations

import json

import numpy as np
import pytest

from cosim.platoon.cli import main
from cosim.platoon.errors import ScenarioError
from cosim.platoon.running.run import run_scenario
from cosim.platoon.scenario.checks import check_scenario
from cosim.platoon.scenario.model import load_scenario

from .scenario_helpers import scenario, write_scenario


def _check(capsys, path, *extra):
    code = main(["check", str(path), *extra])
    cap = capsys.readouterr()
    return code, cap.out + cap.err


def test_paper_scenario_is_default_and_clean(capsys):
    sc = load_scenario()
    assert sc.run.name == "paper" and sc.platoon.count == 5 and sc.preset == "ppc_pt"
    assert check_scenario(sc) == []
    assert main(["check"]) == 0
    assert main(["scenarios"]) == 0
    assert "paper" in capsys.readouterr().out


@pytest.mark.parametrize(
    "changes, message",
    [
        ({"platoon": {"initial_spacing": None, "initial_eta": [[0.0] * 6] * 5}}, "literal Table 1 state"),
        ({"platoon": {"initial_spacing": 0.0}}, "same point"),
        ({"platoon": {"initial_spacing": 0.03}}, "Assumption 2 needs 0.05 < distance < 10.0"),
        ({"platoon": {"initial_spacing": 3.9}}, "initial delta_x = 1.9 is outside its funnel"),
        ({"controller": {"rho_0": 3.0}}, "Remark 3"),
        ({"controller": {"preset": "ppc", "k_const": 300.0}}, "k_const = 300"),
        ({"controller": {"K_kap_scale": 2000.0}}, "largest admissible macro step is 0.0005 s"),
        ({"controller": {"gamma_cap": False}}, "gamma_cap = true"),
        ({"platoon": {"vehicle": "missing.urdf"}}, "missing.urdf: no such file"),
        ({"plant": {"actuation": "rotors"}}, "declares no rotors (<cosim_rotor>"),
    ],
    ids=[
        "table1",
        "same-point",
        "too-close",
        "outside-funnel",
        "remark3",
        "gain",
        "observer-gain",
        "uncapped",
        "missing-urdf",
        "rotors-without-rotors",
    ],
)
def test_check_refuses(tmp_path, capsys, changes, message):
    path = write_scenario(tmp_path, changes)
    code, text = _check(capsys, path)
    assert code == 2, text
    assert message in text and str(path) in text


@pytest.mark.parametrize(
    "changes, message",
    [
        ({"network": {"rang": 3.0}}, "unknown key 'network.rang'"),
        ({"platoon": {"count": 0}}, "key 'platoon.count' = 0: Input should be greater than or equal to 1"),
        ({"run": {"master": "newton"}}, "key 'run.master' = 'newton'"),
        ({"controller": {"lamda1": 0.5}}, "unknown key 'controller.lamda1'"),
        (
            {"controller": {"lambda1": 1.5}},
            "key 'controller.lambda1' = 1.5: out of range; allowed: a number or 6 numbers in (0, 1)",
        ),
        (
            {"controller": {"preset": "pid"}},
            "key 'controller.preset' = 'pid': not allowed; allowed: one of baseline, ppc, pt, ppc_pt",
        ),
        ({"controller": {"T": "abc"}}, "key 'controller.T' = 'abc': not a number; allowed: a number > 0"),
        ({"reference": {"eta_0": [1, 2, 3]}}, "key 'reference.eta_0' = [1, 2, 3]: 3 values"),
        ({"plant": {"substeps": 1.0}}, "key 'plant.substeps' = 1.0: not an integer"),
        ({"network": {"seed": -1}}, "key 'network.seed' = -1: out of range; allowed: an integer >= 0"),
        ({"run": {"t_stop": "30"}}, "key 'run.t_stop' = '30': Input should be a valid number"),
        ({"run": {"h": 0.003, "t_stop": 1.0}}, "multiple of h"),
        ({"platoon": {"initial_eta": [[0.0] * 6] * 5}}, "exactly one of initial_eta"),
        ({"bogus": {"x": 1}}, "unknown key 'bogus'"),
    ],
)
def test_bad_values_name_the_key(tmp_path, capsys, changes, message):
    path = write_scenario(tmp_path, changes)
    code, text = _check(capsys, path)
    assert code == 2
    assert message in text and str(path) in text


def test_not_toml_and_missing_file(tmp_path, capsys):
    p = tmp_path / "broken.toml"
    p.write_text("[run\nname = ")
    code, text = _check(capsys, p)
    assert code == 2 and "not valid TOML" in text and "broken.toml" in text
    code, text = _check(capsys, tmp_path / "nope.toml")
    assert code == 2 and "no such file" in text


def test_set_overrides(tmp_path, capsys):
    assert main(["check", "--set", "controller.T=15", "--set", "run.t_stop=10"]) == 0
    code, text = _check(capsys, "paper", "--set", "controller.T")
    assert code == 2 and "expected key=value" in text
    sc = load_scenario(overrides=["controller.T=15", "reference.kind=line", 'run.name="x"'])
    assert sc.controller.T == 15 and sc.controller_params().T == 15
    assert sc.reference.kind == "line" and sc.run.name == "x"


def test_set_value_is_data_not_code(tmp_path):
    # a value that would be code in Python is just a string in TOML terms; it ends up as a bad value
    with pytest.raises(ScenarioError, match="run.t_stop"):
        load_scenario(overrides=["run.t_stop=__import__('os').getcwd()"])


def test_cli_run_writes_log_and_metrics(tmp_path, capsys):
    out, mj = tmp_path / "r.mcap", tmp_path / "m.json"
    code = main(["run", "--set", "run.t_stop=0.2", "-o", str(out), "--metrics-json", str(mj)])
    text = capsys.readouterr().out
    assert code == 0
    assert "max ratio" in text and "real-time factor" in text
    m = json.loads(mj.read_text())
    assert m["status"] == "ok" and m["steps"] == 200 and out.stat().st_size > 0


def test_cli_run_bad_input_exit_2(tmp_path, capsys):
    assert main(["run", "--set", "platoon.initial_spacing=0", "-o", str(tmp_path / "x.mcap")]) == 2
    assert not (tmp_path / "x.mcap").exists()


def test_executable_exit_status_and_outputs(tmp_path):
    """The ``cosim`` executable's entry (``cosim.platoon.console``: main, then the collector frozen for
    the exit) keeps main's status and loses nothing of what was written: the whole table on a pipe, a
    valid log."""
    import subprocess
    import sys

    from mcap.reader import make_reader

    cmd = [sys.executable, "-m", "cosim.platoon.console", "run", "--set", "run.t_stop=0.05", "-o", "r.mcap"]
    ok = subprocess.run(cmd, cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert ok.returncode == 0, ok.stderr
    assert ok.stdout.rstrip().endswith("r.layout.json") and " all " in ok.stdout
    with open(tmp_path / "r.mcap", "rb") as f:
        assert make_reader(f).get_summary().statistics.message_count > 0
    bad = subprocess.run(
        [*cmd[:5], "platoon.initial_spacing=0", "-o", "x.mcap"], cwd=tmp_path, capture_output=True, text=True
    )
    assert bad.returncode == 2 and "initial_spacing" in bad.stderr + bad.stdout
    assert not (tmp_path / "x.mcap").exists()


def test_the_entry_point_imports_the_command_line_with_the_collector_off():
    """The ``cosim`` executable's entry point (``cosim.platoon.console``): the command line's imports
    without a pass of the cyclic collector (about 200 with it on), then, when the command's arguments
    are parsed, the collector on with what the imports made frozen; the command's status kept."""
    import subprocess
    import sys

    code = (
        "import argparse, gc, sys; passes, seen = [], []; "
        "gc.callbacks.append(lambda phase, info: passes.append(1) if phase == 'start' else None); "
        "parse = argparse.ArgumentParser.parse_args\n"
        "def parse_args(self, *a, **k):\n"
        "    seen.append((len(passes), gc.isenabled(), gc.get_freeze_count()))\n"
        "    return parse(self, *a, **k)\n"
        "argparse.ArgumentParser.parse_args = parse_args\n"
        "from cosim.platoon import console; assert 'cosim.platoon.cli' not in sys.modules\n"
        "sys.argv = ['cosim', 'scenarios']; passes.clear()\n"
        "try:\n    console.console()\n"
        "except SystemExit as e:\n"
        "    print(e.code, *seen[0], file=sys.stderr)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    status, passes, enabled, frozen = out.stderr.split()[-4:]
    assert (status, passes, enabled) == ("0", "0", "True"), out.stderr
    assert int(frozen) > 50_000  # the imports' objects (numpy's, pydantic's, Pinocchio's, ours)
    assert "paper" in out.stdout  # the command ran


def test_mixed_vehicle_platoon(tmp_path):
    sc = scenario(
        tmp_path, {"run": {"t_stop": 3.0}, "platoon": {"count": 3, "vehicle": ["paper_uav", "quad_x", "hex_tilted"]}}
    )
    assert check_scenario(sc) == []
    m = run_scenario(sc, log_path=None).metrics
    assert m["status"] == "ok" and m["platoon"]["breach_events"] == 0
    # each controller's gains follow its own vehicle's M: the 1.5 kg quad needs less thrust
    hover = [u["max_abs_tau"][2] for u in m["per_uav"]]
    assert hover[1] < hover[2] < hover[0]


def test_rotor_actuated_hexarotor(tmp_path):
    """Through the rotors (thrust limits): small errors are tracked; the paper's initial errors ask for
    more lateral force than a 30-degree tilt gives, and the saturation is reported (Remark 6)."""
    small = scenario(
        tmp_path,
        {
            "run": {"t_stop": 5.0},
            "reference": {"eta_0": [0.1, 0.1, 0.1, 0.05, 0.05, 0.05]},
            "platoon": {"count": 2, "vehicle": "hex_tilted", "initial_spacing": 1.9},
            "plant": {"actuation": "rotors"},
        },
    )
    m = run_scenario(small, log_path=None).metrics
    assert m["status"] == "ok" and m["platoon"]["breach_events"] == 0
    assert m["platoon"]["saturated_time_s"] == 0.0 and m["platoon"]["delta_norm_end"] < 0.05
    big = scenario(
        tmp_path,
        {"run": {"t_stop": 1.0}, "platoon": {"count": 2, "vehicle": "hex_tilted"}, "plant": {"actuation": "rotors"}},
    )
    m = run_scenario(big, log_path=None).metrics
    assert m["platoon"]["saturated_time_s"] > 0.1


def _line_run(tmp_path, mode):
    return run_scenario(
        scenario(
            tmp_path,
            {
                "run": {"t_stop": 25.0},
                "reference": {"kind": "line", "eta_0": [0.0] * 6, "velocity": [2.0, 0, 0, 0, 0, 0]},
                "platoon": {"count": 2},
                "controller": {"lumped_error": mode},
            },
        ),
        log_path=None,
    ).metrics


def test_moving_reference_relative_vs_absolute(tmp_path):
    rel, ab = _line_run(tmp_path, "relative"), _line_run(tmp_path, "absolute")
    d_rel = np.array([u["delta_end"] for u in rel["per_uav"]])
    d_ab = np.array([u["delta_end"] for u in ab["per_uav"]])
    assert np.max(np.abs(d_rel)) < 2e-3  # zero steady spacing error
    # absolute mode: eps = eta' + mu zeta -> 0 holds zeta = -v/mu: a steady lag along x
    assert d_ab[0, 0] < -0.02 and abs(d_ab[0, 0]) > 20 * np.max(np.abs(d_rel))
    assert rel["platoon"]["breach_events"] == 0 and ab["platoon"]["breach_events"] == 0

"""Hostile input and output paths: each case exits 2 with one line naming the key, file or option,
and writes nothing (a first part of the reliability suite)."""

from __future__ import annotations

import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

from .scenario_helpers import paper_raw, write_scenario


def _cosim(cwd: Path, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "cosim.platoon.cli", *args], cwd=cwd, capture_output=True, text=True)


def _one_line_exit_2(r: subprocess.CompletedProcess, *needles: str, lines: int | None = 2) -> None:
    """Exit 2, no traceback, one line per problem (``lines``: at most; argparse's own errors add its
    usage line; ``cosim check`` lists every problem, one a line)."""
    err = r.stderr.strip()
    assert r.returncode == 2, (r.returncode, r.stderr)
    assert "Traceback" not in err and err, err
    assert lines is None or len(err.splitlines()) <= lines, err
    for n in needles:
        assert n in err, (n, err)


@pytest.mark.parametrize("changes, needles", [
    ({"run": {"t_stop": 1e308}}, ["run", "max_steps"]),
    ({"run": {"h": 1e-9}}, ["max_steps", "raise run.max_steps"]),
    ({"run": {"t_stop": True}}, ["run.t_stop", "valid number"]),
    ({"platoon": {"count": "5"}}, ["platoon.count", "valid integer"]),
    ({"network": {"seed": -1}}, ["network.seed", ">= 0"]),
    ({"controller": {"rbf_count": 1_000_000_000}}, ["controller.rbf_count", "[1, 1000]"]),
    ({"controller": {"preset": {}}}, ["controller.preset", "not a string"]),
    ({"run": {"name": "../../x"}}, ["run.name", "pattern"]),
    ({"platoon": {"initial_spacing": None, "initial_eta": [[1.5 * i, 0, 0, 0, -1.75 if i else 0.0, 0] for i in range(5)]}},
     ["UAV 2: initial pitch theta = -1.75", "singular"]),
])
def test_bad_scenarios_are_refused_by_check(tmp_path, changes, needles):
    path = write_scenario(tmp_path, changes)
    before = sorted(tmp_path.iterdir())
    _one_line_exit_2(_cosim(tmp_path, "check", str(path)), *needles, lines=None)
    assert sorted(tmp_path.iterdir()) == before


def test_deeply_nested_toml_is_one_line(tmp_path):
    p = tmp_path / "deep.toml"
    p.write_text("x = " + "[" * 50_000 + "]" * 50_000 + "\n")
    _one_line_exit_2(_cosim(tmp_path, "check", str(p)), "deep.toml")


def test_set_value_types_are_strict(tmp_path):
    _one_line_exit_2(_cosim(tmp_path, "check", "--set", "controller.T=abc"), "controller.T", "not a number")
    _one_line_exit_2(_cosim(tmp_path, "check", "--set", "run.h=\"0.001\""), "run.h", "valid number")


def test_set_initial_eta_replaces_initial_spacing(tmp_path):
    eta = [[1.5 * i, 0.0, 0.0, 0.0, 0.0, 0.0] for i in range(5)]
    r = _cosim(tmp_path, "check", "--set", f"platoon.initial_eta={eta}")
    assert r.returncode == 0, r.stderr


@pytest.mark.parametrize("arg", ["5,x", "0", "-3"])
def test_bad_network_sizes(tmp_path, arg):
    _one_line_exit_2(_cosim(tmp_path, "build-fmus", "-o", str(tmp_path / "f"), "--network-sizes", arg),
                     "--network-sizes")
    assert not (tmp_path / "f").exists() or not any((tmp_path / "f").iterdir())


def test_outputs_never_go_onto_inputs_or_each_other(tmp_path):
    scen = write_scenario(tmp_path, {"run": {"t_stop": 0.01}})
    original = scen.read_bytes()
    _one_line_exit_2(_cosim(tmp_path, "run", str(scen), "-o", str(scen), "--force"), "-o", "input")
    assert scen.read_bytes() == original
    _one_line_exit_2(_cosim(tmp_path, "run", str(scen), "-o", "a.mcap", "--metrics-json", "a.mcap"),
                     "--metrics-json", "same file")
    (tmp_path / "folder").mkdir()
    _one_line_exit_2(_cosim(tmp_path, "run", str(scen), "-o", "folder"), "folder", "is a folder")
    assert not (tmp_path / "a.mcap").exists()


def test_ssp_with_infinite_stop_time_or_bare_connection(tmp_path):
    ssd = ('<?xml version="1.0"?><ssd:SystemStructureDescription xmlns:ssd="http://ssp-standard.org/SSP1/'
           'SystemStructureDescription" version="1.0" name="x"><ssd:System name="s"><ssd:Connections>'
           '{cons}</ssd:Connections></ssd:System><ssd:DefaultExperiment startTime="0" stopTime="{stop}"/>'
           '</ssd:SystemStructureDescription>')
    for name, stop, cons, needle in (("inf.ssp", "inf", "", "stopTime"),
                                     ("bare.ssp", "1", "<ssd:Connection/>", "ssd:Connection needs")):
        p = tmp_path / name
        with zipfile.ZipFile(p, "w") as z:
            z.writestr("SystemStructure.ssd", ssd.format(stop=stop, cons=cons))
        _one_line_exit_2(_cosim(tmp_path, "run", str(p), "-o", str(tmp_path / f"{name}.mcap")), needle)
        assert not (tmp_path / f"{name}.mcap").exists()


def test_paper_raw_is_untouched():
    assert paper_raw()["run"]["name"] == "paper"

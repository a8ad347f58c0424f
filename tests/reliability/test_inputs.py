"""Hostile input and output paths: each case exits 2 with one line naming the key, file or option,
and writes nothing (a first part of the reliability suite)."""

from __future__ import annotations

import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

import robots
from cosim.platoon.scenario.model import resolve_path

from ..scenario_helpers import paper_raw, write_scenario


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


@pytest.mark.parametrize(
    "changes, needles",
    [
        ({"run": {"t_stop": 1e308}}, ["run", "max_steps"]),
        ({"run": {"h": 1e-9}}, ["max_steps", "raise run.max_steps"]),
        ({"run": {"t_stop": True}}, ["run.t_stop", "valid number"]),
        ({"platoon": {"count": "5"}}, ["platoon.count", "valid integer"]),
        ({"network": {"seed": -1}}, ["network.seed", ">= 0"]),
        ({"controller": {"rbf_count": 1_000_000_000}}, ["controller.rbf_count", "[1, 1000]"]),
        ({"controller": {"preset": {}}}, ["controller.preset", "not a string"]),
        ({"run": {"name": "../../x"}}, ["run.name", "pattern"]),
        (
            {
                "platoon": {
                    "initial_spacing": None,
                    "initial_eta": [[1.5 * i, 0, 0, 0, -1.75 if i else 0.0, 0] for i in range(5)],
                }
            },
            ["UAV 2: initial pitch theta = -1.75", "singular"],
        ),
    ],
)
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
    _one_line_exit_2(_cosim(tmp_path, "check", "--set", 'run.h="0.001"'), "run.h", "valid number")


def test_set_initial_eta_replaces_initial_spacing(tmp_path):
    eta = [[1.5 * i, 0.0, 0.0, 0.0, 0.0, 0.0] for i in range(5)]
    r = _cosim(tmp_path, "check", "--set", f"platoon.initial_eta={eta}")
    assert r.returncode == 0, r.stderr


@pytest.mark.parametrize("arg", ["5,x", "0", "-3"])
def test_bad_network_sizes(tmp_path, arg):
    _one_line_exit_2(
        _cosim(tmp_path, "build-fmus", "-o", str(tmp_path / "f"), "--network-sizes", arg), "--network-sizes"
    )
    assert not (tmp_path / "f").exists() or not any((tmp_path / "f").iterdir())


def test_outputs_never_go_onto_inputs_or_each_other(tmp_path):
    scen = write_scenario(tmp_path, {"run": {"t_stop": 0.01}})
    original = scen.read_bytes()
    _one_line_exit_2(_cosim(tmp_path, "run", str(scen), "-o", str(scen), "--force"), "-o", "input")
    assert scen.read_bytes() == original
    _one_line_exit_2(
        _cosim(tmp_path, "run", str(scen), "-o", "a.mcap", "--metrics-json", "a.mcap"), "--metrics-json", "same file"
    )
    (tmp_path / "folder").mkdir()
    _one_line_exit_2(_cosim(tmp_path, "run", str(scen), "-o", "folder"), "folder", "is a folder")
    assert not (tmp_path / "a.mcap").exists()


def test_ssp_with_infinite_stop_time_or_bare_connection(tmp_path):
    ssd = (
        '<?xml version="1.0"?><ssd:SystemStructureDescription xmlns:ssd="http://ssp-standard.org/SSP1/'
        'SystemStructureDescription" version="1.0" name="x"><ssd:System name="s"><ssd:Connections>'
        '{cons}</ssd:Connections></ssd:System><ssd:DefaultExperiment startTime="0" stopTime="{stop}"/>'
        "</ssd:SystemStructureDescription>"
    )
    for name, stop, cons, needle in (
        ("inf.ssp", "inf", "", "stopTime"),
        ("bare.ssp", "1", "<ssd:Connection/>", "ssd:Connection needs"),
    ):
        p = tmp_path / name
        with zipfile.ZipFile(p, "w") as z:
            z.writestr("SystemStructure.ssd", ssd.format(stop=stop, cons=cons))
        _one_line_exit_2(_cosim(tmp_path, "run", str(p), "-o", str(tmp_path / f"{name}.mcap")), needle)
        assert not (tmp_path / f"{name}.mcap").exists()


def test_zip_bomb_is_refused_before_extraction(tmp_path):
    """A small file that would unpack to 600 MiB: refused with the limit and how to raise it."""
    bomb = tmp_path / "bomb.fmu"
    with zipfile.ZipFile(bomb, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("modelDescription.xml", "<fmiModelDescription/>")
        with z.open("resources/zeros.bin", "w") as f:
            block = bytes(2**20)
            for _ in range(600):
                f.write(block)
    assert bomb.stat().st_size < 5 * 2**20
    raw = paper_raw()
    raw["fmu"] = [{"name": "bomb", "path": str(bomb), "connect": []}]
    import tomli_w

    scen = tmp_path / "bomb.toml"
    scen.write_text(tomli_w.dumps(raw))
    tmpdir = tmp_path / "tmp"
    tmpdir.mkdir()
    import os

    r = subprocess.run(
        [sys.executable, "-m", "cosim.platoon.cli", "check", str(scen)],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        env={**os.environ, "TMPDIR": str(tmpdir)},
    )
    _one_line_exit_2(r, "refusing to extract", "600 MiB", "COSIM_MAX_ARCHIVE_BYTES", lines=None)
    assert list(tmpdir.iterdir()) == []  # nothing was unpacked


def test_metrics_table_prints_huge_and_missing_values_cleanly():
    from cosim.platoon.running.monitor import format_table

    u = {
        "uav": 1,
        "max_funnel_ratio": [9.3e21] * 6,
        "breach_events": [0] * 6,
        "delta_at_T": [None] * 6,
        "delta_end": [1e30] * 6,
        "converged_after_s": [None] * 6,
        "max_abs_tau": [3.7e286] * 6,
        "max_abs_tau_minus_G": [1.0] * 6,
        "min_distance": 1.0,
        "max_distance": 2.0,
        "link_down_time_s": 0.0,
    }
    p = {
        "max_funnel_ratio": 9.3e21,
        "breach_events": 3,
        "delta_norm_at_T": None,
        "delta_norm_end": 1e30,
        "converged_after_s": None,
        "max_abs_tau": 3.7e286,
        "max_abs_tau_minus_G": 1.0,
        "min_neighbour_distance": 1.0,
        "max_neighbour_distance": 2.0,
        "link_down_time_s": 0.0,
        "T": 20.0,
        "lambda1_rho_T": [0.04] * 6,
        "collisions": 0,
    }
    table = format_table(
        {"status": "failed", "per_uav": [u], "platoon": p, "wall_time_s": 1.0, "real_time_factor": None}
    )
    lines = table.splitlines()
    assert "9.30e+21" in lines[2] and "3.70e+286" in lines[2] and "9307584441683910066176" not in table
    assert len(lines[2]) == len(lines[1])  # the columns hold


# --- fuzzing: the loaders either accept or say why in their own error type, never anything else ------
from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

_scalars = st.one_of(
    st.none(), st.booleans(), st.integers(-(10**12), 10**12), st.floats(allow_nan=True), st.text(max_size=8), st.dates()
)
_values = st.recursive(
    _scalars,
    lambda inner: st.lists(inner, max_size=6) | st.dictionaries(st.text(max_size=6), inner, max_size=4),
    max_leaves=12,
)
_keys = st.sampled_from(["run", "platoon", "controller", "plant", "network", "reference", "log", "fmu", "bogus"])
_fields = st.sampled_from(
    [
        "t_stop",
        "h",
        "count",
        "preset",
        "T",
        "range",
        "seed",
        "eta_0",
        "vehicle",
        "offset",
        "initial_spacing",
        "initial_eta",
        "D_lin",
        "log_every",
        "name",
        "substeps",
        "kind",
    ]
)


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(changes=st.dictionaries(_keys, st.dictionaries(_fields, _values, max_size=3), max_size=3))
def test_fuzz_scenario_loader(tmp_path, changes):
    import tomli_w

    from cosim.platoon.errors import ScenarioError
    from cosim.platoon.scenario.checks import check_scenario
    from cosim.platoon.scenario.model import load_scenario

    raw = paper_raw()
    for section, fields in changes.items():
        node = raw.setdefault(section, {})
        if isinstance(node, dict):
            node.update({k: v for k, v in fields.items() if v is not None})
    path = tmp_path / "fuzz.toml"
    try:
        path.write_text(tomli_w.dumps(raw))
    except (TypeError, ValueError):
        return  # not representable in TOML at all
    try:
        sc = load_scenario(path)
    except ScenarioError as exc:
        assert str(exc).startswith(str(path)) or "fuzz.toml" in str(exc)
        return
    assert isinstance(check_scenario(sc), list)


@settings(max_examples=80, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(
    ssd=st.one_of(
        st.binary(max_size=300),
        st.text(max_size=300).map(str.encode),
        st.sampled_from(
            [
                b"<ssd:SystemStructureDescription xmlns:ssd='http://ssp-standard.org/SSP1/"
                b"SystemStructureDescription'><ssd:System/></ssd:SystemStructureDescription>",
                b"<a><b/></a>",
            ]
        ),
    )
)
def test_fuzz_ssp_reader(tmp_path, ssd):
    from cosim.core.errors import FMUError, SSPError
    from cosim.core.ssp_read import read_ssp

    p = tmp_path / "fuzz.ssp"
    with zipfile.ZipFile(p, "w") as z:
        z.writestr("SystemStructure.ssd", ssd)
    try:
        pkg = read_ssp(p)
    except (SSPError, FMUError):
        return
    pkg.cleanup()


# --- vehicle variants ---------------------------------------------------------------------------------
def test_rotors_that_give_neither_every_wrench_nor_thrust_and_torques_are_refused(tmp_path):
    """A quadrotor flies through the cascade (docs/control-law.md §9); two rotors cannot (rank 2)."""
    r = _cosim(tmp_path, "check", "--set", 'platoon.vehicle="quad_x"', "--set", 'plant.actuation="rotors"')
    assert r.returncode == 0, r.stderr
    quad = robots.path("quad_x").read_text()
    two = "\n".join(
        line for line in quad.splitlines() if not any(f'<cosim_rotor link="rotor_{k}"' in line for k in (3, 4))
    )
    (tmp_path / "bi.urdf").write_text(two)
    _one_line_exit_2(
        _cosim(tmp_path, "check", "--set", 'platoon.vehicle="bi.urdf"', "--set", 'plant.actuation="rotors"'),
        "bi.urdf",
        "rank-2",
        "neither",
        lines=None,
    )


def test_rotor_saturation_is_predicted_with_a_warning(tmp_path):
    r = _cosim(tmp_path, "check", "--set", 'platoon.vehicle="hex_tilted"', "--set", 'plant.actuation="rotors"')
    assert r.returncode == 0, r.stderr
    assert "warning: UAV 1: its first command" in r.stderr and "Remark 6" in r.stderr
    r = _cosim(tmp_path, "check", "hex_rotors")
    assert r.returncode == 0 and "warning" not in r.stderr, r.stderr


@pytest.mark.slow
def test_hexarotor_platoon_flies_the_task_through_its_rotors_within_limits():
    """The shipped hex_rotors scenario: every command realised by the rotors (never saturated), the
    funnel kept, every error inside lambda1 rho(T) by T (measured: converged after 5.8 s, max funnel
    ratio 0.33, |delta|(T) = 3.5e-4)."""
    from cosim.platoon.running.run import run_scenario
    from cosim.platoon.scenario.model import load_scenario

    m = run_scenario(load_scenario("hex_rotors", ["run.t_stop=22"]), log_path=None).metrics
    p = m["platoon"]
    assert m["status"] == "ok", m["failure"]
    assert p["saturated_time_s"] == 0.0 and p["breach_events"] == 0 and p["max_funnel_ratio"] < 1.0
    assert p["converged_after_s"] is not None and p["converged_after_s"] <= p["T"]


def test_a_log_too_large_for_the_limit_is_refused_before_the_run(tmp_path):
    path = write_scenario(tmp_path, {"run": {"t_stop": 3000.0}, "log": {"log_every": 1}})
    _one_line_exit_2(_cosim(tmp_path, "check", str(path)), "log.max_bytes", "log.log_every", lines=None)
    ok = write_scenario(
        tmp_path, {"run": {"t_stop": 3000.0}, "log": {"log_every": 1, "max_bytes": 20 * 2**30}}, name="ok.toml"
    )
    assert _cosim(tmp_path, "check", str(ok)).returncode == 0


def test_an_unwritable_output_is_refused_before_the_run(tmp_path):
    _one_line_exit_2(
        _cosim(tmp_path, "run", "--set", "run.t_stop=0.05", "-o", "/sys/cosim_test.mcap"),
        "/sys/cosim_test.mcap",
        "cannot write",
    )


def test_a_full_disk_ends_the_run_with_exit_1_and_a_recoverable_partial_log(tmp_path):
    """A file-size limit stands in for a full disk: writing the log fails with EFBIG mid-run."""
    import resource
    import signal

    def limit():
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (300_000, 300_000))

    r = subprocess.run(
        [sys.executable, "-m", "cosim.platoon.cli", "run", "--quiet", "--set", "run.t_stop=3", "-o", "full.mcap"],
        cwd=tmp_path,
        preexec_fn=limit,
        capture_output=True,
        text=True,
    )
    err = r.stderr.strip()
    assert r.returncode == 1 and len(err.splitlines()) == 1 and "Traceback" not in err, err
    assert "File too large" in err and "could not be finished" in err and "cosim recover" in err
    assert not (tmp_path / "full.mcap").exists()
    partial = next(tmp_path.glob("full.mcap.*.partial"))
    rec = subprocess.run(
        [sys.executable, "-m", "cosim.platoon.cli", "recover", str(partial), "-o", "rec.mcap"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
    )
    assert rec.returncode == 0, rec.stderr


def test_a_string_fmu_parameter_is_refused_by_check(tmp_path):
    import tomli_w

    from cosim.platoon.scenario.model import load_scenario

    raw = load_scenario("gust").model_dump(exclude={"source"}, exclude_none=True)
    raw["fmu"][0]["parameters"]["amplitude"] = "strong"
    p = tmp_path / "g.toml"
    p.write_text(tomli_w.dumps(raw))
    _one_line_exit_2(_cosim(tmp_path, "check", str(p)), "amplitude", "'strong'", "Real", lines=None)


def test_an_ssp_cannot_name_a_local_file_to_attach(tmp_path):
    """A package's embedded scenario with a source path: the file is neither read nor attached."""
    from mcap.reader import make_reader

    from cosim.platoon.interop.ssp_export import export_ssp
    from cosim.platoon.scenario.model import load_scenario

    secret = tmp_path / "secret.toml"
    secret.write_text("password = 'x'\n")
    ssp = export_ssp(load_scenario("paper", ["run.t_stop=0.02"]), tmp_path / "p.ssp")
    evil = tmp_path / "evil.ssp"
    with zipfile.ZipFile(ssp) as zin, zipfile.ZipFile(evil, "w") as zout:
        for item in zin.infolist():
            data = zin.read(item.filename)
            if item.filename == "resources/scenario.toml":
                data = f"source = {str(secret)!r}\n".encode() + data
            zout.writestr(item, data)
    tmpdir = tmp_path / "tmp"
    tmpdir.mkdir()
    import os

    r = subprocess.run(
        [sys.executable, "-m", "cosim.platoon.cli", "run", str(evil), "-o", "e.mcap"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        env={**os.environ, "TMPDIR": str(tmpdir)},
    )
    assert r.returncode == 0, r.stderr
    with open(tmp_path / "e.mcap", "rb") as f:
        names = [a.name for a in make_reader(f).iter_attachments()]
    assert "secret.toml" not in names and names  # the URDFs are attached, nothing else
    assert list(tmpdir.iterdir()) == []  # the package's extraction folder is gone


def test_export_ssp_never_writes_onto_its_scenario(tmp_path):
    scen = write_scenario(tmp_path, {"run": {"t_stop": 0.05}})
    before = scen.read_bytes()
    _one_line_exit_2(_cosim(tmp_path, "export-ssp", str(scen), "-o", str(scen)), "-o", "input")
    assert scen.read_bytes() == before


def test_a_misspelt_set_key_names_the_option_and_the_nearest_key(tmp_path):
    """A typo in --set is the option's, not the shipped file's, with the declared name it nearly is."""
    for opt, want in (
        ("controler.T=15", "unknown key 'controler' (did you mean 'controller'?)"),
        ("controller.t=15", "unknown key 'controller.t' (did you mean 'T'?)"),
        ("plant.substep=2", "unknown key 'plant.substep' (did you mean 'substeps'?)"),
    ):
        r = _cosim(tmp_path, "check", "--set", opt)
        _one_line_exit_2(r, f"--set {opt}: {want}")
        assert "paper.toml" not in r.stderr, r.stderr


def test_the_metrics_table_rounds_alike_and_says_what_uav_1s_distance_is(tmp_path):
    r = _cosim(tmp_path, "run", "--set", "run.t_stop=0.2", "-o", "t.mcap")
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()
    rows = [ln.split() for ln in lines if ln.split() and (ln.split()[0].isdigit() or ln.split()[0] == "all")]
    assert len(rows) == 6
    for cells in rows:  # min dist and max dist: three decimals in every row, 'all' included
        assert all(len(c.split(".")[1]) == 3 for c in cells[8:10]), cells
    assert any("UAV 1's is to the reference point it tracks" in ln for ln in lines)


def _repacked(src: Path, dst: Path, rename: dict[str, str] | None = None, drop: str | None = None) -> Path:
    """A copy of a zip archive with member names renamed by prefix and (``drop``) members left out."""
    import zipfile

    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w", zipfile.ZIP_DEFLATED) as zout:
        for info in zin.infolist():
            name = info.filename
            if drop is not None and name.startswith(drop):
                continue
            for a, b in (rename or {}).items():
                if name.startswith(a):
                    name = b + name[len(a) :]
            zout.writestr(name, zin.read(info))
    return dst


def test_check_refuses_an_fmu_without_a_binary_for_this_platform(tmp_path):
    from cosim.platoon.components.fmu_catalogue import builtin_path

    fmu = _repacked(builtin_path("Gust"), tmp_path / "GustWin.fmu", {"binaries/linux64/": "binaries/win64/"})
    text = resolve_path("gust").read_text().replace('path = "builtin:Gust"', f'path = "{fmu}"')
    (tmp_path / "g.toml").write_text(text)
    r = _cosim(tmp_path, "check", "g.toml")
    _one_line_exit_2(r, "GustWin.fmu", "no binary for this platform, linux64", "it has win64", lines=None)
    assert len(r.stderr.strip().splitlines()) == 1, r.stderr


def test_check_sees_an_ssp_whose_embedded_scenario_is_not_its_own(tmp_path):
    """cosim check X.ssp reads the package as a run would: an embedded scenario.toml that is not TOML, or
    says 7 UAVs where the package's system holds 5, is one line each (exit 2); the package itself is ok."""
    r = _cosim(tmp_path, "export-ssp", "-o", "p.ssp", "--set", "run.t_stop=0.05")
    assert r.returncode == 0, r.stderr
    r = _cosim(tmp_path, "check", "p.ssp")
    assert r.returncode == 0 and "p.ssp: ok (a platoon of 5 UAVs" in r.stdout, r.stderr
    with zipfile.ZipFile(tmp_path / "p.ssp") as z:
        toml = z.read("resources/scenario.toml").decode()
    for name, text, needles in (
        ("bad.ssp", "[run\\nname = ", ("resources/scenario.toml: not valid TOML",)),
        ("seven.ssp", toml.replace("count = 5", "count = 7"), ("platoon.count = 7", "holds 5 plants")),
    ):
        _repacked(tmp_path / "p.ssp", tmp_path / "tmp.ssp", drop="resources/scenario.toml")
        with zipfile.ZipFile(tmp_path / "tmp.ssp", "a") as z:
            z.writestr("resources/scenario.toml", text)
        (tmp_path / "tmp.ssp").rename(tmp_path / name)
        for cmd in (["check", name], ["run", name, "-o", f"{name}.mcap"]):
            _one_line_exit_2(_cosim(tmp_path, *cmd), name, *needles)

"""Foreign FMUs as the FMI standards draw them: the life cycle, every type, status and capabilities.

The suite stands on the C test FMU ``Conformance`` (fmus/conformance, built by ``cosim build-fmus``):
every FMI 2.0 type passed through, the call sequence checked (an illegal call is fmi2Error, as in
the Reference FMUs) and traced to a file, a terminate and a warning on request. The Modelica
Association's Reference FMUs are used where ``../shared/reference-fmus`` exists.
"""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest
from foxglove_schemas_protobuf.Log_pb2 import Log
from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory

from cosim.core.errors import FMUError, WiringError
from cosim.core.fmu import FmuComponent, open_fmu
from cosim.core.fmu_component import fmu_component
from cosim.core.fmu_run import capped_experiment, default_experiment, run_fmu
from cosim.core.orchestrator import Orchestrator
from cosim.core.outputs_log import LOG_TIMES, OutputsLogger
from cosim.core.system import System
from cosim.platoon.components.fmu_catalogue import builtin_path

REF = Path(__file__).resolve().parents[2] / "shared" / "reference-fmus"
needs_ref = pytest.mark.skipif(not REF.is_dir(), reason=f"the Reference FMUs are not here ({REF})")


@pytest.fixture(scope="module")
def conformance(tmp_path_factory) -> Path:
    return builtin_path("Conformance").resolve()


def _read_topics(path: Path) -> dict[str, list[dict]]:
    out: dict[str, list[dict]] = {}
    with open(path, "rb") as f:
        for schema, channel, message in make_reader(f).iter_messages():
            if channel.message_encoding == "json":
                out.setdefault(channel.topic, []).append(json.loads(message.data))
    return out


def _pair(conformance: Path, tmp_path: Path, **b_params):
    s = System()
    a = s.add(
        fmu_component(
            "a",
            conformance,
            {
                "trace": str(tmp_path / "a.trace"),
                "int_in": 4,
                "bool_in": True,
                "enum_in": "third",
                "str_in": "there",
                "real_in": 1.25,
            },
        )
    )
    b = s.add(fmu_component("b", conformance, {"trace": str(tmp_path / "b.trace"), **b_params}))
    for x, y in (("real_out", "real_in"), ("int_out", "int_in"), ("bool_out", "bool_in"), ("enum_out", "enum_in")):
        s.connect("a", x, "b", y)
    return s, a, b


@pytest.mark.parametrize("master", ["gauss-seidel", "jacobi"])
def test_call_sequence_is_the_fmi2_state_machine(conformance, tmp_path, master):
    s, a, b = _pair(conformance, tmp_path)
    r = Orchestrator(s, 0.1, 0.0, 1.0, master).run()
    assert r.status == "ok", r.failure
    for name in ("a", "b"):
        calls = (tmp_path / f"{name}.trace").read_text().split()
        enter, exit_ = calls.index("fmi2EnterInitializationMode"), calls.index("fmi2ExitInitializationMode")
        assert calls.count("fmi2EnterInitializationMode") == 1 and calls.count("fmi2ExitInitializationMode") == 1
        first_step = calls.index("fmi2DoStep")
        assert enter < exit_ < first_step
        # the initial exchange happens inside initialization mode: gets and sets between enter and exit
        inside = calls[enter + 1 : exit_]
        assert "fmi2GetReal" in inside and "fmi2GetInteger" in inside and "fmi2GetBoolean" in inside
        if name == "b":
            assert "fmi2SetReal" in inside and "fmi2SetInteger" in inside and "fmi2SetBoolean" in inside
        # parameters only before initialization mode
        assert all(c.startswith("fmi2Set") for c in calls[:enter])
        assert calls.count("fmi2DoStep") == 10
        assert calls[-2:] == ["fmi2Terminate", "fmi2FreeInstance"]
        # inputs: b's (all fed) before every step; a's (given values, nothing feeds them) once, in
        # initialization mode, and never again
        stepping = calls[exit_:]
        sets = sum(c in ("fmi2SetReal", "fmi2SetInteger", "fmi2SetBoolean") for c in stepping)
        assert sets == (30 if name == "b" else 0), (name, stepping[:12])


def test_every_fmi2_type_moves_through_connections(conformance, tmp_path):
    s, a, b = _pair(conformance, tmp_path, invert=True, offset=2.0, int_step=10, prefix="> ")
    r = Orchestrator(s, 0.1, 0.0, 0.5).run()
    assert r.status == "ok", r.failure
    assert a.outputs["real_out"][0] == 1.75 and b.outputs["real_out"][0] == 3.75
    assert a.outputs["int_out"][0] == 5 and b.outputs["int_out"][0] == 15
    assert a.outputs["bool_out"][0] == 1 and b.outputs["bool_out"][0] == 0  # b inverts
    assert a.outputs["enum_out"][0] == 3 and b.outputs["enum_out"][0] == 3
    assert a.text_outputs["str_out"] == "hello there" and b.text_outputs["str_out"] == "> world"
    assert a.outputs["steps"][0] == 5


def test_unlike_types_and_strings_are_refused_naming_both_ends(conformance):
    s = System()
    s.add(fmu_component("a", conformance))
    s.add(fmu_component("b", conformance))
    s.connect("a", "int_out", "b", "real_in")
    with pytest.raises(WiringError, match=r"a\.int_out is Integer \(integer\), b\.real_in is Real"):
        Orchestrator(s, 0.1, 0.0, 1.0)
    s.connections.clear()
    s.connect("a", "str_out", "b", "str_in")
    with pytest.raises(WiringError, match="a.str_out is String: connections carry numbers only"):
        Orchestrator(s, 0.1, 0.0, 1.0)


def test_bad_parameter_values_name_the_type(conformance):
    with pytest.raises(FMUError, match="'mode' = 'fourth': allowed items are 'first', 'second', 'third'"):
        fmu_component("a", conformance, {"mode": "fourth"})
    with pytest.raises(FMUError, match="'int_step' = 1.5: the FMU declares it Integer"):
        fmu_component("a", conformance, {"int_step": 1.5})
    with pytest.raises(FMUError, match="'steps' is an output, not a parameter or an input"):
        fmu_component("a", conformance, {"steps": 1})


def test_terminate_ends_the_run_as_a_success_and_a_warning_is_an_event(conformance, tmp_path):
    log = tmp_path / "run.mcap"
    s = System()
    c = s.add(fmu_component("c", conformance, {"stop_at": 0.55, "warn_at": 0.3}))
    r = Orchestrator(s, 0.1, 0.0, 1.0, observers=[OutputsLogger(log)]).run()
    assert r.status == "ok" and r.terminated_by == "c" and r.t_end == pytest.approx(0.5)
    assert c.outputs["steps"][0] == 5
    topics = _read_topics(log)
    ts = [m["t"] for m in topics["/components/c"]]
    assert ts[0] == 0.0 and ts[-1] == pytest.approx(0.5) and len(ts) == 6
    assert topics["/components/c"][-1]["steps"] == 5 and topics["/components/c"][-1]["bool_out"] is False
    with open(log, "rb") as f:  # foxglove.Log, what the Log panel shows: the warning, then the run's end
        events = [
            m.decoded_message
            for m in make_reader(f, decoder_factories=[DecoderFactory()]).iter_decoded_messages("/events")
        ]
    assert [(e.name, e.message) for e in events] == [
        ("c", "warn_at reached: this is the event"),
        ("run", "run terminated by c at t = 0.5 s after 5 steps"),
    ]
    assert events[0].timestamp.ToNanoseconds() == 300_000_000
    assert [Log.Level.Name(e.level) for e in events] == ["WARNING", "INFO"]
    with open(log, "rb") as f:
        meta = {m.name: m.metadata for m in make_reader(f).iter_metadata()}
    assert meta["run"]["terminated_by"] == "c" and meta["run"]["status"] == "ok"
    assert meta["run"]["log_times"] == LOG_TIMES


def _edited(src: Path, dest: Path, edit) -> Path:
    """A copy of an FMU with its model description edited by ``edit(text) -> text``."""
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dest, "w") as zout:
        for item in zin.infolist():
            data = zin.read(item.filename)
            if item.filename == "modelDescription.xml":
                data = edit(data.decode()).encode()
            zout.writestr(item, data)
    return dest


def test_capabilities_are_checked_at_load(conformance, tmp_path):
    once = _edited(
        conformance,
        tmp_path / "Once.fmu",
        lambda t: t.replace(
            'canBeInstantiatedOnlyOncePerProcess="false"', 'canBeInstantiatedOnlyOncePerProcess="true"'
        ),
    )
    first = fmu_component("a", once)
    with pytest.raises(FMUError, match="canBeInstantiatedOnlyOncePerProcess = true, and component 'a'"):
        fmu_component("b", once)
    first.terminate()
    fmu_component("b", once).terminate()  # once the first is done, another may come
    tool = _edited(
        conformance,
        tmp_path / "Tool.fmu",
        lambda t: t.replace(
            'canHandleVariableCommunicationStepSize="true"',
            'needsExecutionTool="true" canHandleVariableCommunicationStepSize="true"',
        ),
    )
    with pytest.raises(FMUError, match="needsExecutionTool = true"):
        fmu_component("t", tool)
    me = _edited(conformance, tmp_path / "Me.fmu", lambda t: t.replace("<CoSimulation ", "<ModelExchange "))
    with pytest.raises(FMUError, match=r"not a co-simulation FMU \(it offers model exchange only\)"):
        FmuComponent("m", me)
    # a model-exchange FMU is integrated by its component (test_model_exchange.py); this one's binary has
    # no model-exchange functions, which its run names
    s = System()
    s.add(fmu_component("m", me))
    r = Orchestrator(s, 0.1, 0.0, 0.2).run()
    assert r.status == "failed" and "undefined symbol: fmi2CompletedIntegratorStep" in str(r.failure), r.failure
    v1 = _edited(conformance, tmp_path / "V1.fmu", lambda t: t.replace('fmiVersion="2.0"', 'fmiVersion="1.0"'))
    with pytest.raises(FMUError, match=r"V1.fmu: FMI version 1.0; supported: FMI 2.0 and 3.0"):
        fmu_component("v", v1, label=str(tmp_path / "V1.fmu"))


def test_cosim_run_one_fmu_with_inputs_and_csv(conformance, tmp_path):
    inputs = tmp_path / "in.csv"
    inputs.write_text("time,real_in,int_in\n0,0,1\n0.5,1,5\n1,2,5\n")
    out = tmp_path / "c.csv"
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "cosim.platoon.cli",
            "run",
            str(conformance),
            "-o",
            str(tmp_path / "c.mcap"),
            "--input",
            str(inputs),
            "--csv",
            str(out),
            "--set",
            "run.h=0.25",
            "--set",
            "offset=1.0",
        ],
        capture_output=True,
        text=True,
        cwd=tmp_path,
    )
    assert r.returncode == 0, r.stderr
    rows = np.genfromtxt(out, delimiter=",", names=True)
    assert rows["time"].tolist() == [0.0, 0.25, 0.5, 0.75, 1.0]
    # real_out = real_in (linear in time) + offset; int_out = int_in (held from the previous row) + 1; the
    # outputs at t_k come from the inputs held over the step [t_(k-1), t_k) (the component protocol), at
    # t_0 from the initial exchange
    assert rows["real_out"].tolist() == [1.0, 1.0, 1.5, 2.0, 2.5]
    assert rows["int_out"].tolist() == [2, 2, 2, 6, 6]
    bad = subprocess.run(
        [
            sys.executable,
            "-m",
            "cosim.platoon.cli",
            "run",
            str(conformance),
            "-o",
            str(tmp_path / "d.mcap"),
            "--set",
            "nosuch=1",
        ],
        capture_output=True,
        text=True,
        cwd=tmp_path,
    )
    assert bad.returncode == 2 and "no parameter 'nosuch'" in bad.stderr and len(bad.stderr.strip().splitlines()) == 1


def test_cosim_check_one_fmu_takes_set_as_run_does(conformance, tmp_path):
    check = [sys.executable, "-m", "cosim.platoon.cli", "check", str(conformance)]
    ok = subprocess.run([*check, "--set", "offset=2", "--set", "run.t_stop=0.5"], capture_output=True, text=True)
    assert ok.returncode == 0 and f"{conformance}: ok (FMI 2.0" in ok.stdout and "0.5 s at h" in ok.stdout, ok.stderr
    bad = subprocess.run([*check, "--set", "nosuch=1"], capture_output=True, text=True)
    assert bad.returncode == 2 and "no parameter 'nosuch'" in bad.stderr and len(bad.stderr.strip().splitlines()) == 1


# --- the Reference FMUs ----------------------------------------------------------------------------
REFERENCE = [
    (v, m)
    for v in ("fmi2", "fmi3")
    for m in ("BouncingBall", "Dahlquist", "Feedthrough", "Resource", "Stair", "VanDerPol")
] + [("fmi3", "StateSpace"), ("fmi3", "Roberts")]


@needs_ref
@pytest.mark.parametrize("version,model", REFERENCE)
def test_reference_fmu_alone_equals_fmpy(version, model, tmp_path):
    """At its default experiment capped at 10 s, bit for bit. Roberts's (from 1e-5 s, to 10 s at FMPy's
    0.01 s) is off the grid: both end with a shorter step at 10 s, every step from one grid point to
    the next."""
    import fmpy

    path = REF / version / f"{model}.fmu"
    md = open_fmu(path)[1]
    experiment = capped_experiment(md, 10.0)
    res, fmu = run_fmu(path, experiment, csv_path=tmp_path / "ours.csv")
    assert res.status == "ok", res.failure
    t0, t1, h = default_experiment(fmu.md)
    t1, h = experiment.get("t_stop", t1), experiment.get("h", h)
    theirs = fmpy.simulate_fmu(str(path), step_size=h, output_interval=h, stop_time=t1)
    ours = np.genfromtxt(tmp_path / "ours.csv", delimiter=",", names=True)
    np.testing.assert_array_equal(ours["time"], theirs["time"])  # to t1, or where the FMU ended the run (Stair)
    assert ours["time"][-1] == (t1 if res.terminated_by is None else res.t_end)
    for name in theirs.dtype.names[1:]:
        if theirs[name].dtype.kind not in "fiub":
            continue
        col = theirs[name].astype(float)
        if col.ndim == 1:
            assert name in ours.dtype.names, name
            np.testing.assert_array_equal(ours[name], col, err_msg=f"{model} {name}")
        else:  # an FMI 3.0 array: our columns name[1], name[2], ... (numpy reads them as name1, name2, ...)
            for j in range(col.shape[1]):
                np.testing.assert_array_equal(ours[f"{name}{j + 1}"], col[:, j], err_msg=f"{model} {name}[{j + 1}]")


@needs_ref
@pytest.mark.parametrize("version", ["fmi2", "fmi3"])
def test_reference_fmus_in_the_paper_scenario_wired_and_logged(version, tmp_path):
    """Dahlquist into Feedthrough beside the platoon: no illegal call, and both FMUs' outputs in the log."""
    from cosim.platoon.running.run import run_scenario
    from cosim.platoon.scenario.model import load_scenario

    for m in ("Dahlquist", "Feedthrough", "Stair"):
        shutil.copy(REF / version / f"{m}.fmu", tmp_path / f"{m}.fmu")
    (tmp_path / "s.toml").write_text("""
[run]
name = "ref"
t_stop = 0.05

[[fmu]]
name = "dahl"
path = "Dahlquist.fmu"

[[fmu]]
name = "ft"
path = "Feedthrough.fmu"
parameters = { Int32_input = 7, Boolean_input = true, Enumeration_input = 2, String_input = "x" }
connect = [["dahl.x", "ft.Float64_continuous_input"]]
""")
    sc = load_scenario(str(tmp_path / "s.toml"))
    out = run_scenario(sc, log_path=tmp_path / "ref.mcap")
    assert out.result.status == "ok", out.result.failure
    topics = _read_topics(tmp_path / "ref.mcap")
    ft = topics["/components/ft"]
    assert ft[-1]["t"] == pytest.approx(0.05)
    assert ft[-1]["Int32_output"] == 7 and ft[-1]["Boolean_output"] is True and ft[-1]["Enumeration_output"] == 2
    assert ft[-1]["String_output"] == "x"
    assert ft[-1]["Float64_continuous_output"] == topics["/components/dahl"][-1]["x"]
    assert "/components/plant_1" in topics and "/uav1/state" in topics


@needs_ref
def test_clocks_is_refused_as_scheduled_execution_only():
    with pytest.raises(FMUError, match=r"it offers scheduled execution only"):
        fmu_component("c", REF / "fmi3" / "Clocks.fmu")


def test_conformance_defaults_in_c_equal_its_model_description(conformance):
    """The C code's initial values are the XML's start values (the two are written by hand)."""
    from fmpy.fmi2 import FMU2Slave

    from cosim.core.fmu import open_fmu

    unzip, md = open_fmu(conformance)
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=str(unzip), modelIdentifier="Conformance", instanceName="x")
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    get = {
        "Real": fmu.getReal,
        "Integer": fmu.getInteger,
        "Enumeration": fmu.getInteger,
        "Boolean": fmu.getBoolean,
        "String": fmu.getString,
    }
    checked = 0
    for sv in md.modelVariables:
        if sv.start is None:
            continue
        value = get[sv.type]([sv.valueReference])[0]
        start = {
            "Real": float,
            "Integer": int,
            "Enumeration": int,
            "Boolean": lambda s: s == "true",
            "String": lambda s: s.encode(),
        }[sv.type](sv.start)
        assert value == start, (sv.name, value, sv.start)
        checked += 1
    fmu.exitInitializationMode()
    fmu.terminate()
    fmu.freeInstance()
    assert checked == 13


def test_cosim_check_finds_unlike_types_and_string_connections_without_running(conformance, tmp_path):
    shutil.copy(conformance, tmp_path / "C.fmu")
    (tmp_path / "t.toml").write_text("""
[run]
name = "types"
t_stop = 0.01

[[fmu]]
name = "a"
path = "C.fmu"
parameters = { mode = "second", int_step = 2, str_in = "x" }

[[fmu]]
name = "b"
path = "C.fmu"
connect = [["a.int_out", "b.real_in"], ["a.str_out", "b.str_in"], ["a.bool_out", "b.bool_in"]]
""")
    r = subprocess.run(
        [sys.executable, "-m", "cosim.platoon.cli", "check", "t.toml"], cwd=tmp_path, capture_output=True, text=True
    )
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert any("a.int_out is Integer (integer), b.real_in is Real (real)" in ln for ln in lines)
    assert any("a.str_out is String: connections carry numbers only" in ln for ln in lines)
    assert not any("bool_out" in ln for ln in lines)  # like types pass
    assert not (tmp_path / "runs").exists()


def test_conformance_command_and_ssp_features_in_ours(conformance, tmp_path):
    from cosim.platoon.interop.conformance import ssp_features

    (tmp_path / "fmus").mkdir()
    shutil.copy(conformance, tmp_path / "fmus" / "Conformance.fmu")
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "cosim.platoon.cli",
            "conformance",
            str(tmp_path / "fmus"),
            "--no-engines",
            "-o",
            str(tmp_path / "table.md"),
        ],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0, r.stderr
    (row,) = [ln for ln in (tmp_path / "table.md").read_text().splitlines() if ln.startswith("| Conformance")]
    cells = [c.strip() for c in row.strip("|").split("|")]
    assert cells[1] == "ok" and cells[2].startswith("0 (") and cells[4] == "ok"
    rows = ssp_features(("cosim",))
    assert len(rows) == 6 and all(r["cosim"] == "as the standard says" for _, r in rows), rows


@needs_ref
def test_structural_parameters_resize_the_arrays_and_are_set_in_configuration_mode(tmp_path):
    """StateSpace with m = n = r = 2: its arrays take the sizes the given structural parameters make
    (checked against the values given), and the values go to the FMU in configuration mode. That
    build's own fmi3SetUInt64 refuses every call ("Expected nValues >= 2 but was 1", even for the
    start value 3, from FMPy's FMU3Slave too): the FMU's message comes back as it is."""
    from fmpy import extract, read_model_description
    from fmpy.fmi3 import FMU3Slave

    from cosim.core.errors import ComponentFailure

    path = REF / "fmi3" / "StateSpace.fmu"
    params = {
        "m": 2,
        "n": 2,
        "r": 2,
        "A": [0.0] * 4,
        "B": [0.0] * 4,
        "C": [1.0, 0.0, 0.0, 1.0],
        "D": [1.0, 0.0, 0.0, 1.0],
        "x0": [1.0, 2.0],
        "u": [3.0, 4.0],
    }
    fmu = fmu_component("s", path, params)
    assert fmu.variables["y"].size == 2 and fmu.variables["u"].size == 2
    with pytest.raises(FMUError, match="parameter 'A' has 4 entries, got 9 values"):
        fmu_component("s2", path, {**params, "A": [0.0] * 9})
    with pytest.raises(ComponentFailure, match=r"set m returned Error: \[Error\] Expected nValues >= 2 but was 1"):
        fmu.setup(0.0)
    fmu.terminate()
    md = read_model_description(str(path))
    f = FMU3Slave(guid=md.guid, unzipDirectory=extract(str(path)), modelIdentifier="StateSpace", instanceName="x")
    f.instantiate()
    f.enterConfigurationMode()
    with pytest.raises(Exception, match="fmi3SetUInt64 failed"):
        f.setUInt64([1], [3])  # its own start value
    f.freeInstance()


def test_crane_fmu_slewing_runs_as_in_fmpy(tmp_path):
    """crane-fmu's MobileCrane (a PythonFMU model, PyPI crane-fmu) slewing: its pedestal's azimuth rate
    given once. Its model takes a set input as its own state (setting a wire's angle raises), so only
    an input a connection feeds may be set at every step; given ones are set once, as FMPy does."""
    import importlib.metadata
    import math

    import fmpy

    pytest.importorskip("crane_fmu", reason="crane-fmu is not installed (the test extra installs it)")
    (entry,) = [f for f in importlib.metadata.files("crane-fmu") or [] if f.name == "MobileCrane.fmu"]
    path = Path(str(entry.locate()))
    rate = {"der(pedestal.boom[2])": math.radians(10.0)}
    res, _ = run_fmu(path, {"t_stop": 1.0, "h": 0.1}, dict(rate), csv_path=tmp_path / "ours.csv")
    assert res.status == "ok", res.failure
    ours = np.genfromtxt(tmp_path / "ours.csv", delimiter=",", names=True, deletechars="")
    theirs = fmpy.simulate_fmu(str(path), stop_time=1.0, output_interval=0.1, start_values=rate)
    np.testing.assert_array_equal(ours["time"], theirs["time"])
    assert ours["boom.end[1]"][-1] > 0.02  # it slewed
    for name in theirs.dtype.names[1:]:
        np.testing.assert_array_equal(ours[name], theirs[name], err_msg=name)

"""Other engines run our exported SSP unchanged and agree with us: OSP libcosim, Ecos, FMPy.

Real engines (installed by the README's test command), each in a fresh process, as a user runs
them; our FMUs survive a simple master that exchanges nothing before the first step.
"""

from __future__ import annotations

import json
import subprocess
import sys
import zipfile

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from cosim.core.engines import fmpy_parameter_set, run_in_subprocess
from cosim.core.ssp import PARAMETER_SET
from cosim.platoon.components import ControllerComponent
from cosim.platoon.components.fmu_catalogue import BUILD_DIR, ensure_fmus
from cosim.platoon.interop.engine_comparison import observed, ours
from cosim.platoon.interop.ssp_export import export_ssp
from cosim.platoon.scenario.model import load_scenario
from fmus.build import c_fmus

T = 1.0


@pytest.fixture(scope="module")
def fmus():
    return ensure_fmus((5,), BUILD_DIR)


@pytest.fixture(scope="module")
def paper(fmus, tmp_path_factory):
    """The exported paper SSP (1 s) and our native Jacobi run of it (every plant's eta after each step)."""
    sc = load_scenario(overrides=[f"run.t_stop={T}"])
    ssp = export_ssp(sc, tmp_path_factory.mktemp("ssp") / "paper.ssp")
    return sc, ssp, ours(sc)[0]


def test_export_names_one_parameter_set_and_lists_only_fed_inputs(paper):
    _, ssp, _ = paper
    with zipfile.ZipFile(ssp) as z:
        ssd = z.read("SystemStructure.ssd").decode()
    assert ssd.count("<ssv:ParameterSet ") == ssd.count(f'<ssv:ParameterSet version="1.0" name="{PARAMETER_SET}"') > 0
    # tau_ext of the plants is fed by no connection: it is not a connector (FMPy would wire it wrongly)
    assert 'name="tau_ext[1]"' not in ssd and 'name="tau[1]" kind="input"' in ssd
    # a choice travels as its index (FMPy's simulate_ssp cannot set String variables)
    assert '<ssv:Parameter name="lumped_error">\n' in ssd and "<ssv:String" in ssd  # vehicle names stay strings


@pytest.mark.parametrize("engine", ["libcosim", "ecos", "cosim"])
def test_engine_runs_the_exported_ssp_like_our_jacobi_run(paper, tmp_path, engine):
    sc, ssp, reference = paper
    code, run, err = run_in_subprocess(engine, ssp, observed(sc.platoon.count), tmp_path / "run.npz")
    assert code == 0 and run is not None, err[-2000:]
    assert run.values.shape == reference.shape == (int(T / sc.run.h), 6 * sc.platoon.count)
    # measured: libcosim 1.3e-15 (time passed as integer nanoseconds), Ecos 0, ours on the FMUs 0
    assert np.max(np.abs(run.values - reference)) <= 1e-9


def test_fmpy_simulate_ssp_reaches_t_stop_without_discard(paper, tmp_path):
    sc, ssp, reference = paper
    code, run, err = run_in_subprocess("fmpy", ssp, observed(sc.platoon.count), tmp_path / "run.npz")
    assert code == 0 and run is not None, err[-2000:]
    assert run.values.shape == reference.shape and np.isfinite(run.values).all()
    # FMPy starts every connector at 0 and exchanges nothing before the first step: the controllers
    # hover on their G for two steps (no valid data yet) while the plants start from rest; after
    # that the same law flies the same platoon, a little behind ours
    diff = np.abs(run.values - reference)
    assert diff[:3].max() < 1e-4  # two steps of hover differ from ours by the first steps' motion only
    assert diff.max() < 5e-3, diff.max()


def test_fmpy_parameter_set_is_typed_and_prefixed(paper):
    _, ssp, _ = paper
    ps = fmpy_parameter_set(ssp)
    values = {p.name: p.value for p in ps.parameters}
    assert values["plant_3.eta0[1]"] == 3.0 and isinstance(values["controller_2.lumped_error"], int)
    assert all("." in name for name in values)


def test_libcosim_exits_cleanly_in_fresh_processes(paper, tmp_path):
    """pythonfmu 0.7.0 corrupted the heap at process exit (fmus/exit_fix.py); 20 processes,
    each loading the SSP, stepping it and exiting, end with status 0."""
    _, ssp, _ = paper
    script = (
        "import sys\nfrom libcosimpy.CosimExecution import CosimExecution\n"
        "ex = CosimExecution.from_ssp_file(sys.argv[1])\nassert ex.step(10)\n"
    )
    codes = [
        subprocess.run([sys.executable, "-c", script, str(ssp)], capture_output=True).returncode for _ in range(20)
    ]
    assert codes == [0] * 20


def test_a_foreign_host_imports_our_packages_from_one_copy_per_build(paper, tmp_path):
    """libcosim (a host that has not imported our packages) loads them from one copy per build in the
    cache folder, made by the first process and used by the second."""
    import os

    _, ssp, _ = paper
    env = {**os.environ, "COSIM_CACHE_DIR": str(tmp_path / "cache")}
    script = (
        "import sys\nfrom libcosimpy.CosimExecution import CosimExecution\n"
        "ex = CosimExecution.from_ssp_file(sys.argv[1])\nassert ex.step(3)\n"
        "import cosim; open(sys.argv[2], 'a').write(cosim.__file__ + '\\n')\n"
    )
    seen = tmp_path / "where.txt"
    for _ in range(2):
        r = subprocess.run(
            [sys.executable, "-c", script, str(ssp), str(seen)], capture_output=True, text=True, env=env, cwd=tmp_path
        )
        assert r.returncode == 0, r.stderr[-2000:]
    where = seen.read_text().split()
    assert len(where) == 2
    bundles = list((tmp_path / "cache" / "fmu-bundles").iterdir())
    assert len(bundles) == 1 and (bundles[0] / "cosim_bundle.json").is_file()
    assert all(w.startswith(str(bundles[0])) for w in where), where


def test_pythonfmu_exit_fix_is_applied_to_every_python_fmu(fmus):
    for name, path in fmus.items():
        with zipfile.ZipFile(path) as z:
            binary = z.read(f"binaries/linux64/{name}.so")
        if name in c_fmus():  # ours in C (Gust, PdController, RigidBody): no Python interpreter inside
            continue
        # finalizePythonInterpreter: endbr64, then ret (was push %rbp)
        assert binary[0x2F7E0:0x2F7E5] == bytes.fromhex("f30f1efac3"), name


def test_the_exit_fix_patches_only_the_analysed_library_and_can_be_turned_off(monkeypatch):
    """fmus/exit_fix.py on pythonfmu's own library: the five bytes at finalizePythonInterpreter become
    endbr64 + ret and nothing else changes; another binary is left alone; COSIM_PYTHONFMU_EXIT_FIX=0
    leaves even the analysed one as shipped."""
    from pathlib import Path

    import pythonfmu

    from fmus.exit_fix import SWITCH, fix_exit

    lib = (
        Path(pythonfmu.__file__).parent / "resources" / "binaries" / "linux64" / "libpythonfmu-export.so"
    ).read_bytes()
    fixed = fix_exit(lib)
    assert fixed[0x2F7E0:0x2F7E5] == bytes.fromhex("f30f1efac3") and len(fixed) == len(lib)
    assert sum(a != b for a, b in zip(fixed, lib)) == 1
    assert fix_exit(lib + b"x") == lib + b"x"  # another binary (another hash): left alone
    monkeypatch.setenv(SWITCH, "0")
    assert fix_exit(lib) == lib


# --- a master that skips initialization --------------------------------------------------------
@pytest.mark.parametrize("name", ["UavPlant", "UavController", "UavReference", "UavNetwork5"])
def test_fmu_fed_zeros_without_initialization_exchange_stays_finite(fmus, name):
    path = str(fmus[name])
    md = read_model_description(path)
    unzip = extract(path)
    fmu = FMU2Slave(
        guid=md.guid, unzipDirectory=unzip, modelIdentifier=md.coSimulation.modelIdentifier, instanceName="zeros"
    )
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    inputs = [v.valueReference for v in md.modelVariables if v.causality == "input" and v.type == "Real"]
    outputs = [v.valueReference for v in md.modelVariables if v.causality == "output"]
    try:
        for k in range(100):
            fmu.setReal(inputs, [0.0] * len(inputs))
            fmu.doStep(currentCommunicationPoint=k * 1e-3, communicationStepSize=1e-3)
            assert np.isfinite(fmu.getReal(outputs)).all(), (name, k)
    finally:
        fmu.terminate()
        fmu.freeInstance()


finite = st.floats(min_value=-1e6, max_value=1e6, allow_nan=False)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.lists(finite, min_size=37, max_size=37), st.booleans())
def test_control_law_is_finite_for_any_finite_input(values, valid):
    """Inputs up to 1e6 in every entry (a breach is clamped and flagged), valid or not."""
    c = ControllerComponent("c")
    for k, a in c.inputs.items():
        a[:] = 0.0
    flat = np.array(values)
    for k in ("eta", "eta_dot", "eta_ddot", "pred_eta", "pred_eta_dot", "pred_eta_ddot"):
        c.inputs[k][:], flat = flat[:6], flat[6:]
    c.inputs["link_up"][0] = 1.0 if flat[0] > 0 else 0.0
    c.inputs["valid"][0] = c.inputs["pred_valid"][0] = 1.0 if valid else 0.0
    c.setup(0.0)
    c.initialize(0.0)
    for k in range(3):
        c.do_step(k * 1e-3, 1e-3)
        assert np.isfinite(c.outputs["tau"]).all()


def test_invalid_inputs_command_the_gravity_term_and_keep_the_law_state():
    c = ControllerComponent("c")
    c.setup(0.0)
    c.inputs["eta"][:] = [0, 0, 0, 0, 0, 0]
    c.inputs["pred_eta"][:] = [5, 0, 0, 0, 0, 0]  # a made-up sample: no link to it yet
    c.inputs["valid"][0], c.inputs["pred_valid"][0] = 1.0, 0.0
    c.initialize(0.0)
    c.do_step(0.0, 1e-3)
    assert np.array_equal(c.outputs["tau"], c.outputs["G"]) and c.outputs["G"][2] > 0
    assert not c.law.held_set[0] and not c.law.W_hat.any() and not c.law.kappa_set[0]


# --- cosim run X.ssp ---------------------------------------------------------------------------
def test_run_ssp_reports_its_backend_and_takes_t_stop(paper, tmp_path):
    _, ssp, _ = paper
    out = tmp_path / "m.json"
    res = subprocess.run(
        [
            sys.executable,
            "-m",
            "cosim.platoon.cli",
            "run",
            str(ssp),
            "--set",
            "run.t_stop=0.05",
            "-o",
            str(tmp_path / "r.mcap"),
            "--metrics-json",
            str(out),
            "--quiet",
        ],
        capture_output=True,
        text=True,
    )
    assert res.returncode == 0, res.stderr
    m = json.loads(out.read_text())
    assert m["backend"] == "ssp" and m["steps"] == 50 and m["t_end"] == pytest.approx(0.05)


@pytest.mark.parametrize(
    "item, message",
    [
        ("controller.T=4", "takes run.t_start, run.t_stop, run.h"),
        ("run.t_stop=-1", "positive number"),
        ("run.t_stop", "expected KEY=VALUE"),
    ],
)
def test_run_ssp_refuses_other_overrides(paper, tmp_path, item, message):
    _, ssp, _ = paper
    res = subprocess.run(
        [sys.executable, "-m", "cosim.platoon.cli", "run", str(ssp), "--set", item, "-o", str(tmp_path / "r.mcap")],
        capture_output=True,
        text=True,
    )
    assert res.returncode == 2 and message in res.stderr and len(res.stderr.strip().splitlines()) == 1, res.stderr

"""FMUs: built by the project, validated by FMPy, run by FMPy, our orchestrator and OSP libcosim."""

from __future__ import annotations

import json
import re
import zipfile

import numpy as np
import pytest
from fmpy import simulate_fmu
from fmpy.validation import validate_fmu

import robots
from cosim.core.errors import ComponentFailure, FMUError
from cosim.core.fmu import FmuComponent, safe_extract
from cosim.core.orchestrator import Orchestrator
from cosim.platoon.cli import main
from cosim.platoon.components.fmu_catalogue import BUILD_DIR, ensure_fmus
from cosim.platoon.interop.ssp_export import export_ssp
from cosim.platoon.running.run import run_scenario, run_ssp
from cosim.platoon.scenario.checks import check_scenario
from cosim.platoon.scenario.model import load_scenario
from cosim.vehicle.dynamics import VehicleDynamics
from cosim.vehicle.plant import PlantParams, paper_disturbance

from .oracle.plant import RigidBodyPlant
from .scenario_helpers import build, write_scenario

STATE = ("eta", "eta_dot", "eta_ddot")


@pytest.fixture(scope="module")
def fmus():
    return ensure_fmus((5,), BUILD_DIR)


def test_every_fmu_validates_with_zero_problems(fmus):
    assert set(fmus) == {
        "UavPlant",
        "UavController",
        "UavReference",
        "UavAttitude",
        "UavNetwork5",
        "Gust",
        "PdController",
        "RigidBody",
        "Conformance",
    }
    for name, path in fmus.items():
        assert validate_fmu(str(path)) == [], name


def test_model_description_has_structure_units_and_host_note(fmus):
    with zipfile.ZipFile(fmus["UavPlant"]) as z:
        md = z.read("modelDescription.xml").decode()
        names = z.namelist()
    assert "<InitialUnknowns>" in md and 'dependencies=""' in md
    assert 'name="eta[4]"' in md and '<Unit name="rad"' in md and 'unit="N.m"' in md
    assert "pin (Pinocchio)" in md  # the host-Python requirement is in the description
    assert "resources/robots/paper_uav.urdf" in names and "resources/cosim/vehicle/dynamics.py" in names


def test_build_reuses_up_to_date_fmus(fmus, capsys):
    assert main(["build-fmus", "-o", str(BUILD_DIR)]) == 0
    out = capsys.readouterr().out
    assert "building" not in out and "UavPlant" in out


def test_plant_fmu_standalone_matches_native_plant(fmus):
    """fmpy.simulate_fmu with a constant input and drag set against the native RK4 plant."""
    tau = np.array([1.0, -0.5, 49.05, 0.01, -0.02, 0.03])
    start = {f"tau[{j + 1}]": float(tau[j]) for j in range(6)}
    start.update({f"D_lin[{j + 1}]": 0.5 for j in range(6)})
    start.update({f"D_quad[{j + 1}]": 0.0 for j in range(6)})
    res = simulate_fmu(
        str(fmus["UavPlant"]),
        start_time=0.0,
        stop_time=1.0,
        step_size=1e-3,
        output_interval=1e-3,
        start_values=start,
        output=[f"eta[{j}]" for j in range(1, 7)],
    )
    plant = RigidBodyPlant(
        VehicleDynamics(robots.path("paper_uav")),
        PlantParams(D_lin=(0.5,) * 6, D_quad=(0.0,) * 6),
        np.zeros(6),
        np.zeros(6),
    )
    plant.set_input(tau)
    for k in range(1000):
        plant.step(k * 1e-3, 1e-3)
    fmu_final = np.array([res[f"eta[{j}]"][-1] for j in range(1, 7)])
    assert res["time"][-1] == pytest.approx(1.0)
    np.testing.assert_allclose(fmu_final, plant.eta, rtol=0, atol=1e-12)
    assert abs(fmu_final[0]) > 0.05  # it moved


def test_plant_fmu_with_default_parameters_is_the_native_default_plant(fmus):
    """Used alone in another tool, the plant FMU is the native plant with its declared defaults (the
    paper's drag and disturbance): no parameter set on either side."""
    from cosim.platoon.components import PlantComponent

    tau = np.array([0.5, -0.2, 49.05, 0.01, -0.02, 0.03])
    start = {f"tau[{j + 1}]": float(tau[j]) for j in range(6)}
    res = simulate_fmu(
        str(fmus["UavPlant"]),
        start_time=0.0,
        stop_time=2.0,
        step_size=1e-3,
        output_interval=1e-3,
        start_values=start,
        output=[f"{q}[{j}]" for q in STATE for j in range(1, 7)],
    )
    native = PlantComponent("plant")
    native.setup(0.0)
    native.inputs["tau"][:] = tau
    native.initialize(0.0)
    for k in range(2000):
        native.do_step(k * 1e-3, 1e-3)
    final = np.array([res[f"{q}[{j}]"][-1] for q in STATE for j in range(1, 7)])
    ours = np.concatenate([native.outputs[q] for q in STATE])
    # FMPy steps at its own time points (they differ from t0 + k h in the last bit): measured 7e-14
    np.testing.assert_allclose(final, ours, rtol=0, atol=1e-12)
    assert np.abs(native.plant_params.D_quad).max() > 0 and native.plant_params.disturbance_scale == 1.0
    # the old FMU default (no drag) is far from it: the test tells the two apart
    no_drag = PlantComponent("plant", {"D_lin": 0.0, "D_quad": 0.0})
    no_drag.setup(0.0)
    no_drag.inputs["tau"][:] = tau
    no_drag.initialize(0.0)
    for k in range(2000):
        no_drag.do_step(k * 1e-3, 1e-3)
    assert np.max(np.abs(no_drag.outputs["eta_dot"] - native.outputs["eta_dot"])) > 0.1


class Trajectory:
    every = 1

    def start(self, system, *a):
        self.rows = []

    def observe(self, k, t, system):
        c = system.components
        self.rows.append(
            np.concatenate(
                [c[f"plant_{i}"].outputs[q] for i in range(1, 6) for q in STATE]
                + [c[f"controller_{i}"].outputs[q] for i in range(1, 6) for q in ("tau", "delta", "tau_hat", "eps")]
            )
        )

    def finish(self, result):
        self.result = result


@pytest.mark.parametrize("master", ["gauss-seidel", "jacobi"])
def test_fmu_backend_matches_native(fmus, master):
    sc = load_scenario(overrides=["run.t_stop=1.0"])
    runs = {}
    for name in ("native", "fmu"):
        rec = Trajectory()
        r = Orchestrator(build(sc, name).system, sc.run.h, 0.0, 1.0, master, [rec]).run()
        assert r.status == "ok", r.failure
        runs[name] = np.array(rec.rows)
    assert runs["fmu"].shape == (1000, 5 * 18 + 5 * 24)
    assert np.max(np.abs(runs["fmu"] - runs["native"])) <= 1e-9  # measured: 0.0, bit-identical


def test_fmu_backend_with_native_plants(fmus):
    """``build_platoon(..., native={"plant"})`` (what ``cosim bench`` measures against the FMU backend):
    the plants are our batched classes, the rest FMUs, and the run is the FMU backend's, bit for bit."""
    from cosim.platoon.components import PlantComponent
    from cosim.platoon.running.assembly import build_platoon
    from cosim.platoon.scenario.description import describe

    sc = load_scenario(overrides=["run.t_stop=0.3"])
    runs = {}
    for native in (frozenset(), frozenset({"plant"})):
        pl = build_platoon(describe(sc), "fmu", native=native)
        assert all(isinstance(c, PlantComponent) == bool(native) for c in pl.plants)
        assert all(isinstance(c, FmuComponent) for c in pl.controllers)
        rec = Trajectory()
        r = Orchestrator(pl.system, sc.run.h, 0.0, 0.3, "gauss-seidel", [rec]).run()
        assert r.status == "ok", r.failure
        runs[native] = np.array(rec.rows)
    np.testing.assert_array_equal(runs[frozenset({"plant"})], runs[frozenset()])


def test_gust_fmu_in_the_loop(fmus, tmp_path):
    """The C gust FMU adds its force to every plant's disturbance: tau_dist_y = paper + 1-cosine."""
    sc = load_scenario("gust", overrides=["run.t_stop=6.5"])
    assert check_scenario(sc) == []
    pl = build(sc)

    class Dist:
        every = 1

        def start(self, system, *a):
            self.t, self.d = [], []
            self.p = system.components["plant_3"]

        def observe(self, k, t, system):
            self.t.append(t)
            self.d.append(self.p.outputs["tau_dist"].copy())

        def finish(self, r):
            self.r = r

    rec = Dist()
    assert Orchestrator(pl.system, 1e-3, 0.0, 6.5, observers=[rec]).run().status == "ok"
    t = np.array(rec.t)
    d = np.array(rec.d)

    def gust(tt):  # amplitude 4 N, start 5 s, duration 2 s (gust.toml)
        return 4.0 * 0.5 * (1 - np.cos(2 * np.pi * (tt - 5.0) / 2.0)) if 5.0 <= tt < 7.0 else 0.0

    for tk in (5.5, 6.0, 6.4):
        k = int(np.argmin(np.abs(t - tk)))
        # the plant holds tau_ext over [t_k-1, t_k]: its disturbance at t_k carries the gust of t_k-1
        expected = paper_disturbance(t[k])[1] + gust(t[k] - 1e-3)
        assert d[k, 1] == pytest.approx(expected, abs=1e-12)
    k4 = int(np.argmin(np.abs(t - 4.0)))
    assert d[k4, 1] == pytest.approx(paper_disturbance(t[k4])[1], abs=1e-12)  # before the gust


def test_gust_run_metrics(fmus):
    m = run_scenario(load_scenario("gust", overrides=["run.t_stop=8.0"]), log_path=None).metrics
    assert m["status"] == "ok" and m["platoon"]["breach_events"] == 0


def test_fmu_failing_dostep_stops_run_cleanly(fmus, tmp_path):
    raw = load_scenario("gust").model_dump(exclude={"source"}, exclude_none=True)
    raw["run"]["t_stop"] = 2.0
    raw["fmu"][0]["parameters"]["fail_at"] = 0.5
    sc = load_scenario(write_scenario(tmp_path, {}, base=raw))
    out = run_scenario(sc, log_path=tmp_path / "fail.mcap")
    f = out.result.failure
    assert out.result.status == "failed" and f.component == "gust" and f.t == pytest.approx(0.5)
    assert "Gust.fmu" in str(f) and "simulated gust sensor failure at t = 0.500000 s" in str(f)
    from mcap.reader import make_reader

    with open(tmp_path / "fail.mcap", "rb") as fh:
        summary = make_reader(fh).get_summary()
    assert summary is not None and summary.statistics.message_count > 0


def test_python_fmu_exception_is_an_fmi_error_with_its_message(fmus):
    """An exception inside the plant FMU's do_step (Euler singularity) comes back as fmi2Discard + log."""
    c = FmuComponent("plant_x", fmus["UavPlant"], {"eta0": [0, 0, 0, 0, 1.5, 0]})
    c.setup(0.0)
    c.initialize(0.0)
    c.exit_initialization(0.0)
    c.inputs["tau"][:] = [0, 0, 49.05, 0, 400.0, 0]
    with pytest.raises(
        ComponentFailure, match=r"fmi2DoStep returned Discard: .*EulerSingularityError: pitch theta"
    ) as info:
        for k in range(100):
            c.do_step(k * 1e-3, 1e-3)
    assert info.value.component == "plant_x"
    c.terminate()


# --- bad input ------------------------------------------------------------------------------------
def _zip(tmp_path, name, files):
    p = tmp_path / name
    with zipfile.ZipFile(p, "w") as z:
        for n, data in files.items():
            z.writestr(n, data)
    return p


def test_not_a_zip(tmp_path):
    p = tmp_path / "x.fmu"
    p.write_text("hello")
    with pytest.raises(FMUError, match="not an FMU \\(not a zip archive\\)"):
        FmuComponent("x", p)


def test_zip_slip_is_refused_and_nothing_extracted(tmp_path):
    p = _zip(tmp_path, "evil.fmu", {"modelDescription.xml": "<x/>", "../../evil.txt": "boom"})
    target = tmp_path / "out"
    target.mkdir()
    with pytest.raises(FMUError, match="zip slip"):
        safe_extract(p, target)
    assert not (tmp_path / "evil.txt").exists() and not (tmp_path.parent / "evil.txt").exists()


def test_not_fmi2_cs(tmp_path, fmus):
    with zipfile.ZipFile(fmus["Gust"]) as z:
        md = z.read("modelDescription.xml").decode()
    fmi3 = _zip(tmp_path, "v3.fmu", {"modelDescription.xml": md.replace('fmiVersion="2.0"', 'fmiVersion="3.0"')})
    with pytest.raises(FMUError, match="FMI version 3.0"):
        FmuComponent("x", fmi3)
    me = md.replace("<CoSimulation", "<ModelExchange").replace('canNotUseMemoryManagementFunctions="true"\n', "")
    with zipfile.ZipFile(fmus["Gust"]) as z:  # its binary too: the refusal is for the interface
        binaries = {n: z.read(n) for n in z.namelist() if n.startswith("binaries/")}
    me_only = _zip(tmp_path, "me.fmu", {"modelDescription.xml": me, **binaries})
    with pytest.raises(FMUError, match="not a co-simulation FMU"):
        FmuComponent("x", me_only)


def _gust_scenario(tmp_path, **changes):
    raw = load_scenario("gust").model_dump(exclude={"source"}, exclude_none=True)
    raw["fmu"][0].update(changes)
    return write_scenario(tmp_path, {}, base=raw)


@pytest.mark.parametrize(
    "changes, message",
    [
        ({"connect": [["gust.force[9]", "plant_*.tau_ext[1]"]]}, "index out of range"),
        ({"connect": [["gust.wind", "plant_*.tau_ext[1]"]]}, "has no variable 'wind'"),
        ({"connect": [["gust.force[1]", "plant_*.eta[1]"]]}, "plant_1.eta[1] is a output"),
        ({"connect": [["gust.force[1]", "plant_*.tau[1]"]]}, "driven twice"),
        ({"parameters": {"amplitud": 3.0}}, "no parameter 'amplitud'"),
        ({"path": "missing.fmu"}, "missing.fmu: no such FMU file"),
        ({"path": "builtin:Nope"}, "no builtin FMU 'Nope'"),
        ({"name": "plant_2"}, "already taken"),
    ],
)
def test_bad_fmu_scenarios(tmp_path, capsys, fmus, changes, message):
    path = _gust_scenario(tmp_path, **changes)
    code = main(["check", str(path)])
    err = capsys.readouterr().err
    assert code == 2 and message in err, err


# --- SSP and OSP libcosim -----------------------------------------------------------------------------
def _libcosim_run(ssp_path, t_end, h):
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver

    log_output_level(CosimLogLevel.WARNING)
    ex = CosimExecution.from_ssp_file(str(ssp_path))
    obs = CosimObserver.create_last_value()
    ex.add_observer(obs)
    infos = {s.name.decode(): s.index for s in ex.slave_infos()}
    refs = []
    for i in range(1, 6):
        idx = infos[f"plant_{i}"]
        names = {v.name.decode(): v.reference for v in ex.slave_variables(idx)}
        refs.append((idx, [names[f"{q}[{j}]"] for q in STATE for j in range(1, 7)]))
    rows = []
    for _ in range(int(round(t_end / h))):
        assert ex.step(1)
        rows.append(np.concatenate([obs.last_real_values(idx, r) for idx, r in refs]))
    return np.array(rows)


class AfterStep:
    """Plant states after each step (what libcosim's last-value observer sees)."""

    every = 1

    def start(self, system, *a):
        self.system, self.rows = system, []

    def _row(self):
        c = self.system.components
        return np.concatenate([c[f"plant_{i}"].outputs[q] for i in range(1, 6) for q in STATE])

    def observe(self, k, t, system):
        if k > 0:
            self.rows.append(self._row())

    def finish(self, result):
        self.rows.append(self._row())


def test_ssp_runs_in_libcosim_like_our_jacobi_run(fmus, tmp_path):
    T = 1.0
    sc = load_scenario(overrides=[f"run.t_stop={T}"])
    ssp = export_ssp(sc, tmp_path / "paper.ssp")
    with zipfile.ZipFile(ssp) as z:
        names = z.namelist()
        ssd = z.read("SystemStructure.ssd").decode()
    assert "SystemStructure.ssd" in names and "resources/UavPlant.fmu" in names
    assert 'baseStepSize="0.001"' in ssd and "<ssv:Real" in ssd and "<ssd:Connection " in ssd
    theirs = _libcosim_run(ssp, T, sc.run.h)
    rec = AfterStep()
    assert Orchestrator(build(sc).system, sc.run.h, 0.0, T, "jacobi", [rec]).run().status == "ok"
    ours = np.array(rec.rows)
    assert theirs.shape == ours.shape == (1000, 90)
    # measured 1.3e-15: libcosim passes time as integer nanoseconds, so t differs in the last bit
    assert np.max(np.abs(theirs - ours)) <= 1e-9


def test_cosim_run_imports_an_ssp(fmus, tmp_path, capsys):
    sc = load_scenario(overrides=["run.t_stop=0.3"])
    ssp = export_ssp(sc, tmp_path / "p.ssp")
    assert main(["run", str(ssp), "-o", str(tmp_path / "p.mcap"), "--metrics-json", str(tmp_path / "m.json")]) == 0
    m = json.loads((tmp_path / "m.json").read_text())
    ref = run_scenario(sc, log_path=None).metrics
    assert m["status"] == "ok" and m["steps"] == 300
    assert m["platoon"]["delta_norm_end"] == ref["platoon"]["delta_norm_end"]  # same numbers through the SSP
    out = run_ssp(ssp, None)
    assert out.result.status == "ok"


def test_bad_ssp(tmp_path, capsys):
    p = tmp_path / "x.ssp"
    p.write_text("no zip")
    assert main(["run", str(p)]) == 2
    assert "not an SSP package (not a zip archive)" in capsys.readouterr().err
    q = _zip(tmp_path, "y.ssp", {"foo.txt": "x"})
    assert main(["run", str(q)]) == 2
    assert "no SystemStructure.ssd" in capsys.readouterr().err


def test_fmu_from_another_build_is_refused_not_mixed(fmus, tmp_path):
    """Two builds cannot share one Python process: a bundle that differs from the loaded cosim is refused."""
    other = tmp_path / "UavReferenceOld.fmu"
    with zipfile.ZipFile(fmus["UavReference"]) as zin, zipfile.ZipFile(other, "w") as zout:
        for item in zin.infolist():
            data = zin.read(item.filename)
            if item.filename == "resources/cosim_bundle.json":
                data = json.dumps({"hash": "0" * 64}).encode()
            zout.writestr(item, data)
    c = FmuComponent("old_reference", other)
    with pytest.raises(ComponentFailure, match="FMUs from different builds cannot share one Python process"):
        c.setup(0.0)


def test_each_fmu_lists_what_its_host_needs_as_the_project_pins_it(fmus):
    """resources/cosim_bundle.json's ``requires``: measured from what the slave imports, as pinned in
    this project's own requirements: numpy and pin (the compiled core links its library) among them,
    nothing this project does not require, and no test or CLI-only package (matplotlib, dask)."""
    import importlib.metadata

    pinned = set(importlib.metadata.requires("uav-platoon-cosim"))
    for name in ("UavController", "UavPlant"):
        with zipfile.ZipFile(fmus[name]) as z:
            req = json.loads(z.read("resources/cosim_bundle.json"))["requires"]
        names = {re.split(r"[<>=!~;\s]", r, maxsplit=1)[0] for r in req}
        assert {"numpy", "pin", "pythonfmu"} <= names and "numba" not in names, (name, req)
        assert set(req) <= pinned and not names & {"matplotlib", "dask", "pytest", "mcap"}, (name, req)

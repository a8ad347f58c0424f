"""Native FMUs (fmus/native_build.py): the compiled core behind the FMI 2.0 C API, no Python on the host.

The plant FMU is held to the native plant component bit for bit (the same C++ sources, the same
flags), loaded by FMPy's importer in this process and in a fresh virtual environment that has only
FMPy installed; its binary links only the C and C++ runtime and exports only the FMI API.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import (
    FMU2Slave,
    calloc,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
    free,
)
from fmpy.fmi3 import FMU3Slave
from fmpy.validation import validate_fmu

from cosim.platoon.components.fmu_catalogue import BUILD_DIR, ensure_native_fmus
from cosim.platoon.components.plant import PlantComponent

ROOT = Path(__file__).resolve().parent.parent
#: what a native FMU's binary may link: the C and C++ runtime
RUNTIME = {"linux-vdso.so.1", "libc.so.6", "libm.so.6", "libstdc++.so.6", "libgcc_s.so.1", "ld-linux-x86-64.so.2"}


@pytest.fixture(scope="module")
def built() -> dict[str, Path]:
    """`cosim build-fmus --native` (the Python FMUs too, reused where tests/test_fmus.py built them)."""
    from cosim.platoon.cli import main

    assert main(["build-fmus", "--native", "--network-sizes", "5,3", "-o", str(BUILD_DIR)]) == 0
    return ensure_native_fmus(BUILD_DIR, network_sizes=(5, 3))  # built: the paths


@pytest.fixture(scope="module")
def plant_fmu(built) -> Path:
    return built["UavPlantNative"]


@pytest.fixture(scope="module", params=["UavPlantNative", "UavPlantNativeFmi3"], ids=["fmi2", "fmi3"])
def either_fmu(request, built) -> Path:
    """The FMI 2.0 and the FMI 3.0 package of the one binary."""
    return built[request.param]


@pytest.fixture(scope="module", params=["UavAttitudeNative", "UavAttitudeNativeFmi3"], ids=["fmi2", "fmi3"])
def attitude_fmu(request, built) -> Path:
    return built[request.param]


class Slave:
    """The FMU through FMPy's FMI 2.0 or 3.0 importer, with the messages its logger received."""

    def __init__(self, path: Path, name: str = "p1", component=PlantComponent):
        self.component = component
        self.md = read_model_description(str(path))
        self.v3 = self.md.fmiVersion.startswith("3")
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.messages: list[str] = []
        kwargs = dict(
            guid=self.md.guid,
            unzipDirectory=extract(str(path)),
            modelIdentifier=self.md.coSimulation.modelIdentifier,
            instanceName=name,
        )
        if self.v3:

            def log3(env, status, category, message):
                self.messages.append(message.decode())

            self.fmu = FMU3Slave(**kwargs)
            self.fmu.instantiate(loggingOn=True, logMessage=log3)
        else:

            def log2(env, instance, status, category, message):
                self.messages.append(f"{instance.decode()}: {message.decode()}")

            self.callbacks = fmi2CallbackFunctions()  # kept: the FMU calls them as long as it lives
            self.callbacks.logger = fmi2CallbackLoggerTYPE(log2)
            self.callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
            self.callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
            self.fmu = FMU2Slave(**kwargs)
            self.fmu.instantiate(loggingOn=True, callbacks=self.callbacks)
            self.fmu.setupExperiment(startTime=0.0)
        self.outputs = [v.valueReference for v in self.md.modelVariables if v.causality == "output"]

    def set(self, params: dict) -> None:
        """Parameters as a scenario gives them (a choice by its name, vectors as tuples)."""
        f = self.fmu
        real = f.setFloat64 if self.v3 else f.setReal
        integer = f.setInt32 if self.v3 else f.setInteger
        for k, value in params.items():
            p = next(p for p in self.component.params if p.name == k)
            if p.choices is not None:
                integer([self.vr[k]], [p.to_fmi(value)])
            elif isinstance(value, str):
                f.setString([self.vr[k]], [value])
            elif isinstance(value, bool):
                f.setBoolean([self.vr[k]], [value])
            elif isinstance(value, int):
                integer([self.vr[k]], [value])
            elif isinstance(value, tuple):
                real([self.vr[f"{k}[{j + 1}]"] for j in range(len(value))], list(value))
            else:
                real([self.vr[k]], [value])

    def set_tau(self, tau: np.ndarray, name: str = "tau") -> None:
        vrs = [self.vr[name]] if len(tau) == 1 else [self.vr[f"{name}[{j + 1}]"] for j in range(len(tau))]
        (self.fmu.setFloat64 if self.v3 else self.fmu.setReal)(vrs, list(tau))

    def y(self) -> np.ndarray:
        return np.array((self.fmu.getFloat64 if self.v3 else self.fmu.getReal)(self.outputs))

    def enter(self) -> None:
        self.fmu.enterInitializationMode(startTime=0.0) if self.v3 else self.fmu.enterInitializationMode()

    def restart(self) -> None:
        """reset, then initialization again (FMI 2.0 wants its experiment set up again)."""
        self.fmu.reset()
        if not self.v3:
            self.fmu.setupExperiment(startTime=0.0)
        self.enter()


def hover_commands(mass: float, steps: int) -> np.ndarray:
    """(steps, 6): a hover thrust with a slow ripple and small lateral forces and torques (seeded)."""
    rng = np.random.default_rng(7)
    tau = np.zeros((steps, 6))
    tau[:, 2] = mass * 9.81 * (1.0 + 0.05 * np.sin(0.01 * np.arange(steps)))
    tau[:, :2] = 0.01 * mass * rng.standard_normal((steps, 2))
    tau[:, 3:] = 1e-7 * mass * rng.standard_normal((steps, 3))
    return tau


@pytest.mark.parametrize(
    "params",
    [
        {},
        {"vehicle": "cf2x", "actuation": "rotors", "mass_scale": 1.1, "substeps": 2},
        {"vehicle": "hex_tilted", "actuation": "rotors", "substeps": 3},
        {
            "vehicle": "quad_x",
            "vehicle_scale": False,
            "D_lin": (0.5, 0.4, 0.3, 0.02, 0.03, 0.04),
            "disturbance_scale": 0.3,
            "fault_axis": 2,
            "fault_scale": 0.5,
            "fault_start": 0.05,
            "fault_stop": 0.15,
            "eta0": (1.0, 2.0, 3.0, 0.1, 0.2, 0.3),
            "eta_dot0": (0.1, 0.0, -0.1, 0.0, 0.01, 0.0),
        },
    ],
    ids=["paper_uav", "cf2x-rotors", "hex_tilted-rotors", "quad_x-fault"],
)
def test_the_plant_fmu_equals_the_native_plant_bit_for_bit(either_fmu, params):
    native = PlantComponent("p1", params)
    native.setup(0.0)
    fmu = Slave(either_fmu)
    fmu.set(params)
    tau = hover_commands(native.dynamics.mass, 200)
    names = [v.name for v in native.of("output")]

    def native_y() -> np.ndarray:
        return np.concatenate([np.atleast_1d(native.outputs[n]) for n in names])

    fmu.enter()
    fmu.set_tau(tau[0])
    native.inputs["tau"][:] = tau[0]
    native.initialize(0.0)
    fmu.fmu.exitInitializationMode()
    assert np.array_equal(fmu.y(), native_y())
    h = 1e-3
    for k in range(200):
        fmu.set_tau(tau[k])
        native.inputs["tau"][:] = tau[k]
        native.do_step(k * h, h)
        fmu.fmu.doStep(k * h, h)
        assert np.array_equal(fmu.y(), native_y()), k
    fmu.fmu.terminate()
    fmu.fmu.freeInstance()


def test_the_binary_links_only_the_c_and_cxx_runtime_and_exports_only_the_fmi_api(plant_fmu, tmp_path):
    with zipfile.ZipFile(plant_fmu) as z:
        z.extractall(tmp_path)
    so = tmp_path / "binaries" / "linux64" / "UavPlantNative.so"
    ldd = subprocess.run(["ldd", str(so)], capture_output=True, text=True, check=True).stdout
    linked = {Path(line.split()[0]).name for line in ldd.splitlines() if line.strip()}
    assert linked <= RUNTIME, linked - RUNTIME
    assert not any("python" in x or "pinocchio" in x for x in linked)
    nm = subprocess.run(["nm", "-D", "--defined-only", str(so)], capture_output=True, text=True, check=True).stdout
    exported = {line.split()[-1] for line in nm.splitlines() if line.strip()}
    assert exported and all(s.startswith(("fmi2", "fmi3")) for s in exported), sorted(exported)[:5]
    assert {"fmi2Instantiate", "fmi2DoStep", "fmi2GetReal", "fmi3InstantiateCoSimulation", "fmi3DoStep"} <= exported


def test_the_fmi3_package_validates_with_the_same_variables_and_time(built):
    fmu3 = built["UavPlantNativeFmi3"]
    assert validate_fmu(str(fmu3)) == []
    md2, md3 = (read_model_description(str(built[k])) for k in ("UavPlantNative", "UavPlantNativeFmi3"))
    assert md3.fmiVersion == "3.0" and md3.guid == md2.guid  # one binary, one token
    v3 = {v.name: v for v in md3.modelVariables}
    assert v3.pop("time").causality == "independent"
    for v in md2.modelVariables:
        w = v3[v.name]
        assert (w.valueReference, w.causality, w.unit, w.start) == (v.valueReference, v.causality, v.unit, v.start)
    assert v3["vehicle"].type == "String" and v3["substeps"].type == "Int32" and v3["eta[1]"].type == "Float64"
    with zipfile.ZipFile(fmu3) as z:
        assert "binaries/x86_64-linux/UavPlantNative.so" in z.namelist()


def test_the_model_description_validates_and_is_the_components_declarations(plant_fmu):
    assert validate_fmu(str(plant_fmu)) == []
    md = read_model_description(str(plant_fmu))
    assert md.fmiVersion == "2.0" and md.coSimulation.modelIdentifier == "UavPlantNative"
    by_name = {v.name: v for v in md.modelVariables}
    for p in PlantComponent.params:
        for j, name in enumerate(p.scalar_names() if p.choices is None else [p.name]):
            v = by_name[name]
            assert v.causality == "parameter" and v.variability == "fixed", name
            assert v.unit == (p.unit_of(j) or None) or v.type != "Real", name
    for var in PlantComponent.declare():
        for j, name in enumerate(var.scalar_names()):
            assert by_name[name].causality == var.causality, name
            assert by_name[name].unit == (var.unit_of(j) or None), name
    assert by_name["vehicle"].type == "String" and by_name["vehicle"].start == "paper_uav"
    assert by_name["actuation"].type == "Integer" and by_name["substeps"].type == "Integer"
    assert by_name["vehicle_scale"].type == "Boolean"
    assert [u.variable.name for u in md.outputs][0] == "eta[1]"
    with zipfile.ZipFile(plant_fmu) as z:
        assert {"resources/vehicles/paper_uav.txt", "resources/vehicles/cf2x.txt"} <= set(z.namelist())


@pytest.mark.parametrize(
    "params, message",
    [
        ({"vehicle": "no_such_uav"}, r"vehicle no_such_uav: no vehicle file .*vehicles/no_such_uav\.txt"),
        ({"mass_scale": -1.0}, r"mass_scale must be a finite number > 0"),
        ({"substeps": 0}, r"substeps >= 1"),
        ({"actuation": "rotors"}, r"actuation = rotors: vehicle paper_uav has no rotors"),
        ({"eta0": (0.0, 0.0, 0.0, 0.0, 1.56, 0.0)}, r"pitch theta = 1\.56\d* rad is within 0\.05"),
    ],
    ids=["unknown-vehicle", "mass-scale", "substeps", "no-rotors", "singular-start"],
)
def test_a_bad_parameter_is_an_error_with_a_message_never_a_crash(either_fmu, params, message):
    fmu = Slave(either_fmu, "bad_plant")
    fmu.set(params)
    fmu.enter()
    with pytest.raises(Exception, match="fmi[23]ExitInitializationMode"):
        fmu.fmu.exitInitializationMode()
    assert any("bad_plant: initialization failed: " in m and re.search(message, m) for m in fmu.messages), fmu.messages
    # the instance is still usable: reset, and it builds
    fmu.restart()
    fmu.fmu.exitInitializationMode()
    assert np.isfinite(fmu.y()).all()
    fmu.fmu.freeInstance()


def test_a_diverging_step_is_an_error_naming_the_time(either_fmu):
    fmu = Slave(either_fmu, "falling")
    fmu.set({"vehicle": "cf2x"})
    fmu.enter()
    fmu.fmu.exitInitializationMode()
    fmu.set_tau(np.array([0.0, 0.0, 0.0, 1e3, 0.0, 0.0]))  # a torque no 27 g airframe survives
    status = None
    for k in range(1000):
        try:
            fmu.fmu.doStep(k * 1e-3, 1e-3)
        except Exception as exc:
            status = str(exc)
            break
    assert status is not None and re.search("fmi[23]DoStep", status)
    assert any(re.search(r"falling: doStep at t = \d+\.\d{6} s failed: ", m) for m in fmu.messages), fmu.messages


def test_it_runs_in_a_fresh_environment_that_has_only_fmpy(plant_fmu, tmp_path):
    """No cosim, no numpy of ours, no Pinocchio: FMPy's simulate_fmu in a virtual environment of its own
    (FMPy and its requirements, at constraints.txt's versions) gives the native plant's free fall."""
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
    py = venv / "bin" / "python"
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    pip = subprocess.run(
        [str(py), "-m", "pip", "install", "-q", "fmpy", "-c", str(ROOT / "constraints.txt")],
        capture_output=True,
        text=True,
        env=env,
    )
    if pip.returncode != 0 and "No matching distribution" in pip.stderr + pip.stdout:
        pytest.skip(f"fmpy cannot be installed here: {pip.stderr.strip().splitlines()[-1]}")
    assert pip.returncode == 0, pip.stderr
    script = (
        "import sys, json\n"
        "from fmpy import simulate_fmu\n"
        "r = simulate_fmu(sys.argv[1], stop_time=0.5, output_interval=0.001, step_size=0.001,\n"
        "                 start_values={'vehicle': 'cf2x', 'substeps': 2}, output=['eta[3]', 'eta_dot[1]'])\n"
        "mods = sorted(m for m in sys.modules if m.split('.')[0] in ('cosim', 'pinocchio', 'controllers'))\n"
        "print(json.dumps({'z': r['eta[3]'].tolist(), 'vx': r['eta_dot[1]'].tolist(), 'mods': mods}))\n"
    )
    out = subprocess.run(
        [str(py), "-c", script, str(plant_fmu.resolve())], capture_output=True, text=True, env=env, cwd=tmp_path
    )
    assert out.returncode == 0, out.stderr
    import json

    got = json.loads(out.stdout.strip().splitlines()[-1])
    assert got["mods"] == []
    native = PlantComponent("p", {"vehicle": "cf2x", "substeps": 2})
    native.setup(0.0)
    native.initialize(0.0)
    z, vx = [float(native.outputs["eta"][2])], [float(native.outputs["eta_dot"][0])]
    for k in range(500):  # at FMPy's communication points: t_k = k h, the step t_(k+1) - t_k
        native.do_step(k * 1e-3, (k + 1) * 1e-3 - k * 1e-3)
        z.append(float(native.outputs["eta"][2]))
        vx.append(float(native.outputs["eta_dot"][0]))
    assert got["z"] == z and got["vx"] == vx  # bit for bit: the same arithmetic
    assert z[-1] < -1.0  # it fell (tau = 0): the comparison is of a motion, not of zeros


def test_a_foreign_urdf_flies_through_its_vehicle_file(plant_fmu, tmp_path, capsys):
    """`cosim vehicles X.urdf --fmu-data F` writes what the FMU reads of a URDF it cannot parse itself;
    with its path as `vehicle` the FMU is the native plant of that URDF, bit for bit."""
    from cosim.platoon.cli import main

    src = ROOT / "robots" / "quad_x.urdf"
    urdf = tmp_path / "my_quad.urdf"
    urdf.write_text(src.read_text())
    assert main(["vehicles", str(urdf), "--fmu-data", str(tmp_path / "data")]) == 0
    data = tmp_path / "data" / "my_quad.txt"
    assert capsys.readouterr().out.strip() == str(data)
    native = PlantComponent("p1", {"vehicle": str(urdf), "actuation": "rotors"})
    native.setup(0.0)
    fmu = Slave(plant_fmu)
    fmu.set({"vehicle": str(data), "actuation": "rotors"})
    tau = hover_commands(native.dynamics.mass, 50)
    fmu.enter()
    fmu.set_tau(tau[0])
    native.inputs["tau"][:] = tau[0]
    native.initialize(0.0)
    fmu.fmu.exitInitializationMode()
    for k in range(50):
        fmu.set_tau(tau[k])
        native.inputs["tau"][:] = tau[k]
        native.do_step(k * 1e-3, 1e-3)
        fmu.fmu.doStep(k * 1e-3, 1e-3)
    assert np.array_equal(fmu.y()[:6], native.outputs["eta"])
    fmu.fmu.freeInstance()


# --- other engines: what no Python FMU of ours could do ---------------------------------------------------
SHARED = ROOT.parent / "shared"
OMS = SHARED / "omsimulator" / "bin" / "OMSimulator"
ETA = [f"eta[{j}]" for j in range(1, 7)]


def native_free_fall(steps: int, h: float, params: dict | None = None) -> np.ndarray:
    """(steps + 1, 6): the native plant's eta at t_k = k h under tau = 0 (its disturbance acting)."""
    native = PlantComponent("p", params or {})
    native.setup(0.0)
    native.initialize(0.0)
    out = [native.outputs["eta"].copy()]
    for k in range(steps):
        native.do_step(k * h, h)
        out.append(native.outputs["eta"].copy())
    return np.array(out)


def omsimulator_mat(path: Path) -> dict[str, np.ndarray]:
    """The signals of OMSimulator's .mat result (MATLAB v4, Dymola's layout: names as columns of a
    character matrix; dataInfo's table 0 is the time of data_2), full doubles where its CSV has 12 digits."""
    import scipy.io

    m = scipy.io.loadmat(str(path))
    width = max(len(r) for r in m["name"])
    rows = [r.ljust(width, "\0") for r in m["name"]]
    names = ["".join(r[j] for r in rows).rstrip("\0 ") for j in range(width)]
    out = {}
    for j, name in enumerate(names):
        table, col = int(m["dataInfo"][0, j]), int(m["dataInfo"][1, j])
        table, col = (2, 1) if table == 0 else (table, col)
        out[name] = np.sign(col) * m[f"data_{table}"][abs(col) - 1]
    return out


@pytest.mark.skipif(not OMS.is_file(), reason=f"no OMSimulator build at {OMS}")
def test_omsimulators_command_line_runs_it_alone(plant_fmu, tmp_path):
    """OMSimulator's own binary (no Python anywhere): the pythonfmu plant crashed in it; this one runs,
    equal to the native plant to its clock's last bits."""
    r = subprocess.run(
        [
            str(OMS),
            str(plant_fmu.resolve()),
            "--mode=cs",
            "--stopTime=1",
            "--stepSize=0.001",
            "--intervals=1000",
            "--resultFile=out.mat",
        ],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=300,
    )
    out = r.stdout + r.stderr
    assert r.returncode == 0 and "error" not in out.lower() and "warning" not in out.lower(), out
    res = omsimulator_mat(tmp_path / "out.mat")
    t = res["time"]
    eta = np.array([res[n] for n in ETA]).T
    native = native_free_fall(1000, 1e-3)
    assert t[-1] == pytest.approx(1.0) and len(t) > 1000
    ours = native[np.rint(t / 1e-3).astype(int)]
    assert abs(ours[-1, 2]) > 4.0  # it fell: a motion, not zeros
    np.testing.assert_allclose(eta, ours, rtol=0, atol=1e-12)  # its accumulated clock: 6e-15 here


def test_libcosim_and_ecos_run_it_from_our_ssp(plant_fmu, tmp_path):
    """The plant alone in an SSP of ours, with a String parameter: libcosim and Ecos each load the
    binary and equal the native plant (their clocks are integer nanoseconds: t_k = k h exactly)."""
    from cosim.core.engines import EngineUnavailable, run_ecos, run_libcosim
    from cosim.core.ssp import write_ssp
    from cosim.core.system import ComponentSpec, SystemDescription

    desc = SystemDescription(
        "alone",
        (ComponentSpec("plant", "fmu", {"vehicle": "cf2x", "substeps": 2}, source=str(plant_fmu.resolve())),),
        (),
        0.0,
        0.5,
        1e-3,
        "jacobi",
    )
    ssp = write_ssp(desc, lambda spec: Path(str(spec.source)), tmp_path / "alone.ssp")
    native = native_free_fall(500, 1e-3, {"vehicle": "cf2x", "substeps": 2})[1:]
    ran = 0
    for run in (run_libcosim, run_ecos):
        try:
            got = run(ssp, [f"plant.{n}" for n in ETA])
        except EngineUnavailable as exc:
            print(f"skipped: {exc}")
            continue
        ran += 1
        assert got.values.shape == native.shape, got.engine
        np.testing.assert_allclose(got.values, native, rtol=0, atol=1e-12, err_msg=got.engine)
    if ran == 0:
        pytest.skip("neither libcosim nor Ecos is installed")


# --- the attitude loop -------------------------------------------------------------------------------
@pytest.mark.parametrize(
    "params",
    [
        {"vehicle": "cf2x"},
        {"vehicle": "quad_x", "nominal_mass_scale": 1.2, "omega_n": 25.0, "damping": 0.8, "max_tilt": 0.3, "h": 0.002},
    ],
    ids=["cf2x", "quad_x-gains"],
)
def test_the_attitude_fmu_equals_the_native_loop_bit_for_bit(attitude_fmu, params):
    from cosim.platoon.components.attitude import AttitudeComponent

    native = AttitudeComponent("a1", params)
    native.setup(0.0)
    fmu = Slave(attitude_fmu, "a1", AttitudeComponent)
    fmu.set(params)
    mass = native.dynamics.mass
    rng = np.random.default_rng(3)
    names = [v.name for v in native.of("output")]

    def inputs(k: int) -> dict[str, np.ndarray]:
        tilt = 0.4 * np.sin(0.02 * k)  # through max_tilt and back: the limit is met
        tau_cmd = np.array([mass * 9.81 * tilt, -0.3 * mass * tilt, mass * 9.81, 0.0, 0.0, 1e-4 * mass])
        eta = np.concatenate([0.1 * rng.standard_normal(3), 0.05 * rng.standard_normal(3)])
        return {"tau_cmd": tau_cmd, "eta": eta, "eta_dot": 0.1 * rng.standard_normal(6)}

    def apply(u: dict[str, np.ndarray]) -> None:
        for name, value in u.items():
            native.inputs[name][:] = value
            fmu.set_tau(value, name)

    fmu.enter()
    apply(inputs(0))
    native.initialize(0.0)
    fmu.fmu.exitInitializationMode()
    y = lambda: np.concatenate([np.atleast_1d(native.outputs[n]) for n in names])  # noqa: E731
    assert np.array_equal(fmu.y(), y())
    limited = 0
    for k in range(1, 150):
        apply(inputs(k))
        native.do_step(k * 1e-3, 1e-3)
        fmu.fmu.doStep(k * 1e-3, 1e-3)
        assert np.array_equal(fmu.y(), y()), k
        limited += int(native.outputs["tilt_limited"][0])
    if "max_tilt" in params:  # 0.3 rad: the command's 0.38 rad peaks are limited, its troughs not
        assert 0 < limited < 149
    fmu.fmu.freeInstance()


def test_the_attitude_fmu_validates_and_refuses_a_bad_vehicle(built):
    from cosim.platoon.components.attitude import AttitudeComponent

    for name in ("UavAttitudeNative", "UavAttitudeNativeFmi3"):
        assert validate_fmu(str(built[name])) == [], name
        fmu = Slave(built[name], "att", AttitudeComponent)
        fmu.set({"vehicle": "nope", "h": 0.001})
        fmu.enter()
        with pytest.raises(Exception, match="ExitInitializationMode"):
            fmu.fmu.exitInitializationMode()
        assert any("att: initialization failed: vehicle nope: no vehicle file" in m for m in fmu.messages), fmu.messages
        fmu.fmu.freeInstance()


# --- the network -------------------------------------------------------------------------------------
def test_the_network_fmu_equals_the_native_network_bit_for_bit(built):
    """3 UAVs drifting apart past the range, a latency of 2 steps, UAV 2's link forced down a while."""
    from cosim.platoon.components.network import NetworkComponent

    params = {"range": 1.5, "latency_steps": 2, "fault_uav": 2, "fault_start": 0.02, "fault_stop": 0.04}
    for name in ("UavNetwork3Native", "UavNetwork3NativeFmi3"):
        assert validate_fmu(str(built[name])) == [], name
        native = NetworkComponent("net", params, n=3)
        native.setup(0.0)
        fmu = Slave(built[name], "net", NetworkComponent)
        fmu.set(params)
        names = [v.name for v in native.of("output")]

        def apply(k: int) -> None:
            for i in range(4):  # the reference and 3 UAVs, spreading along x; UAV 3 stays valid until k = 30
                eta = np.array([-i * (1.0 + 0.01 * k), 0.1 * i, 0.0, 0.0, 0.0, 0.01 * k])
                for q, value in (("eta", eta), ("eta_dot", 0.1 * eta), ("eta_ddot", 0.01 * eta)):
                    native.inputs[f"{q}_{i}"][:] = value
                    fmu.set_tau(value, f"{q}_{i}")
                valid = np.array([0.0 if (i == 3 and k > 30) else 1.0])
                native.inputs[f"valid_{i}"][:] = valid
                fmu.set_tau(valid, f"valid_{i}")

        fmu.enter()
        apply(0)
        native.initialize(0.0)
        fmu.fmu.exitInitializationMode()
        y = lambda: np.concatenate([np.atleast_1d(native.outputs[n]) for n in names])  # noqa: E731
        assert np.array_equal(fmu.y(), y())
        ups = []
        for k in range(1, 80):
            apply(k)
            native.do_step(k * 1e-3 * 0.5, 5e-4)
            fmu.fmu.doStep(k * 1e-3 * 0.5, 5e-4)
            assert np.array_equal(fmu.y(), y()), (name, k)
            ups.append([native.outputs[f"link_up_{i}"][0] for i in (1, 2, 3)])
        ups_ = np.array(ups)
        assert ups_[:, 0].all() and not ups_[:, 1].all() and not ups_[:, 2].all()  # range and fault both met
        fmu.fmu.freeInstance()


def test_the_cores_generator_is_numpys_default_rng_bit_for_bit():
    """The loss draws (rng.hpp): numpy.random.default_rng(seed).random(n), for seeds of one and two
    32-bit words and the extremes, without numpy."""
    from cosim.compiled_core import core

    for seed in (0, 1, 2, 42, 12345, 2**31 - 1, 2**32 - 1, 2**32, 2**32 + 5, 2**63, 2**64 - 1):
        assert np.array_equal(core().Pcg64(seed).random(2000), np.random.default_rng(seed).random(2000)), seed


def test_the_network_fmu_draws_the_native_networks_losses(built):
    """Losses (and a burst of them) with a seed: the FMU's links and held samples are the native
    network's, bit for bit, FMI 2.0 and 3.0."""
    from cosim.platoon.components.network import NetworkComponent

    params = {
        "range": 100.0,
        "loss_probability": 0.3,
        "seed": 7,
        "burst_probability": 0.9,
        "burst_start": 0.02,
        "burst_stop": 0.03,
    }
    for name in ("UavNetwork5Native", "UavNetwork5NativeFmi3"):
        native = NetworkComponent("net", params, n=5)
        native.setup(0.0)
        fmu = Slave(built[name], "net", NetworkComponent)
        fmu.set(params)
        names = [v.name for v in native.of("output")]
        y = lambda: np.concatenate([np.atleast_1d(native.outputs[n]) for n in names])  # noqa: E731

        def apply(k: int) -> None:
            for i in range(6):
                eta = np.array([-i * 1.0 + 0.001 * k, 0.0, 0.0, 0.0, 0.0, 0.0])
                for q, value in (("eta", eta), ("eta_dot", 0.1 * eta), ("eta_ddot", 0.01 * eta)):
                    native.inputs[f"{q}_{i}"][:] = value
                    fmu.set_tau(value, f"{q}_{i}")
                native.inputs[f"valid_{i}"][:] = 1.0
                fmu.set_tau(np.array([1.0]), f"valid_{i}")

        fmu.enter()
        apply(0)
        native.initialize(0.0)
        fmu.fmu.exitInitializationMode()
        downs = 0
        for k in range(1, 60):
            apply(k)
            native.do_step(k * 1e-3, 1e-3)
            fmu.fmu.doStep(k * 1e-3, 1e-3)
            assert np.array_equal(fmu.y(), y()), (name, k)
            downs += sum(native.outputs[f"link_up_{i}"][0] == 0.0 for i in range(2, 6))
        assert 0 < downs < 4 * 59  # samples were lost, not all
        fmu.fmu.freeInstance()


# --- the reference -----------------------------------------------------------------------------------
def test_the_core_reference_path_is_its_transcription_bit_for_bit():
    from cosim.platoon.components.reference import ReferencePath

    from .oracle.reference import reference

    rng = np.random.default_rng(11)
    for kind in ("constant", "line", "circle"):
        for _ in range(50):
            args = (tuple(rng.normal(size=6)), tuple(rng.normal(size=6)), tuple(rng.normal(size=2)), 0.5 + rng.random())
            speed, t = float(rng.normal()), float(100 * rng.random())
            got = ReferencePath(kind, *args, speed)(t)
            for g, w in zip(got, reference(kind, *args, speed, t)):
                assert np.array_equal(g, w), kind


@pytest.mark.parametrize(
    "params",
    [
        {},
        {"kind": "line", "eta_0": (1.0, 2.0, 3.0, 0.0, 0.0, 0.5), "velocity": (0.5, -0.2, 0.1, 0.0, 0.0, 0.01)},
        {"kind": "circle", "center": (1.0, -2.0), "radius": 3.0, "speed": 1.5, "eta_0": (0.0, 0.0, 10.0, 0, 0, 0)},
    ],
    ids=["constant", "line", "circle"],
)
def test_the_reference_fmu_equals_the_native_reference_bit_for_bit(built, params):
    from cosim.platoon.components.reference import ReferenceComponent

    for name in ("UavReferenceNative", "UavReferenceNativeFmi3"):
        native = ReferenceComponent("ref", params)
        native.setup(0.0)
        fmu = Slave(built[name], "ref", ReferenceComponent)
        fmu.set(params)
        fmu.enter()
        fmu.fmu.exitInitializationMode()
        names = [v.name for v in native.of("output")]
        y = lambda: np.concatenate([np.atleast_1d(native.outputs[n]) for n in names])  # noqa: E731
        assert np.array_equal(fmu.y(), y())
        for k in range(100):
            native.do_step(k * 1e-2, 1e-2)
            fmu.fmu.doStep(k * 1e-2, 1e-2)
            assert np.array_equal(fmu.y(), y()), (name, k)
        fmu.fmu.freeInstance()


# --- in the platoon: every component but the controllers from a native FMU --------------------------------
@pytest.mark.parametrize("suffix", ["", "Fmi3"], ids=["fmi2", "fmi3"])
def test_the_paper_platoon_on_native_fmus_is_the_native_run_byte_for_byte(built, tmp_path, suffix):
    """The paper platoon with every plant, the network and the reference replaced by their native FMUs
    through ``replaces`` (identity maps, inherited parameters), under our orchestrator: the native run's
    log, every message byte for byte (the same C++ behind both)."""
    import tomli_w
    from mcap.reader import make_reader

    from cosim.platoon.running.run import run_scenario
    from cosim.platoon.scenario.model import load_scenario

    from .scenario_helpers import paper_raw

    def scenario(name: str, entries: list[dict]) -> Path:
        raw = paper_raw()
        raw["run"]["t_stop"] = 0.3
        raw["fmu"] = entries
        path = tmp_path / name
        path.write_text(tomli_w.dumps(raw))
        return path

    def messages(path: Path) -> list:
        with open(path, "rb") as f:
            return [(c.topic, m.log_time, m.data) for _, c, m in make_reader(f).iter_messages() if c.topic != "/events"]

    entries = [
        {"name": f"native_{k}", "path": str(built[ident + suffix].resolve()), "replaces": target}
        for k, (ident, target) in enumerate(
            [("UavPlantNative", "plant_*"), ("UavNetwork5Native", "network"), ("UavReferenceNative", "reference")]
        )
    ]
    a = run_scenario(load_scenario(scenario("native.toml", entries)), log_path=tmp_path / "fmus.mcap")
    b = run_scenario(load_scenario(scenario("plain.toml", [])), log_path=tmp_path / "plain.mcap")
    assert a.result.status == b.result.status == "ok"
    assert set(a.metrics["replaced"]) == {f"plant_{i}" for i in range(1, 6)} | {"network", "reference"}
    ma, mb = messages(tmp_path / "fmus.mcap"), messages(tmp_path / "plain.mcap")
    assert len(ma) > 300 and ma == mb

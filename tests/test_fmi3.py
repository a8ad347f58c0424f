"""FMI 3.0: the plant, controller, reference and network as pythonfmu3 FMUs with array variables,
validated and run by FMPy, equal to their FMI 2.0 builds; Ecos loads and steps them (and reads
an array variable as its first element only: where it breaks)."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi2 import FMU2Slave
from fmpy.fmi3 import FMU3Slave
from fmpy.validation import validate_fmu

from cosim.platoon.components.fmu_catalogue import BUILD_DIR, ensure_fmus

H = 1e-3


@pytest.fixture(scope="module")
def fmus():
    return ensure_fmus((5,), BUILD_DIR, fmi3=True)


def _slave(path, name):
    md = read_model_description(str(path))
    cls = FMU3Slave if md.fmiVersion.startswith("3") else FMU2Slave
    fmu = cls(
        guid=md.guid,
        unzipDirectory=extract(str(path)),
        modelIdentifier=md.coSimulation.modelIdentifier,
        instanceName=name,
    )
    fmu.instantiate()
    return md, fmu


class Pair:
    """The FMI 2.0 and FMI 3.0 builds of one class, driven with the same values."""

    def __init__(self, fmus, ident, params):
        self.md2, self.f2 = _slave(fmus[ident], "two")
        self.md3, self.f3 = _slave(fmus[f"{ident}Fmi3"], "three")
        self.v2 = {v.name: v for v in self.md2.modelVariables}
        self.v3 = {v.name: v for v in self.md3.modelVariables}
        self.f2.setupExperiment(startTime=0.0)
        self.f3.enterInitializationMode(startTime=0.0)
        self.f2.enterInitializationMode()
        for name, value in params.items():
            self.set(name, value)
        self.f2.exitInitializationMode()
        self.f3.exitInitializationMode()

    def _scalars2(self, name, n):
        return (
            [self.v2[name].valueReference]
            if n == 1
            else [self.v2[f"{name}[{j}]"].valueReference for j in range(1, n + 1)]
        )

    def set(self, name, value):
        value = np.atleast_1d(np.asarray(value, dtype=float)).tolist()
        self.f2.setReal(self._scalars2(name, len(value)), value)
        self.f3.setFloat64([self.v3[name].valueReference], value)

    def get(self, name, n):
        a = np.array(self.f2.getReal(self._scalars2(name, n)))
        b = np.array(self.f3.getFloat64([self.v3[name].valueReference], nValues=n))
        return a, b

    def step(self, k):
        self.f2.doStep(k * H, H)
        self.f3.doStep(k * H, H)

    def close(self):
        for f in (self.f2, self.f3):
            f.terminate()
            f.freeInstance()


@pytest.mark.parametrize("ident", ["UavPlant", "UavController", "UavReference", "UavNetwork5"])
def test_fmi3_fmu_validates_and_has_array_variables(fmus, ident):
    path = fmus[f"{ident}Fmi3"]
    assert validate_fmu(str(path)) == []
    md = read_model_description(str(path))
    assert md.fmiVersion == "3.0"
    arrays = {v.name: [d.start for d in v.dimensions] for v in md.modelVariables if v.dimensions}
    if ident in ("UavPlant", "UavController"):
        assert arrays["eta"] == [6] and arrays["eta_dot"] == [6]


def test_fmi3_plant_equals_fmi2_plant(fmus):
    pair = Pair(fmus, "UavPlant", {"eta0": [1.0, 2.0, 3.0, 0.1, -0.2, 0.3], "eta_dot0": [0.5, 0, 0, 0, 0.02, 0]})
    rng = np.random.default_rng(1)
    scale = np.array([5, 5, 5, 0.05, 0.05, 0.05])  # forces and small torques: the attitude stays regular
    worst = 0.0
    try:
        for k in range(1000):  # 1 s: the paper's disturbance torques tumble an uncontrolled body later
            pair.set("tau", scale * rng.normal(0, 1, 6) + [0, 0, 49.05, 0, 0, 0])
            pair.step(k)
            for q in ("eta", "eta_dot", "eta_ddot"):
                a, b = pair.get(q, 6)
                worst = max(worst, float(np.max(np.abs(a - b))))
    finally:
        pair.close()
    assert worst <= 1e-12  # measured 0: the same class, the same code, the same numbers


def test_fmi3_controller_equals_fmi2_controller(fmus):
    pair = Pair(fmus, "UavController", {"offset": [-1.5, 0, 0, 0, 0, 0]})
    rng = np.random.default_rng(2)
    worst = 0.0
    try:
        for k in range(300):
            for q in ("eta", "pred_eta"):
                pair.set(q, rng.normal(0, 0.3, 6))
            for q in ("eta_dot", "pred_eta_dot", "eta_ddot", "pred_eta_ddot"):
                pair.set(q, rng.normal(0, 0.1, 6))
            for q in ("link_up", "valid", "pred_valid"):
                pair.set(q, 1.0)
            pair.step(k)
            for q in ("tau", "zeta", "tau_hat"):
                a, b = pair.get(q, 6)
                worst = max(worst, float(np.max(np.abs(a - b))))
    finally:
        pair.close()
    assert worst <= 1e-12


def test_fmpy_simulates_the_fmi3_plant(fmus):
    res = simulate_fmu(
        str(fmus["UavPlantFmi3"]),
        stop_time=0.5,
        step_size=H,
        output_interval=H,
        output=["eta"],
        start_values={"eta0": [0.0, 0.0, 10.0, 0.0, 0.0, 0.0]},
    )
    assert len(res) >= 500 and np.isfinite(res["eta"]).all()
    two = simulate_fmu(
        str(fmus["UavPlant"]),
        stop_time=0.5,
        step_size=H,
        output_interval=H,
        output=["eta[3]"],
        start_values={"eta0[3]": 10.0},
    )
    assert res["eta"][-1, 2] < 9.0  # it falls (tau = 0)
    assert np.max(np.abs(res["eta"][:, 2] - two["eta[3]"])) <= 1e-12


ECOS = """
import sys
from cosim.core.engines import _load_tbb
_load_tbb()
from ecospy import EcosSimulation, EcosSimulationStructure
ss = EcosSimulationStructure()
ss.add_model("plant", sys.argv[1])
ss.add_parameter_set("init", {"plant::disturbance_scale": 1.0})
with EcosSimulation(structure=ss, step_size=1e-3) as sim:
    sim.init(parameter_set="init")
    sim.step(100)
    print(repr(sim.get_real("plant::eta")))
    sim.terminate()
"""


def test_ecos_steps_the_fmi3_plant_but_reads_an_array_as_its_first_element(fmus):
    res = subprocess.run(
        [sys.executable, "-c", ECOS, str(fmus["UavPlantFmi3"])], capture_output=True, text=True, timeout=300
    )
    assert res.returncode == 0, res.stderr[-2000:]
    ecos_eta = float(res.stdout.strip().splitlines()[-1])
    md, fmu = _slave(fmus["UavPlantFmi3"], "ref")
    fmu.enterInitializationMode(startTime=0.0)
    fmu.exitInitializationMode()
    for k in range(100):
        fmu.doStep(k * H, H)
    eta = fmu.getFloat64([next(v.valueReference for v in md.modelVariables if v.name == "eta")], nValues=6)
    fmu.terminate()
    fmu.freeInstance()
    # Ecos 0.7.2 asks for one value per value reference (fmi3_slave::get_real): x, the first entry
    # (to the last bits: Ecos accumulates its time, the disturbance depends on t)
    assert abs(ecos_eta - eta[0]) <= 1e-15 and eta[0] != 0.0 and abs(eta[2] - eta[0]) > 1e-3


def test_pythonfmu3_exit_fix_is_applied(fmus):
    import zipfile

    with zipfile.ZipFile(fmus["UavPlantFmi3"]) as z:
        binary = z.read("binaries/x86_64-linux/UavPlantFmi3.so")
    assert binary[0x1B7C0:0x1B7C1] == b"\xc3"  # finalizePythonInterpreter returns at once (fmus/build.py)

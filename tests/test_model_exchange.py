"""Model-exchange FMUs integrated inside their component (cosim/core/fmu_me.py): the Reference FMUs'
model-exchange interface against FMPy's model-exchange simulation with the same method (Euler), the
order of RK4, and an FMU that offers model exchange only, alone and in a scenario."""

from __future__ import annotations

import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

from cosim.core.fmu import open_fmu
from cosim.core.fmu_run import capped_experiment, default_experiment, run_fmu

REF = Path(__file__).resolve().parents[2] / "shared" / "reference-fmus"
needs_ref = pytest.mark.skipif(not REF.is_dir(), reason=f"the Reference FMUs are not in {REF}")
MODELS = [
    (v, m)
    for v in ("fmi2", "fmi3")
    for m in ("BouncingBall", "Dahlquist", "Feedthrough", "Resource", "Stair", "VanDerPol")
] + [("fmi3", "StateSpace")]


def _csv(path: Path) -> np.ndarray:
    return np.genfromtxt(path, delimiter=",", names=True, deletechars="")


@needs_ref
@pytest.mark.parametrize("version,model", MODELS)
def test_model_exchange_euler_equals_fmpys(version, model, tmp_path):
    """Bit for bit, at every time of ours (FMPy records an event's time twice: its last row there),
    to the default experiment capped at 10 s, or where the FMU ends the run (Stair at 9 s)."""
    import fmpy

    path = REF / version / f"{model}.fmu"
    md = open_fmu(path)[1]
    experiment = capped_experiment(md, 10.0)
    res, fmu = run_fmu(
        path, experiment, csv_path=tmp_path / "o.csv", integration={"interface": "me", "solver": "euler"}
    )
    assert res.status == "ok", res.failure
    assert type(fmu).__name__ in ("FmuMeComponent", "Fmu3MeComponent")
    _, t1, h = default_experiment(md)
    t1, h = experiment.get("t_stop", t1), experiment.get("h", h)
    theirs = fmpy.simulate_fmu(
        str(path), fmi_type="ModelExchange", solver="Euler", step_size=h, output_interval=h, stop_time=t1
    )
    t = np.round(theirs["time"], 9)
    theirs = theirs[np.append(t[1:] != t[:-1], True)]
    ours = _csv(tmp_path / "o.csv")
    np.testing.assert_array_equal(ours["time"], theirs["time"])
    compared = 0
    for name in theirs.dtype.names[1:]:
        col = theirs[name]
        if col.dtype.kind not in "fiub":
            continue
        cols = (
            [(name, col.astype(float))]
            if col.ndim == 1
            else [(f"{name}[{j + 1}]", col[:, j]) for j in range(col.shape[1])]
        )
        for n, c in cols:
            np.testing.assert_array_equal(ours[n], c, err_msg=f"{model} {n}")
            compared += 1
    assert compared >= 1


@needs_ref
def test_rk4_is_of_order_four_and_events_end_a_step(tmp_path):
    path = REF / "fmi2" / "Dahlquist.fmu"  # x' = -k x, x(0) = 1, k = 1
    errors = []
    for n in (1, 2, 4):
        res, _ = run_fmu(path, {}, csv_path=tmp_path / f"{n}.csv", integration={"interface": "me", "substeps": n})
        assert res.status == "ok", res.failure
        o = _csv(tmp_path / f"{n}.csv")
        errors.append(float(np.max(np.abs(o["x"] - np.exp(-o["time"])))))
    assert errors[0] < 1e-6 and all(10 < a / b < 20 for a, b in zip(errors, errors[1:])), errors  # 2^4 = 16
    # Stair counts up at time events every second: with RK4 too, exactly at them, ending at 9 s
    res, _ = run_fmu(REF / "fmi2" / "Stair.fmu", {}, csv_path=tmp_path / "s.csv", integration={"interface": "me"})
    s = _csv(tmp_path / "s.csv")
    assert res.terminated_by == "Stair" and res.t_end == pytest.approx(9.0)
    assert s["counter"][np.isclose(s["time"], 2.0)][0] == 3 and s["counter"][np.isclose(s["time"], 1.8)][0] == 2


def _me_only(src: Path, out: Path) -> Path:
    """The FMU with its co-simulation interface taken out of its model description."""
    import re

    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(out, "w") as zout:
        for item in zin.infolist():
            data = zin.read(item.filename)
            if item.filename == "modelDescription.xml":
                data = re.sub(rb"<CoSimulation[^>]*?(/>|>.*?</CoSimulation>)", b"", data, flags=re.S)
            zout.writestr(item, data)
    return out


@needs_ref
def test_an_fmu_of_model_exchange_only_runs_alone_and_in_a_scenario(tmp_path):
    fmu = _me_only(REF / "fmi2" / "Dahlquist.fmu", tmp_path / "DahlquistME.fmu")
    assert open_fmu(fmu)[1].coSimulation is None
    cosim = [sys.executable, "-m", "cosim.platoon.cli"]
    r = subprocess.run(
        [*cosim, "run", str(fmu), "-o", "alone.mcap", "--csv", "alone.csv"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0, r.stderr
    o = _csv(tmp_path / "alone.csv")
    assert abs(o["x"][-1] - np.exp(-10.0)) < 1e-8  # RK4 at 0.1 s
    shutil.copy(fmu, tmp_path / "x.fmu")
    (tmp_path / "s.toml").write_text('[run]\nname = "me"\nt_stop = 0.05\n\n[[fmu]]\nname = "x"\npath = "x.fmu"\n')
    r = subprocess.run([*cosim, "run", "s.toml", "-o", "s.mcap"], cwd=tmp_path, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    from cosim.platoon.review.logread import read_log

    x = [m["x"] for m in read_log(tmp_path / "s.mcap").messages["/components/x"]]
    assert x[0] == 1.0 and 0.9 < x[-1] < 1.0

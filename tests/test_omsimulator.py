"""Our SSP export in OMSimulator (built from source in ``../shared/omsimulator``), its command line and
its Python API, against our Jacobi run (OMSimulator's fixed-step master is Jacobi). The package is
written by our exporter around two Reference FMUs (Dahlquist -> Feedthrough, a parameter set);
FMUs that need a Python host (ours, today) are the FMU issue's: docs/interop.md says what happens."""

from __future__ import annotations

import csv
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from cosim.core.engines import run_cosim
from cosim.core.ssp import write_ssp
from cosim.core.system import ComponentSpec, Connection, SystemDescription

SHARED = Path(__file__).resolve().parents[2] / "shared"
OMS = SHARED / "omsimulator"
REF = SHARED / "reference-fmus" / "fmi2"
pytestmark = pytest.mark.skipif(
    not (OMS / "bin" / "OMSimulator").is_file() or not REF.is_dir(),
    reason=f"no OMSimulator build in {OMS} or no Reference FMUs in {REF}",
)
T_STOP, H = 1.0, 0.1
OBSERVED = ["dahlquist.x", "feedthrough.Float64_continuous_output"]


def _package(tmp: Path) -> Path:
    desc = SystemDescription(
        "pair",
        (
            ComponentSpec("dahlquist", "fmu", {"k": 2.0}, source=str(REF / "Dahlquist.fmu")),
            ComponentSpec("feedthrough", "fmu", source=str(REF / "Feedthrough.fmu")),
        ),
        (Connection("dahlquist", "x", "feedthrough", "Float64_continuous_input"),),
        0.0,
        T_STOP,
        H,
        "jacobi",
    )
    return write_ssp(desc, lambda spec: Path(str(spec.source)), tmp / "pair.ssp")


def _result(path: Path, prefix: str) -> np.ndarray:
    """The observed columns at t_1 .. t_K: each time's first row, the outputs of the step that ended
    there (OMSimulator writes a time twice, the second after the inputs' update, where a direct
    feedthrough already shows its new input)."""
    rows = list(csv.reader(path.open()))
    col = {name: j for j, name in enumerate(rows[0])}
    first: dict[float, list[str]] = {}
    for r in rows[1:]:
        first.setdefault(round(float(r[0]), 9), r)
    K = round(T_STOP / H)
    return np.array([[float(first[round(k * H, 9)][col[prefix + n]]) for n in OBSERVED] for k in range(1, K + 1)])


def _ours(ssp: Path) -> np.ndarray:
    return run_cosim(ssp, OBSERVED).values


def test_our_export_runs_in_omsimulators_command_line(tmp_path):
    ssp = _package(tmp_path)
    r = subprocess.run(
        [
            str(OMS / "bin" / "OMSimulator"),
            str(ssp),
            "--mode=cs",
            f"--stopTime={T_STOP}",
            f"--stepSize={H}",
            f"--intervals={round(T_STOP / H)}",
            "--resultFile=out.csv",
        ],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=300,
    )
    out = r.stdout + r.stderr
    assert r.returncode == 0 and "error:" not in out and "info:    0 errors" in out, out
    theirs = _result(tmp_path / "out.csv", "pair.system.")
    ours = _ours(ssp)
    assert theirs.shape == ours.shape and ours[-1, 1] != 0  # the feedthrough carries dahlquist's x
    np.testing.assert_allclose(theirs, ours, rtol=0, atol=1e-12)


def test_our_export_runs_in_omsimulators_python_api(tmp_path):
    ssp = _package(tmp_path)
    script = (
        "import sys\n"
        f"sys.path.insert(0, {str(OMS / 'lib' / 'x86_64-linux-gnu')!r})\n"
        "from OMSimulator import SSP\n"
        f"m = SSP({str(ssp)!r}).instantiate()\n"
        "m.setResultFile('api.csv')\n"
        f"m.setStopTime({T_STOP}); m.setFixedStepSize({H}); m.setLoggingInterval({H})\n"
        "m.initialize(); m.simulate(); m.terminate(); m.delete()\n"
    )
    env = {**os.environ, "PYTHONWARNINGS": "ignore"}
    r = subprocess.run(
        [sys.executable, "-c", script], cwd=tmp_path, capture_output=True, text=True, timeout=300, env=env
    )
    assert r.returncode == 0, r.stdout + r.stderr
    assert "Failed to validate" not in r.stdout + r.stderr  # the SSD is valid against SSP 1.0's schema
    theirs = _result(tmp_path / "api.csv", "system.")
    np.testing.assert_allclose(theirs, _ours(ssp), rtol=0, atol=1e-12)

"""Every command the README and the docs show inline runs as documented (runs shortened with run.t_stop)."""

from __future__ import annotations

import re
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
SHORT = ["--set", "run.t_stop=0.2"]

#: (the command as the README shows it, the arguments actually run) in an order that makes the files
#: the later ones read; the actual arguments only add a shorter horizon or name the files "..." stands for
SEQUENCE = [
    ("cosim run", ["run", *SHORT]),  # the main job; .ci/run also runs it at full length
    ("cosim run --preset all", ["run", "--preset", "all", *SHORT, "-o", "runs"]),
    ("cosim report runs/paper-ppc_pt.mcap", None),
    ("cosim compare A.mcap B.mcap ...", ["compare", "A.mcap", "B.mcap"]),
    ("cosim run gust", ["run", "gust", *SHORT]),
    ("cosim run --backend fmu", ["run", "--backend", "fmu", "--set", "run.t_stop=0.05"]),
    ("cosim export-ssp -o paper.ssp", ["export-ssp", "-o", "paper.ssp", "--set", "run.t_stop=0.05"]),
    ("cosim run paper.ssp", None),
    ("cosim engines --set run.t_stop=2", ["engines", "--set", "run.t_stop=0.05", "--engine", "libcosim"]),
    ('cosim check --set controller.T=15 --set platoon.count=2 --set platoon.vehicle=\'["paper_uav","quad_x"]\'', None),
    ("cosim build-fmus", None),
    ("cosim build-fmus --fmi3", None),
    ("cosim run hex_rotors", ["run", "hex_rotors", "--set", "run.t_stop=0.05"]),
    ("cosim run mixed", ["run", "mixed", "--set", "run.t_stop=0.05"]),
    ("cosim layout\nLOG.mcap", ["layout", "runs/paper-ppc_pt.mcap", "-o", "lay.json"]),
    ("cosim run --set run.t_stop=0.01", None),  # docs/performance.md: start-up alone, the exit
]
#: shown in the README but run elsewhere in the suite
ELSEWHERE = {
    "cosim bench": "tests/test_bench.py runs cosim bench --quick",
    "cosim run crazyflie": "tests/test_cascade.py runs it for 5 s and (slow) 30 s",
    "cosim run quad_x": "tests/test_cascade.py runs it for 3 s",
    "cosim run crazyflie --master jacobi": "the run the docs say tumbles at 1.14 s; tests/test_cascade.py "
    "checks the warning cosim check and cosim run give for it",
    "cosim sweep NAME --dry-run": "tests/test_sweep.py::test_dry_run_lists_and_limit_spreads",
    "cosim sweep NAME --limit 2": "tests/test_sweep.py::test_dry_run_lists_and_limit_spreads",
    "cosim sweep\ncrazyflie": "a 15-run sweep of 25 s runs; tests/test_sweep.py expands it",
    "cosim recover runs/X.mcap.PID.partial": "tests/reliability/test_crash_safety.py kills a run and recovers it",
    "cosim compare": "the name of the command, its example is above",
    "cosim engines": "the name of the command, its example is above; tests/test_engines.py runs every engine",
    "cosim run X.ssp": "tests/test_engines.py runs an exported SSP with --set run.t_stop",
    "cosim sweep FILE [--workers N] [--scheduler ADDRESS] [-o DIR] [--logs] [--batch N]": (
        "tests/test_sweep.py runs sweeps serially, on a LocalCluster and on a scheduler address, and batched"
    ),
    "cosim sweep predefined_time --quiet": "the 200-run sweep timed in docs/sweeps.md; tests/test_sweep.py expands it",
    "cosim sweep": "the name of the command, its examples are above",
    "cosim run --realtime [FACTOR]": "tests/test_realtime.py runs a paced 2 s run and compares its log",
    "cosim export-ssp": "the name of the command, its example is above",
    "cosim export-ssp mixed -o mixed.ssp": "tests/test_replace.py exports mixed and runs it in libcosim",
    "cosim report runs/mixed-ppc_pt.mcap": "tests/test_replace.py reports the 30 s mixed run",
    "cosim run --live": "tests/test_live.py joins a paced --live run with Foxglove's own client",
    "cosim check": "the name of the command; tests/test_multirate.py runs the period check it names",
    "cosim run --set controller.period=0.01": "tests/test_multirate.py runs the 30 s multi-rate paper platoon (slow)",
    "cosim sweep predefined_time": "a 200-run sweep (8.6 min here); tests/test_sweep.py expands it",
    "cosim sweep robustness": "a 100-run sweep; tests/test_sweep.py expands it",
    "cosim conformance ../shared/reference-fmus": (
        "tests/test_fmi_conformance.py runs cosim conformance on a folder and each Reference FMU in every mode"
    ),
    "cosim vehicles cf2x.urdf": "tests/test_foreign_urdf.py runs cosim vehicles on the published cf2x.urdf",
    "cosim build-fmus --native": "tests/test_native_fmus.py builds the native FMUs with it and runs them",
    "cosim vehicles X.urdf --fmu-data FOLDER": "tests/test_native_fmus.py writes a URDF's file, flies the FMU on it",
    "cosim conformance": "the name of the command; tests/test_fmi_conformance.py runs it",
    "cosim run X.fmu": "tests/test_fmi_conformance.py runs single FMUs (cosim run MODEL.fmu)",
    "cosim run MODEL.fmu": "tests/test_fmi_conformance.py runs each Reference FMU alone",
    "cosim run PACKAGE.ssp": "tests/test_engines.py and tests/test_ssp_foreign.py run SSP packages",
    "cosim check PACKAGE.ssp": "tests/test_ssp_foreign.py checks a package with and without --set",
    "cosim check MODEL.fmu": "tests/test_fmi_conformance.py checks one FMU with --set",
    "cosim sweep crazyflie": "a 15-run sweep of 25 s runs; tests/test_sweep.py expands it",
    "cosim plot": "the name of the command, its example is above",
    "cosim report": "the name of the command, its example is above",
    "cosim vehicles PATH": "tests/test_foreign_urdf.py runs cosim vehicles on the published cf2x.urdf",
    "cosim run paper --set platoon.vehicle=PATH --metrics-json m.json": (
        "tests/test_foreign_urdf.py flies each published gym-pybullet-drones file for 30 s (slow)"
    ),
    "cosim run paper --set platoon.vehicle=racer.urdf --set plant.actuation=rotors": (
        "tests/test_foreign_urdf.py checks the warning it gets (the 30 s runs are measured in the page)"
    ),
    "cosim view runs/paper-ppc_pt.mcap": (
        "tests/test_viewer.py serves a run's log with cosim view, opens the URL it prints in Lichtblick, then Ctrl-C"
    ),
    "cosim view LOG.mcap": "tests/test_viewer.py (above); tests/test_serve.py its answers to bad input",
    "cosim view": "the name of the command, its example is above",
    "cosim run paper --set platoon.vehicle=cf2x.urdf": (
        "tests/test_foreign_urdf.py flies each published gym-pybullet-drones file for 30 s (slow)"
    ),
}


def _documented() -> set[str]:
    """Every inline ``cosim ...`` of the README and of the docs pages it leads to."""
    pages = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
    return {c for p in pages for c in re.findall(r"`(cosim [^`]*)`", p.read_text())}


def test_every_inline_command_is_covered():
    covered = {doc for doc, _ in SEQUENCE} | set(ELSEWHERE)
    assert _documented() - covered == set()


def test_documented_commands_run(tmp_path):
    for doc, args in SEQUENCE:
        if args is None:
            args = shlex.split(doc)[1:]
        if doc.startswith("cosim compare"):
            h = next((tmp_path / "runs").glob("paper-ppc-*.mcap"))
            shutil.copy(h, tmp_path / "A.mcap")
            shutil.copy(next((tmp_path / "runs").glob("paper-pt-*.mcap")), tmp_path / "B.mcap")
        if doc == "cosim report runs/paper-ppc_pt.mcap":
            shutil.copy(next((tmp_path / "runs").glob("paper-ppc_pt-*.mcap")), tmp_path / "runs" / "paper-ppc_pt.mcap")
        r = subprocess.run(
            [sys.executable, "-m", "cosim.platoon.cli", *args],
            cwd=tmp_path,
            capture_output=True,
            text=True,
            timeout=600,
        )
        assert r.returncode == 0, (doc, r.stdout[-2000:], r.stderr[-2000:])

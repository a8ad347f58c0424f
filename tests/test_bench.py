"""``cosim bench --quick``: its output format (no timing is asserted: machines are noisy)."""

from __future__ import annotations

import json
import subprocess
import sys
import time

import pytest


def test_bench_quick_reports_every_case(tmp_path):
    out = tmp_path / "bench.json"
    t0 = time.perf_counter()
    res = subprocess.run(
        [sys.executable, "-m", "cosim.platoon.cli", "bench", "--quick", "--json", str(out)],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=300,
    )
    wall = time.perf_counter() - t0
    assert res.returncode == 0, res.stderr
    lines = res.stdout.splitlines()
    assert lines[0].startswith("cosim bench --quick")
    for tag in (
        "(a) main job",
        "(a') the cascade, crazyflie scenario",
        "(b) per UAV-step",
        "(b') n=20 against the C++ floor",
        "(c) per step at n = 5",
        "(d) log on",
        "(e) FMU backend",
        "(f) MuJoCo",
        "(g) the compiled pieces",
        "(h) a step at n = 5",
        "(i) the main job's run loop",
    ):
        assert any(line.startswith(tag) for line in lines), (tag, res.stdout)
    data = json.loads(out.read_text())
    assert {
        "machine",
        "main_job",
        "cascade",
        "per_uav_step_us",
        "breakdown_us_per_step",
        "breakdown_log_process_us_per_step",
        "log",
        "fmu_backend",
        "peer_mujoco",
        "compiled_pieces_us_per_uav",
        "compiled_runs",
        "observers_share",
        "large_against_floor",
    } <= set(data)
    cascade = data["cascade"]
    assert 0 < cascade["run_loop_s"] < cascade["wall_s"] and cascade["run_loop_to_cpp_floor"] > 0
    runs = data["compiled_runs"]
    assert runs["compiled_us_per_step"] > 0 and runs["loop_us_per_step"] > 0
    main = data["main_job"]
    assert main["wall_s"] > 0 and main["ratio_to_floor"] == main["wall_s"] / main["pinocchio_floor_s"]
    assert 0 < main["run_loop_s"] < main["wall_s"] and 0 < main["run_setup_s"] < main["start_up_s"]
    # the start-up (the launch to the first step) and the outputs (the last step to the exit), each run's
    # from the clock the run and the bench share: each below the two together
    assert 0 < main["outputs_s"] < main["start_up_and_outputs_s"]
    assert main["start_up_s"] < main["start_up_and_outputs_s"] < main["wall_s"]
    share = data["observers_share"]  # the stepping with the monitor and log, the monitor alone, none
    assert min(share["log_s"], share["monitor_s"], share["none_s"]) > 0
    assert share["monitor_and_log_share"] == pytest.approx(share["monitor_share"] + share["log_share"])
    from cosim import compiled_core as compiled

    assert data["dynamics"] == compiled.path() and lines[1] == f"dynamics: {compiled.path()}"
    # the paper platoon takes compiled runs where its batches' steps are compiled (else the loop)
    assert runs["stepped_by"] == ("compiled runs" if compiled.AVAILABLE else "loop")
    if compiled.AVAILABLE:  # the C++ floor is built with the compiled step, and is below the bindings'
        assert 0 < main["cpp_floor_s"] < main["pinocchio_floor_s"]
        assert main["run_loop_to_cpp_floor"] == main["run_loop_s"] / main["cpp_floor_s"]
    paired = data["large_against_floor"]  # the largest size's UAV-step and the C++ floor's, in pairs
    if compiled.AVAILABLE:
        assert len(paired["ratios"]) == data["repeat"] and paired["ratios"] == sorted(paired["ratios"])
        assert paired["ratio"] == paired["ratios"][len(paired["ratios"]) // 2]  # the median (3 pairs)
        assert paired["run_us"] > paired["cpp_floor_us"] > 0
    else:
        assert paired is None
    fmu = data["fmu_backend"]
    assert fmu["wall_s"] > 0 and fmu["plants_native_wall_s"] > 0
    assert set(data["per_uav_step_us"]) == {"5", "20"}
    assert set(data["breakdown_us_per_step"]) == {
        "network",
        "controllers",
        "reference",
        "plants",
        "exchange",
        "monitor",
        "log",
    }
    by_process = data["breakdown_log_process_us_per_step"]  # where it ran, the time the run waited for it
    assert set(by_process) - {"waiting"} == set(data["breakdown_us_per_step"]) and by_process.get("waiting", 0) >= 0
    assert ("waiting" in by_process) == (data["log"]["writer"] == "process")
    assert data["log"]["writer"] == "process" or data["log"]["writer"].startswith("this process (")
    pieces = data["compiled_pieces_us_per_uav"]
    if compiled.AVAILABLE:
        assert set(pieces) == {"law", "terms", "rk4", "sum", "cpp_floor"} and min(pieces.values()) > 0
        assert pieces["sum"] == pieces["law"] + pieces["rk4"]  # the law's step computes its terms
    else:
        assert pieces is None
    assert wall < 120  # the quick bench is meant to take well under a minute on a quiet machine

"""Sweeps on Dask: a LocalCluster gives the rows a serial run gives, a restart skips finished runs,
bad samples and bad files are named, a real scheduler and worker on loopback run a sweep."""

from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

import pytest

from cosim.platoon.cli import main
from cosim.platoon.studies.sweep import load_sweep, run_sweep

TINY = """
[sweep]
name = "tiny"
base = "paper"
samples = 2
seed = 3
set = {{ "run.t_stop" = 0.2 }}

[grid]
"controller.T" = [4.0, 8.0]

[random]
"plant.mass_scale" = {{ uniform = [0.8, 1.2] }}

[initial]
position = {position}
"""


def tiny(tmp_path, position=0.1, name="tiny.toml"):
    path = tmp_path / name
    path.write_text(TINY.format(position=position))
    return path


def _rows(rows):
    return [{k: v for k, v in r.items() if k not in ("wall_s", "batch")} for r in rows]


SEEDS_ONLY = """
[sweep]
name = "seeds"
base = "paper"
samples = 3
seed = 5
set = { "run.t_stop" = 0.3 }

[grid]
"controller.T" = [4.0, 8.0]

[initial]
position = 0.2
attitude = 0.1
"""


def test_runs_stepped_as_one_system_give_the_rows_of_each_alone(tmp_path):
    """Runs that differ only in their initial conditions are batched across platoons (one plant batch,
    one controller batch) with their own networks and monitors: every metric the same number."""
    path = tmp_path / "seeds.toml"
    path.write_text(SEEDS_ONLY)
    sweep = load_sweep(path)
    alone = run_sweep(sweep, tmp_path / "alone", workers=0, batch=1)
    together = run_sweep(sweep, tmp_path / "together", workers=0, batch=10)
    assert len(alone) == 6 and all(r["status"] == "ok" for r in alone)
    assert [r["batch"] for r in alone] == [1] * 6 and [r["batch"] for r in together] == [3] * 6
    assert _rows(together) == _rows(alone)
    assert len({r["max_abs_tau"] for r in together}) == 6  # six different runs, not one run six times


def test_a_group_with_a_failing_run_gives_each_run_s_own_row(tmp_path):
    """One run failing ends the system it is stepped in: the group's runs then run alone, and each row
    is the one the run gives alone (the failure named, the others finished)."""
    from cosim.platoon.scenario.model import load_scenario
    from cosim.platoon.studies.sweep import run_group, run_task

    good = load_scenario("paper", ["run.t_stop=0.3"])
    eta = [[1.5 * i, 0, 0, 0, 1.56 if i == 2 else 0.0, 0] for i in range(5)]  # UAV 3 at the singularity
    bad = load_scenario("paper", ["run.t_stop=0.3", f"platoon.initial_eta={eta}"])
    items = [("a", good.to_toml()), ("b", bad.to_toml()), ("c", good.to_toml())]
    rows = run_group(items)
    assert [r["status"] for r in rows] == ["ok", "failed", "ok"] and "plant_3" in rows[1]["error"]
    assert [r["batch"] for r in rows] == [1, 1, 1]
    assert _rows(rows) == _rows([run_task(i, t) for i, t in items])


def test_local_cluster_gives_the_serial_rows(tmp_path):
    sweep = load_sweep(tiny(tmp_path))
    assert len(sweep.runs) == 4 and len({r.run_id for r in sweep.runs}) == 4
    serial = run_sweep(sweep, tmp_path / "serial", workers=0)
    cluster = run_sweep(sweep, tmp_path / "cluster", workers=2)
    assert all(r["status"] == "ok" for r in serial)
    assert _rows(serial) == _rows(cluster)
    # the same file and seed give the same runs (ids and values)
    again = load_sweep(tiny(tmp_path, name="again.toml"))
    assert [(r.run_id, r.values) for r in again.runs] == [(r.run_id, r.values) for r in sweep.runs]
    header = (tmp_path / "serial" / "results.csv").read_text().splitlines()[0]
    assert header.startswith("run_id,status,claim,controller.T,plant.mass_scale,initial_seed")


def test_restart_skips_finished_runs(tmp_path):
    sweep = load_sweep(tiny(tmp_path))
    out = tmp_path / "out"
    ran = []
    run_sweep(sweep, out, workers=0, on_row=ran.append)
    assert len(ran) == 4
    lines = (out / "rows.jsonl").read_text().splitlines()
    # a sweep killed while writing its third row: two finished, one line cut short
    (out / "rows.jsonl").write_text("\n".join(lines[:2]) + "\n" + lines[2][:15])
    ran.clear()
    rows = run_sweep(sweep, out, workers=0, on_row=ran.append)
    assert sorted(r["run_id"] for r in ran) == sorted(r.run_id for r in sweep.runs[2:])
    assert len(rows) == 4 and all(r["status"] == "ok" for r in rows)


def test_a_sample_outside_assumption_2_is_a_bad_input_row(tmp_path):
    sweep = load_sweep(tiny(tmp_path, position=3.0))  # UAVs up to 3 m off: errors leave the funnel at t = 0
    bad = [r for r in sweep.runs if r.error is not None]
    assert bad, "no sample violates Assumption 2"
    rows = run_sweep(sweep, tmp_path / "out", workers=0)
    row = next(r for r in rows if r["run_id"] == bad[0].run_id)
    assert row["status"] == "bad-input" and "funnel" in row["error"] and row["claim"] is False


def test_scheduler_address_runs_on_a_real_scheduler_and_worker(tmp_path):
    info = tmp_path / "scheduler.json"
    procs = [
        subprocess.Popen(
            [
                sys.executable,
                "-m",
                "distributed.cli.dask_scheduler",
                "--host",
                "127.0.0.1",
                "--port",
                "0",
                "--no-dashboard",
                "--scheduler-file",
                str(info),
            ],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
    ]
    try:
        deadline = time.time() + 60
        while not info.is_file() and time.time() < deadline:
            time.sleep(0.2)
        address = json.loads(info.read_text())["address"]
        assert address.startswith("tcp://127.0.0.1:")
        procs.append(
            subprocess.Popen(
                [
                    sys.executable,
                    "-m",
                    "distributed.cli.dask_worker",
                    address,
                    "--nworkers",
                    "1",
                    "--nthreads",
                    "1",
                    "--no-dashboard",
                    "--host",
                    "127.0.0.1",
                ],
                stdout=subprocess.DEVNULL,
                stderr=subprocess.DEVNULL,
            )
        )
        out = tmp_path / "out"
        assert main(["sweep", str(tiny(tmp_path)), "--scheduler", address, "-o", str(out), "--quiet"]) == 0
        rows = [json.loads(line) for line in (out / "rows.jsonl").read_text().splitlines()]
        assert len(rows) == 4 and all(r["status"] == "ok" for r in rows)
    finally:
        for p in procs[::-1]:
            p.terminate()
            p.wait(timeout=30)


@pytest.mark.parametrize(
    "body, message",
    [
        ('[sweep]\nbase = "paper"\nsampels = 3\n', "unknown key 'sweep.sampels'"),
        ('[sweep]\n[random]\n"plant.mass_scale" = { uniform = [1.2, 0.8] }\n', "finite lo <= hi"),
        ('[sweep]\n[grid]\n"controller.TT" = [1.0]\n', "controller.TT"),
        ('[sweep]\n[grid]\n"controller.T" = [-1.0]\n', "controller.T"),
        ('[sweep]\nbase = "nowhere.toml"\n', "no such scenario"),
        ("[sweep\n", "not valid TOML"),
    ],
)
def test_bad_sweep_file_exits_2_with_one_line(tmp_path, capsys, body, message):
    path = tmp_path / "bad.toml"
    path.write_text(body)
    assert main(["sweep", str(path), "-o", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and len(err.splitlines()) == 1, err
    assert not (tmp_path / "out").exists()


def test_shipped_sweeps_expand():
    for name, n in (("predefined_time", 200), ("robustness", 100), ("crazyflie", 15)):
        sweep = load_sweep(name)
        assert len(sweep.runs) == n
    assert Path(load_sweep("predefined_time").path).name == "predefined_time.toml"


def test_the_failure_map_marks_saturated_runs(tmp_path):
    """Rows of rotor-actuated runs: the failure map draws those whose rotors saturated (saturated_time_s)."""
    from cosim.platoon.studies.sweep import _saturated, plot_sweep

    rows = [
        {
            "run_id": str(k),
            "status": "ok",
            "claim": k < 2,
            "plant.disturbance_scale": float(k),
            "T": 20.0,
            "converged_after_s": 5.0 if k < 2 else None,
            "breach_events": 0 if k < 2 else 3,
            "max_funnel_ratio": 0.5,
            "max_abs_tau_minus_G": 1.0,
            "saturated_time_s": [0.0, 0.01, 2.0, 5.0][k],
        }
        for k in range(4)
    ]
    assert [_saturated(r) for r in rows] == [False, False, True, True]
    files = plot_sweep(rows, ["plant.disturbance_scale"], tmp_path)
    assert tmp_path / "failure_map.png" in files


def test_the_sweeps_cluster_drops_only_the_heartbeat_traceback_of_its_close():
    """The upstream close race (dask/distributed#7105) logs a traceback from a worker's heartbeat
    once the scheduler is gone: the plugin the sweep registers on its own LocalCluster drops that
    one record in the worker processes and lets every other record of the worker's logger through."""
    from dask.distributed import Client, LocalCluster

    from cosim.platoon.studies.quiet_close import HEARTBEAT_FAILED, QuietClose

    def probe(dask_worker):
        import logging

        log = logging.getLogger("distributed.worker")
        made = [log.makeRecord(log.name, logging.ERROR, __file__, 1, m, (), None) for m in (HEARTBEAT_FAILED, "other")]
        return [all(f.filter(r) for f in log.filters) for r in made]

    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        with Client(cluster) as client:
            before = client.run(probe)
            client.register_plugin(QuietClose())
            client.register_plugin(QuietClose())  # idempotent: one filter
            after = client.run(probe)
            filters = client.run(lambda: len(__import__("logging").getLogger("distributed.worker").filters))
    assert list(before.values()) == [[True, True]]
    assert list(after.values()) == [[False, True]]
    assert list(filters.values()) == [1]

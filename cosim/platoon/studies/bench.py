"""``cosim bench``: what the main job costs, measured side by side in one invocation.

Each case runs once to warm up (imports, FMU builds), then ``repeat`` times; the
table shows medians. Cases:

(a) the main job (``cosim run`` of the paper scenario as a subprocess through the executable's entry
    point, log on, start-up included):
    wall time, real-time factor, its run loop (the stepping: the run's own ``wall_time_s`` less its
    ``setup_time_s``, the observers' start, the components' setup and the compiled-code loads before
    the first step, which count with the start-up) and their ratios to the
    Pinocchio floor: the calls one UAV-step needs (``crba``, ``nonLinearEffects`` and
    ``computeGeneralizedGravity`` for the law's ``M``, ``C eta'`` and ``G``, as ``VehicleDynamics.terms``
    makes them, four ``aba`` for the plant's RK4) on the same model for the same number of UAVs and
    steps, once in C++ (``_core.Models.floor_seconds``, built with the compiled step) and once as a
    plain Python loop over the bindings; the header names the path the dynamics took
    (:func:`cosim.compiled_core.path`);
(a') the cascade: ``cosim run crazyflie`` (5 Crazyflies through their rotors, the attitude loop and the
    bounded allocation each step) as (a), its run loop against the same C++ floor (the same Pinocchio
    work: 5 UAVs, as many steps);
(b) the cost per UAV-step at several platoon sizes (log off; the stepping, as (a)'s run loop);
(b') the UAV-step at n = 100 and the C++ floor's, side by side in pairs (their ratio's median);
(c) the cost breakdown of one step at n = 5 (network, controllers, plants, monitor, log, exchange);
(d) the run with the MCAP log on and off;
(e) the FMU backend on the same scenario, and the same with its plants native (what one FMU holding
    all the plants could save at most), and OSP libcosim on its exported SSP, when installed;
(f) a peer: MuJoCo stepping as many free rigid bodies at the same step with a Python controller
    every step (``pip install '.[bench]'``; reported as missing otherwise);
(g) the compiled pieces of a UAV-step each alone (the law's step with its terms, the terms alone, the RK4) at n = 100;
(h) the paper platoon's step (n = 5, the monitor observing, no log) in compiled runs of points
    (:mod:`cosim.core.compiled_run`) and in the orchestrator's loop, alternately;
(i) the main job's run loop with the monitor and the log, with the monitor alone and with no observer,
    each in a fresh process: the monitor's and the log's shares of it.
"""

from __future__ import annotations

import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np


def _median(xs: list[float]) -> float:
    return float(statistics.median(xs))


def _timed(fn, repeat: int) -> float:
    fn()  # warm-up
    walls = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        walls.append(time.perf_counter() - t0)
    return _median(walls)


def pinocchio_floor(n: int, steps: int) -> float:
    """Seconds for ``n * steps`` UAV-steps of the bare Pinocchio calls (the reference formulation)."""
    import pinocchio as pin

    import robots

    from ...vehicle.dynamics import VehicleDynamics

    dyn = VehicleDynamics(robots.path("paper_uav"))
    m, d = dyn.model, dyn.data
    rng = np.random.default_rng(0)
    q, v, tau = rng.normal(size=(n, 6)) * 0.1, rng.normal(size=(n, 6)) * 0.1, rng.normal(size=(n, 6))
    t0 = time.perf_counter()
    for _ in range(steps):
        for i in range(n):
            pin.crba(m, d, q[i], pin.Convention.LOCAL)  # the law's M, C eta' + G and G (VehicleDynamics.terms)
            pin.nonLinearEffects(m, d, q[i], v[i])
            pin.computeGeneralizedGravity(m, d, q[i])
            for _ in range(4):
                pin.aba(m, d, q[i], v[i], tau[i])
    return time.perf_counter() - t0


def cpp_floor(n: int, steps: int) -> float | None:
    """Seconds for ``n * steps`` UAV-steps of the same Pinocchio calls in C++, or None where the
    compiled step is not built."""
    import robots

    from ... import compiled_core as compiled
    from ...vehicle.dynamics import VehicleDynamics

    models = compiled.models([VehicleDynamics(robots.path("paper_uav"))])
    return None if models is None else float(models.floor_seconds(n, steps))


def _main_job(t_stop: float, scenario: str = "paper") -> tuple[float, float, float, float, float]:
    """``cosim run`` of ``scenario``: the command's wall time, its run loop's (the stepping: the run's
    ``wall_time_s`` less its ``setup_time_s``), the run's setup (``setup_time_s``), the start-up (from the
    command's launch to its first step: the run's ``started_perf_counter_s`` and setup against this
    process's ``time.perf_counter()`` at the launch, one clock for both on Linux) and the outputs (from its
    last step to its exit: the log finished, the layout, the metrics, the process's end)."""
    with tempfile.TemporaryDirectory(prefix="cosim_bench_") as tmp:
        metrics = Path(tmp) / "m.json"
        cmd = [
            sys.executable,
            "-m",
            "cosim.platoon.console",  # the executable's entry point
            "run",
            scenario,
            "--quiet",
            "-o",
            str(Path(tmp) / "b.mcap"),
            "--set",
            f"run.t_stop={t_stop}",
            "--metrics-json",
            str(metrics),
        ]
        t0 = time.perf_counter()
        subprocess.run(cmd, check=True, capture_output=True)
        wall = time.perf_counter() - t0
        m = json.loads(metrics.read_text())
        run_wall, setup, began = (float(m[k]) for k in ("wall_time_s", "setup_time_s", "started_perf_counter_s"))
        start_up = began + setup - t0
        return wall, run_wall - setup, setup, start_up, wall - start_up - (run_wall - setup)


#: one run of the paper scenario in a fresh process, its imports as the executable makes them (the
#: collector off, then frozen: cosim/platoon/console.py); argv: what observes it ("log": the monitor and
#: the log, "monitor", "none"), t_stop, the log's path; prints the run's stepping and setup [s] as JSON
_FRESH_RUN = """
import gc, json, sys
gc.disable()
from cosim.core.orchestrator import Orchestrator
from cosim.platoon.running.assembly import build_platoon
from cosim.platoon.scenario.description import describe
from cosim.platoon.running.run import run_scenario
from cosim.platoon.scenario.model import load_scenario
gc.enable()
gc.freeze()
what, t_stop, path = sys.argv[1], float(sys.argv[2]), sys.argv[3]
sc = load_scenario("paper", [f"run.t_stop={t_stop}"])
if what == "none":
    platoon = build_platoon(describe(sc))
    r = Orchestrator(platoon.system, sc.run.h, 0.0, t_stop, observers=[]).run()
else:
    r = run_scenario(sc, log_path=path if what == "log" else None).result
print(json.dumps({"stepping": r.wall_time - r.setup_time, "setup": r.setup_time, "status": r.status}))
"""


def observers_share(t_stop: float, repeat: int) -> dict:
    """The main job's run loop (the stepping) with the monitor and the log, with the monitor alone and
    with no observer, each in a fresh process as the command runs it (a long-lived process, larger,
    pays more for the log's fork), the three alternately after a warm-up of each: medians [s], and the
    monitor's and the log's shares of the run loop with both."""
    walls: dict[str, list[float]] = {"log": [], "monitor": [], "none": []}
    with tempfile.TemporaryDirectory(prefix="cosim_bench_") as tmp:
        for k in range(repeat + 1):
            for what in walls:
                cmd = [sys.executable, "-c", _FRESH_RUN, what, str(t_stop), str(Path(tmp) / "b.mcap")]
                res = json.loads(subprocess.run(cmd, check=True, capture_output=True, text=True).stdout)
                if res["status"] != "ok":
                    raise RuntimeError(f"bench: the {what} run ended {res['status']}")
                if k:
                    walls[what].append(res["stepping"])
    m = {what: _median(v) for what, v in walls.items()}
    return {
        "log_s": m["log"],
        "monitor_s": m["monitor"],
        "none_s": m["none"],
        "monitor_share": (m["monitor"] - m["none"]) / m["log"],
        "log_share": (m["log"] - m["monitor"]) / m["log"],
        "monitor_and_log_share": (m["log"] - m["none"]) / m["log"],
    }


def _per_uav_step(n: int, t_stop: float, repeat: int, warm_up: bool = True) -> float:
    """Seconds a UAV-step of the paper scenario at ``n`` UAVs (the stepping, log off), the median of
    ``repeat`` runs after one of warm-up (``warm_up``)."""
    from ..running.assembly import build_platoon
    from ..running.run import run_platoon
    from ..scenario.description import describe
    from ..scenario.model import load_scenario

    sc = load_scenario("paper", [f"platoon.count={n}", f"run.t_stop={t_stop}"])
    steps = int(round(t_stop / sc.run.h))
    walls = []
    for k in range(repeat + int(warm_up)):
        platoon = build_platoon(describe(sc))  # start-up (URDFs, Pinocchio models) is not timed
        r = run_platoon(sc, platoon, None).result
        if k or not warm_up:
            walls.append(r.wall_time - r.setup_time)  # the stepping, as the main job's run loop
    return _median(walls) / (n * steps)


def large_against_floor(n: int, t_stop: float, repeat: int) -> dict | None:
    """The stepping's UAV-step at ``n`` UAVs (as case (b)) and the C++ floor's (as case (g)) side by
    side: ``repeat`` pairs, each a run then the floor over the same number of UAV-steps, after a
    warm-up of each; the median of the pairs' ratios, so that both sides of a ratio see the same
    moment of a noisy machine (case (b) and case (g) run minutes apart). None where the compiled step
    is not built."""
    steps = int(round(t_stop / 0.001))
    if cpp_floor(n, 10) is None:
        return None
    pairs = []
    for k in range(repeat + 1):
        run = _per_uav_step(n, t_stop, 1, warm_up=False)  # the first pair is the warm-up
        floor = cpp_floor(n, steps) / (n * steps)  # type: ignore[operator]  # built: checked above
        if k:
            pairs.append((run * 1e6, floor * 1e6))
    ratios = sorted(r / f for r, f in pairs)
    return {
        "run_us": _median([r for r, _ in pairs]),
        "cpp_floor_us": _median([f for _, f in pairs]),
        "ratio": _median(ratios),
        "ratios": ratios,
    }


def compiled_against_loop(t_stop: float, repeat: int) -> dict:
    """Microseconds a step of the paper platoon (n = 5, the monitor observing, no log, start-up not
    timed) in compiled runs of points and in the orchestrator's loop (``compiled_run=False``), the two
    alternately after a warm-up of each; ``stepped_by`` what the first really took."""
    from ...core.orchestrator import Orchestrator
    from ..running.assembly import build_platoon
    from ..running.monitor import Monitor
    from ..scenario.description import describe
    from ..scenario.model import load_scenario

    sc = load_scenario("paper", [f"run.t_stop={t_stop}"])
    steps = int(round(t_stop / sc.run.h))
    walls: dict[bool, list[float]] = {True: [], False: []}
    stepped_by = ""
    for k in range(repeat + 1):  # the first of each is the warm-up
        for compiled in (True, False):
            platoon = build_platoon(describe(sc))
            monitor = Monitor(platoon, sc.controller_params(), sc.network.safety_distance, {})
            orch = Orchestrator(platoon.system, sc.run.h, 0.0, t_stop, observers=[monitor], compiled_run=compiled)
            t0 = time.perf_counter()
            orch.run()
            if k:
                walls[compiled].append(time.perf_counter() - t0)
            if compiled:
                stepped_by = orch.stepped_by
    return {
        "compiled_us_per_step": _median(walls[True]) / steps * 1e6,
        "loop_us_per_step": _median(walls[False]) / steps * 1e6,
        "stepped_by": stepped_by,
    }


def compiled_pieces(n: int, steps: int) -> dict[str, float] | None:
    """Microseconds per UAV of each compiled piece of a step at ``n`` UAVs of the paper's model and
    law, each alone in a loop of ``steps`` calls over the same arrays (one call per step, as in the
    run, so a call's own cost is spread over ``n``): the core's law step (bound as the controllers' batch
    binds it: its terms, adaptive and observer updates included), the C++ terms (``crba``, ``nonLinearEffects``,
    ``computeGeneralizedGravity`` a UAV) and the C++ RK4 with the disturbance at its stage times (four
    ``aba``, and the fifth at ``t + h`` for the acceleration the plant publishes); beside them the C++
    floor's UAV-step. None where the compiled step is not built."""
    import robots
    from controllers.batch import INPUTS, OUTPUTS, LawBatch

    from ... import compiled_core as compiled
    from ...vehicle.dynamics import VehicleDynamics
    from ...vehicle.plant import PlantBatch, PlantParams
    from ..running.assembly import build_platoon
    from ..scenario.description import describe
    from ..scenario.model import load_scenario

    dyn = VehicleDynamics(robots.path("paper_uav"))
    cpp = compiled.models([dyn] * n)
    if cpp is None:
        return None
    sc = load_scenario("paper", [])
    h = sc.run.h
    law = next(c.resolved for c in build_platoon(describe(sc)).system.components.values() if hasattr(c, "resolved"))
    rng = np.random.default_rng(0)
    own = np.zeros((n, 3, 6))
    own[:, :2] = rng.normal(size=(n, 2, 6)) * 0.1
    pred = own + rng.normal(size=(n, 3, 6)) * 0.05
    M, C_eta_dot, G = np.empty((n, 6, 6)), np.empty((n, 6)), np.empty((n, 6))
    cpp.terms(own, M, C_eta_dot, G)
    batch = LawBatch(law, h, np.zeros((n, 6)), [dyn] * n)
    rows_in, rows_out = np.zeros((n, 39)), np.zeros((n, 63))
    for q in range(3):  # the inputs' layout of INPUTS: own and predecessor interleaved per quantity
        rows_in[:, 12 * q : 12 * q + 6], rows_in[:, 12 * q + 6 : 12 * q + 12] = own[:, q], pred[:, q]
    rows_in[:, 36:] = 1.0
    batch.bind(rows_in, rows_out, list(INPUTS), list(OUTPUTS))
    plants = PlantBatch(dyn, [PlantParams()] * n, own[:, 0], own[:, 1])

    def per_uav(fn) -> float:
        fn(0)  # warm-up
        t0 = time.perf_counter()
        for k in range(steps):
            fn(k)
        return (time.perf_counter() - t0) / (n * steps) * 1e6

    pieces = {
        "law": per_uav(lambda k: batch.step(k * h, True)),  # its terms included
        "terms": per_uav(lambda k: cpp.terms(own, M, C_eta_dot, G)),
        "rk4": per_uav(lambda k: plants.step(k * h, h)),
    }
    pieces["sum"] = pieces["law"] + pieces["rk4"]  # the law's step computes its terms
    pieces["cpp_floor"] = float(cpp.floor_seconds(n, steps)) / (n * steps) * 1e6
    return pieces


def breakdown(t_stop: float, log_process: bool = False) -> dict[str, float]:
    """Microseconds per step at n = 5, by part (one run, each part timed around its call); the log
    written in the run's process (its whole cost), or with ``log_process`` by its own process where
    that is safe (the run's part: the monitor, which stays in the run's process, the snapshot and
    the pipe at the logged points under "log", and the time the run waited for that process to free
    a slot of its ring, under "waiting")."""
    from ...core.orchestrator import Orchestrator
    from ..review.mcap_log import McapLogger
    from ..running.assembly import build_platoon
    from ..running.monitor import Monitor
    from ..scenario.description import describe
    from ..scenario.model import load_scenario

    sc = load_scenario("paper", [f"run.t_stop={t_stop}"])
    pl = build_platoon(describe(sc))
    mon = Monitor(pl, sc.controller_params(), sc.network.safety_distance, {})
    tmp = tempfile.TemporaryDirectory(prefix="cosim_bench_")
    log = McapLogger(
        Path(tmp.name) / "b.mcap",
        pl,
        mon,
        every=sc.log.log_every,
        scene_every=sc.log.scene_every,
        safety_distance=sc.network.safety_distance,
        comm_range=sc.network.range,
        own_process=log_process,
    )
    N = int(round(t_stop / sc.run.h))
    o = Orchestrator(pl.system, sc.run.h, 0.0, t_stop, observers=[mon, log])
    for c in o.order:
        c.setup(0.0)
    for g in o._sampled + o._continuous:
        g.setup(0.0)
    o._initial_exchange(0.0)
    mon.start(pl.system, 0.0, sc.run.h, N)
    log.start(pl.system, 0.0, sc.run.h, N)
    parts = {
        "network": 0.0,
        "controllers": 0.0,
        "reference": 0.0,
        "plants": 0.0,
        "exchange": 0.0,
        "monitor": 0.0,
        "log": 0.0,
    }

    def part(g) -> str:
        name = g.members[0].name
        return "controllers" if name.startswith("controller") else "plants" if name.startswith("plant") else name

    clock = time.perf_counter

    copies = {id(g): o._copy_of(o._plans[id(g)]) for g in o._sampled + o._continuous}  # as the run's loop

    def step(groups, t: float) -> None:
        for g in groups:
            a = clock()
            copy = copies[id(g)]
            if copy is not None:
                copy()
            else:
                o._pull(g)
            b = clock()
            g.step(t, sc.run.h)
            parts["exchange"] += b - a
            parts[part(g)] += clock() - b

    for k in range(N):
        t = k * sc.run.h
        step(o._sampled, t)
        a = clock()
        mon.observe(k, t, pl.system)
        b = clock()
        if k % log.every == 0:
            log.observe(k, t, pl.system)
        parts["monitor"] += b - a
        parts["log"] += clock() - b
        step(o._continuous, t)
    from ...core.orchestrator import RunResult

    if log._proc is not None:  # the run waiting for the log's process: in "monitor" (its hand-off), split out
        waited = log._proc.waited
        parts["monitor"] -= waited
        parts["waiting"] = waited
    mon.finish(RunResult("ok", N, t_stop, 0.0))
    log.finish(RunResult("ok", N, t_stop, 0.0))
    tmp.cleanup()
    return {k: v / N * 1e6 for k, v in parts.items()}


def _log_on_off(t_stop: float, repeat: int) -> tuple[float, float, str]:
    """The run with its log and without, and where the log was written (its ``log_writer``)."""
    from mcap.reader import make_reader

    from ..running.run import run_scenario
    from ..scenario.model import load_scenario

    sc = load_scenario("paper", [f"run.t_stop={t_stop}"])
    tmp = tempfile.TemporaryDirectory(prefix="cosim_bench_")
    on = _timed(lambda: run_scenario(sc, log_path=Path(tmp.name) / "b.mcap"), repeat)
    off = _timed(lambda: run_scenario(sc, log_path=None), repeat)
    with open(Path(tmp.name) / "b.mcap", "rb") as f:
        meta = {m.name: m.metadata for m in make_reader(f).iter_metadata()}
    writer = meta.get("run", {}).get("log_writer", "?")
    tmp.cleanup()
    return on, off, writer


def _fmu_backend(t_stop: float, repeat: int) -> tuple[float, float]:
    """The FMU backend (log off, building the FMUs' instances included), and the same with the plants
    native: one batch, no FMU crossings (the most one FMU holding all the plants could save, as it
    would still cross once a step). Alternately, ``repeat`` times each."""
    from ..running.assembly import build_platoon
    from ..running.run import run_platoon
    from ..scenario.description import describe
    from ..scenario.model import load_scenario

    sc = load_scenario("paper", [f"run.t_stop={t_stop}"])
    desc = describe(sc)

    def once(native: frozenset[str]) -> float:
        t0 = time.perf_counter()
        run_platoon(sc, build_platoon(desc, "fmu", native=native), None)
        return time.perf_counter() - t0

    once(frozenset())  # warm-up: builds the FMUs when missing
    walls: tuple[list[float], list[float]] = ([], [])
    for _ in range(repeat):
        walls[0].append(once(frozenset()))
        walls[1].append(once(frozenset({"plant"})))
    return _median(walls[0]), _median(walls[1])


def _libcosim(t_stop: float, repeat: int) -> float | None:
    try:
        from libcosimpy.CosimExecution import CosimExecution
        from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    except ImportError:
        return None
    log_output_level(CosimLogLevel.WARNING)
    from ..interop.ssp_export import export_ssp
    from ..scenario.model import load_scenario

    sc = load_scenario("paper", [f"run.t_stop={t_stop}"])
    tmp = tempfile.TemporaryDirectory(prefix="cosim_bench_")
    ssp = export_ssp(sc, Path(tmp.name) / "b.ssp")
    steps = int(round(t_stop / sc.run.h))

    def once():
        ex = CosimExecution.from_ssp_file(str(ssp))
        ex.step(steps)

    wall = _timed(once, repeat)
    tmp.cleanup()
    return wall


def _mujoco(n: int, t_stop: float, repeat: int) -> float | None:
    """n free 5 kg bodies at 1 kHz, a Python PD law with gravity compensation every step."""
    try:
        import mujoco
    except ImportError:
        return None
    bodies = "".join(
        f'<body pos="{2 * i} 0 1"><freejoint/><geom type="box" size=".2 .2 .05" mass="5"/></body>' for i in range(n)
    )
    xml = f'<mujoco><option timestep="0.001"/><worldbody>{bodies}</worldbody></mujoco>'
    model = mujoco.MjModel.from_xml_string(xml)
    steps = int(round(t_stop / 0.001))

    def once():
        data = mujoco.MjData(model)
        target = data.qpos.copy()
        for _ in range(steps):
            for i in range(n):
                p = data.qpos[7 * i : 7 * i + 3]
                v = data.qvel[6 * i : 6 * i + 3]
                pd = 4 * (target[7 * i : 7 * i + 3] - p) - 2 * v
                data.xfrc_applied[i + 1, :3] = 5 * 9.81 * np.array([0, 0, 1.0]) + pd
            mujoco.mj_step(model, data)

    return _timed(once, repeat)


def run_bench(quick: bool = False, log=print) -> dict:
    repeat = 3 if quick else 5
    t_main = 3.0 if quick else 30.0
    sizes = (5, 20) if quick else (5, 10, 20, 50, 100)
    t_size = 0.3 if quick else 2.0
    out: dict = {
        "machine": {
            "python": platform.python_version(),
            "platform": platform.platform(),
            "cpus": os.cpu_count(),
            "processor": platform.processor() or platform.machine(),
        },
        "quick": quick,
        "repeat": repeat,
    }
    from ... import compiled_core as compiled

    out["dynamics"] = compiled.path()
    log(f"dynamics: {compiled.path()}")
    _main_job(t_main)  # warm-up
    runs = [_main_job(t_main) for _ in range(repeat)]
    wall, loop, setup, start_up, outputs = (_median([r[i] for r in runs]) for i in range(5))
    steps = int(round(t_main / 0.001))
    k = 10 if quick else 1  # --quick: the Python floor over a tenth of the steps, scaled
    floor = _median([pinocchio_floor(5, steps // k) * k for _ in range(repeat)])
    cpp = [cpp_floor(5, steps) for _ in range(repeat)]
    c_floor = None if cpp[0] is None else _median([c for c in cpp if c is not None])
    out["main_job"] = {
        "t_stop_s": t_main,
        "wall_s": wall,
        "real_time_factor": t_main / wall,
        "run_loop_s": loop,
        "start_up_and_outputs_s": wall - loop,
        "start_up_s": start_up,
        "outputs_s": outputs,
        "run_setup_s": setup,
        "pinocchio_floor_s": floor,
        "ratio_to_floor": wall / floor,
        "cpp_floor_s": c_floor,
        "run_loop_to_cpp_floor": None if c_floor is None else loop / c_floor,
    }
    log(
        f"(a) main job, paper scenario {t_main:g} s, log on, start-up included: wall {wall:.2f} s, real-time "
        f"factor {t_main / wall:.2f}; its run loop (the stepping) {loop:.2f} s, the rest (start-up, outputs) "
        f"{wall - loop:.2f} s: the start-up (the launch to the first step) {start_up:.2f} s, of it the run's "
        f"setup (the log's start, the kernels' loads) {setup:.2f} s, the outputs (the last step to the exit) "
        f"{outputs:.2f} s; "
        f"Pinocchio floor in C++ "
        + ("not built" if c_floor is None else f"{c_floor:.2f} s (run loop / C++ floor {loop / c_floor:.2f})")
        + f", through the bindings {floor:.2f} s (main job / it {wall / floor:.2f})"
    )
    _main_job(t_main, "crazyflie")  # warm-up
    cf = [_main_job(t_main, "crazyflie") for _ in range(repeat)]
    cf_wall, cf_loop, _, cf_start, _ = (_median([r[i] for r in cf]) for i in range(5))
    out["cascade"] = {
        "t_stop_s": t_main,
        "wall_s": cf_wall,
        "real_time_factor": t_main / cf_wall,
        "run_loop_s": cf_loop,
        "start_up_s": cf_start,
        "run_loop_to_cpp_floor": None if c_floor is None else cf_loop / c_floor,
    }
    log(
        f"(a') the cascade, crazyflie scenario {t_main:g} s, log on: wall {cf_wall:.2f} s, real-time factor "
        f"{t_main / cf_wall:.2f}; its run loop {cf_loop:.2f} s"
        + ("" if c_floor is None else f" (run loop / C++ floor {cf_loop / c_floor:.2f})")
        + f", start-up {cf_start:.2f} s"
    )
    per = {n: _per_uav_step(n, t_size, repeat) * 1e6 for n in sizes}
    out["per_uav_step_us"] = per
    log(
        "(b) per UAV-step [us]: "
        + ", ".join(f"n={n}: {v:.1f}" for n, v in per.items())
        + f"; n={sizes[-1]} / n=5: {per[sizes[-1]] / per[5]:.2f}"
    )
    big = sizes[-1]
    paired = large_against_floor(big, t_size, repeat)
    out["large_against_floor"] = paired
    log(
        f"(b') n={big} against the C++ floor, side by side ({repeat} pairs of a run and the floor): "
        + (
            "not built"
            if paired is None
            else f"{paired['run_us']:.2f} us against {paired['cpp_floor_us']:.2f} us a UAV-step, median ratio "
            f"{paired['ratio']:.3f} (pairs {paired['ratios'][0]:.3f}-{paired['ratios'][-1]:.3f})"
        )
    )
    breakdown(0.05)  # warm-up: on a fresh install the log's kernels compile at their first use (0.4 s)
    parts = breakdown(0.5 if quick else 3.0)
    out["breakdown_us_per_step"] = parts
    total = sum(parts.values())
    log(
        "(c) per step at n = 5, the log in the run's process [us]: "
        + ", ".join(f"{k} {v:.0f} ({100 * v / total:.0f} %)" for k, v in parts.items())
    )
    handoff = breakdown(0.5 if quick else 3.0, log_process=True)
    out["breakdown_log_process_us_per_step"] = handoff
    total = sum(handoff.values())
    log(
        f"    the log by its own process where safe: what the step pays for the monitor and the log's hand-off, "
        f"monitor {handoff['monitor']:.1f} us + log {handoff['log']:.1f} us = "
        f"{100 * (handoff['log'] + handoff['monitor']) / total:.0f} % of {total:.0f} us; "
        f"waiting for that process to keep up {handoff.get('waiting', 0.0):.1f} us"
    )
    on, off, writer = _log_on_off(1.0 if quick else 5.0, repeat)
    out["log"] = {"on_s": on, "off_s": off, "ratio": on / off, "writer": writer}
    log(f"(d) log on {on:.2f} s, off {off:.2f} s: ratio {on / off:.2f} (log written by: {writer})")
    share = observers_share(t_main, 1 if quick else repeat)
    out["observers_share"] = share
    log(
        f"(i) the main job's run loop (paper, {t_main:g} s), each in a fresh process: with the monitor and the log "
        f"{share['log_s']:.2f} s, the monitor alone {share['monitor_s']:.2f} s, no observer {share['none_s']:.2f} s: "
        f"monitor {100 * share['monitor_share']:.1f} % + log {100 * share['log_share']:.1f} % = "
        f"{100 * share['monitor_and_log_share']:.1f} % of the run loop"
    )
    t_fmu = 0.2 if quick else 2.0
    fmu, native_plants = _fmu_backend(t_fmu, 1 if quick else 3)
    lib = None if quick else _libcosim(t_fmu, 3)
    out["fmu_backend"] = {
        "t_stop_s": t_fmu,
        "wall_s": fmu,
        "real_time_factor": t_fmu / fmu,
        "plants_native_wall_s": native_plants,
        "libcosim_wall_s": lib,
    }
    log(
        f"(e) FMU backend {t_fmu:g} s: wall {fmu:.2f} s (real-time factor {t_fmu / fmu:.2f}); with its plants "
        f"native (no plant FMU: the most one FMU of all plants could save) {native_plants:.2f} s "
        f"({native_plants / fmu:.2f})"
        + (
            f"; libcosim on the exported SSP {lib:.2f} s, ratio {fmu / lib:.2f}"
            if lib
            else "; libcosim: skipped" + (" (--quick)" if quick else " (libcosimpy not installed)")
        )
    )
    muj = _mujoco(5, 1.0 if quick else 5.0, repeat)
    t_peer = 1.0 if quick else 5.0
    out["peer_mujoco"] = None if muj is None else {"t_stop_s": t_peer, "wall_s": muj, "real_time_factor": t_peer / muj}
    log(
        "(f) MuJoCo, 5 bodies with a Python controller: "
        + (
            "not installed (pip install '.[bench]')"
            if muj is None
            else f"real-time factor {t_peer / muj:.2f} against ours {t_main / wall:.2f}"
        )
    )
    pieces = compiled_pieces(100, 200 if quick else 2000)
    out["compiled_pieces_us_per_uav"] = pieces
    log(
        "(g) the compiled pieces alone, per UAV at n = 100 [us]: "
        + (
            "not built"
            if pieces is None
            else f"law's step (with its terms) {pieces['law']:.2f}, terms {pieces['terms']:.2f}, RK4 with its five aba "
            f"{pieces['rk4']:.2f}: {pieces['sum']:.2f}, against the C++ floor's {pieces['cpp_floor']:.2f} "
            f"({pieces['sum'] / pieces['cpp_floor']:.2f}x)"
        )
    )
    stepping = compiled_against_loop(0.5 if quick else 3.0, repeat)
    out["compiled_runs"] = stepping
    log(
        f"(h) a step at n = 5, log off [us]: {stepping['stepped_by']} {stepping['compiled_us_per_step']:.1f}, the "
        f"orchestrator's loop {stepping['loop_us_per_step']:.1f} "
        f"({stepping['compiled_us_per_step'] / stepping['loop_us_per_step']:.2f})"
    )
    return out


def main(quick: bool, json_path: str | None) -> int:
    res = run_bench(quick)
    if json_path:
        Path(json_path).write_text(json.dumps(res, indent=2))
    return 0

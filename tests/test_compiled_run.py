"""Runs of steps in one compiled call (cosim/core/compiled_run.py) against the orchestrator's loop.

The loop stays the reference: ``Orchestrator(..., compiled_run=False)`` steps every point in Python.
Every output at every point an observer sees, the monitor's metrics and events, and the final
buffers must be the same bits either way, with the compiled call returning to Python at an
observer's points, at the monitor's events (collisions, link changes, convergence, ``T``) and at
the end of each segment.
"""

from __future__ import annotations

import numpy as np
import pytest

from cosim.core import compiled_run
from cosim.core.orchestrator import Orchestrator
from cosim.platoon.running.monitor import Monitor

from .scenario_helpers import build, scenario


class Every:
    """Records every output at its points (every ``every``-th), as a log would read them."""

    def __init__(self, every: int):
        self.every = every
        self.rows: list[np.ndarray] = []
        self.ks: list[int] = []

    def start(self, system, *a):
        self.system = system

    def observe(self, k, t, system):
        self.ks.append(k)
        self.rows.append(np.concatenate([np.concatenate(list(c.outputs.values())) for c in system.components.values()]))

    def finish(self, result):
        self.result = result


def _run(sc, compiled: bool, safety: float, every: int, t_stop: float):
    pl = build(sc)
    mon = Monitor(pl, sc.controller_params(), safety, {})
    rec = Every(every)
    orch = Orchestrator(pl.system, sc.run.h, 0.0, t_stop, observers=[mon, rec], compiled_run=compiled)
    result = orch.run()
    metrics = mon.metrics()
    metrics.pop("wall_time_s"), metrics.pop("setup_time_s"), metrics.pop("real_time_factor")
    metrics.pop("started_perf_counter_s")
    events = [(e.t, e.level, e.kind, e.message, e.uav) for e in mon.events]
    return orch, result, metrics, events, rec, orch.outbuf.copy()


@pytest.mark.parametrize(
    "changes, safety, every",
    [
        ({}, 0.05, 10),  # the paper's: the log's every tenth point
        ({"network": {"latency_steps": 3}}, 1.7, 7),  # the ring's part; collisions while the spacing closes
        ({"network": {"range": 1.55}}, 0.05, 1000),  # a link going down; few Python points
    ],
)
def test_compiled_runs_are_the_loops_bits(tmp_path, changes, safety, every):
    t_stop = 0.7  # more than one segment of 512 points
    sc = scenario(tmp_path, {"run": {"t_stop": t_stop}, "controller": {"T": 0.3}, **changes})
    ref = _run(sc, False, safety, every, t_stop)
    fast = _run(sc, True, safety, every, t_stop)
    assert ref[0].stepped_by == "loop" and fast[0].stepped_by == "compiled runs"
    assert ref[1].status == fast[1].status == "ok" and ref[1].steps == fast[1].steps == 700
    assert fast[2] == ref[2]
    assert fast[3] == ref[3]
    assert ref[4].ks == fast[4].ks == list(range(0, 700, every))
    np.testing.assert_array_equal(np.array(fast[4].rows), np.array(ref[4].rows))
    np.testing.assert_array_equal(fast[5], ref[5])
    kinds = {e[2] for e in ref[3]}
    assert "convergence" in kinds or changes  # the events that made the compiled call return
    if safety > 1:
        assert "collision" in kinds
    if "range" in changes.get("network", {}):
        assert "link_down" in kinds


def test_a_failure_in_a_compiled_run_is_the_loops(tmp_path):
    """Links down from the start (range 1.2 m) leave the followers' laws without their predecessors:
    breaches at t = 0, then a member fails; the same member, time, message, events and outputs."""
    t_stop = 0.1
    sc = scenario(tmp_path, {"run": {"t_stop": t_stop}, "controller": {"T": 0.3}, "network": {"range": 1.2}})
    ref = _run(sc, False, 0.05, 10, t_stop)
    fast = _run(sc, True, 0.05, 10, t_stop)
    assert ref[1].status == fast[1].status == "failed"
    assert str(fast[1].failure) == str(ref[1].failure) and ref[1].failure.component != "orchestrator"
    assert fast[1].steps == ref[1].steps and fast[1].t_end == ref[1].t_end
    assert fast[2] == ref[2] and fast[3] == ref[3]
    assert {"funnel_breach", "link_down", "component_failure"} <= {e[2] for e in ref[3]}
    np.testing.assert_array_equal(np.array(fast[4].rows), np.array(ref[4].rows))
    np.testing.assert_array_equal(fast[5], ref[5])


def test_a_run_the_compiled_parts_do_not_cover_takes_the_loop(tmp_path):
    sc = scenario(tmp_path, {"run": {"t_stop": 0.05}, "network": {"loss_probability": 0.2}})
    pl = build(sc)
    orch = Orchestrator(pl.system, sc.run.h, 0.0, 0.05, observers=[])
    assert orch.run().status == "ok"
    assert orch.stepped_by == "loop"  # the loss draws are numpy's at every point
    pl = build(sc)
    orch = Orchestrator(pl.system, sc.run.h, 0.0, 0.05, observers=[Every(1)])
    assert orch.run().status == "ok" and orch.stepped_by == "loop"  # an observer of every point without a part


def test_the_next_stop_is_an_observers_point_or_a_segment_on():
    run = compiled_run.CompiledRun.__new__(compiled_run.CompiledRun)
    run.others = [10, 7]
    assert run._next_stop(0, 1000) == 0
    assert run._next_stop(1, 1000) == 7
    assert run._next_stop(8, 1000) == 10
    assert run._next_stop(995, 1000) == 999
    run.others = []
    assert run._next_stop(3, 10_000) == 3 + compiled_run.SEGMENT

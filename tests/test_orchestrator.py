"""Orchestrator semantics: time grid, Gauss-Seidel vs Jacobi, failures, wiring checks."""

from __future__ import annotations

import numpy as np
import pytest

from cosim.core.component import Component
from cosim.core.errors import RunConfigError, WiringError
from cosim.core.orchestrator import Orchestrator
from cosim.core.system import System, validate
from cosim.core.variables import Variable
from cosim.platoon.running.run import run_scenario

from .scenario_helpers import build, scenario


class Counter(Component):
    """Integrates its input: y(t + h) = y(t) + h u(t)."""

    def __init__(self, name):
        super().__init__(name, [Variable("u", "input"), Variable("y", "output")])
        self.times = []

    def do_step(self, t, h):
        self.times.append(t)
        self.outputs["y"][0] += h * self.inputs["u"][0]


class Source(Component):
    sampled = True

    def __init__(self, name, fail_at=None):
        super().__init__(name, [Variable("y", "output")])
        self.fail_at = fail_at

    def do_step(self, t, h):
        if self.fail_at is not None and t >= self.fail_at:
            raise RuntimeError("sensor exploded")
        self.outputs["y"][0] = 1.0


def test_time_grid_is_exact():
    s = System()
    s.add(Source("src"))
    c = s.add(Counter("int"))
    s.connect("src", "y", "int", "u")
    r = Orchestrator(s, 0.1, 0.3, 1.3, observers=[]).run()
    assert r.status == "ok" and r.steps == 10
    assert c.times == [0.3 + k * 0.1 for k in range(10)]  # t0 + k h, bit for bit


class Recorder:
    every = 1

    def start(self, system, t0, h, n):
        self.tau, self.applied = [], []
        self.c, self.p = system.components["controller_1"], system.components["plant_1"]

    def observe(self, k, t, system):
        self.tau.append(self.c.outputs["tau"].copy())  # command computed at t_k
        self.applied.append(self.p.outputs["tau_applied"].copy())  # what the plant applied over [t_k-1, t_k]

    def finish(self, result):
        pass


def _one_uav(tmp_path, t_stop):
    return scenario(tmp_path, {"run": {"t_stop": t_stop}, "platoon": {"count": 1}})


@pytest.mark.parametrize("master", ["gauss-seidel", "jacobi"])
def test_master_delay(tmp_path, master):
    """Gauss-Seidel applies tau_k over [t_k, t_k+1]; Jacobi applies tau_k-1 (one step of extra delay)."""
    sc = _one_uav(tmp_path, 0.05)
    pl = build(sc)
    rec = Recorder()
    assert Orchestrator(pl.system, sc.run.h, 0.0, 0.05, master, [rec]).run().status == "ok"
    tau, applied = np.array(rec.tau), np.array(rec.applied)
    if master == "gauss-seidel":
        np.testing.assert_array_equal(applied[1:], tau[:-1])
    else:
        np.testing.assert_array_equal(applied[2:], tau[:-2])
        assert not np.array_equal(applied[1:], tau[:-1])


def test_gauss_seidel_and_jacobi_both_converge_and_differ_by_order_h(tmp_path):
    sc = _one_uav(tmp_path, 22.0)
    gs = run_scenario(sc, master="gauss-seidel", log_path=None).metrics["platoon"]
    ja = run_scenario(sc, master="jacobi", log_path=None).metrics["platoon"]
    bound = np.array(gs["lambda1_rho_T"])
    for m in (gs, ja):
        assert m["converged_after_s"] is not None and m["converged_after_s"] < 20.0
        assert m["delta_norm_at_T"] < bound[0]
    assert gs["delta_norm_at_T"] != ja["delta_norm_at_T"]
    assert abs(gs["delta_norm_at_T"] - ja["delta_norm_at_T"]) < 0.1 * gs["delta_norm_at_T"]


def test_component_failure_stops_cleanly():
    s = System()
    s.add(Source("src", fail_at=0.5))
    s.add(Counter("int"))
    s.connect("src", "y", "int", "u")
    r = Orchestrator(s, 0.1, 0.0, 2.0).run()
    assert r.status == "failed"
    assert r.failure.component == "src" and r.failure.t == pytest.approx(0.5) and r.failure.step == 5
    assert "sensor exploded" in str(r.failure)


class SlowSetup(Source):
    """A source whose setup takes ``setup_s`` of wall time (or fails)."""

    def __init__(self, name, setup_s=0.0, fails=False):
        super().__init__(name)
        self.setup_s, self.fails = setup_s, fails

    def setup(self, start_time):
        import time

        time.sleep(self.setup_s)
        if self.fails:
            raise RuntimeError("no such port")


def test_the_setup_time_is_the_wall_time_before_the_first_step():
    """``setup_time``: the part of ``wall_time`` before the first step (what ``cosim bench`` counts with the
    start-up, not the run loop); a run whose setup fails never steps: all of its wall time."""
    s = System()
    s.add(SlowSetup("src", setup_s=0.05))
    s.add(Counter("int"))
    s.connect("src", "y", "int", "u")
    r = Orchestrator(s, 0.1, 0.0, 2.0).run()
    assert r.status == "ok" and 0.05 <= r.setup_time < r.wall_time
    s = System()
    s.add(SlowSetup("src", fails=True))
    r = Orchestrator(s, 0.1, 0.0, 2.0).run()
    assert r.status == "failed" and r.steps == 0 and r.setup_time == r.wall_time > 0


class Vec(Component):
    """A 3-vector out and in."""

    def __init__(self, name):
        super().__init__(name, [Variable("y", "output", 3), Variable("u", "input", 3)])


def test_an_input_driven_whole_after_a_part_names_the_part_first_driven():
    s = System()
    for name in ("a", "b", "dst"):
        s.add(Vec(name))
    s.connect("a", "y[2]", "dst", "u[2]")
    s.connect("b", "y[3]", "dst", "u[3]")
    s.connect("b", "y", "dst", "u")  # the whole input, of which u[2] and u[3] are driven already
    problems = validate(s)
    assert len(problems) == 1 and "input dst.u is driven twice" in problems[0]
    assert "by a.y[2] -> dst.u[2] and by b.y -> dst.u" in problems[0].replace("'", ""), problems


def test_wiring_problems_are_all_reported():
    s = System()
    s.add(Source("src"))
    s.add(Counter("int"))
    s.connect("src", "y", "int", "u")
    s.connect("src", "y", "int", "u")  # driven twice
    s.connect("src", "nope", "int", "u")
    s.connect("int", "y", "src", "y")  # output -> output
    s.connect("ghost", "y", "int", "u")
    problems = validate(s)
    text = "\n".join(problems)
    assert "driven twice" in text
    assert "has no variable 'nope'" in text
    assert "src.y is a output" in text
    assert "no component named 'ghost'" in text
    with pytest.raises(WiringError, match="wiring"):
        Orchestrator(s, 0.1, 0.0, 1.0)


def test_grid_must_divide():
    s = System()
    s.add(Counter("int"))
    with pytest.raises(RunConfigError, match="multiple of h"):
        Orchestrator(s, 0.3, 0.0, 1.0)


def test_initial_exchange_is_consistent(tmp_path):
    """A follower's first command uses its predecessor's acceleration under the predecessor's first
    command (relative mode), not the free fall of tau = 0: no 49 N dip at t = 0."""
    sc = scenario(
        tmp_path, {"run": {"t_stop": 0.003}, "platoon": {"count": 3}, "controller": {"lumped_error": "relative"}}
    )
    pl = build(sc)
    rec = Recorder()
    rec_tau = []

    class First:
        every = 1

        def start(self, system, *a):
            self.c = [system.components[f"controller_{i}"] for i in (1, 2, 3)]

        def observe(self, k, t, system):
            rec_tau.append([c.outputs["tau"][2] for c in self.c])

        def finish(self, r):
            pass

    assert Orchestrator(pl.system, sc.run.h, 0.0, 0.003, observers=[rec, First()]).run().status == "ok"
    assert min(rec_tau[0]) > 45.0, rec_tau[0]  # hover is 49 N; the glitch gave -1 N
    p2 = pl.system.components["plant_2"]
    assert p2.outputs["eta_ddot"][2] > -1.0  # not falling


def test_an_initial_algebraic_loop_is_named():
    """Two components whose outputs are their inputs plus one, wired in a loop: no fixed point."""
    from cosim.core.component import Component
    from cosim.core.orchestrator import Orchestrator
    from cosim.core.system import System
    from cosim.core.variables import Variable

    class Inc(Component):
        def __init__(self, name):
            super().__init__(name, [Variable("u", "input"), Variable("y", "output")])

        def initialize(self, t0):
            self.outputs["y"][0] = self.inputs["u"][0] + 1.0

        def do_step(self, t, h):
            self.initialize(t)

    s = System()
    s.add(Inc("a"))
    s.add(Inc("b"))
    s.connect("a", "y", "b", "u")
    s.connect("b", "y", "a", "u")
    r = Orchestrator(s, 0.1, 0.0, 1.0).run()
    assert r.status == "failed" and "WiringError" in str(r.failure)
    assert "still changing after 3 passes: a.y, b.y" in str(r.failure)


def test_the_compiled_copy_is_numpys_fancy_index_copy_bit_for_bit():
    """The exchange's compiled copy (cosim/core/exchange.py) writes what ``inbuf[dst] = outbuf[src]``
    writes, every bit (NaNs with payloads, -0.0, infinities, subnormals), and refuses what it cannot
    check at each call (its loop checks no bounds)."""
    from cosim.core.exchange import bind_copy

    rng = np.random.default_rng(3)
    out = rng.normal(size=300)
    out[:6] = [np.nan, -0.0, np.inf, -np.inf, 5e-324, -np.nan]
    out.view(np.uint64)[6] = 0x7FF0000000000001  # a signalling NaN's bits
    src = rng.permutation(300)[:120].astype(np.intp)
    dst = rng.permutation(200)[:120].astype(np.intp)
    ours, numpys = np.full(200, 7.0), np.full(200, 7.0)
    bind_copy(ours, out, dst, src)()
    numpys[dst] = out[src]
    assert ours.tobytes() == numpys.tobytes()
    with pytest.raises(IndexError):
        bind_copy(ours, out, dst, np.full(120, 300, np.intp))
    with pytest.raises(ValueError):
        bind_copy(ours, out, dst, src[:-1])
    with pytest.raises(TypeError):
        bind_copy(ours, out, dst.astype(np.int32), src)


def test_a_one_rate_platoon_transfers_through_compiled_copies():
    """Every group of the paper platoon takes its inputs through one compiled copy (no plan walked in
    Python); a plan with a transformation or two rates is walked by ``_transfer``."""
    from cosim.platoon.running.assembly import build_platoon
    from cosim.platoon.scenario.description import describe
    from cosim.platoon.scenario.model import load_scenario

    sc = load_scenario("paper", ["run.t_stop=0.01"])
    o = Orchestrator(build_platoon(describe(sc)).system, sc.run.h, 0.0, 0.01)
    copies = [o._copy_of(o._plans[id(g)]) for g in o._sampled + o._continuous]
    assert all(c is not None for c in copies)
    from cosim import compiled_core

    copy = compiled_core.core().Copy
    assert sum(isinstance(c, copy) for c in copies) >= 3  # network, controllers, plants: the core's copies
    two_rates = [(1, np.arange(2), np.arange(2), None), (5, np.arange(2, 4), np.arange(2, 4), None)]
    assert o._copy_of(two_rates) is None

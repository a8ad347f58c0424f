"""Fast paths against their readable references.

- the plant batch and the law's step in the core are held to their oracles in tests/test_plant_core.py
  and tests/test_law_core.py;
- ``VehicleDynamics.terms`` (``crba``, ``nonLinearEffects``, ``computeGeneralizedGravity``) equals ``M``,
  ``C eta'``, ``G`` to 1e-13;
- a run with batched components is bit-identical to the same run stepping each component alone,
  under both masters, and the flat exchange is checked by every orchestrator test.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import controllers as ctl
import robots
from cosim.core.orchestrator import Orchestrator
from cosim.core.variables import stacked
from cosim.vehicle.dynamics import VehicleDynamics

from .conftest import assert_close, random_states
from .scenario_helpers import build, scenario


def test_terms_is_M_C_eta_dot_and_G():
    for name in robots.available():
        dyn = VehicleDynamics(robots.path(name))
        for eta, eta_dot, _ in random_states(7):
            M, Ce, G = dyn.terms(eta, eta_dot)
            assert np.array_equal(M, M.T)
            assert_close(M, dyn.M(eta), 1e-13, f"{name}: M")
            assert_close(Ce, dyn.C(eta, eta_dot) @ eta_dot, 1e-13, f"{name}: C eta'")
            assert_close(G, dyn.G(eta), 1e-13, f"{name}: G")


class Trace:
    every = 1

    def start(self, system, *a):
        self.system, self.rows = system, []

    def observe(self, k, t, system):
        self.rows.append(np.concatenate([np.concatenate(list(c.outputs.values())) for c in system.components.values()]))

    def finish(self, result):
        self.result = result


@pytest.mark.parametrize("master", ["gauss-seidel", "jacobi"])
def test_batched_run_is_bit_identical_to_per_component_run(tmp_path, master):
    sc = scenario(
        tmp_path,
        {"run": {"t_stop": 0.4}, "network": {"loss_probability": 0.2, "latency_steps": 2}, "controller": {"T": 0.3}},
    )
    rows = {}
    for batch in (False, True):
        pl = build(sc)
        rec = Trace()
        orch = Orchestrator(pl.system, sc.run.h, 0.0, 0.4, master, [rec], batch=batch)
        kinds = {type(g).__name__ for g in orch._sampled + orch._continuous}
        assert ("ControllerGroup" in kinds and "PlantGroup" in kinds) == batch, kinds
        assert orch.run().status == "ok"
        rows[batch] = np.array(rec.rows)
    assert rows[True].shape[0] == 400
    np.testing.assert_array_equal(rows[True], rows[False])


def test_mixed_platoon_batches_by_vehicle(tmp_path):
    sc = scenario(
        tmp_path,
        {
            "run": {"t_stop": 0.05},
            "platoon": {"count": 4, "vehicle": ["paper_uav", "paper_uav", "hex_tilted", "hex_tilted"]},
        },
    )
    pl = build(sc)
    orch = Orchestrator(pl.system, sc.run.h, 0.0, 0.05, observers=[])
    sizes = [len(g.members) for g in orch._continuous if type(g).__name__ == "PlantGroup"]
    assert sizes == [2, 2]
    assert orch.run().status == "ok"


def test_stacked_views_and_refusals():
    buf = np.arange(30.0)
    rows = [buf[0:4], buf[10:14], buf[20:24]]
    v = stacked(rows)
    assert v.shape == (3, 4) and v[2, 1] == 21.0
    buf[21] = -1.0
    assert v[2, 1] == -1.0  # a view, not a copy
    assert stacked([buf[0:4], buf[10:14], buf[15:19]]) is None  # unevenly spaced
    assert stacked([np.zeros(4), np.zeros(4)]) is None  # separate buffers


@pytest.mark.parametrize("nominal_scale", [1.0, 0.8])
def test_monitor_max_tau_minus_G_uses_the_plants_true_model(tmp_path, nominal_scale):
    """With the nominal model the plant's own, the monitor reuses the controller's G; with a mismatch
    it evaluates the plant's: either way max |tau - G_true(eta)| over the run, recomputed here."""
    from cosim.platoon.running.monitor import Monitor

    sc = scenario(tmp_path, {"run": {"t_stop": 0.2}, "platoon": {"count": 2, "nominal_mass_scale": nominal_scale}})
    pl = build(sc)
    mon = Monitor(pl, sc.controller_params(), 0.05, {})
    seen = []

    class Rec:
        every = 1

        def start(self, *a):
            pass

        def observe(self, k, t, system):
            seen.append([(c.outputs["tau"].copy(), p.outputs["eta"].copy()) for c, p in zip(pl.controllers, pl.plants)])

        def finish(self, r):
            pass

    assert Orchestrator(pl.system, sc.run.h, 0.0, 0.2, observers=[mon, Rec()]).run().status == "ok"
    assert (mon._read["G"] is None) == (nominal_scale != 1.0)
    expected = max(float(np.max(np.abs(tau - dyn.G(eta)))) for row in seen for (tau, eta), dyn in zip(row, pl.vehicles))
    assert mon.metrics()["platoon"]["max_abs_tau_minus_G"] == pytest.approx(expected, rel=1e-12)


@pytest.mark.parametrize(
    "latency, loss, fault, burst",
    [(0, 0.0, 0, 0.0), (2, 0.3, 2, 0.0), (0, 0.5, 1, 0.0), (1, 0.0, 3, 0.9), (7, 0.2, 0, 0.0)],
)
def test_the_network_is_the_oracle(latency, loss, fault, burst):
    """The network in the core, on the exchange buffer's own rows (its inputs one block, its outputs one
    (n, 21) block) and on copies (inputs and outputs apart), against the plain list of samples in flight
    (tests/oracle/network.py): every output, every step, bit for bit, with latency, loss, a burst and a
    link fault, over two runs of the same component."""
    from cosim.platoon.components.network import QUANTITIES, NetworkComponent

    from .oracle.network import Network

    n = 5
    given = {"range": 1.2, "latency_steps": latency, "loss_probability": loss, "seed": 3}
    given |= {"fault_uav": fault, "fault_start": 0.01, "fault_stop": 0.03}
    given |= {"burst_probability": burst, "burst_start": 0.02, "burst_stop": 0.04}

    def make(flat: bool) -> NetworkComponent:
        net = NetworkComponent("network", given, n=n)
        if flat:  # inputs and outputs as views of flat buffers in declaration order, as the orchestrator lays them
            for group in (net.inputs, net.outputs):
                buf = np.zeros(sum(a.size for a in group.values()))
                k = 0
                for name, a in list(group.items()):
                    buf[k : k + a.size] = a
                    group[name] = buf[k : k + a.size]
                    k += a.size
            net.rebind()
        return net

    nets = [make(False), make(True)]
    assert nets[0]._copies and not nets[1]._copies
    rng = np.random.default_rng(0)
    oracle = Network(n, NetworkComponent("x", given, n=n).p)
    for k in range(90):
        if k in (0, 60):  # two runs of the same components: the second one starts afresh
            for c in nets:
                c.setup(0.0)
            held = (oracle.pred, oracle.link_up, oracle.distance, oracle.pred_valid)
            oracle = Network(n, NetworkComponent("x", given, n=n).p)
            # a component's outputs hold their values from the run before
            oracle.pred, oracle.link_up, oracle.distance, oracle.pred_valid = held
        x = rng.normal(size=(n + 1, 3, 6))
        valid = (rng.random(n + 1) > 0.2).astype(float)
        t = 0.001 * (k % 60)
        for c in nets:
            for i in range(n + 1):
                for q, name in enumerate(QUANTITIES):
                    c.inputs[f"{name}_{i}"][:] = x[i, q]
                c.inputs[f"valid_{i}"][0] = valid[i]
            if k % 60 < 2:  # initialized twice, as the orchestrator's initial exchange may: the second one counts
                c.initialize(0.0)
            else:
                c.do_step(t, 0.001)
        if k % 60 < 2:
            oracle.initialize(x, valid)
        else:
            oracle.step(t, x, valid)
        for c in nets:
            for i in range(1, n + 1):
                for q, name in enumerate(QUANTITIES):
                    np.testing.assert_array_equal(c.outputs[f"pred_{name}_{i}"], oracle.pred[i - 1, q], f"step {k}")
                assert c.outputs[f"link_up_{i}"][0] == oracle.link_up[i - 1], (k, i)
                assert c.outputs[f"distance_{i}"][0] == oracle.distance[i - 1], (k, i)
                assert c.outputs[f"pred_valid_{i}"][0] == oracle.pred_valid[i - 1], (k, i)
    assert 0.0 in oracle.link_up or (loss == 0.0 and not fault)  # the case exercised links going down


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), t=st.floats(allow_nan=False, allow_infinity=False))
def test_the_component_topics_from_arrays_are_the_readable_messages(seed, t):
    """``ComponentChannels`` writes an all-number component from its arrays (one ``orjson`` call, a
    size-1 output as its float64 element): the same bytes as :func:`cosim.core.outputs_log.message` (its
    Python floats through ``orjson``), with NaN, infinities, -0.0, subnormals and huge values among the
    outputs, one output a strided view, and with a component that has a text output (as an FMU's
    String) written the readable way between the others."""
    from cosim.core.outputs_log import message

    system = _log_system()
    texted = list(system.components.values())[2]
    texted.text_outputs["label"] = "not a number"  # before the channels are made: the readable way
    rng = np.random.default_rng(seed)
    specials = np.array([np.nan, np.inf, -np.inf, -0.0, 5e-324, 1.7976931348623157e308, 1e16, 1e-7])
    for c in system.components.values():
        for name, a in c.outputs.items():
            x = rng.normal(size=a.shape) * 10.0 ** rng.integers(-20, 20, a.shape)
            pick = rng.random(a.shape) < 0.2
            a[...] = np.where(pick, specials[rng.integers(0, specials.size, a.shape)], x)
    cc, got, names = recorded_channels(system)
    cc.write(t)
    strided = list(system.components.values())[0]
    name = next(k for k, a in strided.outputs.items() if a.size > 1)
    strided.outputs[name] = np.repeat(strided.outputs[name], 2)[::2]  # non-contiguous: orjson's default path
    cc.write(t)
    assert [arrays for *_, arrays in cc._rows].count(False) == 1 and len(cc._rows) >= 10
    assert b'"label":"not a number"' in got[list(system.components).index(texted.name)]
    for ch, data in got.items():
        assert data == message(system.components[names[ch]], t), names[ch]


def recorded_channels(system):
    """``ComponentChannels`` of ``system`` whose messages are kept: (channels, {channel: its last
    message}, {channel: its component's name})."""
    from cosim.core.outputs_log import ComponentChannels

    got: dict[int, bytes] = {}
    names: dict[int, str] = {}

    def channel(topic, schema_name, schema):
        names[len(names)] = topic.rsplit("/", 1)[1]
        return len(names) - 1

    return ComponentChannels(system, channel, lambda ch, t_, data: got.__setitem__(ch, data)), got, names


def _log_system():
    """The paper platoon's system (all-number components)."""
    from cosim.platoon.running.assembly import build_platoon
    from cosim.platoon.scenario.description import describe
    from cosim.platoon.scenario.model import load_scenario

    return build_platoon(describe(load_scenario("paper", ["run.t_stop=0.01"]))).system


def test_an_orchestrator_run_twice_runs_the_same():
    """A second run of the same orchestrator starts from a reset state (the groups' setup resets in place
    what their compiled steppers hold): the same final outputs, bit for bit."""
    from cosim.platoon.scenario.model import load_scenario

    pl = build(load_scenario("paper", ["run.t_stop=0.3"]))
    o = Orchestrator(pl.system, 1e-3, 0.0, 0.3, observers=[])
    assert o.run().status == "ok"
    first = o._outputs()
    assert o.run().status == "ok"
    np.testing.assert_array_equal(o._outputs(), first)


@pytest.mark.parametrize("preset", ctl.PRESETS)
@settings(max_examples=30, deadline=None)
@given(t=st.floats(0.0, 60.0))
def test_the_funnel_axis_by_axis_is_the_arrays_funnel(preset, t):
    """``funnel_at`` (what the scenario checks and the monitor's start call) is ``rho`` and the bounds of
    the core's, bit for bit."""
    from controllers import funnel
    from controllers.params import per_axis

    p = ctl.preset(preset)
    args = [per_axis(getattr(p, k), k) for k in ("rho_0", "rho_inf", "l")]
    lambda1, H = per_axis(p.lambda1, "lambda1"), per_axis(p.H, "H")
    rho_t, lower, upper = funnel.funnel_at(t, *args, lambda1, H)
    rho_a, _ = funnel.rho(t, *args)
    lower_a, upper_a = funnel.bounds(rho_a, lambda1, H)
    assert np.array_equal(rho_t, rho_a) and np.array_equal(lower, lower_a) and np.array_equal(upper, upper_a)
    assert np.array_equal(upper, lambda1 * rho_a)  # the monitor's lambda1 rho(T), as it was computed

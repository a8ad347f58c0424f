"""Fast paths against their readable references.

- the batched plant (``PlantBatch``: ``abaInParallel``, compiled RK4 arithmetic) is bit-identical to
  ``RigidBodyPlant``, one body or many, with and without substeps and disturbance;
- the compiled law (``controllers.kernel``) is bit-identical to ``controllers.law.step`` for every preset
  and mode (both compose the same compiled equations);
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
from controllers.kernel import OUTPUTS, LawBatch
from controllers.law import Measurement
from cosim.core.orchestrator import Orchestrator
from cosim.core.variables import stacked
from cosim.vehicle import compiled
from cosim.vehicle.dynamics import PERM, VehicleDynamics
from cosim.vehicle.plant import PlantBatch, PlantParams, RigidBodyPlant, _stage_disturbances, paper_disturbance_q

from .conftest import assert_close, random_states
from .scenario_helpers import build, scenario


@pytest.mark.parametrize("use_compiled", [True, False], ids=["cpp", "bindings"])
@pytest.mark.parametrize("substeps", [1, 3])
@pytest.mark.parametrize("n", [1, 7])
def test_plant_batch_is_bit_identical_to_the_reference(n, substeps, use_compiled):
    """Both paths of the batch (the C++ step where built, the bindings' abaInParallel) against the
    readable one-body reference, bit for bit."""
    if use_compiled and not compiled.AVAILABLE:
        pytest.skip(f"the compiled step is {compiled.path()}")
    dyn = VehicleDynamics(robots.path("paper_uav"))
    rng = np.random.default_rng(n * 10 + substeps)
    eta0, v0 = rng.normal(size=(n, 6)) * 0.3, rng.normal(size=(n, 6)) * 0.5
    params = [
        PlantParams(
            D_lin=tuple(rng.uniform(0, 1, 6)),
            D_quad=tuple(rng.uniform(0, 0.5, 6)),
            disturbance_scale=[1.0, 0.0, 2.5][i % 3],
            substeps=substeps,
        )
        for i in range(n)
    ]
    refs = [RigidBodyPlant(dyn, p, eta0[i], v0[i]) for i, p in enumerate(params)]
    batch = PlantBatch(dyn, params, eta0, v0, use_compiled=use_compiled)
    assert (batch._cpp is not None) == use_compiled
    for k in range(300):
        tau = rng.normal(size=(n, 6))
        tau[:, 2] += 49.05
        ext = rng.normal(size=(n, 6)) * 0.1
        for i, r in enumerate(refs):
            r.set_input(tau[i], ext[i])
            r.step(k * 1e-3, 1e-3)
        batch.tau_q[:], batch.extra_q[:] = tau[:, PERM].T, ext[:, PERM].T
        batch.step(k * 1e-3, 1e-3)
    for name in ("q", "v", "a"):
        np.testing.assert_array_equal(getattr(batch, name), np.array([getattr(r, name) for r in refs]).T, name)


def test_terms_is_M_C_eta_dot_and_G():
    for name in robots.available():
        dyn = VehicleDynamics(robots.path(name))
        for eta, eta_dot, _ in random_states(7):
            M, Ce, G = dyn.terms(eta, eta_dot)
            assert np.array_equal(M, M.T)
            assert_close(M, dyn.M(eta), 1e-13, f"{name}: M")
            assert_close(Ce, dyn.C(eta, eta_dot) @ eta_dot, 1e-13, f"{name}: C eta'")
            assert_close(G, dyn.G(eta), 1e-13, f"{name}: G")


CASES = [(p, {}) for p in ctl.PRESETS] + [
    ("ppc_pt", {"lumped_error": "absolute", "adaptive_law": "paper"}),
    ("ppc", {"lumped_error": "absolute"}),
    ("ppc_pt", {"H": 1.0, "gamma_cap": True, "rbf_count": 4}),
]


@pytest.mark.parametrize("preset, changes", CASES, ids=[f"{p}-{'-'.join(c) or 'default'}" for p, c in CASES])
def test_compiled_law_equals_the_reference(preset, changes):
    """Random states and link drops over 300 steps (state carried): the kernel equals the readable law bit for
    bit (the same compiled equations, per axis there, on (6,) arrays here)."""
    dyn = VehicleDynamics(robots.path("paper_uav"))
    p = ctl.preset(preset, **changes)
    n = 4
    rng = np.random.default_rng(len(preset) + len(changes))
    offsets = rng.normal(size=(n, 6)) * 0.2
    refs = [ctl.PlatoonController(p, dyn, 1e-3, offsets[i]) for i in range(n)]
    batch = LawBatch(refs[0].law, 1e-3, offsets)
    out = {k: np.zeros((n, 6)) for k in OUTPUTS}
    out["w_hat_norm"], out["held"] = np.zeros((n, 1)), np.zeros((n, 1))
    for k in range(300):
        t = 19.8 + k * 1e-3  # across T: the capped predefined-time gain and its switch
        own = rng.normal(size=(n, 3, 6)) * 0.2
        pred = rng.normal(size=(n, 3, 6)) * 0.2
        if k % 50 == 0:
            own[0, 0, 0] += 3.0  # far out of the funnel: clamped and flagged on both sides
        up = rng.random(n) > 0.2
        terms = [dyn.terms(own[i, 0], own[i, 1]) for i in range(n)]
        M, Ce, G = (np.array([x[j] for x in terms]) for j in range(3))
        batch.step(t, own, pred, up, M, Ce, G, out)
        for i in range(n):
            tau, d = refs[i].step(t, Measurement(*own[i]), Measurement(*pred[i]), bool(up[i]))
            np.testing.assert_array_equal(out["tau"][i], tau, f"tau, step {k}, UAV {i}")
            for name in ("delta", "s", "zeta", "eps", "tau_hat", "lower", "upper"):
                np.testing.assert_array_equal(out[name][i], getattr(d, name), f"{name}, step {k}, UAV {i}")
            np.testing.assert_array_equal(out["breach"][i] > 0.5, d.breach)
            assert out["held"][i, 0] == (1.0 if d.held else 0.0)
            assert out["w_hat_norm"][i, 0] == d.W_hat_norm
        for i in range(n):  # and the state carried to the next step
            np.testing.assert_array_equal(batch.W_hat[i], refs[i].state.W_hat, f"W_hat, step {k}, UAV {i}")
            if refs[i].state.kappa is not None:
                np.testing.assert_array_equal(batch.kappa[i], refs[i].state.kappa, f"kappa, step {k}, UAV {i}")


@pytest.mark.parametrize("preset, changes", CASES, ids=[f"{p}-{'-'.join(c) or 'default'}" for p, c in CASES])
def test_the_compiled_law_makes_no_array_per_uav(preset, changes):
    """The kernel's arrays are its scratch, made once per call: numba's runtime counts the same
    allocations for a step of 1 UAV and of 9 (the array forms of the shared equations made 7-18 a UAV)."""
    from numba.core.runtime import _nrt_python as nrt

    dyn = VehicleDynamics(robots.path("paper_uav"))
    p = ctl.preset(preset, **changes)
    rng = np.random.default_rng(0)

    def allocations(n: int) -> int:
        batch = LawBatch(ctl.PlatoonController(p, dyn, 1e-3, np.zeros(6)).law, 1e-3, rng.normal(size=(n, 6)))
        out = batch.outputs({k: np.zeros((n, 1 if k in ("w_hat_norm", "held", "gamma") else 6)) for k in OUTPUTS})
        own, pred = rng.normal(size=(n, 3, 6)) * 0.2, rng.normal(size=(n, 3, 6)) * 0.2
        M = np.repeat(dyn.M(own[0, 0])[None], n, axis=0)
        Ce, G, up = np.zeros((n, 6)), np.zeros((n, 6)), np.ones(n, np.bool_)
        counts = []
        for k in range(3):  # the first step starts the observer (kappa(0)), the others carry it
            before = nrt.memsys_get_stats_mi_alloc()
            batch.step(1.0 + k * 1e-3, own, pred, up, M, Ce, G, out)
            counts.append(nrt.memsys_get_stats_mi_alloc() - before)
        return counts[-1]

    was_on = nrt.memsys_stats_enabled()
    nrt.memsys_enable_stats()
    try:
        one, nine = allocations(1), allocations(9)
    finally:
        if not was_on:
            nrt.memsys_disable_stats()
    assert one > 0 and nine == one, (one, nine)


def test_one_uav_alone_and_in_a_batch_are_bit_identical():
    """The kernel's arithmetic per UAV does not depend on the batch around it."""
    dyn = VehicleDynamics(robots.path("paper_uav"))
    law = ctl.PlatoonController(ctl.preset("ppc_pt"), dyn, 1e-3).law
    rng = np.random.default_rng(5)
    n = 6
    offsets = rng.normal(size=(n, 6))
    batch = LawBatch(law, 1e-3, offsets)
    alone = [LawBatch(law, 1e-3, offsets[i : i + 1]) for i in range(n)]

    def outs(m):
        o = {k: np.zeros((m, 6)) for k in OUTPUTS}
        o["w_hat_norm"], o["held"] = np.zeros((m, 1)), np.zeros((m, 1))
        return o

    ob, oa = outs(n), [outs(1) for _ in range(n)]
    for k in range(100):
        own, pred = rng.normal(size=(n, 3, 6)) * 0.3, rng.normal(size=(n, 3, 6)) * 0.3
        up = rng.random(n) > 0.3
        M = np.array([dyn.terms(own[i, 0], own[i, 1])[0] for i in range(n)])
        Ce = rng.normal(size=(n, 6))
        G = rng.normal(size=(n, 6))
        batch.step(k * 1e-3, own, pred, up, M, Ce, G, ob)
        for i in range(n):
            alone[i].step(
                k * 1e-3,
                own[i : i + 1],
                pred[i : i + 1],
                up[i : i + 1],
                M[i : i + 1],
                Ce[i : i + 1],
                G[i : i + 1],
                oa[i],
            )
            for key in OUTPUTS:
                np.testing.assert_array_equal(ob[key][i], oa[i][key][0], key)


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


@pytest.mark.parametrize("latency, loss, fault", [(0, 0.0, 0), (2, 0.3, 2), (0, 0.5, 1), (1, 0.0, 3), (7, 0.2, 0)])
def test_the_networks_compiled_block_equals_the_reference(latency, loss, fault):
    """The network's compiled path (its inputs one block and its outputs one (n, 21) block of flat
    buffers: the samples in flight in a ring, one compiled call a step) against its per-output
    reference path (a list of samples): every output, every step, bit for bit, with latency, loss and
    a fault."""
    from cosim.platoon.components.network import QUANTITIES, NetworkComponent

    n = 5
    given = {"range": 1.2, "latency_steps": latency, "loss_probability": loss, "seed": 3}
    given |= {"fault_uav": fault, "fault_start": 0.01, "fault_stop": 0.03}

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

    ref, fast = make(False), make(True)
    assert ref._block is None and fast._block is not None
    rng = np.random.default_rng(0)
    for k in range(90):
        if k in (0, 60):  # two runs of the same components: the second one starts afresh
            for c in (ref, fast):
                c.setup(0.0)
            assert ref._ring is None and fast._ring is not None and fast._ring[0].shape[0] == latency + 1
        x = rng.normal(size=(n + 1, 3, 6))
        valid = (rng.random(n + 1) > 0.2).astype(float)
        for c in (ref, fast):
            for i in range(n + 1):
                for q, name in enumerate(QUANTITIES):
                    c.inputs[f"{name}_{i}"][:] = x[i, q]
                c.inputs[f"valid_{i}"][0] = valid[i]
            if k % 60 < 2:  # initialized twice, as the orchestrator's initial exchange may: the second one counts
                c.initialize(0.0)
            else:
                c.do_step(0.001 * (k % 60), 0.001)
        for name in ref.outputs:
            np.testing.assert_array_equal(fast.outputs[name], ref.outputs[name], err_msg=f"step {k}: {name}")
    downs = [ref.outputs[f"link_up_{i}"][0] for i in range(1, n + 1)]
    assert 0.0 in downs or loss == 0.0  # the case exercised links going down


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
    from cosim.platoon.running.assembly import build_platoon, describe
    from cosim.platoon.scenario.model import load_scenario

    return build_platoon(describe(load_scenario("paper", ["run.t_stop=0.01"]))).system


def test_a_batch_names_the_body_that_left_the_model():
    """After a batch's step, the first body near the Euler singularity stops the run named as itself
    (before any non-finite one), then the first non-finite body: one compiled pass (``_first_bad``)
    over the batch, as the numpy checks it replaced."""
    from cosim.platoon.components.plant import PlantComponent, advance
    from cosim.vehicle.errors import EulerSingularityError

    members = [PlantComponent(f"plant_{i}") for i in range(1, 4)]
    dyn = members[0].dynamics

    def batch(eta0, eta_dot0):
        return PlantBatch(dyn, [PlantParams()] * 3, np.array(eta0, float), np.array(eta_dot0, float))

    still = [[0.0] * 6] * 3
    near = np.pi / 2 - 0.049  # inside the 0.05 rad margin
    pb = batch([[0.0] * 6, [0, 0, 0, 0, near, 0], [0.0] * 6], [[0.0] * 6, [0.0] * 6, [np.nan] + [0.0] * 5])
    with pytest.raises(EulerSingularityError) as e:
        advance(pb, members, 0.0, 1e-3)
    assert e.value.failed_member is members[1]
    pb = batch(still, [[0.0] * 6, [0.0] * 6, [0.0, np.inf] + [0.0] * 4])
    with pytest.raises(FloatingPointError, match="state went non-finite in the step from t = 0 s") as f:
        advance(pb, members, 0.0, 1e-3)
    assert f.value.failed_member is members[2]
    pb = batch(still, still)
    advance(pb, members, 0.0, 1e-3)  # nothing wrong: nothing raised


def test_an_invalid_member_keeps_its_state_and_commands_G_in_a_batch():
    """A member whose inputs did not come from their sources (``valid`` false) commands its ``G`` and
    keeps its law's state inside the kernel; the others step exactly as in a batch with all valid,
    and the kernel reports a non-finite command by its row."""
    dyn = VehicleDynamics(robots.path("paper_uav"))
    law = ctl.PlatoonController(ctl.preset("ppc_pt"), dyn, 1e-3).law
    n = 4
    rng = np.random.default_rng(11)
    offsets = rng.normal(size=(n, 6)) * 0.2
    a, b = LawBatch(law, 1e-3, offsets), LawBatch(law, 1e-3, offsets)

    def outs():
        o = {k: np.zeros((n, 6)) for k in OUTPUTS}
        o["w_hat_norm"], o["held"], o["gamma"] = np.zeros((n, 1)), np.zeros((n, 1)), np.zeros((n, 1))
        return o

    oa, ob = outs(), outs()
    valid = np.array([True, False, True, True])
    for k in range(20):
        own, pred = rng.normal(size=(n, 3, 6)) * 0.2, rng.normal(size=(n, 3, 6)) * 0.2
        terms = [dyn.terms(own[i, 0], own[i, 1]) for i in range(n)]
        M, Ce, G = (np.array([x[j] for x in terms]) for j in range(3))
        up = np.ones(n, bool)
        assert a.step(1.0 + k * 1e-3, own, pred, up, M, Ce, G, oa) == -1
        assert b.step(1.0 + k * 1e-3, own, pred, up, M, Ce, G, ob, valid=valid) == -1
        np.testing.assert_array_equal(ob["tau"][1], G[1])
        np.testing.assert_array_equal(ob["G"], G)
        assert (ob["gamma"] == oa["gamma"]).all() and ob["gamma"][0, 0] > 0
        for key in OUTPUTS:
            np.testing.assert_array_equal(ob[key][valid], oa[key][valid], key)
    assert not b.W_hat[1].any() and not b.kappa_set[1] and not b.held_set[1]
    assert b.W_hat[0].any() and b.kappa_set[0] and b.held_set[0]
    np.testing.assert_array_equal(b.W_hat[valid], a.W_hat[valid])
    G[2, 0] = np.nan  # a non-finite nominal term: the command of row 2 is not finite
    assert b.step(1.1, own, pred, up, M, Ce, G, ob, valid=np.array([True, True, False, True])) == 2


@pytest.mark.parametrize("preset", ["ppc_pt", "baseline"])
def test_the_bound_law_step_equals_step_bit_for_bit(preset):
    """``LawBatch.bind`` (the kernel looked up once for fixed arrays, rewritten in place between calls, as
    the controller group does) gives what ``step`` gives, step by step: strided input views, a link
    down, an invalid member, a non-finite row, ``advance`` false."""
    dyn = VehicleDynamics(robots.path("paper_uav"))
    law = ctl.PlatoonController(ctl.preset(preset), dyn, 1e-3).law
    n = 3
    rng = np.random.default_rng(5)
    offsets = rng.normal(size=(n, 6)) * 0.2
    a, b = LawBatch(law, 1e-3, offsets), LawBatch(law, 1e-3, offsets)
    rows = np.zeros((n, 40))  # as an exchange buffer's rows: own and pred interleaved, strided views
    q = rows[:, :36].reshape(n, 3, 2, 6)
    own, pred = q[:, :, 0, :], q[:, :, 1, :]
    M, Ce, G = np.empty((n, 6, 6)), np.empty((n, 6)), np.empty((n, 6))
    up, valid = np.empty(n, np.bool_), np.empty(n, np.bool_)
    out = {k: np.zeros((n, 6)) for k in OUTPUTS}
    out["w_hat_norm"], out["held"], out["gamma"] = np.zeros((n, 1)), np.zeros((n, 1)), np.zeros((n, 1))
    record = b.outputs(out)
    stepper = b.bind(own, pred, up, M, Ce, G, record, valid)
    ref = {k: v.copy() for k, v in out.items()}
    for k in range(40):
        t = k * 1e-3
        rows[:, :36] = rng.normal(size=(n, 36)) * 0.2
        for i in range(n):
            M[i], Ce[i], G[i] = dyn.terms(own[i, 0], own[i, 1])
        up[:] = [True, k % 7 != 3, k % 5 != 0]
        valid[:] = [k > 0, True, k % 11 != 4]
        if k == 39:  # last: a non-finite state would make every later command non-finite
            G[1, 2] = np.nan
        advance = k % 9 != 8
        ka = a.step(t, own.copy(), pred.copy(), up.copy(), M.copy(), Ce.copy(), G.copy(), ref, advance, valid.copy())
        assert stepper(t, advance) == ka == (1 if k == 39 else -1)
        for key in OUTPUTS:
            np.testing.assert_array_equal(out[key], ref[key], key)
        for x, y in zip(a.state(), b.state()):
            np.testing.assert_array_equal(x, y)
    # a reset (a group's setup before a run) resets what the bound stepper steps: as a fresh batch
    b.reset()
    fresh = LawBatch(law, 1e-3, offsets)
    valid[:] = True
    assert fresh.step(0.0, own.copy(), pred.copy(), up.copy(), M.copy(), Ce.copy(), G.copy(), ref) == stepper(0.0, True)
    for key in OUTPUTS:
        np.testing.assert_array_equal(out[key], ref[key], key)
    for x, y in zip(fresh.state(), b.state()):
        np.testing.assert_array_equal(x, y)


@pytest.mark.parametrize("substeps", [1, 3])
def test_the_batch_stage_disturbances_are_the_ones_the_reference_steps_use(substeps):
    """The plant batch's one compiled call for the disturbance at its RK4 stage times gives, row by row,
    what the readable steps ask ``paper_disturbance_q`` for at the same times (the same bits)."""
    t, h = 12.345, 1e-3
    base = np.full((3 * substeps + 1, 6), np.nan)
    _stage_disturbances(t, h, substeps, base)
    dt = h / substeps
    times = []
    for k in range(substeps):
        tk = t + k * dt
        times += [tk, tk + 0.5 * dt, tk + dt]
    for row, time in zip(base, times + [t + h]):
        np.testing.assert_array_equal(row, paper_disturbance_q(time, 1.0))
    assert np.isfinite(base).all() and len({tuple(r) for r in base}) > substeps  # every row written, at its time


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
    """``funnel_at`` (rho and the bounds on each axis's scalars, as the batched kernel evaluates them:
    the scenario checks and the monitor's start call it) is bit-identical to the (6,) arrays' forms."""
    from controllers import funnel
    from controllers.params import per_axis

    p = ctl.preset(preset)
    args = [per_axis(getattr(p, k), k) for k in ("rho_0", "rho_inf", "l")]
    lambda1, H = per_axis(p.lambda1, "lambda1"), per_axis(p.H, "H")
    rho_t, lower, upper = funnel.funnel_at(t, *args, lambda1, H)
    rho_a, _, _ = funnel.rho(t, *args)
    lower_a, upper_a = funnel.bounds(rho_a, lambda1, H)
    assert np.array_equal(rho_t, rho_a) and np.array_equal(lower, lower_a) and np.array_equal(upper, upper_a)
    assert np.array_equal(upper, lambda1 * rho_a)  # the monitor's lambda1 rho(T), as it was computed

"""Fault injection through the scenario ([[faults]]): each kind acts on the components, is an event
in the log and a count in the metrics, with its documented outcome."""

from __future__ import annotations

import pytest

from cosim.core.orchestrator import Orchestrator
from cosim.platoon.errors import ScenarioError
from cosim.platoon.running.run import run_scenario

from ..scenario_helpers import build, paper_raw, write_scenario


def _with_faults(tmp_path, faults, **run):
    raw = paper_raw()
    raw["run"].update({"t_stop": 3.0, **run})
    raw["faults"] = faults
    from cosim.platoon.scenario.model import load_scenario

    return load_scenario(write_scenario(tmp_path, {}, base=raw))


def test_link_forced_down_holds_the_sample_and_is_logged(tmp_path):
    sc = _with_faults(tmp_path, [{"kind": "link_down", "uav": 3, "start": 1.0, "stop": 1.5}])
    m = run_scenario(sc, log_path=None).metrics
    p = m["platoon"]
    assert m["status"] == "ok"
    assert m["per_uav"][2]["link_down_time_s"] == pytest.approx(0.5, abs=2e-3)  # exactly the fault
    assert sum(u["link_down_time_s"] for u in m["per_uav"]) == pytest.approx(0.5, abs=2e-3)
    assert p["faults"] == [{"kind": "link_down", "uav": 3, "start": 1.0, "stop": 1.5}]
    assert p["fault_time_s"] == pytest.approx(0.5)
    assert p["breach_events"] == 0  # the held sample keeps UAV 3 in its funnel for half a second


def test_loss_burst_is_seeded_and_bounded_in_time(tmp_path):
    sc = _with_faults(tmp_path, [{"kind": "loss_burst", "probability": 0.6, "start": 0.5, "stop": 1.5}])
    a = run_scenario(sc, log_path=None).metrics["platoon"]
    b = run_scenario(sc, log_path=None).metrics["platoon"]
    assert a["link_down_time_s"] == b["link_down_time_s"]  # seeded: the same losses twice
    # 4 lossy links (UAV 1's never drops) over 1 s at 60 %: about 2.4 s of link-down time, all in the burst
    assert 1.8 < a["link_down_time_s"] < 3.0


def test_actuator_failure_zeroes_the_axis_and_is_an_event(tmp_path):
    """UAV 2 loses its z force for 0.2 s: the plant applies nothing on z then, the UAV sinks and
    recovers; the events mark the fault's start and end."""
    sc = _with_faults(tmp_path, [{"kind": "actuator", "uav": 2, "axis": "z", "scale": 0.0, "start": 1.0, "stop": 1.2}])
    pl = build(sc)
    applied = []

    class Rec:
        every = 1

        def start(self, *a):
            pass

        def observe(self, k, t, system):
            applied.append((t, pl.plants[1].outputs["tau_applied"][2], pl.controllers[1].outputs["tau"][2]))

        def finish(self, r):
            pass

    assert Orchestrator(pl.system, sc.run.h, 0.0, 3.0, observers=[Rec()]).run().status == "ok"
    # the plant's applied force at t_k was held over [t_k-1, t_k) with the command of t_k-1
    held = [(t, a, prev) for (t, a, _), (_, _, prev) in zip(applied[1:], applied[:-1])]
    during = [a for t, a, _ in held if 1.001 < t <= 1.2]
    after = [(a, c) for t, a, c in held if t > 1.2015]
    assert during and all(a == 0.0 for a in during)  # no z force at all during the fault
    assert after and all(a == c for a, c in after)  # then exactly what the controller commands again
    m = run_scenario(sc, log_path=tmp_path / "f.mcap").metrics
    assert m["status"] == "ok" and m["platoon"]["fault_time_s"] == pytest.approx(0.2)
    assert m["platoon"]["breach_events"] == 0 and m["per_uav"][1]["max_funnel_ratio"][2] < 1.0  # it sank, within
    from mcap.reader import make_reader
    from mcap_protobuf.decoder import DecoderFactory

    dec = DecoderFactory()
    with open(tmp_path / "f.mcap", "rb") as f:
        events = [
            dec.decoder_for("protobuf", s)(m.data) for s, ch, m in make_reader(f).iter_messages(topics=["/events"])
        ]
    faults = [e.message for e in events if e.name == "fault"]
    assert faults == [
        "fault actuator begins: UAV 2's z axis gives 0 of its command",
        "fault actuator ends: UAV 2's z axis gives 0 of its command",
    ]


@pytest.mark.parametrize(
    "faults, needle",
    [
        ([{"kind": "actuator", "uav": 9, "axis": "z", "start": 1.0, "stop": 2.0}], "uav = 9"),
        ([{"kind": "actuator", "uav": 2, "start": 1.0, "stop": 2.0}], "needs axis"),
        ([{"kind": "link_down", "start": 2.0, "stop": 1.0, "uav": 2}], "must be > start"),
        (
            [
                {"kind": "link_down", "uav": 2, "start": 1.0, "stop": 2.0},
                {"kind": "link_down", "uav": 3, "start": 1.0, "stop": 2.0},
            ],
            "a second link_down",
        ),
        ([{"kind": "meteor", "start": 1.0, "stop": 2.0}], "faults.0.kind"),
    ],
)
def test_bad_faults_name_the_entry(tmp_path, faults, needle):
    with pytest.raises(ScenarioError, match=needle.replace("(", r"\(")):
        _with_faults(tmp_path, faults)

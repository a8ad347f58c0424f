"""Native components tested on their own (no orchestrator): network, reference, CLI basics."""

from __future__ import annotations

import numpy as np
import pytest

from cosim.platoon.cli import main
from cosim.platoon.components import NetworkComponent, ReferenceComponent, ReferencePath
from cosim.platoon.running.run import run_scenario

from .scenario_helpers import scenario


def _network(n=3, **kw):
    net = NetworkComponent("network", kw, n=n)
    net.setup(0.0)
    return net


def _set_positions(net, xs, k=0.0):
    for i, x in enumerate(xs):
        net.inputs[f"eta_{i}"][:] = [x, 0, 0, 0, 0, 0]
        net.inputs[f"eta_dot_{i}"][:] = k  # a tag to tell samples apart


def test_network_range_limit():
    net = _network(3, range=10.0)
    _set_positions(net, [0.0, 1.0, 12.0, 14.0])  # reference, UAV 1..3
    net.initialize(0.0)
    assert [net.outputs[f"link_up_{i}"][0] for i in (1, 2, 3)] == [1.0, 0.0, 1.0]
    assert net.outputs["distance_2"][0] == pytest.approx(11.0)
    np.testing.assert_array_equal(net.outputs["pred_eta_3"], [12.0, 0, 0, 0, 0, 0])
    np.testing.assert_array_equal(net.outputs["pred_eta_2"], np.zeros(6))  # never received


def test_network_latency_delays_samples():
    net = _network(2, latency_steps=3)
    _set_positions(net, [0.0, 1.0, 2.0], k=0.0)
    net.initialize(0.0)
    seen = []
    for k in range(1, 8):
        _set_positions(net, [0.0, 1.0, 2.0], k=float(k))
        net.do_step((k - 1) * 1e-3, 1e-3)
        seen.append(net.outputs["pred_eta_dot_2"][0])
    # the sample tagged k arrives 3 steps later; before that the initial sample is held
    assert seen == [0.0, 0.0, 0.0, 1.0, 2.0, 3.0, 4.0]


def test_network_loss_is_seeded_and_holds_last_sample():
    def run(seed):
        net = _network(2, loss_probability=0.5, seed=seed)
        _set_positions(net, [0.0, 1.0, 2.0])
        net.initialize(0.0)
        ups = []
        for k in range(200):
            _set_positions(net, [0.0, 1.0, 2.0], k=float(k))
            net.do_step(k * 1e-3, 1e-3)
            up = net.outputs["link_up_2"][0]
            ups.append(up)
            if up == 0.0 and k > 0:
                assert net.outputs["pred_eta_dot_2"][0] < k  # an older sample is held
        return np.array(ups)

    a, b, c = run(1), run(1), run(2)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)
    assert 0.35 < 1 - a.mean() < 0.65


def test_lossy_platoon_still_converges(tmp_path):
    sc = scenario(
        tmp_path,
        {
            "run": {"t_stop": 22.0},
            "platoon": {"count": 3},
            "network": {"loss_probability": 0.3, "latency_steps": 2, "seed": 4},
        },
    )
    m = run_scenario(sc, log_path=None).metrics
    pl = m["platoon"]
    assert m["status"] == "ok" and pl["link_down_time_s"] > 1.0
    assert pl["breach_events"] == 0 and pl["converged_after_s"] is not None and pl["converged_after_s"] < 20.0


@pytest.mark.parametrize(
    "path",
    [
        ReferencePath("line", (1, 2, 3, 0, 0, 0.1), (2, 0, 0.5, 0, 0, 0)),
        ReferencePath("circle", (0, 0, 5, 0, 0, 0), center=(1.0, -1.0), radius=3.0, speed=1.5),
    ],
)
def test_reference_derivatives(path):
    e = 1e-5
    for t in (0.0, 1.3, 7.0):
        eta, d, a = path(t)
        np.testing.assert_allclose(d, (path(t + e)[0] - path(t - e)[0]) / (2 * e), atol=1e-8)
        np.testing.assert_allclose(a, (path(t + e)[1] - path(t - e)[1]) / (2 * e), atol=1e-8)
    if path.kind == "circle":
        eta, d, _ = path(2.0)
        assert np.hypot(eta[0] - 1.0, eta[1] + 1.0) == pytest.approx(3.0)
        assert np.hypot(d[0], d[1]) == pytest.approx(1.5)


def test_reference_component_outputs_at_t_plus_h():
    ref = ReferenceComponent("reference", {"kind": "line", "velocity": (1, 0, 0, 0, 0, 0)})
    ref.setup(0.0)
    assert ref.outputs["eta"][0] == 0.0
    ref.do_step(0.0, 0.5)
    assert ref.outputs["eta"][0] == 0.5


def test_cli_version_and_help(capsys):
    with pytest.raises(SystemExit) as e:
        main(["--version"])
    assert e.value.code == 0 and capsys.readouterr().out.startswith("cosim ")
    assert main([]) == 0
    assert "run" in capsys.readouterr().out
    assert main(["vehicles"]) == 0
    assert "hex_tilted" in capsys.readouterr().out

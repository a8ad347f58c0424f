"""The claims of the paper's Section 5 (docs/control-law.md §8) as assertions on run metrics.

Full 30 s paper runs of all four presets: marked slow (about 2 minutes), run by CI.
"""

from __future__ import annotations

import numpy as np
import pytest

from cosim.platoon.running.run import run_scenario
from cosim.platoon.scenario.model import load_scenario

from .scenario_helpers import scenario


@pytest.fixture(scope="module")
def paper_metrics():
    sc = load_scenario("paper")
    return {p: run_scenario(sc, preset=p, log_path=None).metrics for p in ("baseline", "ppc", "pt", "ppc_pt")}


pytestmark = pytest.mark.slow


def test_runs_complete(paper_metrics):
    for p, m in paper_metrics.items():
        assert m["status"] == "ok" and m["steps"] == 30000, p


def test_claim1_ppc_presets_strictly_inside_funnel(paper_metrics):
    for p in ("ppc", "ppc_pt"):
        pl = paper_metrics[p]["platoon"]
        assert pl["breach_events"] == 0, p
        assert pl["max_funnel_ratio"] < 1.0, p


def test_claim2_ppc_pt_inside_lambda1_rho_T_at_T_and_after(paper_metrics):
    m = paper_metrics["ppc_pt"]
    bound = np.array(m["platoon"]["lambda1_rho_T"])
    for u in m["per_uav"]:
        assert np.all(np.abs(u["delta_at_T"]) < bound), u["uav"]
        assert max(u["converged_after_s"]) <= m["platoon"]["T"], u["uav"]


def test_claim3_bounded_inputs(paper_metrics):
    for p, m in paper_metrics.items():
        tau = np.array([u["max_abs_tau"] for u in m["per_uav"]])
        assert np.all(np.isfinite(tau)) and tau.max() < 100.0, p  # hover needs 49 N on z


def test_claim4_baseline_worse_rejection_than_ppc(paper_metrics):
    b, p = paper_metrics["baseline"]["platoon"], paper_metrics["ppc"]["platoon"]
    assert b["delta_norm_end"] > 3 * p["delta_norm_end"]
    assert b["max_neighbour_distance"] > p["max_neighbour_distance"]  # overshoot past the 2 m spacing


def test_claim5_neighbour_distances_inside_limits(paper_metrics):
    for p in ("ppc", "ppc_pt"):
        pl = paper_metrics[p]["platoon"]
        assert 0.05 < pl["min_neighbour_distance"] and pl["max_neighbour_distance"] < 10.0, p
        assert pl["collisions"] == 0 and pl["link_down_time_s"] == 0.0, p


def test_spec_reference_values(paper_metrics):
    """docs/control-law.md §8 and the independent implementation's table, row by row.

    ppc and ppc_pt agree to ~15 %. pt agrees in kind: its funnel ratio to 5 %, |delta| at T and at
    the end within 25 % (measured 1.43e-2 and 1.45e-2 against 1.2e-2), and it needs less input than
    ppc (measured 14 N against 35 N). The table's baseline row is a PD + RBF stand-in; ours is the
    real ref. [20] baseline with its sliding term, so only its kind is compared: no funnel is
    enforced (its error map is linear), and it ends further from the formation than every other preset.
    """
    ref = {"ppc": (1.9e-2, 1.2e-2, 0.52, 35), "ppc_pt": (5.2e-4, 2.0e-3, 0.53, 21)}
    for p, (d20, d30, ratio, tau_g) in ref.items():
        pl = paper_metrics[p]["platoon"]
        assert pl["delta_norm_at_T"] == pytest.approx(d20, rel=0.15), p
        assert pl["delta_norm_end"] == pytest.approx(d30, rel=0.15), p
        assert pl["max_funnel_ratio"] == pytest.approx(ratio, rel=0.05), p
        assert pl["max_abs_tau_minus_G"] == pytest.approx(tau_g, rel=0.05), p
    pt = paper_metrics["pt"]["platoon"]
    assert pt["max_funnel_ratio"] == pytest.approx(0.53, rel=0.05)
    assert pt["delta_norm_at_T"] == pytest.approx(1.2e-2, rel=0.25)
    assert pt["delta_norm_end"] == pytest.approx(1.2e-2, rel=0.25)
    assert pt["max_abs_tau_minus_G"] < paper_metrics["ppc"]["platoon"]["max_abs_tau_minus_G"]
    base = paper_metrics["baseline"]["platoon"]
    assert base["delta_norm_end"] > max(paper_metrics[p]["platoon"]["delta_norm_end"] for p in ("ppc", "pt", "ppc_pt"))


def test_claim6_predefined_time_independent_of_initial_conditions(tmp_path):
    """Random admissible initial conditions, two values of T: inside lambda1 rho(T) at T every time."""
    rng = np.random.default_rng(6)
    conv, at_T = {}, {}
    for T in (8.0, 16.0):
        for trial in range(3):
            eta = np.zeros((2, 6))
            eta[0] = rng.uniform(-0.6, 0.6, 6) * [1, 1, 1, 0.5, 0.5, 0.5]
            eta[1] = eta[0] + [2.0 + rng.uniform(-0.8, 0.8), *rng.uniform(-0.6, 0.6, 2), 0, 0, 0]
            sc = scenario(
                tmp_path,
                {
                    "run": {"t_stop": T + 1.0},
                    "platoon": {"count": 2, "initial_spacing": None, "initial_eta": eta.tolist()},
                    "controller": {"T": T},
                },
            )
            m = run_scenario(sc, log_path=None).metrics
            bound = np.array(m["platoon"]["lambda1_rho_T"])
            for u in m["per_uav"]:
                assert np.all(np.abs(u["delta_at_T"]) < bound), (T, trial, u)
            assert m["platoon"]["breach_events"] == 0
            conv[(T, trial)] = m["platoon"]["converged_after_s"]
            at_T[(T, trial)] = m["platoon"]["delta_norm_at_T"]
            assert conv[(T, trial)] <= T
    # |delta|(T) is set by T, not by where the UAVs started: within 5 % across initial conditions
    for T in (8.0, 16.0):
        v = [at_T[(T, k)] for k in range(3)]
        assert max(v) < 1.05 * min(v), v
    # the convergence time moves with T: every T = 8 run is in before every T = 16 run
    assert max(conv[(8.0, k)] for k in range(3)) < min(conv[(16.0, k)] for k in range(3)), conv

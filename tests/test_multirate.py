"""Multi-rate: a component steps at its own whole multiple of the macro step; its inputs are
sampled at its steps and its outputs hold in between; libcosim runs the multi-rate SSP alike."""

from __future__ import annotations

import dataclasses
import zipfile

import numpy as np
import pytest

from cosim.core.engines import run_in_subprocess
from cosim.core.errors import RunConfigError
from cosim.core.orchestrator import Orchestrator
from cosim.core.ssp_read import read_ssp
from cosim.core.system import instantiate
from cosim.platoon.cli import main
from cosim.platoon.components import KINDS, ControllerComponent
from cosim.platoon.components.fmu_catalogue import BUILD_DIR, ensure_fmus
from cosim.platoon.interop.engine_comparison import observed, ours
from cosim.platoon.interop.ssp_export import export_ssp
from cosim.platoon.running.assembly import build_platoon
from cosim.platoon.running.run import run_scenario
from cosim.platoon.scenario.description import describe
from cosim.platoon.scenario.model import load_scenario

M = 10  # the controllers at 10 h


class HeldByHand(ControllerComponent):
    """The reference: a controller stepped every macro step that computes only every M-th one
    (sampling its inputs then) and keeps its command in between."""

    def batch_key(self):
        return None

    def setup(self, start_time):
        super().setup(start_time)
        self._k = 0

    def do_step(self, t, h):
        if self._k % M == 0:
            super().do_step(t, M * h)
        self._k += 1


class States:
    every = 1

    def start(self, system, *a):
        self.system, self.rows = system, []

    def observe(self, k, t, system):
        c = self.system.components
        self.rows.append(
            np.concatenate(
                [c[f"plant_{i}"].outputs["eta"] for i in range(1, 6)]
                + [c[f"controller_{i}"].outputs["tau"] for i in range(1, 6)]
            )
        )

    def finish(self, result):
        pass


def _run(system, sc, master="gauss-seidel"):
    rec = States()
    res = Orchestrator(system, sc.run.h, 0.0, sc.run.t_stop, master, [rec]).run()
    assert res.status == "ok", res.failure
    return np.array(rec.rows)


def test_controller_at_10h_equals_sample_and_hold_by_hand():
    sc = load_scenario(overrides=["run.t_stop=1.0", f"controller.period={M * 0.001}"])
    desc = describe(sc)
    assert {s.period for s in desc.components if s.kind == "controller"} == {0.01}
    multi = _run(build_platoon(desc).system, sc)
    by_hand_desc = dataclasses.replace(
        desc, components=tuple(dataclasses.replace(s, period=None) for s in desc.components)
    )

    def factory(spec):
        cls = HeldByHand if spec.kind == "controller" else KINDS[spec.kind]
        return cls(spec.name, spec.parameters, **spec.structure)

    by_hand = _run(instantiate(by_hand_desc, factory), sc)
    assert np.array_equal(multi, by_hand)  # bit for bit
    tau = multi[:, 30:]
    assert not np.array_equal(tau[0], tau[M]) and all(np.array_equal(tau[0], tau[j]) for j in range(M))


def test_a_period_that_is_not_a_multiple_of_h_is_refused(capsys):
    assert main(["check", "--set", "controller.period=0.0015"]) == 2
    err = capsys.readouterr().err
    assert "[controller] period = 0.0015 s is not a whole multiple of run.h = 0.001 s" in err
    sc = load_scenario(overrides=["run.t_stop=0.1"])
    system = build_platoon(describe(sc)).system
    system.components["controller_2"].period = 0.0025
    with pytest.raises(RunConfigError, match="'controller_2': period 0.0025 s is not a whole multiple"):
        Orchestrator(system, sc.run.h, 0.0, sc.run.t_stop)


def test_gain_check_uses_the_controllers_period(capsys):
    assert main(["check", "--set", "controller.period=0.02"]) == 2
    assert "at [controller] period = 0.02" in capsys.readouterr().err
    assert main(["check", "--set", "controller.period=0.01"]) == 0


def test_libcosim_runs_the_multirate_ssp_like_our_jacobi_run(tmp_path):
    ensure_fmus((5,), BUILD_DIR)
    sc = load_scenario(overrides=["run.t_stop=0.5", "run.master=jacobi", "controller.period=0.01"])
    ssp = export_ssp(sc, tmp_path / "multirate.ssp")
    with zipfile.ZipFile(ssp) as z:
        assert '<osp:StepSizeHint value="0.01" />' in z.read("SystemStructure.ssd").decode()
    pkg = read_ssp(ssp)
    try:
        assert pkg.description == describe(sc)  # the period round-trips
    finally:
        pkg.cleanup()
    reference, _ = ours(sc)
    code, run, err = run_in_subprocess("libcosim", ssp, observed(5), tmp_path / "lc.npz")
    assert code == 0 and run is not None, err[-2000:]
    # measured 8.9e-16: a connection transfers every lcm(m_src, m_dst) steps in both
    assert np.max(np.abs(run.values - reference)) <= 1e-9


@pytest.mark.slow
def test_multirate_paper_platoon_keeps_its_funnels():
    """Controllers at 100 Hz over the 1 kHz plants, the paper's 30 s."""
    sc = load_scenario(overrides=["controller.period=0.01"])
    m = run_scenario(sc).metrics
    p = m["platoon"]
    assert m["status"] == "ok" and p["breach_events"] == 0 and p["max_funnel_ratio"] < 1
    assert p["converged_after_s"] is not None and p["converged_after_s"] <= sc.controller.T

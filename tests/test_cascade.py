"""The cascade for under-actuated multirotors (docs/control-law.md §9): the attitude loop alone against
its closed form, the force direction it realises, honest saturation, and Crazyflie platoons."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

import robots
from cosim.platoon.components.attitude import AttitudeComponent
from cosim.platoon.components.plant import PlantComponent
from cosim.vehicle import attitude as att
from cosim.vehicle.allocation import actuation_class, allocate, allocation_matrix, axis_weights
from cosim.vehicle.dynamics import VehicleDynamics

CF = str(robots.path("cf2x"))
QUIET = {"D_lin": (0.0,) * 6, "D_quad": (0.0,) * 6, "disturbance_scale": 0.0}


def _loop(F: np.ndarray, steps: int, actuation: str, omega_n: float = 20.0, eta0=(0.0,) * 6, yaw_pd: bool = False):
    """The attitude loop alone on a Crazyflie with no drag or disturbance, under a held law command
    ``F`` (6,) (``yaw_pd``: its yaw force a PD on psi, as the law's yaw channel would; else yaw is
    free); returns (t, eta, attitude outputs, plant outputs) per step."""
    pl = PlantComponent("p", {"vehicle": CF, "actuation": actuation, "eta0": tuple(eta0), **QUIET})
    at = AttitudeComponent("a", {"vehicle": CF, "omega_n": omega_n})
    pl.setup(0.0)
    at.setup(0.0)
    h, out = 0.001, []
    J_zz = pl.dynamics.M(np.zeros(6))[5, 5]
    for k in range(steps):
        at.inputs["tau_cmd"][:] = F
        if yaw_pd:
            at.inputs["tau_cmd"][5] = -J_zz * (100.0 * pl.outputs["eta"][5] + 20.0 * pl.outputs["eta_dot"][5])
        at.inputs["eta"][:] = pl.outputs["eta"]
        at.inputs["eta_dot"][:] = pl.outputs["eta_dot"]
        at.do_step(k * h, h)
        pl.inputs["tau"][:] = at.outputs["tau"]
        pl.do_step(k * h, h)
        out.append(
            (
                (k + 1) * h,
                pl.outputs["eta"].copy(),
                {n: v.copy() for n, v in at.outputs.items()},
                {n: v.copy() for n, v in pl.outputs.items()},
            )
        )
    return out


def test_the_crazyflie_is_a_thrust_and_torque_vehicle():
    A = allocation_matrix(VehicleDynamics(CF).airframe.rotors)
    assert actuation_class(A) == "thrust_torque"
    assert actuation_class(allocation_matrix(VehicleDynamics(robots.path("hex_tilted")).airframe.rotors)) == "full"


@pytest.mark.parametrize("actuation", ["generalized", "rotors"])
def test_hover(actuation):
    m = VehicleDynamics(CF).airframe.mass
    F = np.array([0.0, 0.0, m * 9.81, 0.0, 0.0, 0.0])
    for t, eta, a, p in _loop(F, 300, actuation):
        assert a["wrench"][2] == pytest.approx(m * 9.81, rel=1e-12)
        np.testing.assert_allclose(a["wrench"][3:], 0.0, atol=1e-15)
    np.testing.assert_allclose(eta, 0.0, atol=1e-12)
    margin = 1 - 1 / 2.25 if actuation == "rotors" else 1.0  # each rotor at m g / 4 of 2.25 m g / 4
    assert p["saturated"][0] == 0.0 and p["thrust_margin"][0] == pytest.approx(margin, rel=1e-9)


@pytest.mark.parametrize("actuation", ["generalized", "rotors"])
def test_roll_step_follows_the_closed_form(actuation):
    """A small tilt of the commanded force: roll obeys phi'' = -omega_n^2 (phi - a) - 2 omega_n phi'
    (critically damped), phi(t) = a (1 - (1 + omega_n t) e^(-omega_n t)), to the loop's discretisation."""
    m, a, wn = VehicleDynamics(CF).airframe.mass, 0.05, 20.0
    F = np.array([0.0, -m * 9.81 * np.tan(a), m * 9.81, 0.0, 0.0, 0.0])  # b3_d tilted by a about x
    run = _loop(F, 400, actuation, wn)
    t = np.array([r[0] for r in run])
    phi = np.array([r[1][3] for r in run])
    closed = a * (1 - (1 + wn * t) * np.exp(-wn * t))
    assert np.max(np.abs(phi - closed)) < 0.02 * a  # 2 % of the step (h = 1 ms against 1 / omega_n = 50 ms)
    assert abs(phi[-1] - closed[-1]) < 1e-3 * a and run[-1][2]["attitude_d"][0] == pytest.approx(a, abs=1e-9)


def test_the_realised_force_is_along_the_commanded_direction():
    """Once the attitude has settled, the generalized force the plant gets points along the law's force
    (with the law's yaw held: the roll and pitch torques' share of the yaw force is the law's to take)."""
    m = VehicleDynamics(CF).airframe.mass
    F = np.array([0.05, -0.03, m * 9.81, 0.0, 0.0, 0.0])
    t, eta, a, p = _loop(F, 1000, "rotors", yaw_pd=True)[-1]
    applied = p["tau_applied"][:3]
    cos = applied @ F[:3] / (np.linalg.norm(applied) * np.linalg.norm(F[:3]))
    assert cos > 1 - 1e-8 and a["attitude_error"][0] < 1e-9
    assert np.linalg.norm(applied) == pytest.approx(np.linalg.norm(F[:3]), rel=1e-6)


def test_saturation_is_honest():
    """A force beyond the rotors: the realised thrusts never exceed their limits and the plant says so."""
    dyn = VehicleDynamics(CF)
    rotors = dyn.airframe.rotors
    A, f_max = allocation_matrix(rotors), np.array([r.thrust_max for r in rotors])
    F = np.array([0.0, 0.0, 3.0 * dyn.airframe.mass * 9.81, 0.0, 0.0, 0.0])  # 3 g, thrust-to-weight 2.25
    run = _loop(F, 50, "rotors")
    assert all(r[3]["saturated"][0] == 1.0 for r in run) and all(r[3]["thrust_margin"][0] >= 0.0 for r in run)
    w = np.array([0.0, 0.0, 1.0, 1e-3, 0.0, 1e-3])  # far beyond: every thrust at a bound, none above
    res = allocate(A, w, f_max, weights=axis_weights(A, f_max))
    assert not res.feasible and np.all(res.thrusts <= f_max) and np.all(res.thrusts >= 0.0)
    # thrust first: the collective thrust is kept closer than the torques
    assert abs(res.wrench[2] - min(1.0, f_max.sum())) < 1e-9 or res.wrench[2] > 0.9 * f_max.sum()


def test_a_wrench_off_the_rotors_span_within_their_limits_is_not_a_saturation():
    """1 % of the thrust sideways on a level Crazyflie (what a thrust computed on the attitude of the step
    before asks, under the Jacobi master): the rotors cannot give it and the plant drops it, but no rotor is
    at a limit, so it is not a saturation; 3 g is one (test_saturation_is_honest)."""
    m = VehicleDynamics(CF).airframe.mass
    pl = PlantComponent("p", {"vehicle": CF, "actuation": "rotors", **QUIET})
    pl.setup(0.0)
    pl.inputs["tau"][:] = [0.01 * m * 9.81, 0.0, m * 9.81, 0.0, 0.0, 0.0]
    pl.do_step(0.0, 1e-3)
    assert pl.outputs["saturated"][0] == 0.0 and pl.outputs["thrust_margin"][0] > 0.5
    assert abs(pl.outputs["tau_applied"][0]) < 1e-12
    assert pl.outputs["tau_applied"][2] == pytest.approx(m * 9.81, rel=1e-9)


def test_the_cascade_under_jacobi_is_warned_and_its_rotors_are_not_flagged(tmp_path):
    """`cosim check` and `cosim run` say that under Jacobi the attitude loop acts one step late; the
    quad_x platoon under Jacobi (0.3 s) flags its rotors only where they are at a limit: measured 0.53 s
    of its 1.5 UAV-seconds (Gauss-Seidel 0.45 s, the first commands); before, every step was flagged, its
    thrust being off the body axis by one step's rotation within every limit."""
    from cosim.platoon.scenario.checks import master_warnings, scenario_warnings
    from cosim.platoon.scenario.model import load_scenario

    (w,) = master_warnings(load_scenario("crazyflie", overrides=["run.master=jacobi"]))
    assert "UAVs 1, 2, 3, 4, 5" in w and "60 rad/s" in w and "gauss-seidel" in w
    assert w in scenario_warnings(load_scenario("crazyflie", overrides=["run.master=jacobi"]))
    assert master_warnings(load_scenario("crazyflie")) == []
    assert master_warnings(load_scenario("paper", overrides=["run.master=jacobi"])) == []
    m = {}
    for master in ("gauss-seidel", "jacobi"):
        r = subprocess.run(
            [
                sys.executable,
                "-m",
                "cosim.platoon.cli",
                "run",
                "quad_x",
                "--quiet",
                "--master",
                master,
                "--set",
                "run.t_stop=0.3",
                "-o",
                "q.mcap",
                "--force",
                "--metrics-json",
                "q.json",
            ],
            cwd=tmp_path,
            capture_output=True,
            text=True,
        )
        assert r.returncode == 0, r.stderr
        assert ("note: run.master = 'jacobi'" in r.stderr) == (master == "jacobi")
        m[master] = json.loads((tmp_path / "q.json").read_text())["platoon"]["saturated_time_s"]
    assert m["gauss-seidel"] < 0.6 and m["jacobi"] < 0.5 * 5 * 0.3


def test_the_cascade_is_wired_and_the_law_leaves_roll_and_pitch_to_it():
    from cosim.platoon.running.assembly import build_platoon
    from cosim.platoon.scenario.description import describe
    from cosim.platoon.scenario.model import load_scenario

    sc = load_scenario("crazyflie")
    assert sc.cascade_uavs() == [1, 2, 3, 4, 5]
    desc = describe(sc)
    names = [c.name for c in desc.components]
    assert [n for n in names if n.startswith("attitude_")] == [f"attitude_{i}" for i in range(1, 6)]
    cons = {(c.src, c.src_var, c.dst, c.dst_var) for c in desc.connections}
    assert ("controller_3", "tau", "attitude_3", "tau_cmd") in cons and ("attitude_3", "tau", "plant_3", "tau") in cons
    assert ("controller_3", "tau", "plant_3", "tau") not in cons
    assert desc.component("controller_3").parameters["axes"] == (1.0, 1.0, 1.0, 0.0, 0.0, 1.0)
    assert desc.component("controller_3").parameters["rate_cap"] == pytest.approx(60.0 / 6)  # omega_n / 6
    p = build_platoon(desc)
    try:
        assert sorted(p.attitudes) == [1, 2, 3, 4, 5]
    finally:
        for c in p.system.components.values():
            c.terminate()


def _run(tmp_path, *args: str) -> dict:
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "cosim.platoon.cli",
            "run",
            *args,
            "--quiet",
            "-o",
            "c.mcap",
            "--metrics-json",
            "m.json",
        ],
        cwd=tmp_path,
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0, r.stderr
    return json.loads((tmp_path / "m.json").read_text())


def _assert_flies(m: dict, converged_by: float | None) -> None:
    p = m["platoon"]
    assert m["status"] == "ok" and p["breach_events"] == 0 and p["max_funnel_ratio"] < 1.0, p
    assert p["attitude_loops"] == 5 and p["collisions"] == 0
    for u in m["per_uav"]:
        assert u["attitude_loop"] and u["max_funnel_ratio"][3] is None and u["max_funnel_ratio"][4] is None
        assert u["max_attitude_error"] < 0.5 and 0.0 <= u["min_thrust_margin"] <= 1.0
    if converged_by is not None:
        assert p["converged_after_s"] is not None and p["converged_after_s"] <= converged_by


@pytest.mark.covered_by_slow("test_crazyflie_platoon_30s")
def test_crazyflie_platoon_5s(tmp_path):
    m = _run(tmp_path, "crazyflie", "--set", "run.t_stop=5")
    _assert_flies(m, None)
    assert m["platoon"]["saturated_time_s"] < 0.5  # the first command's saturation, then none


@pytest.mark.slow
def test_crazyflie_platoon_30s(tmp_path):
    m = _run(tmp_path, "crazyflie")
    _assert_flies(m, 20.0)
    assert m["platoon"]["saturated_time_s"] < 0.5  # the first command's saturation, then none


def test_the_attitude_fmu_replaces_the_native_loop_byte_for_byte(tmp_path):
    """Every attitude loop replaced by the UavAttitude FMU (``replaces = "attitude_*"``): every message
    of the attitude loops, the plants and the controllers equals the native run's, byte for byte."""
    import tomllib

    import tomli_w
    from mcap.reader import make_reader

    from cosim.platoon.components.fmu_catalogue import ensure_fmus
    from cosim.platoon.running.run import run_scenario
    from cosim.platoon.scenario.model import load_scenario, resolve_path

    fm = ensure_fmus((5,))
    raw = tomllib.loads(resolve_path("crazyflie").read_text())
    raw["run"]["t_stop"] = 0.2
    raw["platoon"]["vehicle"] = CF
    raw["fmu"] = [{"name": "att", "path": str(fm["UavAttitude"].resolve()), "replaces": "attitude_*"}]
    (tmp_path / "fmu.toml").write_text(tomli_w.dumps(raw))
    del raw["fmu"]
    (tmp_path / "native.toml").write_text(tomli_w.dumps(raw))
    runs = {}
    for name in ("native", "fmu"):
        r = run_scenario(load_scenario(tmp_path / f"{name}.toml"), log_path=tmp_path / f"{name}.mcap")
        assert r.result.status == "ok"
        with open(tmp_path / f"{name}.mcap", "rb") as f:
            runs[name] = [
                (c.topic, m.log_time, m.data)
                for s, c, m in make_reader(f).iter_messages()
                if c.topic.startswith(
                    ("/components/attitude_", "/components/plant_", "/components/controller_", "/uav")
                )
            ]
    assert len(runs["native"]) > 200 and runs["fmu"] == runs["native"]


def test_the_rate_cap_holds_gamma_before_and_after_T():
    """controller.rate_cap (set by the cascade to omega_n / 5): Gamma lambda_max(M^-1 K_eps) never above it,
    after T too; without it the paper's schedule is untouched (k_tau after T)."""
    import controllers as ctl
    from controllers.gains import peak_gamma, resolve_gains
    from controllers.law import Measurement

    def gamma(t, p, Gamma_max):  # the gain of the command the core computes at t
        c = ctl.PlatoonController(p, VehicleDynamics(CF), 0.001, check_gains=False)
        assert c.law.gains.Gamma_max == Gamma_max
        z = Measurement(np.zeros(6), np.zeros(6), np.zeros(6))
        return c.step(t, z, z)[1].Gamma

    M = VehicleDynamics(CF).M(np.zeros(6))
    plain = ctl.preset("ppc_pt", T=20.0)
    capped = plain.with_(rate_cap=12.0)
    g0, g1 = resolve_gains(plain, M, 0.001), resolve_gains(capped, M, 0.001)
    assert g1.Gamma_max * g1.lam_eps == pytest.approx(12.0, rel=1e-12)
    assert g0.Gamma_max * g0.lam_eps == pytest.approx(500.0)
    for t in (0.0, 10.0, 19.99, 20.0, 25.0):
        assert gamma(t, capped, g1.Gamma_max) * g1.lam_eps <= 12.0 * (1 + 1e-12)
    assert gamma(25.0, plain, g0.Gamma_max) == 12.0  # the paper's k_tau after T
    assert peak_gamma(capped, g1.Gamma_max) == g1.Gamma_max


def test_the_report_draws_the_cascade(tmp_path):
    from cosim.platoon.review.report import report

    _run(tmp_path, "crazyflie", "--set", "run.t_stop=0.5")
    written, missing = report(tmp_path / "c.mcap", tmp_path / "rep")
    names = {p.name for p in written}
    assert "cascade.png" in names and not any(n.startswith("component_attitude") for n in names)
    page = (tmp_path / "rep" / "index.html").read_text()
    assert "attitude loops (cascade)" in page and "min thrust margin" in page


def test_the_position_zero_is_where_pinocchio_swings_the_root_origin():
    """quad_x's centre of mass is c = 6 mm above its root link origin: a pure roll torque at hover
    accelerates the origin sideways by c phi'' (Pinocchio's ABA), against the tilt's g phi, so the
    position measured there has the zeros s^2 = g / c (``position_zero``); the Crazyflie's is at its
    origin (no zero)."""
    quad = VehicleDynamics(robots.path("quad_x"))
    c = quad.com[2]
    assert c == pytest.approx(0.006, abs=1e-9)
    mg = quad.mass * 9.81
    eta, zero = np.zeros(6), np.zeros(6)
    J_b = quad.body_jacobian(eta)
    hover = quad.forward_dynamics(eta, zero, J_b.T @ np.array([0, 0, mg, 0, 0, 0]))
    rolled = quad.forward_dynamics(eta, zero, J_b.T @ np.array([0, 0, mg, 0.01, 0, 0]))
    phi_dd, y_dd = rolled[3] - hover[3], rolled[1] - hover[1]
    assert phi_dd > 0 and y_dd / phi_dd == pytest.approx(c, rel=1e-6)
    # tilted by phi at rest, the thrust accelerates the origin the other way: y'' = -g phi
    tilted = np.array([0, 0, 0, 0.01, 0, 0])
    J_t = quad.body_jacobian(tilted)
    a = quad.forward_dynamics(tilted, zero, J_t.T @ np.array([0, 0, mg, 0, 0, 0]))
    assert a[1] / 0.01 == pytest.approx(-9.81, rel=1e-3)
    assert att.position_zero(quad.com) == pytest.approx(np.sqrt(9.81 / c), rel=1e-12)
    assert att.position_zero(VehicleDynamics(CF).com) == np.inf


def test_check_warns_when_the_funnel_outruns_the_position_zero():
    """`cosim check` on a quad_x cascade: the shipped scenario (rho_inf 0.2 m on x, y, z) passes quietly;
    rho_inf 0.1 m (a funnel rate of 0.52 of the zero at 40 rad/s) is warned with the rho_inf that fits,
    and that rho_inf passes; the Crazyflie (centre of mass at its origin) never gets it."""
    from cosim.platoon.scenario.checks import scenario_warnings
    from cosim.platoon.scenario.model import load_scenario

    def zero_warnings(name: str, rho: float | None = None) -> list[str]:
        over = [] if rho is None else [f"controller.rho_inf={[rho] * 3 + [0.05] * 3}"]
        return [w for w in scenario_warnings(load_scenario(name, overrides=over)) if "right-half-plane" in w]

    assert zero_warnings("quad_x") == []
    (w,) = zero_warnings("quad_x", 0.1)
    assert "quad_x.urdf" in w and "6.0 mm" in w and "40 rad/s" in w and "20.8 1/s" in w
    fits = float(w.split("controller.rho_inf >= ")[1].split(" m")[0])
    assert fits == pytest.approx(3 * 1.0 * 2.5 / (1.5 * 0.8 * np.sqrt(9.81 / 0.006)), rel=1e-2)
    assert zero_warnings("quad_x", fits * 1.001) == []
    assert zero_warnings("crazyflie", 0.001) == []


def test_quad_x_platoon_3s(tmp_path):
    m = _run(tmp_path, "quad_x", "--set", "run.t_stop=3")
    _assert_flies(m, None)

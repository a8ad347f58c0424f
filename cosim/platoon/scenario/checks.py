"""Load-time checks of a scenario: URDFs, Assumption 2, the funnel geometry of Remark 3, the
discrete-time gain bounds (docs/control-law.md §7), and every ``[[fmu]]``'s variables and
connections. Checks read files; they never build an FMU or write anything.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

import controllers as ctl
from controllers import funnel
from controllers.params import PAPER_DIAG_M, per_axis
from controllers.platoon_errors import spacing_error

from ...core.component import Component
from ...core.errors import FMUError, ParameterError
from ...core.fmu import expand_parameters, fmu_variables, open_fmu, text_variables
from ...core.system import System, validate
from ...core.timegrid import whole_steps
from ...errors import CosimError
from ...vehicle import attitude
from ...vehicle.allocation import actuation_class, allocate, allocation_matrix, axis_weights
from ...vehicle.dynamics import InertiaOverride, VehicleDynamics
from ...vehicle.errors import URDFError
from ...vehicle.eta import AXES
from ..components import ControllerComponent, NetworkComponent, PlantComponent, ReferenceComponent
from ..components.fmu_catalogue import builtin_model_description
from ..errors import ScenarioError
from .description import describe_with_replacements, platoon_connections
from .model import LOG_BYTES_PER_UAV_POINT, Scenario


def _box_distance_range(center: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> tuple[float, float]:
    """Min and max of ``|center + d|`` over ``d`` in the box ``[lo, hi]`` (3,)."""
    a, b = center + lo, center + hi
    nearest = np.clip(0.0, a, b)
    farthest = np.where(np.abs(a) > np.abs(b), a, b)
    return float(np.linalg.norm(nearest)), float(np.linalg.norm(farthest))


def check_scenario(sc: Scenario) -> list[str]:
    """Every load-time problem: URDFs, Assumption 2, the funnel geometry of Remark 3, gain bounds (each
    check below names what it holds; the problems come in this order)."""
    where = str(sc.source) if sc.source else "scenario"
    try:
        p = sc.controller_params()
    except ParameterError as exc:
        return [f"{where}: [controller] {exc}"]
    problems, nominal_M = _vehicle_problems(sc, p, where)
    problems += _gain_problems(sc, p, nominal_M, where)
    problems += _rotor_problems(sc, where)
    problems += _check_fmus(sc, where)
    problems += integration_problems(sc, where)
    problems += _log_size_problems(sc, where)
    problems += _singularity_problems(sc, where)
    problems += _distance_problems(sc, where)  # Assumption 2, distances
    lower, upper = _initial_funnel(sc, p)
    problems += _initial_error_problems(sc, lower, upper, where)  # Assumption 2, errors
    problems += _remark3_problems(sc, lower, upper, where)
    return problems


def _vehicle_problems(sc: Scenario, p: ctl.ControllerParams, where: str) -> tuple[list[str], dict[Path, np.ndarray]]:
    """The URDFs (the plants' copies and the controllers' nominal copies), and each nominal ``M`` at
    ``eta_nominal`` for the gain bound."""
    problems: list[str] = []
    nominal_M: dict[Path, np.ndarray] = {}
    refused: set[Path] = set()  # a file's problems are listed once, under the first key that names it
    for paths, what in (
        (sc.vehicle_paths(), "platoon.vehicle"),
        (sc.vehicle_paths(nominal=True), "platoon.nominal_vehicle"),
    ):
        for path in dict.fromkeys(paths):
            try:
                dyn = VehicleDynamics(
                    path, InertiaOverride(sc.platoon.nominal_mass_scale) if what.endswith("nominal_vehicle") else None
                )
            except URDFError as exc:
                if Path(path).resolve() not in refused:
                    problems.append(f"{where}: {what}: {exc}")
                refused.add(Path(path).resolve())
                continue
            if what.endswith("nominal_vehicle"):
                nominal_M[path] = dyn.M(per_axis(p.eta_nominal, "eta_nominal"))
    return problems, nominal_M


def _gain_problems(sc: Scenario, p: ctl.ControllerParams, nominal_M: dict[Path, np.ndarray], where: str) -> list[str]:
    """The controllers' period on the macro grid, and the discrete-time gain bound of §7 at that period."""
    problems = []
    h_c = sc.controller_period()  # the step the controllers run at: their gains are checked against it
    if whole_steps(h_c, sc.run.h) is None:
        problems.append(
            f"{where}: [controller] period = {h_c:g} s is not a whole multiple of run.h = {sc.run.h:g} s "
            f"(it is {h_c / sc.run.h:.6g} macro steps)"
        )
    what_h = f"run.h = {sc.run.h}" if sc.controller.period is None else f"[controller] period = {h_c}"
    for path, M in nominal_M.items():
        for msg in ctl.gain_problems(p, M, h_c):
            problems.append(f"{where}: [controller] gains for {path.name} at {what_h}: {msg}")
    return problems


def _rotor_problems(sc: Scenario, where: str) -> list[str]:
    """With ``actuation = "rotors"``: each airframe has rotors, and they are fully actuated or a multirotor."""
    problems: list[str] = []
    if sc.plant.actuation != "rotors":
        return problems
    for path in dict.fromkeys(sc.vehicle_paths()):
        try:
            rotors = VehicleDynamics(path).airframe.rotors
        except URDFError:
            continue
        if not rotors:
            problems.append(
                f"{where}: plant.actuation = 'rotors' but {path.name} declares no rotors "
                "(<cosim_rotor>, "
                "gym-pybullet-drones <properties> or RotorS motor-model plugins)"
            )
            continue
        A = allocation_matrix(rotors)
        if actuation_class(A) == "none":
            problems.append(
                f"{where}: plant.actuation = 'rotors': the {len(rotors)} rotors of {path.name} span "
                f"a rank-{int(np.linalg.matrix_rank(A))} wrench space that is neither every wrench "
                "(a fully actuated airframe such as hex_tilted) nor a body-z thrust and three "
                "torques (a multirotor, flown through the attitude loop of docs/control-law.md "
                "§9): use such an airframe, or actuation = 'generalized'"
            )
    return problems


def _log_size_problems(sc: Scenario, where: str) -> list[str]:
    """The log's size, before any work: points x UAVs x bytes measured per UAV and point."""
    n = sc.platoon.count
    steps = round((sc.run.t_stop - sc.run.t_start) / sc.run.h)
    estimate = (steps // sc.log.log_every + 1) * (n * LOG_BYTES_PER_UAV_POINT + 200)
    if estimate <= sc.log.max_bytes:
        return []
    return [
        f"{where}: the log would take about {estimate / 2**30:.1f} GiB ({steps} steps, log.log_every = "
        f"{sc.log.log_every}, {n} UAVs), more than log.max_bytes = {sc.log.max_bytes / 2**30:.1f} GiB; "
        "log less often (log.log_every) or raise log.max_bytes"
    ]


def _singularity_problems(sc: Scenario, where: str) -> list[str]:
    """The Euler singularity: eta describes pitch in (-pi/2, pi/2); a UAV starting beyond (or within
    plant.singularity_margin of) +-pi/2 must cross the singularity to reach its place."""
    margin = sc.plant.singularity_margin
    return [
        f"{where}: UAV {i}: initial pitch theta = {theta:.4g} rad is not inside "
        f"(-pi/2 + {margin}, pi/2 - {margin}) (plant.singularity_margin): the ZYX Euler angles "
        "of eta are singular at +-pi/2"
        for i, theta in enumerate(sc.initial_eta()[:, 4], start=1)
        if not abs(theta) < math.pi / 2 - margin
    ]


def _distance_problems(sc: Scenario, where: str) -> list[str]:
    """Assumption 2, distances: neighbours start inside (kappa_a, kappa_c), and not all at one point."""
    problems = []
    n, eta0 = sc.platoon.count, sc.initial_eta()
    ka, kc = sc.network.safety_distance, sc.network.range
    if ka >= kc:
        problems.append(f"{where}: network.safety_distance = {ka} must be < network.range = {kc}")
    if n > 1 and np.allclose(eta0[:, :3], eta0[0, :3]):
        problems.append(
            f"{where}: the initial state (platoon.initial_eta / initial_spacing) puts all {n} UAVs at the same "
            f"point {eta0[0, :3].tolist()} "
            f"(the literal Table 1 state): neighbour distance 0 violates Assumption 2 (> safety_distance = {ka} m), "
            "and no funnel can hold delta_x(0) = -offset with collision avoidance; start them apart, "
            "e.g. initial_spacing = 1.5"
        )
    else:
        for i in range(1, n):
            d = float(np.linalg.norm(eta0[i, :3] - eta0[i - 1, :3]))
            if not ka < d < kc:
                problems.append(
                    f"{where}: UAV {i + 1} starts {d:.4g} m from UAV {i}: Assumption 2 needs "
                    f"{ka} < distance < {kc} (network.safety_distance, network.range)"
                )
    return problems


def _initial_funnel(sc: Scenario, p: ctl.ControllerParams) -> tuple[np.ndarray, np.ndarray]:
    """The enforced funnel at the start, ``(-H lambda1 rho(t_start), lambda1 rho(t_start))`` (6,) each
    (eqs. 6, 7), with the law's own arithmetic (:func:`controllers.funnel.funnel_at`)."""
    _, lower, upper = funnel.funnel_at(
        sc.run.t_start,
        per_axis(p.rho_0, "rho_0"),
        per_axis(p.rho_inf, "rho_inf"),
        per_axis(p.l, "l"),
        per_axis(p.lambda1, "lambda1"),
        per_axis(p.H, "H"),
    )
    return lower, upper


def _initial_error_problems(sc: Scenario, lower: np.ndarray, upper: np.ndarray, where: str) -> list[str]:
    """Assumption 2, errors: every UAV's initial spacing error inside its funnel."""
    problems = []
    eta0 = sc.initial_eta()
    ref_eta, _, _ = reference_path(sc)(sc.run.t_start)
    offsets = sc.offsets()
    for i in range(sc.platoon.count):
        pred = ref_eta if i == 0 else eta0[i - 1]
        # eq. 5, as the law's step makes it (and as _initial_funnel, above)
        delta = spacing_error(eta0[i], pred, offsets[i])
        for j in (j for j in range(6) if not lower[j] < delta[j] < upper[j]):
            problems.append(
                f"{where}: UAV {i + 1}: initial delta_{AXES[j]} = {delta[j]:.4g} is outside its funnel "
                f"({lower[j]:.4g}, {upper[j]:.4g}) = (-H lambda1 rho_0, lambda1 rho_0) (Assumption 2)"
            )
    return problems


def _remark3_problems(sc: Scenario, lower: np.ndarray, upper: np.ndarray, where: str) -> list[str]:
    """Remark 3: the funnel keeps neighbour distances inside (kappa_a, kappa_c) for all t."""
    problems: list[str] = []
    if sc.platoon.count <= 1:
        return problems
    ka, kc = sc.network.safety_distance, sc.network.range
    dmin, dmax = _box_distance_range(np.array(sc.platoon.offset[:3]), lower[:3], upper[:3])
    if dmin <= ka:
        problems.append(
            f"{where}: the funnel allows neighbour distance {dmin:.4g} m <= safety_distance {ka} m "
            "(Remark 3 needs H lambda1 rho_0 <= kappa* - kappa_a on the spacing axis)"
        )
    if dmax >= kc:
        problems.append(
            f"{where}: the funnel allows neighbour distance {dmax:.4g} m >= range {kc} m "
            "(Remark 3 needs lambda1 rho_0 <= kappa_c - kappa*)"
        )
    return problems


def vehicle_warnings(sc: Scenario) -> list[str]:
    """The warnings of every URDF the scenario flies (plants' and controllers' copies, each file once),
    as ``cosim vehicles`` prints them: a mesh that is missing or is not a mesh, what was ignored."""
    out: list[str] = []
    for path in dict.fromkeys(sc.vehicle_paths() + sc.vehicle_paths(nominal=True)):
        out += [f"{path}: {w}" for w in VehicleDynamics(path).airframe.warnings]
    return out


def scenario_warnings(sc: Scenario) -> list[str]:
    """What is allowed but likely to go wrong. With ``actuation = "rotors"``: the first command of each
    UAV (the law on the initial state, where the errors are largest) allocated to its rotors; a
    command they cannot realise saturates them (the paper's Remark 6)."""
    if sc.plant.actuation != "rotors" or check_scenario(sc):
        return []
    from controllers.law import Measurement

    out = master_warnings(sc)
    p = sc.controller_params()
    eta0, eta_dot0, offsets = sc.initial_eta(), sc.initial_eta_dot(), sc.offsets()
    ref, ref_dot, ref_ddot = reference_path(sc)(sc.run.t_start)
    cascade = sc.cascade_uavs()
    seen: set[Path] = set()
    for i, (path, nominal) in enumerate(zip(sc.vehicle_paths(), sc.vehicle_paths(nominal=True))):
        plant = VehicleDynamics(path, InertiaOverride(sc.plant.mass_scale))
        ctrl = ctl.PlatoonController(
            p,
            VehicleDynamics(nominal, InertiaOverride(sc.platoon.nominal_mass_scale)),
            sc.controller_period(),
            offsets[i],
        )
        pred = Measurement(ref, ref_dot, ref_ddot) if i == 0 else Measurement(eta0[i - 1], eta_dot0[i - 1], np.zeros(6))
        tau, _ = ctrl.step(sc.run.t_start, Measurement(eta0[i], eta_dot0[i], np.zeros(6)), pred, advance=False)
        rotors = plant.airframe.rotors
        J = plant.body_jacobian(eta0[i])
        A, f_max, weights = allocation_matrix(rotors), np.array([r.thrust_max for r in rotors]), None
        if i + 1 in cascade:  # through the attitude loop, as the run does
            a = sc.attitude
            J_in = ctrl.dynamics.M(np.zeros(6))[3:6, 3:6]
            tau = attitude.command(tau, eta0[i], eta_dot0[i], J_in, a.omega_n, a.damping, a.max_tilt).tau
            weights = axis_weights(A, f_max)
        res = allocate(A, np.linalg.solve(J.T, tau), f_max, weights=weights)
        if path not in seen:
            seen.add(path)
            out += disturbance_authority(sc, plant, A, f_max, weights)
            if i + 1 in cascade:
                out += position_zero_margin(p, plant)
        if not res.feasible:
            out.append(
                f"UAV {i + 1}: its first command |tau| = {np.linalg.norm(tau):.1f} exceeds what the rotors of "
                f"{path.name} can give (residual {res.residual:.2f}); they will saturate (Remark 6): a "
                "smaller initial error, smaller gains or a larger T asks for less"
            )
    return out


def master_warnings(sc: Scenario) -> list[str]:
    """The attitude cascade under the Jacobi master: every connection is one macro step late, so the attitude
    loop acts on the plant's state of the step before, a delay a stiff inner loop may not stand."""
    cascade = sc.cascade_uavs()
    if sc.run.master != "jacobi" or not cascade:
        return []
    return [
        f"run.master = 'jacobi' with the attitude cascade (UAVs {', '.join(map(str, cascade))}): each "
        f"connection is one macro step late, so the attitude loop (omega_n = {sc.attitude.omega_n:g} rad/s) "
        f"acts on the plant's state of the step before (h = {sc.run.h:g} s); the crazyflie scenario "
        "(60 rad/s) tumbles at 1.14 s so at h = 0.001 s and flies at 0.0005 s: use gauss-seidel, or a "
        "smaller run.h"
    ]


def position_zero_margin(p: ctl.ControllerParams, plant: VehicleDynamics) -> list[str]:
    """The funnel's rate at ``rho_inf`` on the position axes against the right-half-plane zero of a
    cascade whose centre of mass is above the root link origin the law measures (§9): past a third of
    it the position loop goes unstable as the funnel narrows (measured on quad_x: stable at 0.34 of
    the zero, unstable from 0.41)."""
    z = attitude.position_zero(plant.com)
    mu, H, lambda1, rho_inf = (per_axis(getattr(p, k), k)[:3] for k in ("mu", "H", "lambda1", "rho_inf"))
    rate = funnel.funnel_rate(mu, H, lambda1, rho_inf)
    if not np.isfinite(z) or rate.max() <= z / attitude.ZERO_MARGIN:
        return []
    fits = float(np.max(rho_inf * rate * attitude.ZERO_MARGIN / z))  # the rate is inverse in rho_inf
    return [
        f"{plant.airframe.path.name}: its centre of mass is {1e3 * plant.com[2]:.1f} mm above the root link origin "
        f"the law measures, so the cascade's position has a right-half-plane zero at sqrt(g / c) = {z:.0f} rad/s; "
        f"the funnel's rate at rho_inf, mu (1 + H) / (H lambda1 rho_inf) = {rate.max():.1f} 1/s, exceeds a third "
        f"of it: expect the position loop to go unstable as the funnel narrows (controller.rho_inf >= {fits:.3g} m "
        "on x, y, z fits)"
    ]


def disturbance_authority(
    sc: Scenario, plant: VehicleDynamics, A: np.ndarray, f_max: np.ndarray, weights: np.ndarray | None
) -> list[str]:
    """The disturbance's peak on each torque axis, at the vehicle's scale as the plant applies it,
    against the most torque the rotors give on that axis while they hold the hover thrust: beyond it
    no controller can reject the disturbance (a quadrotor's yaw torque is its rotors' drag, about
    k_m m g)."""
    from ...vehicle.plant import paper_disturbance

    pp = sc.plant
    if not pp.disturbance_scale:
        return []
    k = np.diag(plant.M(np.zeros(6))) / np.asarray(PAPER_DIAG_M) if pp.vehicle_scale else np.ones(6)
    ts = np.arange(sc.run.t_start, sc.run.t_stop, 0.005)
    peak = pp.disturbance_scale * k * np.max(np.abs([paper_disturbance(t) for t in ts]), axis=0)
    mg = plant.airframe.mass * 9.81
    out = []
    for j in (3, 4, 5):
        axis = AXES[j]
        w = np.zeros(6)
        w[2], w[j] = mg, 1e3 * peak[j] + 1.0  # far more than any rotor gives: the achieved is the limit
        cap = min(
            abs(allocate(A, s * w, f_max, weights=weights).wrench[j])
            for s in (np.array([1, 1, 1, 1, 1, 1]), np.array([1, 1, 1, -1, -1, -1]))
        )
        if peak[j] > cap:
            out.append(
                f"{plant.airframe.path.name}: the disturbance's peak torque about {axis}, {peak[j]:.3g} N m "
                "at the "
                f"vehicle's scale, exceeds the most its rotors give about that axis while holding hover "
                f"thrust, {cap:.3g} N m: no controller rejects it, expect saturation and breaches "
                f"(plant.disturbance_scale <= {pp.disturbance_scale * cap / peak[j]:.2g} is the rotors' "
                "limit with nothing left for the law: leave it a margin, about half of that)"
            )
    return out


#: RK4's stability limit on the negative real axis: a decay rate lambda is integrated stably while
#: lambda h <= 2.785 (the root of |1 - z + z^2/2 - z^3/6 + z^4/24| = 1)
RK4_LIMIT = 2.785


def integration_problems(sc: Scenario, where: str) -> list[str]:
    """The plants' fastest rate against RK4's stability limit, before anything runs: the drag's rate
    ``lambda_max(M^-1 (D_lin + 2 D_quad |eta_dot0|))`` at the initial state times the plant's step
    ``h / substeps``. Beyond the limit the first steps diverge (a 27 g Crazyflie under the paper
    UAV's angular drag: 3.6e3 1/s at h = 1 ms); the message says the substeps or ``h`` the drag
    needs. (A necessary condition only: the disturbance and the command at the vehicle's scale are
    not predicted here.)"""
    pp = sc.plant
    h = sc.run.h / pp.substeps
    D_lin, D_quad = np.asarray(pp.D_lin, dtype=float), np.asarray(pp.D_quad, dtype=float)
    worst: dict[Path, tuple[float, int]] = {}
    loaded: dict[Path, VehicleDynamics | None] = {}  # one model a file (the paper's five UAVs share one)
    for i, (path, eta0, v0) in enumerate(zip(sc.vehicle_paths(), sc.initial_eta(), sc.initial_eta_dot())):
        if path not in loaded:
            try:
                loaded[path] = VehicleDynamics(path, InertiaOverride(pp.mass_scale))
            except (URDFError, CosimError, ValueError):
                loaded[path] = None
        dyn = loaded[path]
        try:
            if dyn is None:
                continue  # reported by the URDF check
            M = dyn.M(eta0)
        except (URDFError, CosimError, ValueError):
            continue  # reported by the URDF check
        # the plant's own drag: the given one at the vehicle's scale (plant.vehicle_scale, as the plant does)
        k = np.diag(dyn.M(np.zeros(6))) / np.asarray(PAPER_DIAG_M) if pp.vehicle_scale else np.ones(6)
        D = k * (D_lin + 2 * D_quad * np.abs(v0))
        rate = float(np.max(np.real(np.linalg.eigvals(np.linalg.solve(M, np.diag(D))))))
        if rate > worst.get(path, (-1.0, 0))[0]:
            worst[path] = (rate, i + 1)
    out = []
    for path, (rate, uav) in worst.items():
        if rate * h > RK4_LIMIT:
            need = int(np.ceil(rate * sc.run.h / RK4_LIMIT))
            out.append(
                f"{where}: UAV {uav} ({path.name}): the plant's fastest rate {rate:.3g} 1/s (its drag over its "
                f"inertia) times its step run.h / plant.substeps = {h:g} s is {rate * h:.3g}, beyond RK4's "
                f"stability limit {RK4_LIMIT}: it would diverge in its first steps; the drag alone needs "
                "plant.substeps "
                f">= {need} or run.h <= {RK4_LIMIT / rate * pp.substeps:.3g} s, or D_lin and D_quad at this "
                "vehicle's own scale (the paper's are the 5 kg paper UAV's)"
            )
    return out


def reference_path(sc: Scenario):
    """The scenario's reference path ``eta_0(t)``."""
    return ReferenceComponent.path_of(sc.reference.model_dump())


def _check_fmus(sc: Scenario, where: str) -> list[str]:
    """Open every [[fmu]] (zip, FMI 2.0 CS), check its parameters and connections by name, against
    the platoon's declared variables (no component is built, no FMU is built or instantiated)."""
    if not sc.fmu:
        return []
    problems = []
    system = System()
    n = sc.platoon.count
    system.add(Component("reference", ReferenceComponent.declare()))
    system.add(Component("network", NetworkComponent.declare(n)))
    for i in range(1, n + 1):
        system.add(Component(f"plant_{i}", PlantComponent.declare()))
        system.add(Component(f"controller_{i}", ControllerComponent.declare()))
    system.connections.extend(platoon_connections(n))
    for f in sc.fmu:
        try:
            if f.path.startswith("builtin:"):  # read from its sources: a check builds nothing
                md = builtin_model_description(f.path.split(":", 1)[1], where=f"path = {f.path!r}")
                path = Path(f.path.split(":", 1)[1] + ".fmu")
            else:
                path = sc.fmu_path(f)
                _, md = open_fmu(path)
            variables, _ = fmu_variables(md, dict(f.parameters))
            expand_parameters(md, dict(f.parameters), f"{path.name} ({f.name})")
        except (FMUError, ScenarioError) as exc:
            problems.append(f"{where}: [[fmu]] {f.name}: {exc}")
            continue
        if f.replaces is None:
            stub = system.add(Component(f.name, variables))
            stub.text_variables = {n: sv.type for n, sv in text_variables(md).items()}
        try:
            for con in sc.fmu_connections(f):
                system.connect(*con)
        except ScenarioError as exc:
            problems.append(f"{where}: {exc}")
    problems += [f"{where}: [[fmu]] {p}" for p in validate(system)]
    if not problems and any(f.replaces is not None for f in sc.fmu):
        try:  # the variable maps, causalities and units against the FMUs (nothing is built)
            describe_with_replacements(sc)
        except (CosimError, FMUError) as exc:
            problems.append(f"{where}: {exc}")
    return problems

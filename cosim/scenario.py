"""Scenario files: one TOML file describes a whole run (architecture.md, Scenario files).

Parsed with ``tomllib``, validated with pydantic (unknown keys are errors, so a typo never passes
silently), then checked against the paper's assumptions (:func:`check_scenario`). A scenario file
is data only: nothing in it is ever executed.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import fields
from importlib import resources
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
import tomli_w
from pydantic import AfterValidator, BaseModel, ConfigDict, Field, ValidationError, model_validator

import controllers as ctl
import robots
from controllers.params import ParameterError

from .errors import ScenarioError, URDFError

DEFAULT_SCENARIO = "paper"


def _finite(v: list[float]) -> list[float]:
    if not all(math.isfinite(x) for x in v):
        raise ValueError("values must be finite")
    return v


Vec6 = Annotated[list[float], Field(min_length=6, max_length=6), AfterValidator(_finite)]
Finite = Annotated[float, Field(allow_inf_nan=False)]


class _Section(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class RunSection(_Section):
    name: str = "unnamed"
    description: str = ""
    t_start: Finite = 0.0
    t_stop: Finite = Field(30.0, gt=0)
    h: Finite = Field(0.001, gt=0, le=1.0)
    master: Literal["gauss-seidel", "jacobi"] = "gauss-seidel"
    backend: Literal["native", "fmu"] = "native"

    @model_validator(mode="after")
    def _grid(self) -> "RunSection":
        n = (self.t_stop - self.t_start) / self.h
        if n < 1 or abs(n - round(n)) > 1e-6:
            raise ValueError(f"t_stop - t_start = {self.t_stop - self.t_start} must be a positive multiple of h = {self.h}")
        return self


class ReferenceSection(_Section):
    kind: Literal["constant", "line", "circle"] = "constant"
    eta: Vec6 = [0.0] * 6
    velocity: Vec6 = [0.0] * 6
    center: Annotated[list[Finite], Field(min_length=2, max_length=2)] = [0.0, 0.0]
    radius: Finite = Field(1.0, gt=0)
    speed: Finite = 0.0


class PlatoonSection(_Section):
    count: int = Field(5, ge=1, le=1000)
    vehicle: str | list[str] = "paper_uav"  # shipped name or URDF path (relative to the scenario)
    nominal_vehicle: str | list[str] | None = None  # the controllers' copy; default: same as vehicle
    nominal_mass_scale: Finite = Field(1.0, gt=0)  # mismatch of the controllers' copy
    offset: Vec6 = [2.0, 0.0, 0.0, 0.0, 0.0, 0.0]  # kappa_{i,i-1} for i >= 2 (kappa_{1,0} = 0)
    initial_eta: list[Vec6] | None = None  # (count, 6)
    initial_spacing: Finite | None = None  # or: UAV i at x = initial_spacing (i - 1), rest zero
    initial_eta_dot: list[Vec6] | None = None

    @model_validator(mode="after")
    def _initial(self) -> "PlatoonSection":
        if (self.initial_eta is None) == (self.initial_spacing is None):
            raise ValueError("give exactly one of initial_eta (a list of count 6-vectors) or initial_spacing [m]")
        for key in ("initial_eta", "initial_eta_dot"):
            v = getattr(self, key)
            if v is not None and len(v) != self.count:
                raise ValueError(f"{key} has {len(v)} rows, count = {self.count}")
        for key in ("vehicle", "nominal_vehicle"):
            v = getattr(self, key)
            if isinstance(v, list) and len(v) not in (1, self.count):
                raise ValueError(f"{key} lists {len(v)} vehicles: give one, or count = {self.count}")
        return self


class PlantSection(_Section):
    D_lin: Vec6 = [1.0, 1.0, 1.0, 0.05, 0.05, 0.05]
    D_quad: Vec6 = [0.5, 0.5, 0.5, 0.02, 0.02, 0.02]
    disturbance_scale: Finite = Field(1.0, ge=0)
    substeps: int = Field(1, ge=1, le=1000)
    actuation: Literal["generalized", "rotors"] = "generalized"
    mass_scale: Finite = Field(1.0, gt=0)


class NetworkSection(_Section):
    range: Finite = Field(10.0, gt=0)  # kappa_c [m]
    safety_distance: Finite = Field(0.05, gt=0)  # kappa_a [m]
    latency_steps: int = Field(0, ge=0, le=100000)
    loss_probability: Finite = Field(0.0, ge=0, lt=1)
    seed: int = 0


class LogSection(_Section):
    log_every: int = Field(10, ge=1)
    scene_every: int = Field(100, ge=1)


FMU_NAME = r"^[A-Za-z_][A-Za-z0-9_]*$"
ScalarValue = bool | int | float | str | list[float]


class FmuSection(_Section):
    """An external FMI 2.0 co-simulation FMU in the loop, connected to our variables by name."""

    name: str = Field(pattern=FMU_NAME)
    path: str  # .fmu path (relative to the scenario file) or "builtin:Gust"
    sampled: bool = False  # outputs after doStep(t, h) computed from inputs at t (stepped first)
    parameters: dict[str, ScalarValue] = {}
    # [from, to] pairs: "gust.force[1]" -> "plant_*.tau_ext[1]" (* runs over the UAVs)
    connect: list[Annotated[list[str], Field(min_length=2, max_length=2)]] = []


class Scenario(_Section):
    run: RunSection = RunSection()
    reference: ReferenceSection = ReferenceSection()
    platoon: PlatoonSection = PlatoonSection(initial_spacing=1.5)
    controller: dict[str, Any] = {"preset": "ppc_pt"}
    plant: PlantSection = PlantSection()
    network: NetworkSection = NetworkSection()
    log: LogSection = LogSection()
    fmu: list[FmuSection] = []

    # --- resolved views (not fields) ----------------------------------------------------------------
    source: Path | None = None  # the file it came from (for relative paths and attachments)

    @model_validator(mode="after")
    def _controller(self) -> "Scenario":
        try:
            self.controller_params()  # raises with the parameter's name
        except ValueError as exc:
            raise ValueError(f"[controller] {exc}") from None
        return self

    def controller_params(self, preset: str | None = None) -> ctl.ControllerParams:
        table = dict(self.controller)
        name = preset or table.pop("preset", "ppc_pt")
        table.pop("preset", None)
        known = {f.name for f in fields(ctl.ControllerParams)}
        unknown = sorted(set(table) - known)
        if unknown:
            raise ValueError(f"unknown key(s) {unknown}; allowed: preset, {', '.join(sorted(known))}")
        return ctl.preset(name, **table)

    @model_validator(mode="after")
    def _fmu_names(self) -> "Scenario":
        ours = {"reference", "network"} | {f"{k}_{i}" for k in ("plant", "controller")
                                           for i in range(1, self.platoon.count + 1)}
        seen = set()
        for f in self.fmu:
            if f.name in ours or f.name in seen:
                raise ValueError(f"[[fmu]] name {f.name!r} is already taken (names in use: reference, network, "
                                 f"plant_i, controller_i and the other FMUs)")
            seen.add(f.name)
        return self

    def fmu_path(self, f: FmuSection) -> Path:
        if f.path.startswith("builtin:"):
            from fmus.build import DEFAULT_DIR, build_all

            name = f.path.split(":", 1)[1]
            built = build_all(DEFAULT_DIR, log=lambda m: None)
            if name not in built:
                raise ScenarioError(f"[[fmu]] {f.name}: path = {f.path!r}: no builtin FMU {name!r} "
                                    f"(builtin: {', '.join(sorted(built))})")
            return built[name]
        p = Path(f.path)
        if not p.is_absolute() and self.source is not None:
            p = Path(self.source).parent / p
        return p

    def fmu_connections(self, f: FmuSection) -> list[tuple[str, str, str, str]]:
        """``(src, src_var, dst, dst_var)`` with ``*`` expanded over the UAVs ``1..count``."""
        out = []
        for a, b in f.connect:
            for side in (a, b):
                if "." not in side:
                    raise ScenarioError(f"[[fmu]] {f.name}: connect entry {side!r}: expected component.variable")
            idx = range(1, self.platoon.count + 1) if "*" in a or "*" in b else [None]
            for i in idx:
                sa, sb = (x.replace("*", str(i)) if i is not None else x for x in (a, b))
                (ca, va), (cb, vb) = sa.split(".", 1), sb.split(".", 1)
                out.append((ca, va, cb, vb))
        return out

    @property
    def preset(self) -> str:
        return str(self.controller.get("preset", "ppc_pt"))

    def _names(self, key: str) -> list[str]:
        v = getattr(self.platoon, key)
        if v is None:
            return self._names("vehicle")
        names = [v] if isinstance(v, str) else list(v)
        return names * self.platoon.count if len(names) == 1 else names

    def vehicle_paths(self, nominal: bool = False) -> list[Path]:
        """URDF path of each UAV's plant (or, ``nominal``, of its controller's copy)."""
        return [self._urdf(n) for n in self._names("nominal_vehicle" if nominal else "vehicle")]

    def _urdf(self, name: str) -> Path:
        if name.endswith(".urdf") or "/" in name:
            p = Path(name)
            if not p.is_absolute() and self.source is not None:
                p = self.source.parent / p
            return p
        try:
            return robots.path(name)
        except FileNotFoundError as exc:
            raise ScenarioError(f"platoon.vehicle = {name!r}: {exc}") from None

    def initial_eta(self) -> np.ndarray:
        """(count, 6)."""
        p = self.platoon
        if p.initial_eta is not None:
            return np.array(p.initial_eta, dtype=float)
        eta = np.zeros((p.count, 6))
        eta[:, 0] = p.initial_spacing * np.arange(p.count)
        return eta

    def initial_eta_dot(self) -> np.ndarray:
        p = self.platoon
        return np.zeros((p.count, 6)) if p.initial_eta_dot is None else np.array(p.initial_eta_dot, dtype=float)

    def offsets(self) -> np.ndarray:
        """``kappa_{i,i-1}`` (count, 6): zero for UAV 1 (it follows the reference itself)."""
        off = np.tile(np.array(self.platoon.offset, dtype=float), (self.platoon.count, 1))
        off[0] = 0.0
        return off

    def to_toml(self) -> str:
        data = self.model_dump(exclude={"source"}, exclude_none=True)
        return tomli_w.dumps(data)


# --- loading ------------------------------------------------------------------------------------
def shipped_scenarios() -> dict[str, Path]:
    base = resources.files("cosim.scenarios")
    return {Path(p.name).stem: Path(str(p)) for p in base.iterdir() if p.name.endswith(".toml")}


def resolve_path(name: str | Path | None) -> Path:
    """A file path, or the name of a shipped scenario (``paper``)."""
    if name is None:
        name = DEFAULT_SCENARIO
    p = Path(name)
    if p.is_file():
        return p
    shipped = shipped_scenarios()
    if str(name) in shipped:
        return shipped[str(name)]
    raise ScenarioError(f"{name}: no such file, and not a shipped scenario ({', '.join(sorted(shipped))})")


def _parse_value(text: str) -> Any:
    """A ``--set`` value as TOML (numbers, booleans, arrays, quoted strings), else a plain string."""
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text


def apply_overrides(raw: dict, overrides: list[str], source: str = "--set") -> dict:
    for item in overrides:
        if "=" not in item:
            raise ScenarioError(f"{source} {item!r}: expected key=value, e.g. controller.T=15")
        key, value = item.split("=", 1)
        parts = key.strip().split(".")
        if len(parts) < 2 or not all(parts):
            raise ScenarioError(f"{source} {item!r}: the key must be section.name, e.g. run.t_stop")
        node = raw
        for part in parts[:-1]:
            node = node.setdefault(part, {})
            if not isinstance(node, dict):
                raise ScenarioError(f"{source} {item!r}: {part!r} is not a table")
        node[parts[-1]] = _parse_value(value.strip())
    return raw


def _format_errors(path: Path | str, exc: ValidationError) -> str:
    lines = []
    for e in exc.errors():
        loc = ".".join(str(x) for x in e["loc"])
        msg = e["msg"].removeprefix("Value error, ")
        if not loc:
            lines.append(msg)
        elif e["type"] == "extra_forbidden":
            lines.append(f"unknown key {loc!r} (check the spelling; see the shipped paper scenario for all keys)")
        elif e["type"] == "missing":
            lines.append(f"key {loc!r} is required")
        else:
            inp = e.get("input")
            shown = f" = {inp!r}" if not isinstance(inp, dict) and len(repr(inp)) < 120 else ""
            lines.append(f"key {loc!r}{shown}: {msg}")
    return f"{path}: " + ("\n  ".join(lines) if len(lines) == 1 else "\n  " + "\n  ".join(lines))


def load_scenario(name: str | Path | None = None, overrides: list[str] | None = None,
                  preset: str | None = None) -> Scenario:
    """Read, override and validate a scenario. Raises :class:`ScenarioError` naming file and key."""
    path = resolve_path(name)
    try:
        raw = tomllib.loads(path.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{path}: not valid TOML: {exc}") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ScenarioError(f"{path}: cannot read: {exc}") from None
    apply_overrides(raw, list(overrides or []))
    if preset is not None:
        raw.setdefault("controller", {})["preset"] = preset
    try:
        return Scenario.model_validate({**raw, "source": path.resolve()})
    except ValidationError as exc:
        raise ScenarioError(_format_errors(path, exc)) from None
    except ParameterError as exc:
        raise ScenarioError(f"{path}: [controller] {exc}") from None


# --- semantic checks ---------------------------------------------------------------------------------
def _box_distance_range(center: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> tuple[float, float]:
    """Min and max of ``|center + d|`` over ``d`` in the box ``[lo, hi]`` (3,)."""
    a, b = center + lo, center + hi
    nearest = np.clip(0.0, a, b)
    farthest = np.where(np.abs(a) > np.abs(b), a, b)
    return float(np.linalg.norm(nearest)), float(np.linalg.norm(farthest))


def check_scenario(sc: Scenario) -> list[str]:
    """Every load-time problem: URDFs, Assumption 2, the funnel geometry of Remark 3, gain bounds."""
    from controllers import funnel
    from controllers.params import per_axis

    from .dynamics import InertiaOverride, VehicleDynamics

    where = str(sc.source) if sc.source else "scenario"
    problems: list[str] = []
    n = sc.platoon.count
    try:
        p = sc.controller_params()
    except (ParameterError, ValueError) as exc:
        return [f"{where}: [controller] {exc}"]

    # URDFs (plant copies and the controllers' nominal copies) and the gain bound of §7
    nominal_M: dict[Path, np.ndarray] = {}
    for paths, what in ((sc.vehicle_paths(), "platoon.vehicle"), (sc.vehicle_paths(nominal=True), "platoon.nominal_vehicle")):
        for path in dict.fromkeys(paths):
            try:
                dyn = VehicleDynamics(path, InertiaOverride(sc.platoon.nominal_mass_scale)
                                      if what.endswith("nominal_vehicle") else None)
            except URDFError as exc:
                problems.append(f"{where}: {what}: {exc}")
                continue
            if what.endswith("nominal_vehicle"):
                nominal_M[path] = dyn.M(per_axis(p.eta_nominal, "eta_nominal"))
    for path, M in nominal_M.items():
        for msg in ctl.gain_problems(p, M, sc.run.h):
            problems.append(f"{where}: [controller] gains for {path.name} at run.h = {sc.run.h}: {msg}")
    if sc.plant.actuation == "rotors":
        for path in dict.fromkeys(sc.vehicle_paths()):
            try:
                if not VehicleDynamics(path).airframe.rotors:
                    problems.append(f"{where}: plant.actuation = 'rotors' but {path.name} declares no <cosim_rotor>")
            except URDFError:
                pass

    problems += _check_fmus(sc, where)

    # Assumption 2: neighbour distances inside (kappa_a, kappa_c), initial errors inside the funnel
    eta0 = sc.initial_eta()
    ka, kc = sc.network.safety_distance, sc.network.range
    if ka >= kc:
        problems.append(f"{where}: network.safety_distance = {ka} must be < network.range = {kc}")
    if n > 1 and np.allclose(eta0[:, :3], eta0[0, :3]):
        problems.append(
            f"{where}: the initial state (platoon.initial_eta / initial_spacing) puts all {n} UAVs at the same point {eta0[0, :3].tolist()} "
            f"(the literal Table 1 state): neighbour distance 0 violates Assumption 2 (> safety_distance = {ka} m), "
            "and no funnel can hold delta_x(0) = -offset with collision avoidance; start them apart, "
            "e.g. initial_spacing = 1.5"
        )
    else:
        for i in range(1, n):
            d = float(np.linalg.norm(eta0[i, :3] - eta0[i - 1, :3]))
            if not ka < d < kc:
                problems.append(f"{where}: UAV {i + 1} starts {d:.4g} m from UAV {i}: Assumption 2 needs "
                                f"{ka} < distance < {kc} (network.safety_distance, network.range)")
    lam, H = per_axis(p.lambda1, "lambda1"), per_axis(p.H, "H")
    rho0, _, _ = funnel.rho(sc.run.t_start, per_axis(p.rho_0, "rho_0"), per_axis(p.rho_inf, "rho_inf"),
                            per_axis(p.l, "l"))
    lower, upper = funnel.bounds(rho0, lam, H)
    ref_eta, _, _ = _reference(sc)(sc.run.t_start)
    offsets = sc.offsets()
    from controllers.platoon_errors import wrap_angle

    names = ("x", "y", "z", "phi", "theta", "psi")
    for i in range(n):
        pred = ref_eta if i == 0 else eta0[i - 1]
        delta = eta0[i] - pred - offsets[i]
        delta[3:] = wrap_angle(delta[3:])
        bad = [j for j in range(6) if not lower[j] < delta[j] < upper[j]]
        for j in bad:
            problems.append(f"{where}: UAV {i + 1}: initial delta_{names[j]} = {delta[j]:.4g} is outside its funnel "
                            f"({lower[j]:.4g}, {upper[j]:.4g}) = (-H lambda1 rho_0, lambda1 rho_0) (Assumption 2)")

    # Remark 3: the funnel keeps neighbour distances inside (kappa_a, kappa_c) for all t
    if n > 1:
        dmin, dmax = _box_distance_range(np.array(sc.platoon.offset[:3]), lower[:3], upper[:3])
        if dmin <= ka:
            problems.append(f"{where}: the funnel allows neighbour distance {dmin:.4g} m <= safety_distance {ka} m "
                            "(Remark 3 needs H lambda1 rho_0 <= kappa* - kappa_a on the spacing axis)")
        if dmax >= kc:
            problems.append(f"{where}: the funnel allows neighbour distance {dmax:.4g} m >= range {kc} m "
                            "(Remark 3 needs lambda1 rho_0 <= kappa_c - kappa*)")
    return problems


def _reference(sc: Scenario):
    from .components.reference import ReferencePath

    r = sc.reference
    return ReferencePath(r.kind, tuple(r.eta), tuple(r.velocity), (r.center[0], r.center[1]), r.radius, r.speed)


def _check_fmus(sc: Scenario, where: str) -> list[str]:
    """Open every [[fmu]] (zip, FMI 2.0 CS), check its parameters and connections by name."""
    if not sc.fmu:
        return []
    from .component import Component, System, validate
    from .components import ControllerComponent, NetworkComponent, PlantComponent, ReferenceComponent
    from .errors import FMUError
    from .fmu import FmuComponent, fmu_variables, open_fmu

    problems = []
    system = System()
    n = sc.platoon.count
    system.add(Component("reference", ReferenceComponent.declare()))
    system.add(Component("network", NetworkComponent.declare(n)))
    for i in range(1, n + 1):
        system.add(Component(f"plant_{i}", PlantComponent.declare()))
        system.add(Component(f"controller_{i}", ControllerComponent.declare()))
    from .platoon import wire

    wire(system, n)
    for f in sc.fmu:
        try:
            path = sc.fmu_path(f)
            unzip, md = open_fmu(path)
            variables, _ = fmu_variables(md)
            FmuComponent(f.name, path, dict(f.parameters))  # resolves the parameter names
        except (FMUError, ScenarioError) as exc:
            problems.append(f"{where}: [[fmu]] {f.name}: {exc}")
            continue
        system.add(Component(f.name, variables))
        try:
            for con in sc.fmu_connections(f):
                system.connect(*con)
        except ScenarioError as exc:
            problems.append(f"{where}: {exc}")
    problems += [f"{where}: [[fmu]] {p}" for p in validate(system)]
    return problems

"""Scenario files: one TOML file describes a whole run (docs/architecture.md, "Scenario files").

Parsed with ``tomllib``, validated with pydantic (unknown keys are errors, types are strict, so a
typo or a string where a number belongs never passes silently), then checked against the paper's
assumptions (:mod:`cosim.platoon.scenario.checks`). A scenario file is data only: nothing in it is ever
executed, and loading or checking it writes no file.

The ``[reference]``, ``[plant]``, ``[network]`` and ``[controller]`` sections are generated from the
components' own parameter declarations (:func:`section_model`): a parameter added to a component
class is a scenario key with the same default, bounds and message.
"""

from __future__ import annotations

import math
import tomllib
from importlib import resources
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any, Literal

import numpy as np
import tomli_w
from pydantic import (
    AfterValidator,
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Field,
    ValidationError,
    create_model,
    model_validator,
)

import robots
from controllers.params import DEFAULT_PRESET, ControllerParams

from ...core.errors import CosimError, ParameterError
from ...core.system import Master
from ...core.timegrid import whole_steps
from ...core.variables import Param
from ...vehicle.eta import Axis
from ..components import AttitudeComponent, ControllerComponent, NetworkComponent, PlantComponent, ReferenceComponent
from ..components.controller import controller_params as _law_params
from ..errors import ScenarioError
from .backends import RunBackend

DEFAULT_SCENARIO = "paper"
#: largest number of macro steps a run may take unless ``run.max_steps`` raises it
MAX_STEPS = 10_000_000


def _finite(v: list[float]) -> list[float]:
    if not all(math.isfinite(x) for x in v):
        raise ValueError("values must be finite")
    return v


Vec6 = Annotated[list[float], Field(min_length=6, max_length=6), AfterValidator(_finite)]
Finite = Annotated[float, Field(allow_inf_nan=False)]


class _Section(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, strict=True)


def _validator(p: Param, optional: bool):
    def check(v: Any) -> Any:
        if v is None and optional:
            return None
        try:
            return p.check(v)
        except ParameterError as exc:
            raise ValueError(str(exc).removeprefix(f"{p.name} = {v!r}: ")) from None

    return check


class ComponentSection(_Section):
    """A section made at run time from a component's :class:`Param` declarations (:func:`section_model`)."""

    if TYPE_CHECKING:  # its keys are known at run time only: to the type checker each is Any

        def __init__(self, **values: Any) -> None: ...

        def __getattr__(self, name: str) -> Any: ...


def section_model(
    name: str, params: tuple[Param, ...], *, optional: bool = False, exclude: tuple[str, ...] = (), **extra: Any
) -> type[ComponentSection]:
    """A strict pydantic model of a scenario section from component parameter declarations.

    Every value is checked by the declaration's own :meth:`Param.check` (one rule, one message);
    ``optional`` makes every key default to ``None`` ("not given": the component's default or,
    for the controller, the preset's). ``extra`` adds section-only fields (pydantic style).
    """
    fields: dict[str, Any] = {}
    for p in params:
        if p.name in exclude:
            continue
        ann = Annotated[Any, BeforeValidator(_validator(p, optional)), Field(description=p.description)]
        fields[p.name] = (ann, None if optional else p.default)
    fields.update(extra)
    return create_model(name, __base__=ComponentSection, **fields)


class RunSection(_Section):
    name: str = Field("unnamed", pattern=r"^[A-Za-z0-9][A-Za-z0-9_.-]{0,99}$")  # a file name, never a path
    description: str = ""
    t_start: Finite = 0.0
    t_stop: Finite = Field(30.0, gt=0)
    h: Finite = Field(0.001, gt=0, le=1.0)
    master: Master = "gauss-seidel"
    backend: RunBackend = "native"
    max_steps: int = Field(MAX_STEPS, ge=1)  # a guard against h = 1e-9 over 30 s; raise it on purpose

    @model_validator(mode="after")
    def _grid(self) -> "RunSection":
        if not self.t_stop > self.t_start:
            raise ValueError(f"t_stop = {self.t_stop} must be > t_start = {self.t_start}")
        n = (self.t_stop - self.t_start) / self.h
        if n > self.max_steps or not math.isfinite(n):  # before round(): 1e308 / h is inf
            raise ValueError(
                f"(t_stop - t_start) / h = {n:.4g} macro steps is more than max_steps = {self.max_steps}; "
                "raise run.max_steps if you mean it"
            )
        if whole_steps(self.t_stop - self.t_start, self.h) is None:
            raise ValueError(
                f"t_stop - t_start = {self.t_stop - self.t_start} must be a positive multiple of h = {self.h}"
            )
        return self


class PlatoonSection(_Section):
    count: int = Field(5, ge=1, le=1000)
    vehicle: str | list[str] = "paper_uav"  # shipped name or URDF path (relative to the scenario)
    nominal_vehicle: str | list[str] | None = None  # the controllers' copy; default: same as vehicle
    nominal_mass_scale: Finite = Field(1.0, gt=0)  # mismatch of the controllers' copy
    #: folders where package:// meshes are looked up first (relative to the scenario file), then the
    #: folders of ROS_PACKAGE_PATH and AMENT_PREFIX_PATH; the scene only
    mesh_path: list[str] = []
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


#: measured: a paper log holds about 800 bytes per UAV and logged point (zstd), plus the links
LOG_BYTES_PER_UAV_POINT = 800


class LogSection(_Section):
    log_every: int = Field(10, ge=1)
    scene_every: int = Field(100, ge=1)
    max_bytes: int = Field(2 * 2**30, ge=1)  # refuse a run whose log would be larger; raise it on purpose


FMU_NAME = r"^[A-Za-z_][A-Za-z0-9_]*$"
ScalarValue = bool | int | float | str | list[float]


class FmuSection(_Section):
    """An external FMI 2.0 co-simulation FMU in the loop: added and connected to our variables by
    name, or standing in for components of the platoon (``replaces``)."""

    name: str = Field(pattern=FMU_NAME)
    path: str  # .fmu path (relative to the scenario file) or "builtin:Gust"
    # outputs after doStep(t, h) computed from inputs at t (stepped first); a replacement defaults to
    # the replaced component's (controllers and the network are sampled, plants are not)
    sampled: bool | None = None
    parameters: dict[str, ScalarValue] = {}
    # [from, to] pairs: "gust.force[1]" -> "plant_*.tau_ext[1]" (* runs over the UAVs)
    connect: list[Annotated[list[str], Field(min_length=2, max_length=2)]] = []
    # components this FMU takes the place of: "controller_3", "controller_*", ["plant_2", "plant_4"], "network"
    replaces: str | list[str] | None = None
    # FMU variable (or parameter) -> ours: {"u[1]" = "tau[1]"} or whole vectors {"u" = "tau"}; equal names map
    # by themselves
    map: dict[str, str] = {}
    # the replaced component's parameter values go to the FMU's parameters of the same (mapped) name
    inherit_parameters: bool = True

    def targets(self, n: int) -> list[str]:
        """The replaced components' names, ``*`` expanded over the UAVs ``1..n``."""
        given = [] if self.replaces is None else [self.replaces] if isinstance(self.replaces, str) else self.replaces
        out: list[str] = []
        for r in given:
            names = [r.replace("*", str(i)) for i in range(1, n + 1)] if r.endswith("_*") else [r]
            out += [x for x in names if x not in out]
        return out


class FaultSection(_Section):
    """A fault injected into the run: a link forced down, a loss burst, or an actuator axis that
    gives only ``scale`` of its command (0: failed), each over ``[start, stop)``."""

    kind: Literal["link_down", "loss_burst", "actuator"]
    start: Finite = Field(ge=0)
    stop: Finite
    uav: int | None = Field(None, ge=1)  # link_down, actuator
    axis: Axis | None = None  # actuator
    scale: Finite = Field(0.0, ge=0)  # actuator
    probability: Finite = Field(0.5, ge=0, le=1)  # loss_burst

    @model_validator(mode="after")
    def _fields(self) -> "FaultSection":
        if not self.stop > self.start:
            raise ValueError(f"stop = {self.stop} must be > start = {self.start}")
        if self.kind in ("link_down", "actuator") and self.uav is None:
            raise ValueError(f"a {self.kind} fault needs uav (1..count)")
        if self.kind == "actuator" and self.axis is None:
            raise ValueError("an actuator fault needs axis (x, y, z, phi, theta, psi)")
        return self


if TYPE_CHECKING:
    # made at run time from the components' declarations: to the type checker, ComponentSections
    ReferenceSection = ComponentSection
    ControllerSection = ComponentSection
    PlantSection = ComponentSection
    AttitudeSection = ComponentSection
    NetworkSection = ComponentSection
else:
    #: [reference]: the reference trajectory component
    ReferenceSection = section_model("ReferenceSection", ReferenceComponent.params)
    #: [controller]: the preset and any law parameter (not given: the preset's value)
    #: and ``period``: the controllers' own step, a whole multiple of run.h (none: every macro step); the
    #: law's discrete-time gain bounds are checked against it
    ControllerSection = section_model(
        "ControllerSection",
        ControllerComponent.params,
        optional=True,
        exclude=("vehicle", "nominal_mass_scale", "h", "offset", "axes"),
        period=(Finite | None, Field(None, gt=0, le=1.0)),
    )
    #: [plant]: the plant component's parameters but the per-UAV ones ([platoon] sets those)
    PlantSection = section_model(
        "PlantSection",
        PlantComponent.params,
        exclude=(  # the faults are [[faults]]
            "vehicle",
            "mesh_path",
            "eta0",
            "eta_dot0",
            "fault_axis",
            "fault_scale",
            "fault_start",
            "fault_stop",
        ),
    )
    #: [attitude]: the cascade's attitude loop (an under-actuated vehicle flown through its rotors)
    AttitudeSection = section_model(
        "AttitudeSection", AttitudeComponent.params, exclude=("vehicle", "nominal_mass_scale", "h")
    )
    #: [network]: the network component's parameters and the safety distance kappa_a of the checks
    NetworkSection = section_model(
        "NetworkSection",
        NetworkComponent.params,
        exclude=("fault_uav", "fault_start", "fault_stop", "burst_probability", "burst_start", "burst_stop"),
        safety_distance=(Finite, Field(0.05, gt=0)),
    )


class Scenario(_Section):
    run: RunSection = RunSection()
    reference: ReferenceSection = ReferenceSection()
    platoon: PlatoonSection = PlatoonSection(initial_spacing=1.5)
    controller: ControllerSection = ControllerSection(preset=DEFAULT_PRESET)
    plant: PlantSection = PlantSection()
    network: NetworkSection = NetworkSection()
    attitude: AttitudeSection = AttitudeSection()
    log: LogSection = LogSection()
    fmu: list[FmuSection] = []
    faults: list[FaultSection] = []

    # --- resolved views (not fields) ----------------------------------------------------------------
    source: Path | None = Field(None, strict=False)  # the file it came from (relative paths, attachments)

    @model_validator(mode="after")
    def _controller(self) -> "Scenario":
        try:
            self.controller_params()  # cross-field rules of the law (rho_0 >= rho_inf, ...)
        except ParameterError as exc:
            raise ValueError(f"[controller] {exc}") from None
        return self

    def controller_given(self) -> dict[str, Any]:
        """The ``[controller]`` law keys the scenario gives (``preset`` included when given)."""
        return self.controller.model_dump(exclude_none=True, exclude={"period"})

    def controller_period(self) -> float:
        """The controllers' step: ``[controller] period``, else the macro step."""
        return self.run.h if self.controller.period is None else float(self.controller.period)

    def controller_params(self, preset: str | None = None) -> ControllerParams:
        given = self.controller_given()
        given["preset"] = preset or given.get("preset", DEFAULT_PRESET)
        given["h"] = self.controller_period()
        return _law_params(ControllerComponent.resolve(given))

    @model_validator(mode="after")
    def _faults(self) -> "Scenario":
        seen: dict[tuple, int] = {}
        for k, f in enumerate(self.faults):
            if f.uav is not None and f.uav > self.platoon.count:
                raise ValueError(f"[[faults]] {k + 1}: uav = {f.uav}, the platoon has {self.platoon.count} UAVs")
            key = (f.kind, f.uav if f.kind == "actuator" else None)
            if key in seen:  # each component carries one fault of a kind
                raise ValueError(
                    f"[[faults]] {k + 1}: a second {f.kind} fault"
                    + (f" for UAV {f.uav}" if f.uav else "")
                    + f" (entry {seen[key] + 1} is the first); one of each is supported"
                )
            seen[key] = k
        return self

    @model_validator(mode="after")
    def _fmu_names(self) -> "Scenario":
        n = self.platoon.count
        ours = ["reference", "network"] + [f"{k}_{i}" for k in ("controller", "plant") for i in range(1, n + 1)]
        cascade = self.cascade_uavs()
        ours += [f"attitude_{i}" for i in cascade]
        seen = set()
        replaced: dict[str, str] = {}
        for f in self.fmu:
            if f.name in ours or f.name in seen:
                raise ValueError(
                    f"[[fmu]] name {f.name!r} is already taken (names in use: reference, network, "
                    f"plant_i, controller_i and the other FMUs)"
                )
            seen.add(f.name)
            if f.replaces is not None and not f.targets(n):
                raise ValueError(f"[[fmu]] {f.name}: replaces = {f.replaces!r} names no component")
            for r in f.targets(n):
                if r not in ours:
                    raise ValueError(
                        f"[[fmu]] {f.name}: replaces {r!r}: unknown component (the platoon has "
                        f"reference, network, controller_1..{n}, plant_1..{n}"
                        + (f", attitude_{', attitude_'.join(map(str, cascade))}" if cascade else "")
                        + "; _* for every UAV)"
                    )
                if r in replaced:
                    raise ValueError(
                        f"[[fmu]] {f.name}: replaces {r!r}, which [[fmu]] {replaced[r]} already "
                        "replaces (one FMU per component)"
                    )
                replaced[r] = f.name
            if f.replaces is None and (f.map or not f.inherit_parameters):
                raise ValueError(f"[[fmu]] {f.name}: map and inherit_parameters apply only with replaces")
        for k, fault in enumerate(self.faults):
            target = {"actuator": f"plant_{fault.uav}"}.get(fault.kind, "network")
            if target in replaced:
                raise ValueError(
                    f"[[faults]] {k + 1}: a {fault.kind} fault acts inside {target}, which "
                    f"[[fmu]] {replaced[target]} replaces (its FMU knows no faults)"
                )
        return self

    def replacements(self) -> dict[str, FmuSection]:
        """Replaced component name -> the [[fmu]] that takes its place."""
        return {r: f for f in self.fmu for r in f.targets(self.platoon.count)}

    def fmu_path(self, f: FmuSection) -> Path:
        """The FMU file of an ``[[fmu]]`` entry, relative to the scenario file. A ``builtin:NAME`` entry
        has none here: the builder makes it when a run needs it (loading a scenario builds nothing)."""
        if f.path.startswith("builtin:"):
            raise ScenarioError(f"[[fmu]] {f.name}: path = {f.path!r} is a builtin FMU, built by the run, not a file")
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
        return str(self.controller.preset or DEFAULT_PRESET)

    def _names(self, key: str) -> list[str]:
        v = getattr(self.platoon, key)
        if v is None:
            return self._names("vehicle")
        names = [v] if isinstance(v, str) else list(v)
        return names * self.platoon.count if len(names) == 1 else names

    def vehicle_names(self, nominal: bool = False) -> list[str]:
        """Each UAV's vehicle as a component parameter: a shipped name, or an absolute URDF path."""
        out = []
        for name in self._names("nominal_vehicle" if nominal else "vehicle"):
            if name.endswith(".urdf") or "/" in name:
                out.append(str(self._urdf(name).resolve()))
            else:
                self._urdf(name)  # an unknown shipped name is an error here
                out.append(name)
        return out

    def cascade_uavs(self) -> list[int]:
        """The UAVs (1-based) flown through the cascade: ``plant.actuation = "rotors"`` on a vehicle whose
        rotors give a body-z thrust and three torques but not a 6-DoF force (a quadrotor)."""
        if self.plant.actuation != "rotors":
            return []
        from ...vehicle.allocation import actuation_class, allocation_matrix
        from ...vehicle.urdf import load_airframe

        out, seen = [], {}
        for i, path in enumerate(self.vehicle_paths(), start=1):
            if path not in seen:
                try:
                    rotors = load_airframe(path).rotors
                    seen[path] = bool(rotors) and actuation_class(allocation_matrix(rotors)) == "thrust_torque"
                except CosimError:
                    seen[path] = False  # reported by the checks
            if seen[path]:
                out.append(i)
        return out

    def mesh_folders(self) -> list[Path]:
        """``platoon.mesh_path`` as absolute folders (relative ones against the scenario file)."""
        base = self.source.parent if self.source is not None else Path.cwd()
        return [(base / p).resolve() for p in self.platoon.mesh_path]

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
        assert p.initial_spacing is not None  # PlatoonSection's check: exactly one of the two is given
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
    base = resources.files("cosim.platoon.scenarios")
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


#: keys of which a scenario gives exactly one; setting one with --set drops the other
ALTERNATIVES = (("platoon.initial_eta", "platoon.initial_spacing"), ("platoon.initial_spacing", "platoon.initial_eta"))


#: keys naming URDF files: a relative path given on the command line is relative to the working directory
VEHICLE_KEYS = ("platoon.vehicle", "platoon.nominal_vehicle")
#: keys naming folders, likewise
FOLDER_KEYS = ("platoon.mesh_path",)


def _cwd_paths(value: Any) -> Any:
    """A vehicle path (or list of them) from ``--set`` made absolute against the working directory,
    where such a file exists there (a shipped name stays a name)."""
    if isinstance(value, list):
        return [_cwd_paths(v) for v in value]
    if isinstance(value, str) and (value.endswith(".urdf") or "/" in value) and not Path(value).is_absolute():
        p = Path.cwd() / value
        return str(p) if p.is_file() else value
    return value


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
        parsed = _parse_value(value.strip())
        if source == "--set" and key.strip() in VEHICLE_KEYS:
            parsed = _cwd_paths(parsed)
        elif source == "--set" and key.strip() in FOLDER_KEYS:  # one folder or a list of them
            parsed = [
                str(Path.cwd() / v) if isinstance(v, str) else v
                for v in (parsed if isinstance(parsed, list) else [parsed])
            ]
        node[parts[-1]] = parsed
        # an override replaces the alternative it conflicts with
        for a, b in ALTERNATIVES:
            if parts == a.split("."):
                node.pop(b.split(".")[-1], None)
    return raw


def _known_keys(loc: tuple) -> list[str]:
    """The keys a scenario allows where ``loc`` (a validation error's location) points: the fields of
    the section (or the top level) above its last part; empty where that is not a model."""
    model: Any = Scenario
    for part in loc[:-1]:
        if isinstance(part, int):
            continue  # an [[fmu]] or [[faults]] entry: the list's item model
        field = getattr(model, "model_fields", {}).get(part)
        if field is None:
            return []
        ann = field.annotation
        args = [a for a in getattr(ann, "__args__", ()) if isinstance(a, type) and issubclass(a, BaseModel)]
        model = args[0] if args else ann
        if not (isinstance(model, type) and issubclass(model, BaseModel)):
            return []
    return [k for k in getattr(model, "model_fields", {}) if k != "source"]


def did_you_mean(key: str, known: list[str]) -> str:
    """`` (did you mean 'x'?)`` for the nearest known key (a case-insensitive match first), or ""."""
    import difflib

    same = [k for k in known if k.lower() == key.lower()]
    near = same or difflib.get_close_matches(key, known, n=1, cutoff=0.6)
    return f" (did you mean {near[0]!r}?)" if near else ""


def _format_errors(path: Path | str, exc: ValidationError, overrides: list[str] | None = None) -> str:
    """One line per problem, under the file's name, or under the ``--set`` option that caused it."""
    lines, from_set = [], []
    for e in exc.errors():
        loc = ".".join(str(x) for x in e["loc"])
        msg = e["msg"].removeprefix("Value error, ")
        if not loc:
            lines.append(msg)
        elif e["type"] == "extra_forbidden":
            hint = did_you_mean(str(e["loc"][-1]), _known_keys(tuple(e["loc"])))
            hint = hint or " (check the spelling; see the shipped paper scenario for all keys)"
            lines.append(f"unknown key {loc!r}{hint}")
        elif e["type"] == "missing":
            lines.append(f"key {loc!r} is required")
        else:
            inp = e.get("input")
            shown = f" = {inp!r}" if not isinstance(inp, dict) and len(repr(inp)) < 120 else ""
            lines.append(f"key {loc!r}{shown}: {msg}")
        given = [o for o in overrides or [] if loc and (o.split("=", 1)[0].strip() + ".").startswith(loc + ".")]
        from_set.append(given[0] if given else None)
    if lines and all(from_set):  # every problem is an option's: name the options, not the file
        return "\n".join(f"--set {o}: {line}" for o, line in zip(from_set, lines))
    return f"{path}: " + ("\n  ".join(lines) if len(lines) == 1 else "\n  " + "\n  ".join(lines))


def load_scenario(
    name: str | Path | None = None, overrides: list[str] | None = None, preset: str | None = None
) -> Scenario:
    """Read, override and validate a scenario. Raises :class:`ScenarioError` naming file and key."""
    path = resolve_path(name)
    try:
        raw = tomllib.loads(path.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{path}: not valid TOML: {exc}") from None
    except RecursionError:
        raise ScenarioError(f"{path}: not a scenario: tables nested too deep for TOML's parser") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ScenarioError(f"{path}: cannot read: {exc}") from None
    apply_overrides(raw, list(overrides or []))
    if preset is not None:
        raw.setdefault("controller", {})["preset"] = preset
    try:
        return Scenario.model_validate({**raw, "source": path.resolve()})
    except RecursionError:
        raise ScenarioError(f"{path}: values nested too deep") from None
    except ValidationError as exc:
        raise ScenarioError(_format_errors(path, exc, list(overrides or []))) from None
    except ParameterError as exc:
        raise ScenarioError(f"{path}: {exc}") from None

"""Reading SSP 1.0 packages as the standard and the engines write them.

:func:`read_ssp` gives a :class:`~cosim.core.system.SystemDescription` of any package: ours (whose
annotations give back the kinds, structure and master we wrote) and other tools' (OSP libcosim's,
Ecos's, OMSimulator's). It reads

* components (FMUs) with inline parameter sets, external ``.ssv`` parameter sets (with ``prefix``)
  and ``.ssm`` parameter mappings, on components and on systems;
* connections with ``ssc:LinearTransformation``, ``ssc:BooleanMappingTransformation`` and
  ``ssc:IntegerMappingTransformation``, and connector units converted where the two ends' SSP units
  differ (same base-unit exponents; ``factor`` and ``offset``);
* nested ``ssd:System`` elements, flattened through their system connectors (component names
  become ``system.component``); a system connector that only feeds (an input or parameter of the
  top system, or of a nested one that nothing inside its parent feeds) carries the value the
  system's parameter bindings give it to every input and parameter it reaches, as OMSimulator
  does (a package that gives it none is refused, naming it); the top system's outputs are the
  package's outputs, named in :attr:`SspPackage.outputs` by the component output they are;
* OSP's annotations (``osp:StepSizeHint``, ``osp:FixedStepAlgorithm``) in OSP's namespace and in
  the one our earlier exports used.

Anything else it cannot run (signal dictionaries, enumeration mappings, a component that is not
an FMU) is refused at load naming the package, the element and what is supported.
"""

from __future__ import annotations

import math
import shutil
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping, cast, overload

from .errors import FMUError, SSPError
from .fmu import fmu_variables, open_fmu, safe_extract
from .ssp import ANNOTATION, NS, OSP_URIS
from .system import MASTERS, ComponentSpec, Connection, Master, SystemDescription, Transform, group_connections
from .variables import choices_in, vector_index

NS_SSM = "http://ssp-standard.org/SSP1/SystemStructureParameterMapping"
NS_R = {**NS, "ssm": NS_SSM}


@dataclass
class SspPackage:
    """A read SSP: its description, the extracted FMU of each component, and its other resources."""

    description: SystemDescription
    fmus: dict[str, Path]  # component name -> FMU file inside the extracted folder
    folder: Path
    resources: dict[str, bytes]  # resources/ files that are not FMUs (e.g. scenario.toml)
    notes: list[str] = field(default_factory=list)  # what was read in a way worth saying
    #: the top system's output connectors: name -> "component.variable" that each one is
    outputs: dict[str, str] = field(default_factory=dict)

    def cleanup(self) -> None:
        shutil.rmtree(self.folder, ignore_errors=True)


def _tag(el: ET.Element) -> str:
    uri, _, local = el.tag[1:].partition("}") if el.tag.startswith("{") else ("", "", el.tag)
    prefix = next((p for p, u in NS_R.items() if u == uri), uri)
    return f"{prefix}:{local}"


def _osp(el: ET.Element, query: str) -> ET.Element | None:
    """``el.find(query)`` with ``osp:`` in any of :data:`OSP_URIS`."""
    for uri in OSP_URIS:
        found = el.find(query, {**NS, "osp": uri})
        if found is not None:
            return found
    return None


@overload
def _float_attr(path: Path, el: ET.Element, name: str, default: float) -> float: ...
@overload
def _float_attr(path: Path, el: ET.Element, name: str, default: None = None) -> float | None: ...
def _float_attr(path: Path, el: ET.Element, name: str, default: float | None = None) -> float | None:
    text = el.get(name)
    if text is None:
        return default
    try:
        return float(text)
    except ValueError:
        raise SSPError(f"{path}: {_tag(el)} {name}={text!r} is not a number") from None


def _value(path: Path, where: str, p: ET.Element) -> Any:
    for tag, conv in (
        ("Real", float),
        ("Integer", int),
        ("Boolean", lambda s: s.strip().lower() in ("true", "1")),
        ("String", str),
        ("Enumeration", str),
    ):
        el = p.find(f"ssv:{tag}", NS)
        if el is not None:
            try:
                return conv(el.get("value", ""))
            except (TypeError, ValueError):
                raise SSPError(
                    f"{path}: {where}: parameter {p.get('name')!r}: value {el.get('value')!r} is not a valid {tag}"
                ) from None
    raise SSPError(
        f"{path}: {where}: parameter {p.get('name')!r}: no ssv:Real/Integer/Boolean/String/Enumeration value"
    )


def _group_parameters(scalars: dict[str, Any]) -> dict[str, Any]:
    """``{"eta0[1]": a, .., "eta0[6]": f} -> {"eta0": (a, .., f)}``; scalars stay."""
    out: dict[str, Any] = {}
    vec: dict[str, dict[int, Any]] = {}
    for name, v in scalars.items():
        base, idx = vector_index(name)
        if idx is None:
            out[name] = v
        else:
            vec.setdefault(base, {})[idx] = v
    for base, entries in vec.items():
        n = max(entries) + 1
        if sorted(entries) == list(range(n)) and all(
            isinstance(x, (int, float)) and not isinstance(x, bool) for x in entries.values()
        ):
            out[base] = tuple(float(entries[j]) for j in range(n))
        else:
            out.update({f"{base}[{j + 1}]": v for j, v in entries.items()})
    return out


class _Reader:
    def __init__(self, path: Path, folder: Path):
        self.path, self.folder = path, folder
        self.notes: list[str] = []
        self.units: dict[str, tuple[tuple[int, ...], float, float]] = {}

    # --- files inside the package -------------------------------------------------------------------
    def _file(self, source: str, where: str) -> Path:
        f = (self.folder / source).resolve()
        if not f.is_relative_to(self.folder.resolve()):
            raise SSPError(f"{self.path}: {where}: source {source!r} points outside the package")
        if not f.is_file():
            raise SSPError(f"{self.path}: {where}: source {source!r} is not in the package")
        return f

    def _xml(self, source: str, where: str) -> ET.Element:
        try:
            return ET.parse(self._file(source, where)).getroot()
        except ET.ParseError as exc:
            raise SSPError(f"{self.path}: {where}: {source} is not XML: {exc}") from None

    # --- parameters -------------------------------------------------------------------------------
    def bindings(self, el: ET.Element, where: str) -> dict[str, Any]:
        """Every parameter value the element's ``ssd:ParameterBindings`` give, by (mapped) name."""
        out: dict[str, Any] = {}
        for b in el.findall("ssd:ParameterBindings/ssd:ParameterBinding", NS):
            source = b.get("source")
            if source is not None:
                if b.get("type", "application/x-ssp-parameter-set") != "application/x-ssp-parameter-set":
                    raise SSPError(
                        f"{self.path}: {where}: ssd:ParameterBinding type {b.get('type')!r}: supported: "
                        "application/x-ssp-parameter-set (.ssv)"
                    )
                pset = self._xml(source, where)
            else:
                found = b.find("ssd:ParameterValues/ssv:ParameterSet", NS)
                if found is None:
                    continue
                pset = found
            values = {
                p.get("name", ""): _value(self.path, where, p) for p in pset.findall("ssv:Parameters/ssv:Parameter", NS)
            }
            prefix = b.get("prefix", "")
            if prefix:  # as libcosim: only the names under the prefix, the prefix stripped
                values = {k[len(prefix) :]: v for k, v in values.items() if k.startswith(prefix)}
            out.update(self._mapped(b, values, where))
        return out

    def _mapped(self, binding: ET.Element, values: dict[str, Any], where: str) -> dict[str, Any]:
        m = binding.find("ssd:ParameterMapping", NS)
        if m is None:
            return values
        src = m.get("source")
        mapping = self._xml(src, where) if src else m.find("ssm:ParameterMapping", NS_R)
        if mapping is None:
            raise SSPError(
                f"{self.path}: {where}: ssd:ParameterMapping has neither a source nor an inline ssm:ParameterMapping"
            )
        out = dict(values)
        for e in mapping.findall("ssm:MappingEntry", NS_R):
            s, t = e.get("source", ""), e.get("target", "")
            if s not in values:
                continue
            v = out.pop(s)
            tr = self._transform(e, f"{where}: ssm:MappingEntry {s!r} -> {t!r}")
            if tr is not None:
                v = tr.scalar(v)
            out[t] = v
        return out

    # --- transformations and units -----------------------------------------------------------------
    def _transform(self, el: ET.Element, where: str) -> Transform | None:
        found = [c for c in el if _tag(c).startswith("ssc:") and _tag(c).endswith("Transformation")]
        if not found:
            return None
        t = found[0]
        kind = _tag(t)
        if kind == "ssc:LinearTransformation":
            return Transform(_float_attr(self.path, t, "factor", 1.0), _float_attr(self.path, t, "offset", 0.0))
        if kind in ("ssc:BooleanMappingTransformation", "ssc:IntegerMappingTransformation"):
            conv = (lambda s: 1.0 if s.strip().lower() in ("true", "1") else 0.0) if "Boolean" in kind else float
            try:
                pairs = tuple(
                    (conv(m.get("source", "")), conv(m.get("target", ""))) for m in t.findall("ssc:MapEntry", NS)
                )
            except (TypeError, ValueError):
                raise SSPError(f"{self.path}: {where}: {kind}: a MapEntry's source or target is not a value") from None
            return Transform(mapping=pairs)
        raise SSPError(
            f"{self.path}: {where}: {kind} is not supported (supported: ssc:LinearTransformation, "
            "ssc:BooleanMappingTransformation, ssc:IntegerMappingTransformation)"
        )

    def read_units(self, root: ET.Element) -> None:
        for u in root.findall("ssd:Units/ssc:Unit", NS):
            b = u.find("ssc:BaseUnit", NS)
            if b is None:
                continue
            exps = tuple(int(b.get(k, "0")) for k in ("kg", "m", "s", "A", "K", "mol", "cd", "rad"))
            self.units[u.get("name", "")] = (
                exps,
                _float_attr(self.path, b, "factor", 1.0),
                _float_attr(self.path, b, "offset", 0.0),
            )

    def unit_transform(self, a: str | None, b: str | None, where: str) -> Transform | None:
        """The conversion from unit ``a`` to unit ``b`` (None where they agree or one is not given)."""
        if not a or not b or a == b:
            return None
        if a not in self.units or b not in self.units:
            missing = [u for u in (a, b) if u not in self.units]
            raise SSPError(
                f"{self.path}: {where}: unit {missing[0]!r} is not defined in ssd:Units "
                "(needed to convert between the two ends)"
            )
        (ea, fa, oa), (eb, fb, ob) = self.units[a], self.units[b]
        if ea != eb:
            raise SSPError(f"{self.path}: {where}: unit {a!r} cannot be converted to {b!r} (other base units)")
        # x_b = (x_a fa + oa - ob) / fb
        return Transform(fa / fb, (oa - ob) / fb)


def read_ssp(path: Path | str, experiment: Mapping[str, float] | None = None) -> SspPackage:
    """Read an ``.ssp`` into a :class:`SystemDescription`; its FMUs stay extracted until ``cleanup``.
    ``experiment`` (``t_start``, ``t_stop``, ``h``) overrides the package's DefaultExperiment, or
    gives what it lacks."""
    path = Path(path)
    try:
        folder = safe_extract(path, kind="SSP package", required="SystemStructure.ssd")
    except FMUError as exc:
        raise SSPError(str(exc)) from None
    try:
        return _read(path, folder, dict(experiment or {}))
    except BaseException:
        shutil.rmtree(folder, ignore_errors=True)
        raise


@dataclass
class _End:
    element: str  # a component's or a system's full name ("" for the top system)
    connector: str


def _read(path: Path, folder: Path, experiment: dict[str, float]) -> SspPackage:
    try:
        root = ET.parse(folder / "SystemStructure.ssd").getroot()
    except ET.ParseError as exc:
        raise SSPError(f"{path}: SystemStructure.ssd is not XML: {exc}") from None
    sys_el = root.find("ssd:System", NS)
    if sys_el is None:
        raise SSPError(f"{path}: SystemStructure.ssd has no ssd:System")
    r = _Reader(path, folder)
    r.read_units(root)
    fmus: dict[str, Path] = {}
    sizes: dict[tuple[str, str], int] = {}
    units: dict[tuple[str, str], str] = {}  # (element, connector) -> its SSP unit
    systems: set[str] = {""}
    edges: list[tuple[_End, _End, Transform | None, str]] = []
    ports = _Ports()
    pending: list[dict[str, Any]] = []  # the components, made specs once the system connectors' values are known
    flags: dict[str, ET.Element] = {}  # our annotation of each component, by full name

    def walk(el: ET.Element, prefix: str, inherited: dict[str, Any]) -> None:
        here = prefix.rstrip(".")
        where_sys = f"system {here!r}" if here else "the top system"
        # a system's bindings name "component.parameter" (its own and its subsystems')
        params = {**inherited, **{prefix + k: v for k, v in r.bindings(el, where_sys).items()}}
        for f in el.findall(
            f"ssd:Annotations/ssc:Annotation[@type='{ANNOTATION}']/cosim:Components/cosim:Component", NS
        ):
            flags[prefix + f.get("name", "")] = f
        for c in el.findall("ssd:Connectors/ssd:Connector", NS):
            cname = c.get("name", "")
            u = next((t.get("unit") for t in c if _tag(t) == "ssc:Real" and t.get("unit")), None)
            if u:
                units[(here, cname)] = u
            ports.kinds[(here, cname)] = c.get("kind", "")
            if prefix + cname in params:  # a system's binding of its own connector: the value it carries
                ports.values[(here, cname)] = params[prefix + cname]
        elements = el.find("ssd:Elements", NS)
        for child in elements if elements is not None else []:
            kind = _tag(child)
            name = child.get("name")
            if not name:
                raise SSPError(f"{path}: {where_sys}: an {kind} needs a name")
            full = prefix + name
            if kind == "ssd:System":
                systems.add(full)
                walk(child, full + ".", params)
            elif kind == "ssd:Component":
                component(child, full, params)
            elif kind == "ssd:SignalDictionaryReference":
                raise SSPError(
                    f"{path}: {where_sys}: ssd:SignalDictionaryReference {name!r}: signal dictionaries "
                    "are not supported (connect the components directly)"
                )
            else:
                raise SSPError(
                    f"{path}: {where_sys}: element {kind} {name!r} is not supported (ssd:Component with "
                    "an FMU, ssd:System)"
                )
        if el.find("ssd:SignalDictionaries", NS) is not None:
            raise SSPError(
                f"{path}: {where_sys}: ssd:SignalDictionaries are not supported (connect the components directly)"
            )
        for c in el.findall("ssd:Connections/ssd:Connection", NS):
            sc, ec = c.get("startConnector"), c.get("endConnector")
            if not sc or not ec:
                raise SSPError(
                    f"{path}: an ssd:Connection needs startConnector and endConnector (got {dict(c.attrib)})"
                )
            se, ee = c.get("startElement"), c.get("endElement")
            a = _End(prefix + se if se else here, sc)
            b = _End(prefix + ee if ee else here, ec)
            edges.append(
                (
                    a,
                    b,
                    r._transform(c, f"connection {a.element}.{sc} -> {b.element}.{ec}"),
                    f"{a.element or '(system)'}.{sc} -> {b.element or '(system)'}.{ec}",
                )
            )

    def component(el: ET.Element, name: str, params: dict[str, Any]) -> None:
        source = el.get("source")
        if not source:
            raise SSPError(f"{path}: an ssd:Component needs both name and source attributes")
        ctype = el.get("type", "application/x-fmu-sharedlibrary")
        if ctype != "application/x-fmu-sharedlibrary":
            raise SSPError(
                f"{path}: component {name!r}: type {ctype!r} is not supported (application/x-fmu-sharedlibrary: an FMU)"
            )
        fmu = r._file(source, f"component {name!r}")
        scalars = {
            **{k[len(name) + 1 :]: v for k, v in params.items() if k.startswith(name + ".")},
            **r.bindings(el, f"component {name!r}"),
        }
        # ours: on the system by name (since OMSimulator refuses a component's annotations), or on the component
        flag = flags.get(name, el.find(f"ssd:Annotations/ssc:Annotation[@type='{ANNOTATION}']/cosim:Component", NS))
        kind, sampled, structure = "fmu", False, {}
        if flag is not None:
            kind = flag.get("kind", "fmu")
            sampled = flag.get("sampled") == "true"
            for k, v in flag.attrib.items():
                if k not in ("name", "kind", "sampled"):
                    if not v.isdigit():
                        raise SSPError(f"{path}: component {name!r}: structure {k}={v!r} is not an integer")
                    structure[k] = int(v)
        try:
            _, md = open_fmu(fmu, label=f"{path}:{source}")
        except FMUError as exc:
            raise SSPError(f"{path}: component {name!r}: {exc}") from None
        for var in fmu_variables(md)[0]:
            sizes[(name, var.name)] = var.size
        for sv in md.modelVariables:
            ports.causality[(name, sv.name)] = sv.causality
        for c in el.findall("ssd:Connectors/ssd:Connector", NS):
            u = next((t.get("unit") for t in c if _tag(t) == "ssc:Real" and t.get("unit")), None)
            if u:
                units[(name, c.get("name", ""))] = u
        fmus[name] = fmu
        hint = _osp(el, "ssd:Annotations/ssc:Annotation[@type='com.opensimulationplatform']/osp:StepSizeHint")
        period = _float_attr(path, hint, "value") if hint is not None else None
        if period is not None and not (period > 0 and math.isfinite(period)):
            raise SSPError(f"{path}: component {name!r}: osp:StepSizeHint value={period!r} must be > 0")
        pending.append(
            dict(
                name=name,
                kind=kind,
                scalars=scalars,
                structure=structure,
                fmu=fmu,
                md=md,
                sampled=sampled,
                period=period,
            )
        )

    def spec(c: dict[str, Any]) -> ComponentSpec:
        name, md, scalars = c["name"], c["md"], c["scalars"]
        scalars.update({var: v for (comp, var), v in ports.reached.items() if comp == name})
        for sv in md.modelVariables:  # a choice travels as its index: back to its name
            choices = choices_in(sv.description) if sv.type == "Integer" else None
            value = scalars.get(sv.name)
            if choices is not None and isinstance(value, int) and 0 <= value < len(choices):
                scalars[sv.name] = choices[value]
        # an initial value of an input is the input's start (an input no connection feeds), not a parameter
        inputs = {sv.name for sv in md.modelVariables if sv.causality == "input"}
        starts = {k: float(v) for k, v in scalars.items() if k in inputs and not isinstance(v, str)}
        params_ = {k: v for k, v in scalars.items() if k not in starts}
        return ComponentSpec(
            name,
            c["kind"],
            _group_parameters(params_),
            c["structure"],
            None if c["kind"] != "fmu" else str(c["fmu"]),
            c["sampled"],
            c["period"],
            input_starts=starts,
        )

    walk(sys_el, "", {})
    connections = _flatten(path, r, edges, set(fmus), systems, units, ports)
    specs = [spec(c) for c in pending]
    exp = root.find("ssd:DefaultExperiment", NS)
    t0: float = 0.0
    t1: float | None = None
    h: float | None = None
    master: Master = "jacobi"  # an engine's fixed-step master is Jacobi
    if exp is not None:
        t0 = _float_attr(path, exp, "startTime", 0.0)
        t1 = _float_attr(path, exp, "stopTime")
        fs = _osp(exp, "ssd:Annotations/ssc:Annotation/osp:Algorithm/osp:FixedStepAlgorithm")
        h = _float_attr(path, fs, "baseStepSize") if fs is not None else None
        ours = exp.find(f"ssd:Annotations/ssc:Annotation[@type='{ANNOTATION}']/cosim:Experiment", NS)
        if ours is not None and ours.get("master") in MASTERS:
            master = cast(Master, ours.get("master"))
    t0, t1, h = experiment.get("t_start", t0), experiment.get("t_stop", t1), experiment.get("h", h)
    for key, v in (("startTime", t0), ("stopTime", t1), ("baseStepSize", h)):
        if v is not None and not math.isfinite(v):
            raise SSPError(
                f"{path}: the experiment's {key} = {v!r} is not a finite time; give a finite one "
                "(or --set run.t_stop=..., run.h=...)"
            )
    missing = [k for k, v in (("run.t_stop", t1), ("run.h", h)) if v is None]
    if missing:
        raise SSPError(
            f"{path}: the package gives no {' and no '.join(missing)} (its ssd:DefaultExperiment "
            f"{'has no stopTime' if t1 is None else ''}{' and ' if t1 is None and h is None else ''}"
            f"{'has no osp:FixedStepAlgorithm baseStepSize' if h is None else ''}); give "
            + " ".join(f"--set {k}=..." for k in missing)
        )
    assert t1 is not None and h is not None  # missing is empty
    if t1 <= t0:
        raise SSPError(f"{path}: t_stop = {t1:g} s is not after the start time {t0:g} s")
    plain = [c for c in connections if c.transform is None]
    desc = SystemDescription(
        root.get("name", path.stem),
        tuple(specs),
        tuple(group_connections(plain, sizes)) + tuple(c for c in connections if c.transform),
        t0,
        t1,
        h,
        master,
        sys_el.get("description", ""),
    )
    res = {}
    res_dir = folder / "resources"
    if res_dir.is_dir():
        for f in res_dir.iterdir():
            if f.is_file() and f.suffix != ".fmu":
                res[f.name] = f.read_bytes()
    return SspPackage(desc, fmus, folder, res, r.notes, ports.outputs)


@dataclass
class _Ports:
    """The system connectors: what each is, the value a system's bindings give it, and what they wire."""

    kinds: dict[tuple[str, str], str] = field(default_factory=dict)  # (system, connector) -> ssd kind
    values: dict[tuple[str, str], Any] = field(default_factory=dict)  # (system, connector) -> bound value
    causality: dict[tuple[str, str], str] = field(default_factory=dict)  # (component, variable) -> causality
    reached: dict[tuple[str, str], Any] = field(default_factory=dict)  # (component, variable) -> value it gets
    outputs: dict[str, str] = field(default_factory=dict)  # top output connector -> "component.variable"


def _flatten(
    path: Path,
    r: _Reader,
    edges,
    components: set[str],
    systems: set[str],
    units: dict[tuple[str, str], str],
    ports: _Ports,
) -> list[Connection]:
    """Component-to-component connections: each edge from a component output followed through system
    connectors to component inputs, transformations composed along the way, then units converted.
    A system connector that only feeds carries its bound value to what it reaches (``ports.reached``);
    one that ends at the top system's output is a package output (``ports.outputs``)."""
    for a, b, _, text in edges:
        for end in (a, b):
            if end.element not in components and end.element not in systems:
                raise SSPError(f"{path}: connection {text}: no element {end.element!r}")
    out_of: dict[tuple[str, str], list] = {}
    for e in edges:
        out_of.setdefault((e[0].element, e[0].connector), []).append(e)
    fed = {(b.element, b.connector) for _, b, _, _ in edges}
    result: list[Connection] = []
    dead_ends: list[str] = []

    def name(end: _End) -> str:
        return f"{end.element or '(top system)'}.{end.connector}"

    def follow(start: _End, end: _End, tr: Transform | None, text: str, seen: frozenset) -> None:
        if end.element in components:
            where = f"connection {name(start)} -> {end.element}.{end.connector}"
            u = r.unit_transform(
                units.get((start.element, start.connector)), units.get((end.element, end.connector)), where
            )
            if start.element in components:
                result.append(
                    Connection(start.element, start.connector, end.element, end.connector, Transform.compose(tr, u))
                )
            else:
                reach(start, end, Transform.compose(tr, u))
            return
        key = (end.element, end.connector)
        if key in seen:
            raise SSPError(f"{path}: connection {text}: the system connectors form a loop")
        nxt = out_of.get(key, [])
        if not nxt:
            if end.element == "" and ports.kinds.get(key) == "output" and start.element in components:
                ports.outputs[end.connector] = f"{start.element}.{start.connector}"
            else:
                dead_ends.append(name(end))
        for _, b, t2, text2 in nxt:
            follow(start, b, Transform.compose(tr, t2), text2, seen | {key})

    def reach(source: _End, end: _End, tr: Transform | None) -> None:
        """A system connector's value at a component's input or parameter."""
        key = (source.element, source.connector)
        target = f"{end.element}.{end.connector}"
        causality = ports.causality.get((end.element, end.connector))
        if causality not in ("input", "parameter"):
            raise SSPError(
                f"{path}: system connector {name(source)} is connected to {target}, which is "
                f"{'not a variable of that FMU' if causality is None else 'its ' + causality}: a system "
                "connector's value can reach an input or a parameter"
            )
        if key not in ports.values:
            raise SSPError(
                f"{path}: system connector {name(source)} ({ports.kinds.get(key) or 'no kind'}) feeds {target} "
                "but nothing gives it a value: nothing inside the package feeds it and no ssd:ParameterBinding "
                f"of {'the top system' if not source.element else 'system ' + repr(source.element)} names it "
                "(give it a value there, or connect it)"
            )
        v = ports.values[key]
        ports.reached[(end.element, end.connector)] = (
            tr.scalar(v) if tr is not None and isinstance(v, (int, float)) and not isinstance(v, bool) else v
        )

    for a, b, tr, text in edges:
        if a.element in components or (a.element, a.connector) not in fed:
            follow(a, b, tr, text, frozenset())
    if dead_ends:
        r.notes.append(
            "connections to system connectors that lead to no component and are no output of the top "
            f"system carry nothing: {', '.join(sorted(set(dead_ends)))}"
        )
    return result

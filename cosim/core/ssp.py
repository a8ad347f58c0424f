"""SSP 1.0 (System Structure and Parameterization, Modelica Association): the file form of a
:class:`~cosim.core.system.SystemDescription`.

:func:`write_ssp` serialises a description whose components are FMUs: ``SystemStructure.ssd``
(components, connectors, connections, inline parameter values, a default experiment with the
macro step as OSP's ``FixedStepAlgorithm`` annotation) and the FMUs under ``resources/``, zipped.
Each component's kind, structure and sampling, and the master, travel in our own annotations,
so :func:`read_ssp` gives back the same description (vectors regrouped from their scalars).
Other engines ignore those annotations.
"""

from __future__ import annotations

import math
import shutil
import xml.etree.ElementTree as ET
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Mapping

from .errors import FMUError, SSPError
from .fmu import expand_parameters, fmu_variables, open_fmu, safe_extract
from .outputs import AtomicFile
from .system import MASTERS, ComponentSpec, Connection, SystemDescription, group_connections
from .variables import choices_in, scalar_names, vector_index

NS = {
    "ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
    "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
    "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
    "osp": "https://opensimulationplatform.com/SSP/1.0",
    "cosim": "https://github.com/uav-platoon-cosim/ssp",
}
ANNOTATION = "org.uav-platoon-cosim"
#: The name of every component's inline parameter set. SSP 1.0 requires a name; libcosim applies each
#: component's first set by default, Ecos applies the sets of the one name given to ``init`` (none
#: without it) and FMPy's ``simulate_ssp`` applies only the set passed to it. One common name makes
#: the whole package's values one set: libcosim's default, ``init(parameter_set="initialValues")``
#: in Ecos (its own examples use this name), :func:`cosim.core.engines.fmpy_parameter_set` for FMPy.
PARAMETER_SET = "initialValues"
for _p, _u in NS.items():
    ET.register_namespace(_p, _u)


def _q(prefix: str, tag: str) -> str:
    return f"{{{NS[prefix]}}}{tag}"


def _ssv_value(el: ET.Element, sv_type: str, v: Any) -> None:
    if sv_type == "Real":
        ET.SubElement(el, _q("ssv", "Real"), value=repr(float(v)))
    elif sv_type == "Integer":
        ET.SubElement(el, _q("ssv", "Integer"), value=str(int(v)))
    elif sv_type == "Boolean":
        ET.SubElement(el, _q("ssv", "Boolean"), value="true" if v else "false")
    else:
        ET.SubElement(el, _q("ssv", "String"), value=str(v))


def write_ssp(desc: SystemDescription, fmu_of: Callable[[ComponentSpec], Path], out: Path | str,
              extra_files: Mapping[str, bytes] | None = None) -> Path:
    """Write ``desc`` as an SSP package; ``fmu_of(spec)`` is the FMU file of each component."""
    out = Path(out)
    root = ET.Element(_q("ssd", "SystemStructureDescription"), version="1.0", name=desc.name)
    sys_el = ET.SubElement(root, _q("ssd", "System"), name="system", description=desc.description or desc.name)
    elements = ET.SubElement(sys_el, _q("ssd", "Elements"))
    files: dict[str, Path] = {}
    sizes = _sizes(desc, fmu_of)
    scalar_connections = _scalar_connections(desc, sizes)
    fed = {(b, y) for _, _, b, y in scalar_connections}
    for spec in desc.components:
        path = Path(fmu_of(spec))
        fname = path.name
        if files.setdefault(fname, path).resolve() != path.resolve():
            raise SSPError(f"{out}: two different FMUs are named {fname}")
        _, md = open_fmu(path)
        variables, _ = fmu_variables(md)
        el = ET.SubElement(elements, _q("ssd", "Component"), name=spec.name, source=f"resources/{fname}",
                           type="application/x-fmu-sharedlibrary")
        conns = ET.SubElement(el, _q("ssd", "Connectors"))
        for v in variables:
            for scalar in v.scalar_names():
                # an input no connection feeds is left out: engines keep the FMU's start value, where
                # FMPy would wire a listed unfed input to the previous input's source
                if v.causality == "input" and (spec.name, scalar) not in fed:
                    continue
                c = ET.SubElement(conns, _q("ssd", "Connector"), name=scalar, kind=v.causality)
                ET.SubElement(c, _q("ssc", "Real"))
        # inputs no connection feeds but the description sets (input_starts) are initial values too
        params = expand_parameters(md, {**dict(spec.parameters), **dict(spec.input_starts)},
                                   f"{out}: component {spec.name!r}")
        if params:
            pb = ET.SubElement(ET.SubElement(el, _q("ssd", "ParameterBindings")), _q("ssd", "ParameterBinding"))
            pv = ET.SubElement(pb, _q("ssd", "ParameterValues"))
            ps = ET.SubElement(pv, _q("ssv", "ParameterSet"), version="1.0", name=PARAMETER_SET)
            plist = ET.SubElement(ps, _q("ssv", "Parameters"))
            for sv, value in params:
                _ssv_value(ET.SubElement(plist, _q("ssv", "Parameter"), name=sv.name), sv.type, value)
        anns = ET.SubElement(el, _q("ssd", "Annotations"))
        if spec.period is not None:  # OSP's per-component step (libcosim: a decimation of the base step)
            osp = ET.SubElement(anns, _q("ssc", "Annotation"), type="com.opensimulationplatform")
            ET.SubElement(osp, _q("osp", "StepSizeHint"), value=repr(float(spec.period)))
        ann = ET.SubElement(anns, _q("ssc", "Annotation"), type=ANNOTATION)
        ET.SubElement(ann, _q("cosim", "Component"), kind=spec.kind, sampled="true" if spec.sampled else "false",
                      **{k: str(v) for k, v in spec.structure.items()})
    cons = ET.SubElement(sys_el, _q("ssd", "Connections"))
    for a, x, b, y in scalar_connections:
        ET.SubElement(cons, _q("ssd", "Connection"), startElement=a, startConnector=x, endElement=b, endConnector=y)
    exp = ET.SubElement(root, _q("ssd", "DefaultExperiment"), startTime=repr(desc.t_start),
                        stopTime=repr(desc.t_stop))
    anns = ET.SubElement(exp, _q("ssd", "Annotations"))
    ann = ET.SubElement(anns, _q("ssc", "Annotation"), type="com.opensimulationplatform")
    ET.SubElement(ET.SubElement(ann, _q("osp", "Algorithm")), _q("osp", "FixedStepAlgorithm"),
                  baseStepSize=repr(desc.h))
    ours = ET.SubElement(anns, _q("ssc", "Annotation"), type=ANNOTATION)
    ET.SubElement(ours, _q("cosim", "Experiment"), master=desc.master)
    ET.indent(root)
    # boost::property_tree (libcosim) matches the literal prefixes ssd:, ssc:, ssv:, osp:
    ssd = '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="unicode")
    target = AtomicFile(out)  # never a half-written package under its name
    with target.open() as fh, zipfile.ZipFile(fh, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("SystemStructure.ssd", ssd)
        for fname, path in files.items():
            z.write(path, f"resources/{fname}")
        for name, data in (extra_files or {}).items():
            z.writestr(f"resources/{name}", data)
    target.commit()
    return out


def _scalar_connections(desc: SystemDescription, sizes: dict[tuple[str, str], int]) -> list[tuple[str, str, str, str]]:
    """Each vector connection as its scalar ones: ``(start element, connector, end element, connector)``."""
    out = []
    for con in desc.connections:
        a_base, a_idx = vector_index(con.src_var)
        b_base, b_idx = vector_index(con.dst_var)
        na = 1 if a_idx is not None else sizes.get((con.src, a_base), 1)
        nb = 1 if b_idx is not None else sizes.get((con.dst, b_base), 1)
        a = [con.src_var] if a_idx is not None else scalar_names(a_base, na)
        b = [con.dst_var] if b_idx is not None else scalar_names(b_base, nb)
        out += [(con.src, x, con.dst, y) for x, y in zip(a, b)]
    return out


def _sizes(desc: SystemDescription, fmu_of: Callable[[ComponentSpec], Path]) -> dict[tuple[str, str], int]:
    sizes = {}
    for spec in desc.components:
        _, md = open_fmu(fmu_of(spec))
        for v in fmu_variables(md)[0]:
            sizes[(spec.name, v.name)] = v.size
    return sizes


# --- reading ---------------------------------------------------------------------------------------
@dataclass
class SspPackage:
    """A read SSP: its description, the extracted FMU of each component, and its other resources."""

    description: SystemDescription
    fmus: dict[str, Path]  # component name -> FMU file inside the extracted folder
    folder: Path
    resources: dict[str, bytes]  # resources/ files that are not FMUs (e.g. scenario.toml)

    def cleanup(self) -> None:
        shutil.rmtree(self.folder, ignore_errors=True)


def _value(path: Path, comp: str, p: ET.Element) -> Any:
    for tag, conv in (("Real", float), ("Integer", int), ("Boolean", lambda s: s.lower() == "true"), ("String", str)):
        el = p.find(f"ssv:{tag}", NS)
        if el is not None:
            try:
                return conv(el.get("value"))
            except (TypeError, ValueError):
                raise SSPError(f"{path}: component {comp!r}: parameter {p.get('name')!r}: value "
                               f"{el.get('value')!r} is not a valid {tag}") from None
    raise SSPError(f"{path}: component {comp!r}: parameter {p.get('name')!r}: no ssv:Real/Integer/Boolean/String value")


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
        if sorted(entries) == list(range(n)):
            out[base] = tuple(float(entries[j]) for j in range(n))
        else:
            out.update({f"{base}[{j + 1}]": v for j, v in entries.items()})
    return out


def _float_attr(path: Path, el: ET.Element, name: str, default: float | None = None) -> float | None:
    text = el.get(name)
    if text is None:
        return default
    try:
        return float(text)
    except ValueError:
        raise SSPError(f"{path}: {el.tag.split('}')[-1]} {name}={text!r} is not a number") from None


def read_ssp(path: Path | str) -> SspPackage:
    """Read an ``.ssp`` into a :class:`SystemDescription`; its FMUs stay extracted until ``cleanup``."""
    path = Path(path)
    try:
        folder = safe_extract(path, kind="SSP package", required="SystemStructure.ssd")
    except FMUError as exc:
        raise SSPError(str(exc)) from None
    try:
        return _read(path, folder)
    except BaseException:
        shutil.rmtree(folder, ignore_errors=True)
        raise


def _read(path: Path, folder: Path) -> SspPackage:
    try:
        root = ET.parse(folder / "SystemStructure.ssd").getroot()
    except ET.ParseError as exc:
        raise SSPError(f"{path}: SystemStructure.ssd is not XML: {exc}") from None
    sys_el = root.find("ssd:System", NS)
    if sys_el is None:
        raise SSPError(f"{path}: SystemStructure.ssd has no ssd:System")
    specs, fmus, sizes = [], {}, {}
    for el in sys_el.findall("ssd:Elements/ssd:Component", NS):
        name, source = el.get("name"), el.get("source")
        if not name or not source:
            raise SSPError(f"{path}: an ssd:Component needs both name and source attributes")
        fmu = (folder / source).resolve()
        if not fmu.is_relative_to(folder.resolve()):
            raise SSPError(f"{path}: component {name!r}: source {source!r} points outside the package")
        scalars = {p.get("name"): _value(path, name, p) for p in el.findall(
            "ssd:ParameterBindings/ssd:ParameterBinding/ssd:ParameterValues/ssv:ParameterSet/ssv:Parameters/"
            "ssv:Parameter", NS)}
        flag = el.find(f"ssd:Annotations/ssc:Annotation[@type='{ANNOTATION}']/cosim:Component", NS)
        kind, sampled, structure = "fmu", False, {}
        if flag is not None:
            kind = flag.get("kind", "fmu")
            sampled = flag.get("sampled") == "true"
            for k, v in flag.attrib.items():
                if k not in ("kind", "sampled"):
                    if not v.isdigit():
                        raise SSPError(f"{path}: component {name!r}: structure {k}={v!r} is not an integer")
                    structure[k] = int(v)
        try:
            _, md = open_fmu(fmu)
        except FMUError as exc:
            raise SSPError(f"{path}: component {name!r}: {exc}") from None
        for v in fmu_variables(md)[0]:
            sizes[(name, v.name)] = v.size
        for sv in md.modelVariables:  # a choice travels as its index: back to its name
            choices = choices_in(sv.description) if sv.type == "Integer" else None
            value = scalars.get(sv.name)
            if choices is not None and isinstance(value, int) and 0 <= value < len(choices):
                scalars[sv.name] = choices[value]
        fmus[name] = fmu
        hint = el.find("ssd:Annotations/ssc:Annotation[@type='com.opensimulationplatform']/osp:StepSizeHint", NS)
        period = _float_attr(path, hint, "value") if hint is not None else None
        if period is not None and not (period > 0 and math.isfinite(period)):
            raise SSPError(f"{path}: component {name!r}: osp:StepSizeHint value={period!r} must be > 0")
        # an initial value of an input is the input's start (an input no connection feeds), not a parameter
        inputs = {sv.name for sv in md.modelVariables if sv.causality == "input"}
        starts = {k: float(v) for k, v in scalars.items() if k in inputs}
        params = {k: v for k, v in scalars.items() if k not in inputs}
        specs.append(ComponentSpec(name, kind, _group_parameters(params), structure,
                                   None if kind != "fmu" else str(fmu), sampled, period, input_starts=starts))
    scalar_cons = []
    for c in sys_el.findall("ssd:Connections/ssd:Connection", NS):
        attrs = [c.get(a) for a in ("startElement", "startConnector", "endElement", "endConnector")]
        if not all(attrs):
            raise SSPError(f"{path}: an ssd:Connection needs startElement, startConnector, endElement and "
                           f"endConnector (got {dict(c.attrib)})")
        scalar_cons.append(Connection(*attrs))
    exp = root.find("ssd:DefaultExperiment", NS)
    t0, t1, h, master = 0.0, None, None, "jacobi"  # an engine's fixed-step master is Jacobi
    if exp is not None:
        t0 = _float_attr(path, exp, "startTime", 0.0)
        t1 = _float_attr(path, exp, "stopTime")
        fs = exp.find("ssd:Annotations/ssc:Annotation/osp:Algorithm/osp:FixedStepAlgorithm", NS)
        h = _float_attr(path, fs, "baseStepSize") if fs is not None else None
        ours = exp.find(f"ssd:Annotations/ssc:Annotation[@type='{ANNOTATION}']/cosim:Experiment", NS)
        if ours is not None and ours.get("master") in MASTERS:
            master = ours.get("master")
    if h is None or t1 is None:
        raise SSPError(f"{path}: the SSP's DefaultExperiment needs stopTime and an osp:FixedStepAlgorithm "
                       "baseStepSize for a fixed-step run")
    desc = SystemDescription(root.get("name", path.stem), tuple(specs),
                             tuple(group_connections(scalar_cons, sizes)), t0, t1, h, master,
                             sys_el.get("description", ""))
    res = {}
    res_dir = folder / "resources"
    if res_dir.is_dir():
        for f in res_dir.iterdir():
            if f.is_file() and f.suffix != ".fmu":
                res[f.name] = f.read_bytes()
    return SspPackage(desc, fmus, folder, res)

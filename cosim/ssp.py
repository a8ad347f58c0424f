"""SSP 1.0 export and import (System Structure and Parameterization, Modelica Association).

Export writes ``SystemStructure.ssd`` (components, connectors, connections, inline parameter values,
a default experiment with the macro step as OSP's ``FixedStepAlgorithm`` annotation) and the FMUs
under ``resources/``, zipped as ``.ssp``. OSP libcosim runs it with its fixed-step (Jacobi) master.
Import runs an ``.ssp`` with our orchestrator; a package this module wrote also carries its scenario
(``resources/scenario.toml``), so the run gets the platoon's metrics and MCAP log.
"""

from __future__ import annotations

import shutil
import xml.etree.ElementTree as ET
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .component import System
from .errors import FMUError, ScenarioError
from .fmu import FmuComponent, safe_extract
from .scenario import Scenario

NS = {
    "ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
    "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
    "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
    "osp": "https://opensimulationplatform.com/SSP/1.0",
    "cosim": "https://github.com/uav-platoon-cosim/ssp",
}
ANNOTATION = "org.uav-platoon-cosim"
for _p, _u in NS.items():
    ET.register_namespace(_p, _u)


def _q(prefix: str, tag: str) -> str:
    return f"{{{NS[prefix]}}}{tag}"


def _scalar_parameters(comp: FmuComponent) -> dict[str, Any]:
    return {sv.name: v for sv, v in comp.parameters}


def _ssv_value(el: ET.Element, sv_type: str, v: Any) -> None:
    if sv_type == "Real":
        ET.SubElement(el, _q("ssv", "Real"), value=repr(float(v)))
    elif sv_type == "Integer":
        ET.SubElement(el, _q("ssv", "Integer"), value=str(int(v)))
    elif sv_type == "Boolean":
        ET.SubElement(el, _q("ssv", "Boolean"), value="true" if v else "false")
    else:
        ET.SubElement(el, _q("ssv", "String"), value=str(v))


def export_ssp(sc: Scenario, out: Path | str, fmu_dir: Path | str | None = None) -> Path:
    """Write the scenario's platoon (FMU components) as an SSP 1.0 package."""
    from .fmu_backend import BUILD_DIR, build_fmu

    out = Path(out)
    platoon = build_fmu(sc, fmu_dir or BUILD_DIR)
    system = platoon.system
    root = ET.Element(_q("ssd", "SystemStructureDescription"), version="1.0", name=sc.run.name)
    sys_el = ET.SubElement(root, _q("ssd", "System"), name="platoon",
                           description=sc.run.description or "UAV platoon")
    elements = ET.SubElement(sys_el, _q("ssd", "Elements"))
    files: dict[str, Path] = {}
    for comp in system.components.values():
        assert isinstance(comp, FmuComponent)
        fname = comp.path.name
        files[fname] = comp.path
        el = ET.SubElement(elements, _q("ssd", "Component"), name=comp.name, source=f"resources/{fname}",
                           type="application/x-fmu-sharedlibrary")
        conns = ET.SubElement(el, _q("ssd", "Connectors"))
        for v in comp.variables.values():
            if v.causality not in ("input", "output"):
                continue
            for scalar in v.scalar_names():
                c = ET.SubElement(conns, _q("ssd", "Connector"), name=scalar, kind=v.causality)
                ET.SubElement(c, _q("ssc", "Real"))
        by_name = comp._by_name
        params = _scalar_parameters(comp)
        if params:
            pb = ET.SubElement(ET.SubElement(el, _q("ssd", "ParameterBindings")), _q("ssd", "ParameterBinding"))
            pv = ET.SubElement(pb, _q("ssd", "ParameterValues"))
            ps = ET.SubElement(pv, _q("ssv", "ParameterSet"), version="1.0", name=comp.name)
            plist = ET.SubElement(ps, _q("ssv", "Parameters"))
            for scalar, value in params.items():
                p = ET.SubElement(plist, _q("ssv", "Parameter"), name=scalar)
                _ssv_value(p, by_name[scalar].type, value)
        ann = ET.SubElement(ET.SubElement(el, _q("ssd", "Annotations")), _q("ssc", "Annotation"), type=ANNOTATION)
        ET.SubElement(ann, _q("cosim", "Component"), sampled="true" if comp.sampled else "false")
    cons = ET.SubElement(sys_el, _q("ssd", "Connections"))
    for con in system.connections:
        src, dst = system.components[con.src], system.components[con.dst]
        sv, dv = src.variables.get(con.src_var), dst.variables.get(con.dst_var)
        src_names = sv.scalar_names() if sv is not None else [con.src_var]
        dst_names = dv.scalar_names() if dv is not None else [con.dst_var]
        for a, b in zip(src_names, dst_names):
            ET.SubElement(cons, _q("ssd", "Connection"), startElement=con.src, startConnector=a,
                          endElement=con.dst, endConnector=b)
    exp = ET.SubElement(root, _q("ssd", "DefaultExperiment"), startTime=repr(sc.run.t_start),
                        stopTime=repr(sc.run.t_stop))
    ann = ET.SubElement(ET.SubElement(exp, _q("ssd", "Annotations")), _q("ssc", "Annotation"),
                        type="com.opensimulationplatform")
    ET.SubElement(ET.SubElement(ann, _q("osp", "Algorithm")), _q("osp", "FixedStepAlgorithm"),
                  baseStepSize=repr(sc.run.h))
    ET.indent(root)
    # boost::property_tree (libcosim) matches the literal prefixes ssd:, ssc:, ssv:, osp:
    ssd = '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="unicode")
    out.parent.mkdir(parents=True, exist_ok=True)
    with zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("SystemStructure.ssd", ssd)
        for fname, path in files.items():
            z.write(path, f"resources/{fname}")
        z.writestr("resources/scenario.toml", sc.to_toml())
    for comp in system.components.values():
        comp.terminate()
    return out


# --- import --------------------------------------------------------------------------------------
@dataclass
class SspSystem:
    name: str
    system: System
    t_start: float
    t_stop: float | None
    h: float | None
    scenario_toml: str | None
    folder: Path


def _value(p: ET.Element) -> Any:
    for tag, conv in (("Real", float), ("Integer", int), ("Boolean", lambda s: s.lower() == "true"), ("String", str)):
        el = p.find(f"ssv:{tag}", NS)
        if el is not None:
            return conv(el.get("value"))
    raise ScenarioError(f"parameter {p.get('name')!r}: no ssv:Real/Integer/Boolean/String value")


def load_ssp(path: Path | str) -> SspSystem:
    """Read an ``.ssp``: its components become :class:`FmuComponent` s, its connections ours."""
    path = Path(path)
    try:
        folder = safe_extract(path, kind="SSP package", required="SystemStructure.ssd")
    except FMUError as exc:
        raise ScenarioError(str(exc)) from None
    ssd_path = folder / "SystemStructure.ssd"
    try:
        root = ET.parse(ssd_path).getroot()
    except ET.ParseError as exc:
        raise ScenarioError(f"{path}: SystemStructure.ssd is not XML: {exc}") from None
    sys_el = root.find("ssd:System", NS)
    if sys_el is None:
        raise ScenarioError(f"{path}: SystemStructure.ssd has no ssd:System")
    system = System()
    for el in sys_el.findall("ssd:Elements/ssd:Component", NS):
        name, source = el.get("name"), el.get("source", "")
        fmu = (folder / source).resolve()
        if not fmu.is_relative_to(folder.resolve()):
            raise ScenarioError(f"{path}: component {name!r}: source {source!r} points outside the package")
        params = {p.get("name"): _value(p) for p in el.findall(
            "ssd:ParameterBindings/ssd:ParameterBinding/ssd:ParameterValues/ssv:ParameterSet/ssv:Parameters/"
            "ssv:Parameter", NS)}
        flag = el.find(f"ssd:Annotations/ssc:Annotation[@type='{ANNOTATION}']/cosim:Component", NS)
        sampled = flag is not None and flag.get("sampled") == "true"
        try:
            system.add(FmuComponent(name, fmu, params, sampled=sampled))
        except FMUError as exc:
            raise ScenarioError(f"{path}: component {name!r}: {exc}") from None
    for c in sys_el.findall("ssd:Connections/ssd:Connection", NS):
        system.connect(c.get("startElement"), c.get("startConnector"), c.get("endElement"), c.get("endConnector"))
    exp = root.find("ssd:DefaultExperiment", NS)
    t0, t1, h = 0.0, None, None
    if exp is not None:
        t0 = float(exp.get("startTime", 0.0))
        t1 = float(exp.get("stopTime")) if exp.get("stopTime") else None
        fs = exp.find("ssd:Annotations/ssc:Annotation/osp:Algorithm/osp:FixedStepAlgorithm", NS)
        h = float(fs.get("baseStepSize")) if fs is not None else None
    toml_path = folder / "resources" / "scenario.toml"
    return SspSystem(root.get("name", path.stem), system, t0, t1, h,
                     toml_path.read_text() if toml_path.is_file() else None, folder)


def cleanup(ssp: SspSystem) -> None:
    shutil.rmtree(ssp.folder, ignore_errors=True)


"""SSP 1.0 (System Structure and Parameterization, Modelica Association): the file form of a
:class:`~cosim.core.system.SystemDescription`.

:func:`write_ssp` serialises a description whose components are FMUs: ``SystemStructure.ssd``
(components, connectors, connections, inline parameter values, a default experiment with the
macro step as OSP's ``FixedStepAlgorithm`` annotation) and the FMUs under ``resources/``, zipped.
Each component's kind, structure and sampling, and the master, travel in our own annotations,
so :func:`cosim.core.ssp_read.read_ssp` gives back the same description (vectors regrouped from
their scalars). Other engines ignore those annotations.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path
from typing import Any, Callable, Mapping

from .errors import SSPError
from .fmu import expand_parameters, fmu_variables, open_fmu
from .outputs import AtomicFile
from .system import ComponentSpec, SystemDescription
from .variables import scalar_names, vector_index

NS = {
    "ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
    "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
    "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
    "osp": "http://opensimulationplatform.com/SSP/OSPAnnotations",  # OSP's schema (libcosim, Ecos)
    "cosim": "https://github.com/uav-platoon-cosim/ssp",
    # OMSimulator's: its command line learns a system's type only from it (without: "[NewSystem]
    # internal error", then abort); other engines skip an annotation they do not know
    "oms": "https://raw.githubusercontent.com/OpenModelica/OMSimulator/master/schema/oms.xsd",
}
ANNOTATION = "org.uav-platoon-cosim"
#: OSP annotation namespaces read: OSP's own, and the one our export wrote before it used OSP's
OSP_URIS = (NS["osp"], "https://opensimulationplatform.com/SSP/1.0")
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


def write_ssp(
    desc: SystemDescription,
    fmu_of: Callable[[ComponentSpec], Path],
    out: Path | str,
    extra_files: Mapping[str, bytes] | None = None,
) -> Path:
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
        el = ET.SubElement(
            elements,
            _q("ssd", "Component"),
            name=spec.name,
            source=f"resources/{fname}",
            type="application/x-fmu-sharedlibrary",
        )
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
        params = expand_parameters(
            md, {**dict(spec.parameters), **dict(spec.input_starts)}, f"{out}: component {spec.name!r}"
        )
        if params:
            pb = ET.SubElement(ET.SubElement(el, _q("ssd", "ParameterBindings")), _q("ssd", "ParameterBinding"))
            pv = ET.SubElement(pb, _q("ssd", "ParameterValues"))
            ps = ET.SubElement(pv, _q("ssv", "ParameterSet"), version="1.0", name=PARAMETER_SET)
            plist = ET.SubElement(ps, _q("ssv", "Parameters"))
            for sv, value in params:
                _ssv_value(ET.SubElement(plist, _q("ssv", "Parameter"), name=sv.name), sv.type, value)
        if spec.period is not None:  # OSP's per-component step (libcosim: a decimation of the base step)
            anns = ET.SubElement(el, _q("ssd", "Annotations"))
            osp = ET.SubElement(anns, _q("ssc", "Annotation"), type="com.opensimulationplatform")
            ET.SubElement(osp, _q("osp", "StepSizeHint"), value=repr(float(spec.period)))
    if scalar_connections:  # an empty ssd:Connections is not valid SSP 1.0 (it holds one or more)
        cons = ET.SubElement(sys_el, _q("ssd", "Connections"))
        for a, x, b, y in scalar_connections:
            ET.SubElement(cons, _q("ssd", "Connection"), startElement=a, startConnector=x, endElement=b, endConnector=y)
    anns = ET.SubElement(sys_el, _q("ssd", "Annotations"))
    # first: OMSimulator reads a system's type only from its first ssc:Annotation (Model::getSystemType),
    # here a weakly coupled co-simulation with its fixed-step master (Jacobi) at h
    oms = ET.SubElement(anns, _q("ssc", "Annotation"), type="org.openmodelica")
    info = ET.SubElement(ET.SubElement(oms, _q("oms", "Annotations")), _q("oms", "SimulationInformation"))
    ET.SubElement(info, _q("oms", "FixedStepMaster"), description="oms-ma", stepSize=repr(desc.h))
    # each component's kind, sampling and structure, on the system: OMSimulator refuses an
    # ssd:Annotations inside an ssd:Component ("[NewComponent] Wrong xml schema detected")
    # (one element: an ssc:Annotation holds one, in SSP 1.0's schema)
    ours = ET.SubElement(ET.SubElement(anns, _q("ssc", "Annotation"), type=ANNOTATION), _q("cosim", "Components"))
    for spec in desc.components:
        ET.SubElement(
            ours,
            _q("cosim", "Component"),
            {"name": spec.name, "kind": spec.kind, "sampled": "true" if spec.sampled else "false"}
            | {k: str(v) for k, v in spec.structure.items()},
        )
    exp = ET.SubElement(root, _q("ssd", "DefaultExperiment"), startTime=repr(desc.t_start), stopTime=repr(desc.t_stop))
    anns = ET.SubElement(exp, _q("ssd", "Annotations"))
    ann = ET.SubElement(anns, _q("ssc", "Annotation"), type="com.opensimulationplatform")
    ET.SubElement(
        ET.SubElement(ann, _q("osp", "Algorithm")), _q("osp", "FixedStepAlgorithm"), baseStepSize=repr(desc.h)
    )
    ours = ET.SubElement(anns, _q("ssc", "Annotation"), type=ANNOTATION)
    ET.SubElement(ours, _q("cosim", "Experiment"), master=desc.master)
    ET.indent(root)
    # boost::property_tree (libcosim) matches the literal prefixes ssd:, ssc:, ssv:, osp:
    ssd = '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="unicode")
    target = AtomicFile(out)  # never a half-written package under its name
    with target.writing() as fh, zipfile.ZipFile(fh, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("SystemStructure.ssd", ssd)
        for fname, path in files.items():
            z.write(path, f"resources/{fname}")
        for name, data in (extra_files or {}).items():
            z.writestr(f"resources/{name}", data)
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

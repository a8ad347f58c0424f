"""Native FMUs: a component of the compiled core behind the FMI 2.0 C API, with no interpreter behind it.

Each native FMU compiles the compiled core's own sources (``cosim/compiled_core``: the batches, the
models, Pinocchio's algorithms over the two-joint model, header-only) with a C++ adapter
(``fmus/native/slave.hpp``) and the component's source (``fmus/native/<kind>.cpp``). The variables are
the Python component's declarations (its ``params`` and ``declare()``), written once here into both the
model description and the table the binary reads (``VARIABLES``): so the FMU's names, starts, units,
bounds and causalities are the native component's. The binary links only the C and C++ runtime
(``ldd``: libc, libm, libstdc++, libgcc_s); Pinocchio, Eigen and Boost are compiled into it from their
headers, and its symbols other than ``fmi2*`` are hidden, so it never meets another copy of them in a
host process.
"""

from __future__ import annotations

import hashlib
import os
import subprocess
import sys
import tempfile
import uuid
import xml.etree.ElementTree as ET
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable

if TYPE_CHECKING:
    from cosim.core.component import Component

HERE = Path(__file__).resolve().parent
NATIVE = HERE / "native"
CORE = HERE.parent / "cosim" / "compiled_core"
#: Pinocchio's algorithms of the core, compiled once per build folder and linked into every FMU
CORE_UNITS = ("aba.cpp", "terms.cpp")
#: the compile definitions of the pin wheel's CMake config, as setup.py gives the core
DEFINES = (
    "-DBOOST_MPL_LIMIT_LIST_SIZE=30",
    "-DBOOST_MPL_LIMIT_VECTOR_SIZE=30",
    "-DBOOST_MPL_CFG_NO_PREPROCESSED_HEADERS",
    "-DBOOST_FUSION_INVOKE_MAX_ARITY=12",
)
#: the Python module's flags (setup.py after Python's own -DNDEBUG -fwrapv): -ffp-contract=off, no fused multiply-add,
#: so the FMU's bits are the core's in the Python module
FLAGS = (
    "-std=c++17",
    "-O2",
    "-fPIC",
    "-ffp-contract=off",
    "-g0",
    "-DNDEBUG",
    "-fwrapv",
    "-fvisibility=hidden",
    "-fvisibility-inlines-hidden",
)
_TYPE = {"real": 0, "integer": 1, "boolean": 2, "string": 3}
_FMI2_ELEMENT = {"real": "Real", "integer": "Integer", "boolean": "Boolean", "string": "String"}
_FMI3_ELEMENT = {"real": "Float64", "integer": "Int32", "boolean": "Boolean", "string": "String"}


@dataclass(frozen=True)
class NativeSpec:
    """A native FMU: ``model_identifier``, the Python component class whose variables it has, its
    C++ source (``fmus/native/<source>``), the resource files it carries (path in the FMU -> text)
    and the class's structure."""

    model_identifier: str
    component: type[Component]
    source: str
    resources: Callable[[], dict[str, str]] = dict
    structure: tuple[tuple[str, int], ...] = ()  # the class's structure, as FmuSpec's ({"n": 5})


@dataclass(frozen=True)
class Scalar:
    """One FMI scalar variable of a native FMU, in value-reference order."""

    name: str
    causality: str  # parameter, input, output
    kind: str  # real, integer, boolean, string
    slot: int  # index in its store (the Real, the Integer and Boolean, the String parameters; the inputs; the outputs)
    start: Any
    unit: str
    description: str
    bounds: tuple[float | None, float | None] = (None, None)


def scalars(component: type[Component], structure: dict[str, int] | None = None) -> list[Scalar]:
    """The FMU's variables: every parameter (vectors as ``name[1]..name[n]``, a choice as its index),
    then every input and output, as the Python slaves declared them."""
    out: list[Scalar] = []
    # Integer and Boolean parameters share one store (slave.hpp's ints)
    slots = {"real": 0, "integer": 0, "string": 0, "input": 0, "output": 0}
    for p in component.params:
        kind = p.fmi_kind
        store = "integer" if kind == "boolean" else kind
        for j, name in enumerate(p.scalar_names() if p.choices is None else [p.name]):
            out.append(
                Scalar(
                    name,
                    "parameter",
                    kind,
                    slots[store],
                    p.fmi_starts()[j],
                    p.unit_of(j),
                    p.fmi_description(),
                    p.fmi_bounds(),
                )
            )
            slots[store] += 1
    for v in component.declare(**(structure or {})):
        starts = v.start_array()
        for j, name in enumerate(v.scalar_names()):
            out.append(
                Scalar(name, v.causality, "real", slots[v.causality], float(starts[j]), v.unit_of(j), v.description)
            )
            slots[v.causality] += 1
    return out


def _start_text(s: Scalar) -> str:
    if s.kind == "boolean":
        return "true" if s.start else "false"
    if s.kind == "real":
        return repr(float(s.start))
    return str(s.start)


def _c_string(text: str) -> str:
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n") + '"'


def variables_source(vars_: list[Scalar], model_identifier: str, token: str, constants: dict[str, tuple]) -> str:
    """The C++ table the adapter reads (slave.hpp's VARIABLES), and named constants of the component."""
    causality = {"parameter": 0, "input": 1, "output": 2}
    rows = ",\n".join(
        f"  {{{_c_string(s.name)}, {causality[s.causality]}, {_TYPE[s.kind]}, {s.slot}, {_c_string(_start_text(s))}}}"
        for s in vars_
    )
    consts = "".join(
        f"  const double {name}[{len(values)}] = {{{', '.join(repr(float(x)) for x in values)}}};\n"
        for name, values in constants.items()
    )
    return (
        "// generated by fmus/native_build.py from the Python component's declarations: do not edit\n"
        '#include "constants.hpp"\n#include "variables.hpp"\n\nnamespace cosim::fmu\n{\n'
        f"  const Var VARIABLES[] = {{\n{rows}}};\n"
        f"  const std::size_t N_VARIABLES = {len(vars_)};\n"
        f"  const char * const MODEL_IDENTIFIER = {_c_string(model_identifier)};\n"
        f"  const char * const INSTANTIATION_TOKEN = {_c_string(token)};\n"
        f"{consts}}} // namespace cosim::fmu\n"
    )


def constants_header(constants: dict[str, tuple]) -> str:
    return (
        "// generated by fmus/native_build.py: the component's constants, declared in Python\n#pragma once\n\n"
        "namespace cosim::fmu\n{\n"
        + "".join(f"  extern const double {name}[{len(v)}];\n" for name, v in constants.items())
        + "} // namespace cosim::fmu\n"
    )


def _header(root: ET.Element, vars_: list[Scalar], extra_units: frozenset[str] = frozenset()) -> None:
    """UnitDefinitions and LogCategories, the same in both versions."""
    units = sorted({s.unit for s in vars_ if s.unit and s.kind == "real"} | set(extra_units))
    if units:
        ud = ET.SubElement(root, "UnitDefinitions")
        for u in units:
            ET.SubElement(ud, "Unit", name=u)
    cats = ET.SubElement(root, "LogCategories")
    ET.SubElement(cats, "Category", name="logStatusError", description="errors of building or stepping")
    ET.SubElement(cats, "Category", name="logAll", description="everything")


def _variable(s: Scalar, vr: int, sampled: bool) -> dict[str, str]:
    """A variable's attributes, the same in both versions: name, value reference, causality,
    variability, initial, description."""
    attrs = {"name": s.name, "valueReference": str(vr), "causality": s.causality, "description": s.description}
    if s.causality == "parameter":
        attrs.update(variability="fixed", initial="exact")
    elif s.causality == "input":
        attrs.update(variability="continuous")
    else:
        attrs.update(variability="discrete" if sampled else "continuous", initial="calculated")
    return attrs


def _typed(s: Scalar) -> dict[str, str]:
    """The attributes of a variable's type: unit, min, max (FMI 2.0 puts them on its type element, 3.0
    on the variable)."""
    out = {"unit": s.unit} if s.unit and s.kind == "real" else {}
    for key, bound in zip(("min", "max"), s.bounds):
        if bound is not None and s.kind in ("real", "integer"):
            out[key] = repr(float(bound)) if s.kind == "real" else str(int(bound))
    return out


def _dependencies(vars_: list[Scalar], sampled: bool, first: int) -> tuple[list[int], str]:
    """The outputs (numbered from ``first``: an FMI 2.0 index is 1-based, an FMI 3.0 value reference
    0-based) and what they depend on at initialization: the parameters, and a sampled component's
    inputs. At communication points no output depends on an input set after the last doStep."""
    outputs = [vr + first for vr, s in enumerate(vars_) if s.causality == "output"]
    inputs = [vr + first for vr, s in enumerate(vars_) if s.causality == "input"]
    params = [vr + first for vr, s in enumerate(vars_) if s.causality == "parameter"]
    return outputs, " ".join(map(str, sorted((inputs if sampled else []) + params)))


def model_description(spec: NativeSpec, vars_: list[Scalar], token: str) -> str:
    """The FMI 2.0 co-simulation model description of ``vars_`` (value reference = position)."""
    c = spec.component
    root = ET.Element(
        "fmiModelDescription",
        fmiVersion="2.0",
        modelName=spec.model_identifier,
        guid=token,
        description=(c.__doc__ or c.__name__).strip().splitlines()[0] + " A native FMU: needs no Python.",
        generationTool="uav-platoon-cosim (fmus/native_build.py)",
        variableNamingConvention="structured",
        numberOfEventIndicators="0",
    )
    ET.SubElement(
        root,
        "CoSimulation",
        modelIdentifier=spec.model_identifier,
        canHandleVariableCommunicationStepSize="true",
        canBeInstantiatedOnlyOncePerProcess="false",
        canNotUseMemoryManagementFunctions="true",
        needsExecutionTool="false",
    )
    _header(root, vars_)
    mv = ET.SubElement(root, "ModelVariables")
    for vr, s in enumerate(vars_):
        sv = ET.SubElement(mv, "ScalarVariable", _variable(s, vr, c.sampled))
        start = {} if s.causality == "output" else {"start": _start_text(s)}
        ET.SubElement(sv, _FMI2_ELEMENT[s.kind], {**start, **_typed(s)})
    ms = ET.SubElement(root, "ModelStructure")
    outputs, deps = _dependencies(vars_, c.sampled, 1)
    if outputs:
        out_el = ET.SubElement(ms, "Outputs")
        for i in outputs:
            ET.SubElement(out_el, "Unknown", index=str(i), dependencies="")
        init_el = ET.SubElement(ms, "InitialUnknowns")
        for i in outputs:
            ET.SubElement(init_el, "Unknown", index=str(i), dependencies=deps)
    ET.indent(root)
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="unicode") + "\n"


def model_description3(spec: NativeSpec, vars_: list[Scalar], token: str) -> str:
    """The FMI 3.0 co-simulation model description of the same variables (vectors as scalars, as in
    FMI 2.0), with the independent variable ``time`` after them."""
    c = spec.component
    root = ET.Element(
        "fmiModelDescription",
        fmiVersion="3.0",
        modelName=spec.model_identifier,
        instantiationToken=token,
        description=(c.__doc__ or c.__name__).strip().splitlines()[0] + " A native FMU: needs no Python.",
        generationTool="uav-platoon-cosim (fmus/native_build.py)",
        variableNamingConvention="structured",
    )
    ET.SubElement(
        root,
        "CoSimulation",
        modelIdentifier=spec.model_identifier,
        canHandleVariableCommunicationStepSize="true",
        canBeInstantiatedOnlyOncePerProcess="false",
        needsExecutionTool="false",
        providesIntermediateUpdate="false",
        canReturnEarlyAfterIntermediateUpdate="false",
        hasEventMode="false",
    )
    _header(root, vars_, frozenset({"s"}))
    mv = ET.SubElement(root, "ModelVariables")
    for vr, s in enumerate(vars_):
        attrs = {**_variable(s, vr, c.sampled), **_typed(s)}
        el = ET.SubElement(mv, _FMI3_ELEMENT[s.kind], attrs)
        if s.causality != "output":
            if s.kind == "string":
                ET.SubElement(el, "Start", value=_start_text(s))
            else:
                el.set("start", _start_text(s))
    ET.SubElement(
        mv,
        "Float64",
        name="time",
        valueReference=str(len(vars_)),
        causality="independent",
        variability="continuous",
        description="simulation time",
        unit="s",
    )
    ms = ET.SubElement(root, "ModelStructure")
    outputs, deps = _dependencies(vars_, c.sampled, 0)
    for vr in outputs:
        ET.SubElement(ms, "Output", valueReference=str(vr), dependencies="")
    for vr in outputs:
        ET.SubElement(ms, "InitialUnknown", valueReference=str(vr), dependencies=deps)
    ET.indent(root)
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="unicode") + "\n"


def fmi3_identifier(model_identifier: str) -> str:
    """``UavPlantNative`` -> ``UavPlantNativeFmi3``: the FMI 3.0 package of the same binary."""
    return f"{model_identifier}Fmi3"


# --- compiling ---------------------------------------------------------------------------------
def include_dirs() -> list[str]:
    """The headers a native FMU compiles against: the core's, the adapter's, the FMI headers FMPy ships,
    and Pinocchio's, Boost's and Eigen's from the cmeel prefix on sys.path (libpinocchio, cmeel-boost
    and cmeel-eigen install them there, as setup.py finds them to build the core)."""
    import fmpy

    dirs = [str(CORE), str(NATIVE), str(Path(fmpy.__file__).resolve().parent / "c-code")]
    wanted = {"Pinocchio (libpinocchio)": Path("pinocchio/multibody.hpp"), "Eigen (cmeel-eigen)": Path("eigen3/Eigen")}
    found: dict[str, Path] = {}
    for entry in sys.path:
        inc = Path(entry) / "cmeel.prefix" / "include"
        for what, probe in wanted.items():
            if what not in found and (inc / probe).exists():
                found[what] = inc
    missing = [what for what in wanted if what not in found]
    if missing:
        raise RuntimeError(
            f"native FMUs: the headers of {' and '.join(missing)} are not in a cmeel.prefix/include on sys.path "
            "(pip install cmeel-eigen libpinocchio, the versions constraints.txt names)"
        )
    prefixes = sorted({str(p) for p in found.values()})
    return dirs + prefixes + [str(found["Eigen (cmeel-eigen)"] / "eigen3")]


def compiler() -> str:
    cxx = (os.environ.get("CXX") or "g++").split()[0]
    return cxx


def _compile(args: list[str], what: str) -> None:
    res = subprocess.run(args, capture_output=True, text=True)
    if res.returncode != 0:
        raise RuntimeError(f"{compiler()} failed on {what}:\n{res.stderr[-4000:]}")


def core_objects(cache: Path) -> list[Path]:
    """The core's Pinocchio units (aba.cpp, terms.cpp) compiled once into ``cache`` (named by the hash
    of the core's sources and the flags: a changed header compiles them again), in parallel."""
    h = hashlib.sha256(" ".join(FLAGS + DEFINES).encode())
    for f in sorted(CORE.glob("*.[ch]pp")):
        h.update(f.name.encode() + f.read_bytes())
    folder = cache / f"core-{h.hexdigest()[:16]}"
    objects = [folder / (Path(u).stem + ".o") for u in CORE_UNITS]
    if all(o.is_file() for o in objects):
        return objects
    folder.mkdir(parents=True, exist_ok=True)
    inc = [f"-I{d}" for d in include_dirs()]
    jobs = []
    for unit, obj in zip(CORE_UNITS, objects):
        tmp = obj.with_suffix(f".{os.getpid()}.tmp")
        cmd = [compiler(), *FLAGS, *DEFINES, *inc, "-c", str(CORE / unit), "-o", str(tmp)]
        jobs.append((subprocess.Popen(cmd, stderr=subprocess.PIPE, text=True), tmp, obj, unit))
    for proc, tmp, obj, unit in jobs:
        _, err = proc.communicate()
        if proc.returncode != 0:
            raise RuntimeError(f"{compiler()} failed on {unit}:\n{err[-4000:]}")
        tmp.replace(obj)  # whole files only: a concurrent build sees the object or nothing
    return objects


def token_of(spec: NativeSpec, vars_: list[Scalar], constants: dict[str, tuple]) -> str:
    """The FMU's GUID: of its variables, its constants and every source it compiles."""
    h = hashlib.sha256(repr((spec.model_identifier, vars_, sorted(constants.items()))).encode())
    for f in sorted(CORE.glob("*.[ch]pp")) + sorted(NATIVE.glob("*.[ch]pp")):
        h.update(f.name.encode() + f.read_bytes())
    return "{" + str(uuid.UUID(h.hexdigest()[:32])) + "}"


def build_native_fmu(
    spec: NativeSpec,
    out_dir: Path,
    constants: dict[str, tuple] | None = None,
    force: bool = False,
    log: Callable[[str], None] = lambda msg: None,
    objects: list[Path] | None = None,
) -> Path:
    """Compile ``spec`` into ``out_dir/<model_identifier>.fmu`` (FMI 2.0 co-simulation, linux64) and
    ``<model_identifier>Fmi3.fmu`` (FMI 3.0, x86_64-linux; the same binary), unless
    the one there was built from the same sources, variables, compiler flags and resources (its stamp)."""
    constants = constants or {}
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    vars_ = scalars(spec.component, dict(spec.structure))
    token = token_of(spec, vars_, constants)
    ident = spec.model_identifier
    dest = out_dir / f"{ident}.fmu"
    resources = spec.resources()
    stamp = dest.with_suffix(".fmu.stamp")
    digest = hashlib.sha256(
        (token + compiler() + repr(FLAGS + DEFINES) + repr(sorted(resources.items()))).encode()
    ).hexdigest()
    dest3 = dest.with_name(f"{fmi3_identifier(ident)}.fmu")
    if not force and dest.is_file() and dest3.is_file() and stamp.is_file() and stamp.read_text() == digest:
        return dest
    log(f"building {dest}")
    objects = objects or core_objects(out_dir / ".native-objects")
    with tempfile.TemporaryDirectory(prefix="cosim_native_") as tmp_dir:
        tmp = Path(tmp_dir)
        (tmp / "variables.cpp").write_text(variables_source(vars_, ident, token, constants))
        (tmp / "constants.hpp").write_text(constants_header(constants))
        so = tmp / f"{ident}.so"
        inc = [f"-I{tmp}", *(f"-I{d}" for d in include_dirs())]
        _compile(
            [
                compiler(),
                *FLAGS,
                *DEFINES,
                *inc,
                "-shared",
                str(NATIVE / spec.source),
                str(tmp / "variables.cpp"),
                *map(str, objects),
                "-o",
                str(so),
                "-Wl,--no-undefined",
                f"-Wl,--version-script={NATIVE / 'exports.map'}",
            ],
            spec.source,
        )
        for target, md, binary in (
            (dest, model_description(spec, vars_, token), f"binaries/linux64/{ident}.so"),
            (dest3, model_description3(spec, vars_, token), f"binaries/x86_64-linux/{ident}.so"),
        ):
            part = target.with_suffix(f".{os.getpid()}.part")
            with zipfile.ZipFile(part, "w", zipfile.ZIP_DEFLATED) as z:
                z.writestr("modelDescription.xml", md)
                z.write(so, binary)
                for name, text in resources.items():
                    z.writestr(f"resources/{name}", text)
            part.replace(target)
    stamp.write_text(digest)
    return dest


def build_native_fmus(
    jobs: list[tuple[NativeSpec, dict[str, tuple]]],
    out_dir: Path,
    force: bool = False,
    log: Callable[[str], None] = lambda msg: None,
) -> list[Path]:
    """:func:`build_native_fmu` of every ``(spec, constants)``, side by side on every core (each is one
    compiler process); the core's Pinocchio units first, once."""
    from concurrent.futures import ThreadPoolExecutor

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    objects = core_objects(out_dir / ".native-objects")
    with ThreadPoolExecutor(max_workers=max(1, os.cpu_count() or 1)) as pool:
        futures = [pool.submit(build_native_fmu, spec, out_dir, c, force, log, objects) for spec, c in jobs]
        return [f.result() for f in futures]

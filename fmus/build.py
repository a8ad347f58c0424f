"""Build FMUs: any declared component class with pythonfmu, and the C FMUs shipped as sources.

What to build is the caller's (the platoon's catalogue is ``cosim.platoon.components.fmu_catalogue``); this
module knows only :mod:`cosim.core`. pythonfmu writes ``ModelStructure/Outputs`` without dependencies
and no ``InitialUnknowns``, and has no units; :func:`fix_model_description` adds them from the same
declarations the components use, so every FMU passes ``fmpy validate`` with zero problems. FMUs are
rebuilt only when their sources changed (a stamp next to each file). A C FMU (``fmus/gust``) is
compiled with gcc against the FMI 2.0 headers that FMPy ships.
"""

from __future__ import annotations

import functools
import hashlib
import importlib.metadata
import json
import re
import subprocess
import sys
import tempfile
import xml.etree.ElementTree as ET
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable

from .exit_fix import fix_exit

if TYPE_CHECKING:
    from cosim.core.component import Component

DEFAULT_DIR = Path("build") / "fmus"
C_SOURCES = Path(__file__).resolve().parent  # one folder per C FMU: <name lower>/<name lower>.c + modelDescription.xml


@dataclass(frozen=True)
class FmuSpec:
    """A Python FMU of a declared component class: ``model_identifier`` (file stem), the class
    (its module and name are written into the FMU's script) and its structure (``{"n": 5}``)."""

    model_identifier: str
    component: type[Component]
    structure: tuple[tuple[str, int], ...] = ()


def _element(root: ET.Element, tag: str) -> ET.Element:
    """``root``'s child ``tag``, which every model description pythonfmu writes has."""
    el = root.find(tag)
    if el is None:
        raise ValueError(f"the generated modelDescription.xml has no <{tag}>")
    return el


def _package_root() -> Path:
    import cosim

    return Path(cosim.__file__).resolve().parent.parent


#: pythonfmu 0.7.0's findClass (the C++ side of fmi2Instantiate) Py_DECREFs the module dict it got as a
#: *borrowed* reference, once per instantiation: after a few instances of one FMU the dict is freed
#: and the next fmi2Instantiate fails ("module has no attribute ...") or crashes. The wrapper module
#: holds this many extra references to its own dict so that many instances stay safe.
DICT_REFS = 100_000


#: The first lines of every Python FMU's script: import our packages from one copy per build in a
#: cache folder instead of the FMU's extraction folder, which is new in every process, so that Python's
#: bytecode cache (``__pycache__``, where the environment lets Python write one) is written once and
#: read by every later process instead of every module of ours being compiled again at each start-up.
#: The copy is made once per build (atomically: a complete copy is renamed into place) under
#: ``$COSIM_CACHE_DIR`` or ``~/.cache/uav-platoon-cosim``; without a writable cache nothing changes.
STABLE_BUNDLE = """import json as _json
import os as _os
import shutil as _shutil
import sys as _sys
import tempfile as _tempfile
from pathlib import Path as _Path


def _stable_bundle(packages={packages!r}):
    here = _Path(__file__).resolve().parent
    if not all((here / name).is_dir() for name in packages):
        return  # not inside an FMU (the builder imports this script to inspect it)
    try:
        digest = _json.loads((here / "cosim_bundle.json").read_text())["hash"][:20]
        cache = _os.environ.get("COSIM_CACHE_DIR") or str(
            _Path(_os.environ.get("XDG_CACHE_HOME") or _Path.home() / ".cache") / "uav-platoon-cosim")
        target = _Path(cache) / "fmu-bundles" / digest
        if not (target / "cosim_bundle.json").is_file():
            target.parent.mkdir(parents=True, exist_ok=True)
            tmp = _Path(_tempfile.mkdtemp(prefix=digest + ".", dir=target.parent))
            try:
                for name in packages:
                    _shutil.copytree(here / name, tmp / name, ignore=_shutil.ignore_patterns("__pycache__"))
                _shutil.copy2(here / "cosim_bundle.json", tmp / "cosim_bundle.json")
                _os.rename(tmp, target)
            except OSError:  # another process made it first, or no room: this one stays where it is
                _shutil.rmtree(tmp, ignore_errors=True)
        if (target / "cosim_bundle.json").is_file():
            _sys.path.insert(0, str(target))
    except (OSError, KeyError, ValueError):
        pass  # no writable cache: import from the extraction folder


_stable_bundle()
"""


def _preamble() -> str:
    from .slave import BUNDLED_PACKAGES

    return STABLE_BUNDLE.format(packages=tuple(BUNDLED_PACKAGES))


def _script(spec: FmuSpec) -> str:
    c = spec.component
    return (
        f'"""FMU {spec.model_identifier}: {c.__module__}.{c.__name__} as a pythonfmu slave (fmus/slave.py)."""\n\n'
        + _preamble()
        + "\nfrom fmus.slave import ComponentSlave  # noqa: E402\n"
        f"from {c.__module__} import {c.__name__}  # noqa: E402\n\n"
        f"# pythonfmu 0.7.0 drops one reference to this module's dict per fmi2Instantiate (see fmus/build.py)\n"
        f"_DICT_REFS = [globals()] * {DICT_REFS}\n\n\n"
        f"class {spec.model_identifier}(ComponentSlave):\n"
        f"    component = {c.__name__}\n    structure = {dict(spec.structure)!r}\n"
    )


def bundle_hash() -> str:
    import pythonfmu
    import pythonfmu3

    from .slave import source_hash

    return hashlib.sha256(
        (source_hash(_package_root()) + pythonfmu.__version__ + pythonfmu3.__version__).encode()
    ).hexdigest()


# --- model description -------------------------------------------------------------------------
def fix_model_description(
    xml_text: str,
    units: dict[str, str],
    sampled: bool,
    declared: dict[str, tuple[Any, float | None, float | None]] | None = None,
) -> str:
    """Add ``InitialUnknowns``, output dependencies and units to a pythonfmu model description, and
    give each parameter its exact start (``repr``; pythonfmu writes 16 digits) and ``min``/``max``
    (``declared``: scalar name -> (start, min, max))."""
    root = ET.fromstring(xml_text)
    svs = list(_element(root, "ModelVariables"))
    index = {sv.get("name", ""): i + 1 for i, sv in enumerate(svs)}
    inputs = [index[sv.get("name", "")] for sv in svs if sv.get("causality") == "input"]
    params = [index[sv.get("name", "")] for sv in svs if sv.get("causality") == "parameter"]
    outputs = [index[sv.get("name", "")] for sv in svs if sv.get("causality") == "output"]
    used = set()
    for sv in svs:
        u = units.get(sv.get("name", ""), "")
        real = sv.find("Real")
        if u and real is not None:
            real.set("unit", u)
            used.add(u)
        decl = (declared or {}).get(sv.get("name", ""))
        typed = next(iter(sv), None)
        if decl is not None and typed is not None:
            start, lo, hi = decl
            if typed.tag == "Real":
                typed.set("start", repr(float(start)))
            for key, bound in (("min", lo), ("max", hi)):
                if bound is not None and typed.tag in ("Real", "Integer"):
                    typed.set(key, repr(float(bound)) if typed.tag == "Real" else str(int(bound)))
        if sv.get("causality") == "output" and sv.get("initial") is None:
            sv.set("initial", "calculated")
    if used:
        ud = ET.Element("UnitDefinitions")
        for u in sorted(used):
            ET.SubElement(ud, "Unit", name=u)
        # UnitDefinitions come right after CoSimulation/LogCategories, before DefaultExperiment/ModelVariables
        children = list(root)
        pos = next(
            i
            for i, c in enumerate(children)
            if c.tag in ("TypeDefinitions", "LogCategories", "DefaultExperiment", "VendorAnnotations", "ModelVariables")
        )
        root.insert(pos, ud)
    ms = _element(root, "ModelStructure")
    for child in list(ms):
        ms.remove(child)
    if outputs:
        out_el = ET.SubElement(ms, "Outputs")
        for i in outputs:
            # at communication points an output never depends on an input set after the last doStep
            ET.SubElement(out_el, "Unknown", index=str(i), dependencies="")
        init_el = ET.SubElement(ms, "InitialUnknowns")
        deps = sorted((inputs if sampled else []) + params)
        for i in outputs:
            ET.SubElement(init_el, "Unknown", index=str(i), dependencies=" ".join(map(str, deps)))
    ET.indent(root)
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="unicode") + "\n"


def _declared(spec: FmuSpec) -> tuple[dict[str, str], dict[str, tuple[Any, float | None, float | None]]]:
    """Units of every scalar, and (start, min, max) of every parameter scalar, from the declarations."""
    c = spec.component
    units, params = {}, {}
    for v in c.declare(**dict(spec.structure)):
        for j, s in enumerate(v.scalar_names()):
            units[s] = v.unit_of(j)
    for p in c.params:
        for j, s in enumerate(p.scalar_names()):
            units[s] = p.unit_of(j)
            params[s] = (p.fmi_starts()[j], *p.fmi_bounds())
    return units, params


def _rewrite_zip(path: Path, replace: dict[str, bytes]) -> None:
    tmp = path.with_suffix(".tmp")
    with zipfile.ZipFile(path) as zin, zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as zout:
        for item in zin.infolist():
            data = replace.pop(item.filename, None)
            zout.writestr(item.filename, data if data is not None else zin.read(item.filename))
        for name, data in replace.items():
            zout.writestr(name, data)
    tmp.replace(path)


# --- what a host needs ---------------------------------------------------------------------------
#: this project's distribution, whose pinned requirements the FMUs' host requirements are taken from
DISTRIBUTION = "uav-platoon-cosim"
_IMPORTED = (
    "import importlib, json, sys\n"
    "for m in sys.argv[1:]: importlib.import_module(m)\n"
    "top = {n.split('.')[0] for n in list(sys.modules)}\n"
    "print(json.dumps({t: getattr(sys.modules.get(t), '__file__', None) for t in sorted(top)}))"
)


def _canonical(name: str) -> str:
    return re.sub(r"[-_.]+", "-", name).lower()


@functools.lru_cache(maxsize=None)  # one fresh interpreter per set of modules and process
def host_requirements(modules: tuple[str, ...]) -> tuple[str, ...]:
    """What a host Python needs installed to run an FMU whose slave imports ``modules``: the
    distributions that provide every top-level package importing them loads (measured in a fresh
    interpreter, mapped by :func:`importlib.metadata.packages_distributions`), as this project requires
    them (its own requirements; a package it does not require, like the standard library, is not
    listed). Sorted requirement strings, e.g. ``"numpy>=2.4.6"``."""
    out = subprocess.run([sys.executable, "-c", _IMPORTED, *modules], capture_output=True, text=True, check=True)
    top = json.loads(out.stdout)  # top-level module -> its file
    provided = importlib.metadata.packages_distributions()
    unmapped = {Path(f).resolve(): t for t, f in top.items() if t not in provided and f}
    if unmapped:  # installed below a prefix of their own (pin's cmeel.prefix): found by their files
        for dist in importlib.metadata.distributions():
            for f in dist.files or ():
                t = unmapped.get(Path(str(dist.locate_file(f))).resolve()) if f.name == "__init__.py" else None
                if t is not None:
                    provided = {**provided, t: [dist.metadata["Name"]]}
    pins = {}
    for req in importlib.metadata.requires(DISTRIBUTION) or []:
        if "extra ==" in req:
            continue
        name = re.match(r"[A-Za-z0-9._-]+", req)
        if name:
            pins[_canonical(name.group())] = req.split(";")[0].split("#")[0].strip()
    needed = {_canonical(d) for t in top for d in provided.get(t, ())} & pins.keys()
    return tuple(sorted(pins[n] for n in needed))


# --- building ----------------------------------------------------------------------------------
def _build_bundled(
    builder,
    ident: str,
    script_text: str,
    out_dir: Path,
    binary: str,
    fix_md: Callable[[str], str],
    modules: tuple[str, ...],
) -> Path:
    """Build ``ident``'s FMU with a pythonfmu builder from ``script_text``, our packages and their
    hash stamp; then rewrite its model description with ``fix_md`` and fix its ``binary``'s exit."""
    from .slave import BUNDLE_FILE, BUNDLED_PACKAGES, source_hash

    root = _package_root()
    out_dir = Path(out_dir)
    dest = out_dir / f"{ident}.fmu"
    with tempfile.TemporaryDirectory(prefix="cosim_fmu_") as tmp_dir:
        tmp = Path(tmp_dir)
        script = tmp / f"{ident.lower()}.py"  # module name unique per FMU
        script.write_text(script_text)
        stamp = tmp / BUNDLE_FILE
        stamp.write_text(json.dumps({"hash": source_hash(root), "requires": list(host_requirements(modules))}))
        builder.build_FMU(script, dest=out_dir, project_files=[root / p for p in BUNDLED_PACKAGES] + [stamp])
    with zipfile.ZipFile(dest) as z:
        md = z.read("modelDescription.xml").decode()
        lib = z.read(binary) if binary in z.namelist() else None
    replace = {"modelDescription.xml": fix_md(md).encode()}
    if lib is not None:
        replace[binary] = fix_exit(lib)
    _rewrite_zip(dest, replace)
    return dest


def build_python_fmu(spec: FmuSpec, out_dir: Path) -> Path:
    """The FMI 2.0 co-simulation FMU of ``spec``'s class (pythonfmu): vectors as scalars."""
    from pythonfmu.builder import FmuBuilder

    units, params = _declared(spec)
    ident = spec.model_identifier
    return _build_bundled(
        FmuBuilder,
        ident,
        _script(spec),
        out_dir,
        f"binaries/linux64/{ident}.so",
        lambda md: fix_model_description(md, units, bool(spec.component.sampled), params),
        ("pythonfmu", "fmus.slave", spec.component.__module__),
    )


def _script3(spec: FmuSpec, model_identifier: str) -> str:
    c = spec.component
    # pythonfmu3's builder finds the slave class by a regex that wants Fmi3Slave among its bases
    return (
        f'"""FMI 3.0 FMU {model_identifier}: {c.__module__}.{c.__name__} as a pythonfmu3 slave '
        f'(fmus/slave3.py)."""\n\n' + _preamble() + "\nfrom pythonfmu3 import Fmi3Slave  # noqa: E402\n\n"
        "from fmus.slave3 import ComponentSlave3  # noqa: E402\n"
        f"from {c.__module__} import {c.__name__}  # noqa: E402\n\n\n"
        f"class {model_identifier}(ComponentSlave3, Fmi3Slave):\n"
        f"    component = {c.__name__}\n    structure = {dict(spec.structure)!r}\n"
    )


def fmi3_identifier(spec: FmuSpec) -> str:
    """``UavPlant`` -> ``UavPlantFmi3``: the FMI 3.0 build of the same class."""
    return f"{spec.model_identifier}Fmi3"


def build_python_fmu3(spec: FmuSpec, out_dir: Path) -> Path:
    """The FMI 3.0 co-simulation FMU of ``spec``'s class (pythonfmu3): vectors are array variables."""
    from pythonfmu3.builder import FmuBuilder as Fmu3Builder

    ident = fmi3_identifier(spec)
    return _build_bundled(
        Fmu3Builder,
        ident,
        _script3(spec, ident),
        out_dir,
        f"binaries/x86_64-linux/{ident}.so",
        fix_model_description3,
        ("pythonfmu3", "fmus.slave3", spec.component.__module__),
    )


def fix_model_description3(xml_text: str) -> str:
    """Declare the units the variables use (``UnitDefinitions``, before ``TypeDefinitions``) and the
    independent variable ``time`` that FMI 3.0 requires (pythonfmu3 writes none; no call reaches it)."""
    root = ET.fromstring(xml_text)
    mv = _element(root, "ModelVariables")
    if not any(el.get("causality") == "independent" for el in mv):
        vr = 1 + max((int(el.get("valueReference", "0")) for el in mv), default=-1)
        mv.insert(
            0,
            ET.Element(
                "Float64",
                name="time",
                valueReference=str(vr),
                causality="independent",
                variability="continuous",
                description="simulation time",
                unit="s",
            ),
        )
    used = sorted({u for el in root.iter("Float64") if (u := el.get("unit"))})
    if used and root.find("UnitDefinitions") is None:
        ud = ET.Element("UnitDefinitions")
        for u in used:
            ET.SubElement(ud, "Unit", name=u)
        children = list(root)
        pos = next(
            i
            for i, c in enumerate(children)
            if c.tag in ("TypeDefinitions", "LogCategories", "DefaultExperiment", "ModelVariables")
        )
        root.insert(pos, ud)
    ET.indent(root)
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="unicode") + "\n"


#: the header every C FMU includes (cosim_fmu.h: the instance base, the shared lifecycle calls, the
#: unsupported FMI functions)
C_COMMON = C_SOURCES / "common"


def c_source_dir(name: str) -> Path:
    """The folder of a C FMU's sources (``Gust`` -> ``fmus/gust``)."""
    return C_SOURCES / name.lower()


def c_fmus() -> list[str]:
    """Model identifiers of the C FMUs shipped as sources (a folder with a modelDescription.xml)."""
    out = []
    for d in sorted(C_SOURCES.iterdir()):
        md = d / "modelDescription.xml"
        if d.is_dir() and md.is_file():
            cs = ET.parse(md).getroot().find("CoSimulation")
            if cs is not None:
                out.append(cs.get("modelIdentifier", d.name))
    return out


def build_c_fmu(name: str, out_dir: Path) -> Path:
    """Compile ``fmus/<name>/<name>.c`` into a co-simulation FMU with its hand-written model description."""
    import fmpy

    src = c_source_dir(name)
    headers = Path(fmpy.__file__).resolve().parent / "c-code"
    dest = out_dir / f"{name}.fmu"
    with tempfile.TemporaryDirectory(prefix="cosim_cfmu_") as tmp:
        so = Path(tmp) / f"{name}.so"
        sources = sorted(src.glob("*.c"))
        cmd = [
            "gcc",
            "-shared",
            "-fPIC",
            "-O2",
            "-Wall",
            "-Werror",
            "-std=c99",
            f"-I{headers}",
            f"-I{C_COMMON}",
            *map(str, sources),
            "-o",
            str(so),
            "-lm",
        ]
        res = subprocess.run(cmd, capture_output=True, text=True)
        if res.returncode != 0:
            raise RuntimeError(f"gcc failed on {src}:\n{res.stderr}")
        with zipfile.ZipFile(dest, "w", zipfile.ZIP_DEFLATED) as z:
            z.write(src / "modelDescription.xml", "modelDescription.xml")
            z.write(so, f"binaries/linux64/{name}.so")
            for c in sources + sorted(C_COMMON.glob("*.h")):
                z.write(c, f"sources/{c.name}")
    return dest


def _stamp_ok(fmu: Path, digest: str) -> bool:
    stamp = fmu.with_suffix(".fmu.stamp")
    return fmu.is_file() and stamp.is_file() and stamp.read_text() == digest


def build_all(
    specs: list[FmuSpec],
    out_dir: Path | str = DEFAULT_DIR,
    force: bool = False,
    log=print,
    fmi3: list[FmuSpec] | None = None,
) -> dict[str, Path]:
    """Build the Python FMUs of ``specs`` (FMI 2.0), of ``fmi3`` (FMI 3.0, ``<id>Fmi3``) and every C
    FMU into ``out_dir``, reusing up-to-date ones (a stamp next to each file); returns model
    identifier -> path."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    digest = bundle_hash()
    built = {}
    jobs = [(spec, spec.model_identifier, _script(spec), build_python_fmu) for spec in specs]
    jobs += [
        (spec, fmi3_identifier(spec), _script3(spec, fmi3_identifier(spec)), build_python_fmu3) for spec in fmi3 or []
    ]
    for spec, ident, script, build in jobs:
        dest = out_dir / f"{ident}.fmu"
        d = hashlib.sha256((digest + script).encode()).hexdigest()
        if not force and _stamp_ok(dest, d):
            built[ident] = dest
            continue
        log(f"building {dest}")
        build(spec, out_dir)
        dest.with_suffix(".fmu.stamp").write_text(d)
        built[ident] = dest
    for name in c_fmus():
        src = c_source_dir(name)
        dest = out_dir / f"{name}.fmu"
        files = sorted(f for f in src.iterdir() if f.is_file()) + sorted(C_COMMON.glob("*.h"))
        d = hashlib.sha256(b"".join(f.read_bytes() for f in files)).hexdigest()
        if force or not _stamp_ok(dest, d):
            log(f"building {dest}")
            build_c_fmu(name, out_dir)
            dest.with_suffix(".fmu.stamp").write_text(d)
        built[name] = dest
    return built

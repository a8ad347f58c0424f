"""Build the platoon's FMUs with pythonfmu, then fix their model descriptions for FMI 2.0.

pythonfmu writes ``ModelStructure/Outputs`` without dependencies and no ``InitialUnknowns``, and has
no units; :func:`fix_model_description` adds them from the same declarations the components use, so
every FMU passes ``fmpy validate`` with zero problems. FMUs are rebuilt only when their sources
changed (a stamp next to each file). The gust FMU is C, compiled with gcc against the FMI 2.0
headers that FMPy ships.
"""

from __future__ import annotations

import hashlib
import json
import subprocess
import sys
import tempfile
import xml.etree.ElementTree as ET
import zipfile
from dataclasses import dataclass
from pathlib import Path

DEFAULT_DIR = Path("build") / "fmus"
PACKAGES = ("cosim", "controllers", "robots", "fmus")


@dataclass(frozen=True)
class FmuSpec:
    name: str  # model identifier and file stem
    base: str  # class in fmus.wrappers
    n: int | None = None  # platoon size (network only)


def specs(network_sizes: tuple[int, ...] = (5,)) -> list[FmuSpec]:
    out = [FmuSpec("UavPlant", "PlantSlave"), FmuSpec("UavController", "ControllerSlave"),
           FmuSpec("UavReference", "ReferenceSlave")]
    out += [FmuSpec(f"UavNetwork{n}", "NetworkSlave", int(n)) for n in sorted(set(network_sizes))]
    return out


def _package_root() -> Path:
    import cosim

    return Path(cosim.__file__).resolve().parent.parent


#: pythonfmu 0.7.0's findClass (the C++ side of fmi2Instantiate) Py_DECREFs the module dict it got as a
#: *borrowed* reference, once per instantiation: after a few instances of one FMU the dict is freed
#: and the next fmi2Instantiate fails ("module has no attribute ...") or crashes. The wrapper module
#: holds this many extra references to its own dict so that many instances stay safe.
DICT_REFS = 100_000


def _script(spec: FmuSpec) -> str:
    body = f"    N = {spec.n}\n" if spec.n is not None else "    pass\n"
    return (f'"""FMU {spec.name}: a thin wrapper, see fmus/wrappers.py."""\n\nfrom fmus import wrappers\n\n'
            f"# pythonfmu 0.7.0 drops one reference to this module's dict per fmi2Instantiate (see fmus/build.py)\n"
            f"_DICT_REFS = [globals()] * {DICT_REFS}\n\n\n"
            f"class {spec.name}(wrappers.{spec.base}):\n{body}")


def bundle_hash() -> str:
    from .slave import source_hash

    import pythonfmu

    return hashlib.sha256((source_hash(_package_root()) + pythonfmu.__version__).encode()).hexdigest()


def _slave_class(spec: FmuSpec):
    from . import wrappers

    return type(spec.name, (getattr(wrappers, spec.base),), {} if spec.n is None else {"N": spec.n})


# --- model description -------------------------------------------------------------------------
def fix_model_description(xml_text: str, units: dict[str, str], sampled: bool) -> str:
    """Add ``InitialUnknowns``, output dependencies and units to a pythonfmu model description."""
    root = ET.fromstring(xml_text)
    mv = root.find("ModelVariables")
    svs = list(mv)
    index = {sv.get("name"): i + 1 for i, sv in enumerate(svs)}
    inputs = [index[sv.get("name")] for sv in svs if sv.get("causality") == "input"]
    params = [index[sv.get("name")] for sv in svs if sv.get("causality") == "parameter"]
    outputs = [index[sv.get("name")] for sv in svs if sv.get("causality") == "output"]
    used = set()
    for sv in svs:
        u = units.get(sv.get("name"), "")
        real = sv.find("Real")
        if u and real is not None:
            real.set("unit", u)
            used.add(u)
        if sv.get("causality") == "output" and sv.get("initial") is None:
            sv.set("initial", "calculated")
    if used:
        ud = ET.Element("UnitDefinitions")
        for u in sorted(used):
            ET.SubElement(ud, "Unit", name=u)
        # UnitDefinitions come right after CoSimulation/LogCategories, before DefaultExperiment/ModelVariables
        children = list(root)
        pos = next(i for i, c in enumerate(children) if c.tag in ("TypeDefinitions", "LogCategories",
                                                                  "DefaultExperiment", "VendorAnnotations",
                                                                  "ModelVariables"))
        root.insert(pos, ud)
    ms = root.find("ModelStructure")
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


def _units_of(cls) -> dict[str, str]:
    units = {}
    for v in cls.variables():
        for j, s in enumerate(v.scalar_names()):
            units[s] = v.unit_of(j)
    for p in cls.params:
        for j, s in enumerate(p.scalar_names()):
            units[s] = p.unit_of(j)
    return units


def _rewrite_zip(path: Path, replace: dict[str, bytes]) -> None:
    tmp = path.with_suffix(".tmp")
    with zipfile.ZipFile(path) as zin, zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as zout:
        for item in zin.infolist():
            data = replace.pop(item.filename, None)
            zout.writestr(item.filename, data if data is not None else zin.read(item.filename))
        for name, data in replace.items():
            zout.writestr(name, data)
    tmp.replace(path)


# --- building ----------------------------------------------------------------------------------
def build_python_fmu(spec: FmuSpec, out_dir: Path) -> Path:
    from pythonfmu.builder import FmuBuilder

    root = _package_root()
    dest = out_dir / f"{spec.name}.fmu"
    with tempfile.TemporaryDirectory(prefix="cosim_fmu_") as tmp:
        tmp = Path(tmp)
        script = tmp / f"{spec.name.lower()}.py"  # module name unique per FMU
        script.write_text(_script(spec))
        stamp = tmp / "cosim_bundle.json"
        from .slave import source_hash

        stamp.write_text(json.dumps({"hash": source_hash(root), "requires": ["numpy", "pin", "scipy", "pydantic",
                                                                                "tomli-w"]}))
        FmuBuilder.build_FMU(script, dest=dest, project_files=[root / p for p in PACKAGES] + [stamp])
    cls = _slave_class(spec)
    with zipfile.ZipFile(dest) as z:
        md = z.read("modelDescription.xml").decode()
    fixed = fix_model_description(md, _units_of(cls), cls.sampled)
    _rewrite_zip(dest, {"modelDescription.xml": fixed.encode()})
    return dest


def build_gust_fmu(out_dir: Path) -> Path:
    """Compile fmus/gust/gust.c into a co-simulation FMU with its hand-written model description."""
    import fmpy

    src = Path(__file__).resolve().parent / "gust"
    headers = Path(fmpy.__file__).resolve().parent / "c-code"
    dest = out_dir / "Gust.fmu"
    with tempfile.TemporaryDirectory(prefix="cosim_gust_") as tmp:
        so = Path(tmp) / "Gust.so"
        cmd = ["gcc", "-shared", "-fPIC", "-O2", "-Wall", "-Werror", "-std=c99", f"-I{headers}",
               str(src / "gust.c"), "-o", str(so), "-lm"]
        res = subprocess.run(cmd, capture_output=True, text=True)
        if res.returncode != 0:
            raise RuntimeError(f"gcc failed on {src / 'gust.c'}:\n{res.stderr}")
        with zipfile.ZipFile(dest, "w", zipfile.ZIP_DEFLATED) as z:
            z.write(src / "modelDescription.xml", "modelDescription.xml")
            z.write(so, "binaries/linux64/Gust.so")
            z.write(src / "gust.c", "sources/gust.c")
    return dest


def _stamp_ok(fmu: Path, digest: str) -> bool:
    stamp = fmu.with_suffix(".fmu.stamp")
    return fmu.is_file() and stamp.is_file() and stamp.read_text() == digest


def build_all(out_dir: Path | str = DEFAULT_DIR, network_sizes: tuple[int, ...] = (5,), force: bool = False,
              log=print) -> dict[str, Path]:
    """Build every FMU into ``out_dir`` (reusing up-to-date ones); returns name -> path."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    digest = bundle_hash()
    built = {}
    for spec in specs(network_sizes):
        dest = out_dir / f"{spec.name}.fmu"
        d = hashlib.sha256((digest + _script(spec)).encode()).hexdigest()
        if not force and _stamp_ok(dest, d):
            built[spec.name] = dest
            continue
        log(f"building {dest}")
        build_python_fmu(spec, out_dir)
        dest.with_suffix(".fmu.stamp").write_text(d)
        built[spec.name] = dest
    gust_src = Path(__file__).resolve().parent / "gust"
    dest = out_dir / "Gust.fmu"
    d = hashlib.sha256(b"".join((gust_src / f).read_bytes() for f in ("gust.c", "modelDescription.xml"))).hexdigest()
    if force or not _stamp_ok(dest, d):
        log(f"building {dest}")
        build_gust_fmu(out_dir)
        dest.with_suffix(".fmu.stamp").write_text(d)
    built["Gust"] = dest
    return built


if __name__ == "__main__":
    build_all(sys.argv[1] if len(sys.argv) > 1 else DEFAULT_DIR)

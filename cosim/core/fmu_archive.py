"""An FMU file: its archive unpacked safely, its model description read, its capabilities checked.

Everything here happens before any FMU code runs: a file that cannot run in a fixed-step
co-simulation master (model exchange or scheduled execution only, FMI 1.0, an external tool, one
instance per process used twice) is refused with its reason, naming the file the user gave.
"""

from __future__ import annotations

import atexit
import os
import shutil
import tempfile
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

from .errors import FMUError

#: archive limits, checked before anything is extracted (raise them with these environment variables)
MAX_BYTES = int(os.environ.get("COSIM_MAX_ARCHIVE_BYTES", 512 * 2**20))
MAX_MEMBERS = int(os.environ.get("COSIM_MAX_ARCHIVE_MEMBERS", 20_000))


def safe_extract(
    path: str | Path, target: Path | None = None, kind: str = "FMU", required: str = "modelDescription.xml"
) -> Path:
    """Unzip an FMU (or SSP), refusing non-zips, absolute paths, ``..`` and links (zip slip), and
    archives whose members would unpack to more than :data:`MAX_BYTES` or number more than
    :data:`MAX_MEMBERS` (a zip bomb): nothing is written unless every member passes."""
    path = Path(path)
    if not path.is_file():
        raise FMUError(f"{path}: no such {kind} file")
    if not zipfile.is_zipfile(path):
        raise FMUError(f"{path}: not an {kind} (not a zip archive)")
    with zipfile.ZipFile(path) as z:
        infos = z.infolist()
        total = sum(i.file_size for i in infos)
        if len(infos) > MAX_MEMBERS or total > MAX_BYTES:
            raise FMUError(
                f"{path}: refusing to extract: {len(infos)} members, {total / 2**20:.0f} MiB unpacked "
                f"(limits {MAX_MEMBERS} members, {MAX_BYTES / 2**20:.0f} MiB; raise "
                "COSIM_MAX_ARCHIVE_MEMBERS or COSIM_MAX_ARCHIVE_BYTES if you trust it)"
            )
    target = Path(tempfile.mkdtemp(prefix="cosim_fmu_")) if target is None else target
    root = target.resolve()
    with zipfile.ZipFile(path) as z:
        for info in z.infolist():
            name = info.filename
            dest = (root / name).resolve()
            is_link = (info.external_attr >> 16) & 0o170000 == 0o120000
            if name.startswith(("/", "\\")) or ".." in Path(name).parts or not dest.is_relative_to(root) or is_link:
                shutil.rmtree(target, ignore_errors=True)
                raise FMUError(f"{path}: refusing to extract {name!r}: it points outside the {kind} folder (zip slip)")
        if required not in z.namelist():
            shutil.rmtree(target, ignore_errors=True)
            raise FMUError(f"{path}: not an {kind} (no {required})")
        z.extractall(root)
    return target


_extracted: dict[Path, Path] = {}


def _cleanup() -> None:
    for d in _extracted.values():
        shutil.rmtree(d, ignore_errors=True)


atexit.register(_cleanup)


def cs_attributes(unzip: Path) -> dict[str, str]:
    """The attributes of the model description's ``CoSimulation`` element (FMPy keeps only some)."""
    el = ET.parse(Path(unzip) / "modelDescription.xml").getroot().find("CoSimulation")
    return dict(el.attrib) if el is not None else {}


def open_fmu(path: str | Path, label: str | None = None):
    """``(unzip_dir, model_description)`` for an FMI 2.0 or 3.0 co-simulation or model-exchange FMU (extracted once
    per process). ``label`` is how messages name the file (an FMU inside an SSP: ``pkg.ssp:resources/x.fmu``)."""
    from fmpy import read_model_description

    path = Path(path).resolve()
    label = label or str(path)
    if path not in _extracted or not _extracted[path].exists():
        try:
            _extracted[path] = safe_extract(path)
        except FMUError as exc:
            raise FMUError(str(exc).replace(str(path), label, 1)) from None
    unzip = _extracted[path]
    try:
        root = ET.parse(unzip / "modelDescription.xml").getroot()
    except ET.ParseError as exc:
        raise FMUError(f"{label}: modelDescription.xml is not XML: {exc}") from None
    version = root.get("fmiVersion")
    if version not in ("2.0", "3.0"):
        raise FMUError(f"{label}: FMI version {version}; supported: FMI 2.0 and 3.0 co-simulation FMUs")
    if version == "3.0" and root.find("ModelVariables/ScalarVariable") is not None:
        raise FMUError(f"{label}: FMI version 3.0 declared, but its variables are FMI 2.0 ScalarVariables")
    try:
        md = read_model_description(str(unzip), validate=False)
    except Exception as exc:
        raise FMUError(f"{label}: cannot read its modelDescription.xml (FMI version {version}): {exc}") from None
    if md.coSimulation is None and md.modelExchange is None:
        has = [k for k, el in (("scheduled execution", "ScheduledExecution"),) if root.find(el) is not None]
        raise FMUError(
            f"{label}: neither a co-simulation nor a model-exchange FMU (it offers "
            f"{' and '.join(has) or 'no interface'} only); a fixed-step master steps co-simulation FMUs "
            "and integrates model-exchange ones"
        )
    # PythonFMU's FMUs declare the Python interpreter as their tool: the one running this master
    if cs_attributes(unzip).get("needsExecutionTool") == "true" and not str(md.generationTool or "").startswith(
        ("PythonFMU", "pythonfmu")
    ):
        raise FMUError(
            f"{label}: needsExecutionTool = true (generated by {md.generationTool or 'an unnamed tool'}): "
            "it runs only inside its own tool, which is not here; export it as a standalone "
            "co-simulation FMU"
        )
    problem = platform_problem(unzip, (md.coSimulation or md.modelExchange).modelIdentifier, version)
    if problem:
        raise FMUError(f"{label}: {problem}")
    return unzip, md


def platform_problem(unzip: Path, model_identifier: str, version: str) -> str | None:
    """Why the FMU has no binary this machine can load (its platform folder and library), or None."""
    from fmpy import platform, platform_tuple, sharedLibraryExtension

    here = platform if version == "2.0" else platform_tuple  # binaries/linux64 (FMI 2.0), x86_64-linux (3.0)
    lib = unzip / "binaries" / here / f"{model_identifier}{sharedLibraryExtension}"
    if lib.is_file():
        return None
    binaries = unzip / "binaries"
    has = sorted(p.name for p in binaries.iterdir() if p.is_dir()) if binaries.is_dir() else []
    sources = " (it ships sources; this master does not compile them)" if (unzip / "sources").is_dir() else ""
    return (
        f"no binary for this platform, {here} (binaries/{here}/{model_identifier}{sharedLibraryExtension}); "
        f"it has {', '.join(has) or 'no binaries'}{sources}"
    )


def single_instance(unzip: Path) -> bool:
    """Whether the FMU can be instantiated only once per process."""
    return cs_attributes(unzip).get("canBeInstantiatedOnlyOncePerProcess") == "true"

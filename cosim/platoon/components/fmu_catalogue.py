"""The platoon's FMUs: which component classes become which FMUs, built on demand.

``cosim build-fmus`` and ``backend = "fmu"`` build them into ``build/fmus`` with :mod:`fmus.build`
(reused while their sources are unchanged). Every FMU is generated from its component class's
declarations, so its parameters, defaults, units and bounds are the native component's.
"""

from __future__ import annotations

import functools
from pathlib import Path

from fmus.build import DEFAULT_DIR, FmuSpec, build_all, c_fmus, c_source_dir

from ...core.errors import FMUError
from ..errors import ScenarioError
from . import KINDS, NetworkComponent

BUILD_DIR = DEFAULT_DIR
#: model identifier of each kind's FMU (the network's carries its platoon size)
MODEL_IDENTIFIERS = {
    "plant": "UavPlant",
    "controller": "UavController",
    "reference": "UavReference",
    "attitude": "UavAttitude",
    "network": "UavNetwork{n}",
}


def model_identifier(kind: str, structure: dict[str, int] | None = None) -> str:
    return MODEL_IDENTIFIERS[kind].format(**(structure or {}))


def catalogue(network_sizes: tuple[int, ...] = (5,)) -> list[FmuSpec]:
    """Every Python FMU of the platoon (a network FMU per platoon size: its variables depend on it)."""
    out = [FmuSpec(model_identifier(k), KINDS[k]) for k in ("plant", "controller", "reference", "attitude")]
    for n in sorted(set(network_sizes)):
        if isinstance(n, bool) or not isinstance(n, int) or not 1 <= n <= 1000:
            raise ScenarioError(f"network size {n!r}: must be an integer in [1, 1000]")
        out.append(FmuSpec(model_identifier("network", {"n": n}), NetworkComponent, (("n", n),)))
    return out


def ensure_fmus(
    network_sizes: tuple[int, ...] = (5,),
    out_dir: Path | str = BUILD_DIR,
    force: bool = False,
    log=lambda msg: None,
    fmi3: bool = False,
) -> dict[str, Path]:
    """Build (or reuse) every FMU; model identifier -> path. ``fmi3``: also every Python FMU as an
    FMI 3.0 FMU (``UavPlantFmi3``, ...; vectors as array variables)."""
    specs = catalogue(network_sizes)
    return build_all(specs, out_dir, force=force, log=log, fmi3=specs if fmi3 else None)


def builtin_path(name: str, where: str = "", out_dir: Path | str = BUILD_DIR) -> Path:
    """The built file of a shipped C FMU (``builtin:Gust``), building it if needed."""
    if name not in c_fmus():
        raise ScenarioError(f"{where}: no builtin FMU {name!r} (builtin: {', '.join(c_fmus())})")
    return build_all([], out_dir, log=lambda m: None)[name]


def builtin_model_description(name: str, where: str = ""):
    """The model description of a shipped C FMU, read from its sources (nothing is built)."""
    from fmpy import read_model_description

    if name not in c_fmus():
        raise FMUError(f"{where}: no builtin FMU {name!r} (builtin: {', '.join(c_fmus())})")
    return read_model_description(str(c_source_dir(name) / "modelDescription.xml"), validate=False)


# --- native FMUs: the compiled core behind the FMI C API (fmus/native_build.py) -----------------------
#: model identifier of each kind's native FMU (and its FMI 3.0 package: ...Fmi3)
NATIVE_IDENTIFIERS = {
    "plant": "UavPlantNative",
    "attitude": "UavAttitudeNative",
    "reference": "UavReferenceNative",
    "network": "UavNetwork{n}Native",
}


@functools.lru_cache(maxsize=1)  # read by every native FMU's build
def _shipped_vehicle_files() -> dict[str, str]:
    """resources/vehicles/<name>.txt of every shipped vehicle: what the plant FMU reads of its URDF."""
    import robots

    from ...vehicle.dynamics import VehicleDynamics
    from .plant import vehicle_file

    return {f"vehicles/{name}.txt": vehicle_file(VehicleDynamics(robots.path(name))) for name in robots.available()}


def native_catalogue(network_sizes: tuple[int, ...] = (5,)) -> list:
    """Every native FMU: (spec, constants); a network FMU per platoon size, as :func:`catalogue`."""
    from controllers.params import PAPER_DIAG_M
    from fmus.native_build import NativeSpec

    ident = NATIVE_IDENTIFIERS
    return [
        (
            NativeSpec(ident["plant"], KINDS["plant"], "plant.cpp", _shipped_vehicle_files),
            {"PAPER_DIAG_M": PAPER_DIAG_M},
        ),
        (NativeSpec(ident["attitude"], KINDS["attitude"], "attitude.cpp", _shipped_vehicle_files), {}),
        (NativeSpec(ident["reference"], KINDS["reference"], "reference.cpp"), {}),
    ] + [
        (
            NativeSpec(ident["network"].format(n=n), NetworkComponent, "network.cpp", structure=(("n", n),)),
            {"NETWORK_SIZE": (n,)},
        )
        for n in sorted(set(network_sizes))
    ]


def ensure_native_fmus(
    out_dir: Path | str = BUILD_DIR, force: bool = False, log=lambda msg: None, network_sizes: tuple[int, ...] = (5,)
) -> dict[str, Path]:
    """Build (or reuse: a stamp of its sources, variables and resources) every native FMU into
    ``out_dir``, the FMI 2.0 and the FMI 3.0 package of each; model identifier -> path."""
    from fmus.native_build import build_native_fmus, fmi3_identifier

    catalogue(network_sizes)  # the sizes checked as for the Python FMUs
    jobs = native_catalogue(network_sizes)
    built = {}
    for (spec, _), path in zip(jobs, build_native_fmus(jobs, Path(out_dir), force=force, log=log)):
        built[spec.model_identifier] = path
        built[fmi3_identifier(spec.model_identifier)] = path.with_name(f"{fmi3_identifier(spec.model_identifier)}.fmu")
    return built

"""``cosim export-ssp``: a scenario's system description as an SSP package for other engines.

The package is :func:`cosim.core.ssp.write_ssp` of :func:`cosim.platoon.running.assembly.describe`, with each
component's FMU (built on demand) and the scenario itself (``resources/scenario.toml``), so that
``cosim run X.ssp`` gets the platoon's metrics and log back.
"""

from __future__ import annotations

from pathlib import Path

from ...core.ssp import write_ssp
from ...core.system import ComponentSpec
from ..components.fmu_catalogue import BUILD_DIR, ensure_fmus, model_identifier
from ..running.assembly import fmu_source
from ..scenario.description import describe
from ..scenario.model import Scenario


def export_ssp(sc: Scenario, out: Path | str, fmu_dir: Path | str = BUILD_DIR) -> Path:
    desc = describe(sc)
    built = ensure_fmus((sc.platoon.count,), fmu_dir)

    def fmu_of(spec: ComponentSpec) -> Path:
        if spec.kind == "fmu":
            return fmu_source(spec, fmu_dir)
        return built[model_identifier(spec.kind, dict(spec.structure))]

    return write_ssp(desc, fmu_of, out, {"scenario.toml": sc.to_toml().encode()})

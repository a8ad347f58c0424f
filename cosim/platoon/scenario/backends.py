"""How a platoon's components are instantiated, named once: ``native`` (the component classes in this
process) or ``fmu`` (each from its FMU, through FMPy), as a scenario's ``run.backend`` chooses;
``ssp`` is a package's own (``cosim run X.ssp``: every component from the package)."""

from __future__ import annotations

from typing import Literal, get_args

RunBackend = Literal["native", "fmu"]
Backend = Literal["native", "fmu", "ssp"]
#: what ``run.backend`` and ``cosim run --backend`` accept
BACKENDS: tuple[str, ...] = get_args(RunBackend)

"""The root of the project's error family. Each layer defines its own subclasses next to its code
(``cosim.core.errors``, ``cosim.vehicle.errors``, ``cosim.platoon.errors``); the command line maps
exactly this family to "bad input", exit status 2 (``controllers.ParameterError`` is
``cosim.core.errors.ParameterError``: the law declares its parameters with ``cosim.core.variables.Param``)."""

from __future__ import annotations


class CosimError(Exception):
    """Base of every error this package raises on purpose."""

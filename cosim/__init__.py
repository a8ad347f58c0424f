"""UAV platoon co-simulation: Pinocchio plants from URDF, controller components, FMUs, MCAP logs."""

from __future__ import annotations


def __getattr__(name: str) -> str:
    """``__version__``: the installed distribution's version (a source tree that is not installed:
    0.0.0+source), read at its first use, so that importing the package imports nothing: the ``cosim``
    executable's first lines, which handle Ctrl-C, run before any import of weight."""
    if name == "__version__":
        from .distribution import installed_version

        return installed_version("uav-platoon-cosim") or "0.0.0+source"
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")

"""UAV platoon co-simulation: Pinocchio plants from URDF, controller components, FMUs, MCAP logs."""

from .distribution import installed_version

#: the installed distribution's version; a source tree that is not installed: 0.0.0+source
__version__ = installed_version("uav-platoon-cosim") or "0.0.0+source"

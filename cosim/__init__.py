"""UAV platoon co-simulation: Pinocchio plants from URDF, controller components, FMUs, MCAP logs."""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("uav-platoon-cosim")
except PackageNotFoundError:  # running from a source tree that is not installed
    __version__ = "0.0.0+source"

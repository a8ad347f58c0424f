"""The paper's generalized coordinates ``eta = [x, y, z, phi, theta, psi]`` (world position, ZYX Euler
angles; docs/control-law.md §1): their names, in eta order, for every message, figure and key that
names an axis. Imports nothing, so the log readers can use it without loading Pinocchio."""

from typing import Literal, get_args

Axis = Literal["x", "y", "z", "phi", "theta", "psi"]
AXES: tuple[Axis, ...] = get_args(Axis)

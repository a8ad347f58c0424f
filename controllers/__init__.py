"""Control laws for UAV platoons, numpy (numba for the batched kernel): no FMI, no logging, no I/O.

Implements Wang, Fang, Li, "Predefined-Time Platoon Control of Unmanned Aerial Vehicle with
Range-Limited Communication" (Drones 2024, 8, 263) as reconstructed in docs/control-law.md.
"""

from .gains import gain_problems, gamma, max_admissible_step, resolve_gains
from .law import Diagnostics, Law, Measurement, PlatoonController, State, step
from .params import DEFAULT_PRESET, PRESETS, ControllerParams, ParameterError, preset
from .rbf import RBFNetwork

__all__ = [
    "DEFAULT_PRESET",
    "PRESETS",
    "ControllerParams",
    "Diagnostics",
    "Law",
    "Measurement",
    "ParameterError",
    "PlatoonController",
    "RBFNetwork",
    "State",
    "gain_problems",
    "gamma",
    "max_admissible_step",
    "preset",
    "resolve_gains",
    "step",
]

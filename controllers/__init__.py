"""Control laws for UAV platoons: the paper's law's parameters, presets and gains, and its step run by
the compiled core (every equation once, in C++: cosim/compiled_core/law.hpp). No FMI, no logging,
no I/O.

Implements Wang, Fang, Li, "Predefined-Time Platoon Control of Unmanned Aerial Vehicle with
Range-Limited Communication" (Drones 2024, 8, 263) as reconstructed in docs/control-law.md.
"""

from .batch import LawBatch
from .controller import PlatoonController
from .gains import gain_problems, max_admissible_step, resolve_gains
from .law import Diagnostics, Law, Measurement
from .params import DEFAULT_PRESET, PRESETS, ControllerParams, ParameterError, preset
from .rbf import RBFNetwork

__all__ = [
    "DEFAULT_PRESET",
    "PRESETS",
    "ControllerParams",
    "Diagnostics",
    "Law",
    "LawBatch",
    "Measurement",
    "ParameterError",
    "PlatoonController",
    "RBFNetwork",
    "gain_problems",
    "max_admissible_step",
    "preset",
    "resolve_gains",
]

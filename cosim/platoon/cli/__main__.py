"""``python -m cosim.platoon.cli``."""

from . import console

console()

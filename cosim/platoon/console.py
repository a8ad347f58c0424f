"""The ``cosim`` executable's entry point: the command line imported with the cyclic collector off.

Importing the command line (numba, numpy, pydantic, Pinocchio and ours) makes objects that live as
long as the process; the collector, on, passes over them again and again while they are made (about
250 passes, 40-50 ms of every command). Off for the imports, then on again, and what the imports
made frozen (``gc.freeze`` in :func:`cosim.platoon.cli.console`), so that its later passes are over
what the command itself makes.
"""

from __future__ import annotations

import gc


def console() -> None:
    """``cosim``: :func:`cosim.platoon.cli.console`, imported with the collector off."""
    gc.disable()
    try:
        from .cli import console as cli_console
    finally:
        gc.enable()
    cli_console()


if __name__ == "__main__":  # python -m cosim.platoon.console: the executable's own path
    console()

"""The ``cosim`` executable's entry point: the command line imported with the cyclic collector off.

Importing the command line (numba, numpy, pydantic, Pinocchio and ours) makes objects that live as
long as the process; the collector, on, passes over them again and again while they are made (about
250 passes, 40-50 ms of every command). Off for the imports, and what they made frozen before it
is on again (:func:`cosim.platoon.collector.collector_off`; ``cosim run`` imports the run's modules
so too), so that its later passes are over what the command itself makes.
"""

from __future__ import annotations

from .collector import collector_off


def console() -> None:
    """``cosim``: :func:`cosim.platoon.cli.console`, imported with the collector off."""
    with collector_off(freeze=True):
        from .cli import console as cli_console
    cli_console()


if __name__ == "__main__":  # python -m cosim.platoon.console: the executable's own path
    console()

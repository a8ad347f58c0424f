"""The ``cosim`` executable's entry point: the command line imported with the cyclic collector off.

Importing the command line (numpy, pydantic, Pinocchio and ours) makes objects that live as long as
the process; the collector, on, passes over them again and again while they are made. Off for the
imports, and what they made frozen before it is on again
(:func:`cosim.platoon.collector.collector_off`; ``cosim run`` imports the run's modules so too), so
that its later passes are over what the command itself makes.
"""

# nothing else at the top: gc, os and sys are loaded before any line of ours runs, so from the first
# line of ours to the try below no import can be interrupted outside it
import gc
import os
import sys

#: the exit status of a command interrupted (Ctrl-C) before it began or after it ended: 128 + SIGINT,
#: as a shell reports it; a command interrupted while it works says so itself and exits 1
EXIT_INTERRUPTED = 130


def console() -> None:
    """``cosim``: :func:`cosim.platoon.cli.console`, imported with the collector off. Ctrl-C at any
    moment of it (the imports, the parsing, the exit) ends it with one line, never a traceback."""
    try:
        was = gc.isenabled()
        gc.disable()  # before the first import (the collector's module, and typing, contextlib with it)
        # imported here, inside the try: a Ctrl-C while Python compiles it is then ours to report
        from .collector import collector_off

        with collector_off(freeze=True, was=was):
            from .cli import console as cli_console
        cli_console()
    except KeyboardInterrupt:
        interrupted()


def interrupted() -> None:
    """One line and exit 130, without the interpreter's shutdown (a second Ctrl-C could interrupt it:
    nothing of the command is open yet, or all of it is closed)."""
    try:
        print("interrupted", file=sys.stderr, flush=True)
    finally:
        os._exit(EXIT_INTERRUPTED)


if __name__ == "__main__":  # python -m cosim.platoon.console: the executable's own path
    console()

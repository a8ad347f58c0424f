"""The cyclic collector off around imports that make objects living as long as the process."""

from __future__ import annotations

import gc
from contextlib import contextmanager
from typing import Iterator


@contextmanager
def collector_off(freeze: bool = False, was: bool | None = None) -> Iterator[None]:
    """The cyclic collector off inside (as it was, after); ``freeze``: what was made inside, and
    everything else alive then, frozen before the collector is on again (``gc.freeze``: else the
    first allocation after it passes over all of it), for imports a command makes late too (``cosim
    run``'s of the run, Pinocchio and pydantic among them, which the collector on would pass over again
    and again). ``was``: whether it was on (a caller that turned it off before importing this module)."""
    was = gc.isenabled() if was is None else was
    gc.disable()
    try:
        yield
    finally:
        if freeze:
            gc.freeze()
        if was:
            gc.enable()

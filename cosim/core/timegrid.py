"""The fixed grid a fixed-step master runs on, decided in one place.

A span is a whole number of steps ``h`` when ``span / h`` is within a relative ``REL_TOL`` of an
integer ``>= 1``: floating-point quotients such as ``30 / 0.001 = 30000.000000000004`` are, a step
that does not divide the span (``1 / 0.3``) is not. Used for the run's horizon, a component's own
period and a scenario's controller period alike.
"""

from __future__ import annotations

import math

#: relative tolerance on ``span / h`` (far above the rounding of one division, far below a step)
REL_TOL = 1e-9


def whole_steps(span: float, h: float) -> int | None:
    """``span / h`` as an ``int >= 1`` when it is a whole number of steps, else None."""
    n = span / h
    if not math.isfinite(n):
        return None
    k = round(n)
    if k < 1 or abs(n - k) > REL_TOL * max(1.0, n):
        return None
    return int(k)

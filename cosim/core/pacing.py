"""Real-time pacing: simulated time kept at ``factor`` x wall time, never changing the results.

:class:`RealTimePacer` is an observer: at every communication point it sleeps until the wall
clock reaches ``(t - t0) / factor`` after the first point, and counts the points where the run is
more than one macro step (of wall time) behind instead: overruns. It reads nothing and writes
nothing of the system, so a paced run computes exactly the numbers of an unpaced one.
"""

from __future__ import annotations

import math
import time
from typing import Callable


class RealTimePacer:
    every = 1

    def __init__(self, factor: float = 1.0, on_overrun: Callable[[float, float], None] | None = None):
        if not (isinstance(factor, (int, float)) and math.isfinite(factor) and factor > 0):
            raise ValueError(f"real-time factor {factor!r}: must be a number > 0")
        self.factor = float(factor)
        self.on_overrun = on_overrun
        self.overruns = 0  # communication points reached later than one macro step behind
        self.max_late = 0.0  # s of wall time
        self.wall = 0.0  # s of wall time from the first point to the end
        self._wall0: float | None = None
        self._late = False

    def start(self, system, t0: float, h: float, n_steps: int) -> None:
        self.t0, self.h = float(t0), float(h)

    def observe(self, k: int, t: float, system) -> None:
        now = time.perf_counter()
        if self._wall0 is None:
            self._wall0 = now
        late = now - (self._wall0 + (t - self.t0) / self.factor)
        if late < 0:
            time.sleep(-late)
            self._late = False
        elif late > self.h / self.factor:
            self.overruns += 1
            self.max_late = max(self.max_late, late)
            if not self._late and self.on_overrun is not None:  # one event per late stretch
                self.on_overrun(t, late)
            self._late = True
        else:
            self._late = False

    def finish(self, result) -> None:
        if self._wall0 is not None:
            # the last step: wait until its end, so the run lasts its simulated time
            end = self._wall0 + (result.t_end - self.t0) / self.factor
            now = time.perf_counter()
            if now < end:
                time.sleep(end - now)
            self.wall = time.perf_counter() - self._wall0

    def metrics(self) -> dict:
        return {"factor": self.factor, "overruns": self.overruns, "max_late_s": self.max_late, "wall_s": self.wall}

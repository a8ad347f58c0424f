"""A progress bar as an observer (tqdm): it reads nothing of the system and changes nothing."""

from __future__ import annotations

from typing import Any

from .orchestrator import RunResult
from .system import System


class ProgressBar:
    """Shows macro steps done; updates about 200 times a run, so it costs nothing per step."""

    every = 1

    def __init__(self, description: str = ""):
        self.description = description
        self._bar: Any = None  # a tqdm bar once started (tqdm is imported then, not at import)

    def start(self, system: System, t0: float, h: float, n_steps: int) -> None:
        from tqdm import tqdm

        self.every = max(1, n_steps // 200)
        self._done = 0
        self._bar = tqdm(
            total=n_steps, unit="step", unit_scale=True, mininterval=0.5, leave=False, desc=self.description or None
        )

    def observe(self, k: int, t: float, system: System) -> None:
        self._bar.update(k - self._done)
        self._done = k

    def finish(self, result: RunResult) -> None:
        if self._bar is not None:
            self._bar.close()
            self._bar = None

"""The platoon's links transcribed plainly (paper Section 2, Assumption 2; docs/control-law.md §2): a
list of the samples in flight, each UAV's predecessor sample delivered ``latency`` steps late where the
two were within range when it was sent and it was not lost, held otherwise. The oracle the compiled
core's network (cosim/compiled_core/network.hpp) is held to."""

from __future__ import annotations

import numpy as np


class Network:
    """``n`` UAVs; outputs per UAV ``i`` (0-based rows): ``pred`` (n, 3, 6), ``link_up``, ``distance``,
    ``pred_valid`` (n,), from the starts of the component's declaration (0, 1, 0, 1)."""

    def __init__(self, n: int, p: dict):
        self.n, self.p = n, p
        self.rng = np.random.default_rng(p["seed"])
        self.pred = np.zeros((n, 3, 6))
        self.link_up, self.distance, self.pred_valid = np.ones(n), np.zeros(n), np.ones(n)
        self.buffer: list[tuple[np.ndarray, np.ndarray]] = []

    def _outputs(self, now, sample, lost, forced) -> None:
        states, valid = sample
        self.distance = np.linalg.norm(now[0][1:, 0, :3] - now[0][:-1, 0, :3], axis=1)
        d = np.linalg.norm(states[1:, 0, :3] - states[:-1, 0, :3], axis=1)  # measured at sending
        up = d <= self.p["range"]
        if lost is not None:
            up &= ~lost
        up[0] = True  # UAV 1 follows the reference itself
        if forced:
            up[forced - 1] = False
        for i in np.flatnonzero(up):  # row i of the sample is UAV i + 1's predecessor
            self.pred[i] = states[i]
            self.pred_valid[i] = valid[i]
        self.link_up = up.astype(float)

    def initialize(self, states: np.ndarray, valid: np.ndarray) -> None:
        """``states`` (n + 1, 3, 6) of the reference and each UAV, ``valid`` (n + 1,)."""
        now = (states.copy(), valid.copy())
        self.buffer = [now] * self.p["latency_steps"]
        self._outputs(now, now, None, 0)

    def step(self, t: float, states: np.ndarray, valid: np.ndarray) -> None:
        p = self.p
        loss = p["loss_probability"]
        if p["burst_probability"] > loss and p["burst_start"] <= t < p["burst_stop"]:
            loss = p["burst_probability"]
        lost = self.rng.random(self.n) < loss if loss else None
        forced = p["fault_uav"] if (0 < p["fault_uav"] <= self.n and p["fault_start"] <= t < p["fault_stop"]) else 0
        now = (states.copy(), valid.copy())
        self.buffer.append(now)
        self._outputs(now, self.buffer.pop(0), lost, forced)

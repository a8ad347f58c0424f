"""Range-limited predecessor links (paper Section 2, Assumption 2) with optional latency and loss."""

from __future__ import annotations

from typing import Any, Mapping

import numpy as np

from ... import compiled_core as compiled
from ...core.compiled_run import part_of
from ...core.component import Component
from ...core.variables import Param, Variable, stacked
from .units import ETA_UNITS

QUANTITIES = ("eta", "eta_dot", "eta_ddot")
#: a UAV's outputs, in declaration order: pred eta, eta', eta'' (18), link_up, distance, pred_valid
BLOCK = 21


class NetworkComponent(Component):
    """Inputs: the reference (``eta_0``, ...) and every UAV state (``eta_1``, ...), and their
    ``valid_i`` flags. Outputs per UAV ``i``: the predecessor state as received (``pred_eta_i``,
    ...), ``link_up_i``, ``distance_i`` and ``pred_valid_i`` (the received sample's flag) (true distance
    to the predecessor at ``t``; ``i = 1``: to the reference, informative only, that link never drops).

    A link is up while the distance between a UAV and its predecessor is at most ``range``
    (``kappa_c``); ``latency_steps`` delays every sample by that many macro steps;
    ``loss_probability`` drops a sample (seeded, reproducible). Structure: ``n``, the platoon size.
    """

    kind = "network"
    sampled = True
    params = (
        Param("range", 10.0, "communication range kappa_c", "m", gt=0.0),
        Param("latency_steps", 0, "delay of every sample in macro steps", ge=0, le=100_000),
        Param("loss_probability", 0.0, "probability that a sample is lost", ge=0.0, lt=1.0),
        Param("seed", 0, "seed of the loss process", ge=0),
        Param("fault_uav", 0, "link fault: the UAV whose link to its predecessor is forced down; 0: none", ge=0),
        Param("fault_start", 0.0, "link fault: start", "s"),
        Param("fault_stop", 0.0, "link fault: end (down over [start, stop))", "s"),
        Param("burst_probability", 0.0, "loss burst: loss probability of every link during the burst", ge=0.0, le=1.0),
        Param("burst_start", 0.0, "loss burst: start", "s"),
        Param("burst_stop", 0.0, "loss burst: end ([start, stop))", "s"),
    )

    @classmethod
    def declare(cls, n: int = 5) -> list[Variable]:
        vs = []
        for i in range(0, n + 1):
            who = "the reference" if i == 0 else f"UAV {i}"
            for q in QUANTITIES:
                vs.append(Variable(f"{q}_{i}", "input", 6, ETA_UNITS[q], f"{q} of {who}"))
        for i in range(0, n + 1):  # after the states, which stay one block of the exchange buffer
            who = "the reference" if i == 0 else f"UAV {i}"
            vs.append(
                Variable(f"valid_{i}", "input", 1, "", f"{who}'s sample came from it (its valid output)", boolean=True)
            )
        for i in range(1, n + 1):
            for q in QUANTITIES:
                vs.append(
                    Variable(f"pred_{q}_{i}", "output", 6, ETA_UNITS[q], f"{q} of UAV {i}'s predecessor, as received")
                )
            vs.append(Variable(f"link_up_{i}", "output", 1, "", f"UAV {i} receives its predecessor", 1.0, boolean=True))
            vs.append(Variable(f"distance_{i}", "output", 1, "m", f"distance of UAV {i} to its predecessor"))
            vs.append(
                Variable(
                    f"pred_valid_{i}",
                    "output",
                    1,
                    "",
                    f"UAV {i}'s predecessor sample, as received, came "
                    "from the predecessor (held with it while the link is down)",
                    1.0,
                    boolean=True,
                )
            )
        return vs

    def __init__(self, name: str, parameters: Mapping[str, Any] | None = None, n: int = 5):
        if isinstance(n, bool) or not isinstance(n, int) or n < 1:
            raise ValueError(f"{name}: platoon size n = {n!r}: must be an integer >= 1")
        super().__init__(name, self.declare(n))
        self.p = self.resolve(parameters, f"{name}: ")
        self.n = n
        self.range = self.p["range"]
        self.rebind()

    def rebind(self) -> None:
        n = self.n
        ins = [self.inputs[f"{q}_{i}"] for i in range(n + 1) for q in QUANTITIES]
        view = stacked(ins)  # the flat exchange buffer holds them as one block
        valid = stacked([self.inputs[f"valid_{i}"] for i in range(n + 1)])  # (n + 1, 1)
        out = _output_block([self.outputs[v.name] for v in self.variables.values() if v.causality == "output"])
        #: the core's rows: the exchange buffer's own where it holds the inputs and the outputs as blocks,
        #: else arrays of this component's, copied from the inputs and into the outputs around each step
        self._copies = view is None or valid is None or out is None
        if self._copies:
            self._states, self._valid, self._out = np.zeros((n + 1, 18)), np.zeros((n + 1, 1)), np.zeros((n, BLOCK))
        else:
            assert view is not None and valid is not None and out is not None
            self._states, self._valid, self._out = view.reshape(n + 1, 18), valid, out
        self._core: Any = None  # made by setup

    def setup(self, start_time: float) -> None:
        # numpy's default_rng(seed) stream, drawn by the core (rng.hpp), as the native network FMU draws it
        self._rng = compiled.core().Pcg64(int(self.p["seed"]))
        self._core = compiled.core().Network(self.n, int(self.p["latency_steps"]), float(self.range))
        self._core.bind(self._states, self._valid, self._out)

    def _copy_in(self) -> None:
        if self._copies:
            n = self.n
            for i in range(n + 1):
                for j, q in enumerate(QUANTITIES):
                    self._states[i, 6 * j : 6 * j + 6] = self.inputs[f"{q}_{i}"]
                self._valid[i, 0] = self.inputs[f"valid_{i}"][0]

    def _copy_out(self) -> None:
        if self._copies:
            for i in range(1, self.n + 1):
                row = self._out[i - 1]
                for j, q in enumerate(QUANTITIES):
                    self.outputs[f"pred_{q}_{i}"][:] = row[6 * j : 6 * j + 6]
                self.outputs[f"link_up_{i}"][0] = row[18]
                self.outputs[f"distance_{i}"][0] = row[19]
                self.outputs[f"pred_valid_{i}"][0] = row[20]

    def initialize(self, t0: float) -> None:
        if self._copies:  # the outputs' starts: what the core's rows hold until it writes them
            self._copy_in()
            for i in range(1, self.n + 1):
                self._out[i - 1, 18], self._out[i - 1, 20] = 1.0, 1.0
        self._core.initialize()
        self._copy_out()

    def do_step(self, t: float, h: float) -> None:
        p = self.p
        loss = p["loss_probability"]
        if p["burst_probability"] > loss and p["burst_start"] <= t < p["burst_stop"]:
            loss = p["burst_probability"]
        lost = self._rng.random(self.n) < loss if loss else None
        forced = p["fault_uav"] if (0 < p["fault_uav"] <= self.n and p["fault_start"] <= t < p["fault_stop"]) else 0
        self._copy_in()
        self._core.step(lost, int(forced))
        self._copy_out()

    def compiled_part(self) -> Any:
        """:meth:`do_step` as a part of a compiled run of steps (:mod:`cosim.core.compiled_run`) where it is
        the same at every point: no loss draw, no burst, no link fault, and the core on the exchange
        buffer's own rows; else None."""
        p = self.p
        if self._copies or p["loss_probability"] > 0 or p["burst_probability"] > 0 or 0 < p["fault_uav"] <= self.n:
            return None
        return part_of(self._core)


def _output_block(outputs: list[np.ndarray]) -> np.ndarray | None:
    """A writeable (n, 21) view of the outputs (declaration order) when they lie back to back in one
    buffer, as the flat exchange buffer holds them; else None."""
    if not outputs or any(a.ndim != 1 or a.base is None or a.base is not outputs[0].base for a in outputs):
        return None
    if any(a.strides[0] != a.itemsize or a.dtype != np.float64 for a in outputs):
        return None
    start = outputs[0].__array_interface__["data"][0]
    offset = 0
    for a in outputs:
        if a.__array_interface__["data"][0] != start + offset:
            return None
        offset += a.nbytes
    n, rem = divmod(offset // 8, BLOCK)
    if rem:
        return None
    return np.lib.stride_tricks.as_strided(outputs[0], shape=(n, BLOCK), strides=(BLOCK * 8, 8), writeable=True)

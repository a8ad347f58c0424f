"""Range-limited predecessor links (paper Section 2, Assumption 2) with optional latency and loss."""

from __future__ import annotations

import functools
from typing import Any, Mapping, NamedTuple

import numba
import numpy as np

from ...core.compiled_run import part_step_for
from ...core.component import Component
from ...core.variables import Param, Variable, stacked
from ...kernel_cache import njit
from ...native_call import NativeFunction, call_native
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
        self._snap_view = None if view is None else view.reshape(n + 1, 3, 6)
        self._ins = ins
        self._valid_in = [self.inputs[f"valid_{i}"] for i in range(n + 1)]
        self._valid_view = stacked(self._valid_in)  # (n + 1, 1) when the buffer holds them back to back
        self._valid_out = [self.outputs[f"pred_valid_{i}"] for i in range(1, n + 1)]
        self._pred = [[self.outputs[f"pred_{q}_{i}"] for q in QUANTITIES] for i in range(1, n + 1)]
        self._up = np.zeros(n)
        self._dist = np.zeros(n)
        self._up_out = [self.outputs[f"link_up_{i}"] for i in range(1, n + 1)]
        self._dist_out = [self.outputs[f"distance_{i}"] for i in range(1, n + 1)]
        # (n, size) writeable views of the outputs when the flat buffer holds them as rows
        views = [stacked([self.outputs[f"pred_{q}_{i}"] for i in range(1, n + 1)], writeable=True) for q in QUANTITIES]
        views += [stacked(self._up_out, writeable=True), stacked(self._dist_out, writeable=True)]
        rows = [v for v in views if v is not None]
        self._rows = rows if len(rows) == len(views) else None
        self._block = _output_block([self.outputs[v.name] for v in self.variables.values() if v.causality == "output"])
        self._no_loss = np.zeros(n, dtype=np.bool_)
        self._deliver_kernel: Any = None  # _deliver_block's entry point, looked up at its first call
        self._ring_kernel: Any = None  # _ring_step's, bound to the ring (setup)

    def setup(self, start_time: float) -> None:
        self._rng = np.random.default_rng(self.p["seed"])
        self._buffer: list[tuple[np.ndarray, np.ndarray]] = []
        #: where the inputs are one block of the exchange buffer and the outputs one (n, 21) block: the
        #: samples in flight in a ring of latency + 1 slots, sample k in slot k % (latency + 1), so that
        #: the slot after the one just written holds sample k - latency (the list above, without its
        #: allocations and its pop(0)); ``_ring[w]`` is written at each step
        self._ring: tuple[np.ndarray, np.ndarray] | None = None
        if self._block is not None and self._snap_view is not None and self._valid_view is not None:
            slots = self.p["latency_steps"] + 1
            self._ring = (np.empty((slots, self.n + 1, 3, 6)), np.empty((slots, self.n + 1)))
        self._ring_kernel = None  # bound to this ring at its first call
        self._w = np.zeros(1, np.int64)  # the slot written last: an array, which a compiled part shares

    def _snapshot(self) -> tuple[np.ndarray, np.ndarray]:
        """All inputs at this point: eta, eta', eta'' of the reference and each UAV (n + 1, 3, 6), and
        their valid flags (n + 1,)."""
        if self._valid_view is not None:
            valid = self._valid_view[:, 0].copy()
        else:
            valid = np.array([x[0] for x in self._valid_in])
        if self._snap_view is not None:
            return self._snap_view.copy(), valid
        return np.array(self._ins).reshape(self.n + 1, 3, 6), valid

    @staticmethod
    def _neighbour_distances(eta: np.ndarray) -> np.ndarray:
        """(n,): distance of UAV i to its predecessor (i = 1: to the reference), from eta (n + 1, 6)."""
        d = eta[1:, :3] - eta[:-1, :3]
        return np.sqrt(d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1] + d[:, 2] * d[:, 2])

    def _deliver(
        self, sample: tuple[np.ndarray, np.ndarray], lost: np.ndarray | None, forced: int | None = None
    ) -> None:
        """Write outputs from the delivered snapshot; distances are measured at sending time."""
        snap, valid = sample
        up = self._link_up(snap, lost, forced)
        for i in np.flatnonzero(up):  # row i of snap is UAV i + 1's predecessor
            self._valid_out[i][0] = valid[i]  # its flag travels with its sample
        self._deliver_state(snap, up)

    def _link_up(self, snap: np.ndarray, lost: np.ndarray | None, forced: int | None) -> np.ndarray:
        d = self._neighbour_distances(snap[:, 0])
        up = d <= self.range
        if lost is not None:
            up &= ~lost
        up[0] = True  # UAV 1 follows the reference itself: no range or loss applies to it
        if forced is not None:
            up[forced - 1] = False
        return up

    def _deliver_state(self, snap: np.ndarray, up: np.ndarray) -> None:
        if self._rows is not None:
            pe, pd, pa, u, _ = self._rows
            rows = np.flatnonzero(up)
            pe[rows], pd[rows], pa[rows] = snap[rows, 0], snap[rows, 1], snap[rows, 2]
            u[:, 0] = up
            return
        for i in np.flatnonzero(up):
            out = self._pred[i]
            out[0][:], out[1][:], out[2][:] = snap[i, 0], snap[i, 1], snap[i, 2]
        for u, v in zip(self._up_out, up):
            u[0] = 1.0 if v else 0.0

    def _distances(self, sample: tuple[np.ndarray, np.ndarray]) -> None:
        d = self._neighbour_distances(sample[0][:, 0])
        if self._rows is not None:
            self._rows[4][:, 0] = d
            return
        for o, v in zip(self._dist_out, d):
            o[0] = v

    def _step_outputs(
        self,
        now: tuple[np.ndarray, np.ndarray],
        sample: tuple[np.ndarray, np.ndarray],
        lost: np.ndarray | None,
        forced: int | None,
    ) -> None:
        """The distances at ``now`` and the delivered ``sample``: compiled into the output block when
        the exchange buffer holds the outputs as one (n, 21) block, else :meth:`_distances` and
        :meth:`_deliver` (the reference, which a test holds the compiled path bit-identical to)."""
        if self._block is not None:
            snap, valid = sample
            lost_ = self._no_loss if lost is None else lost
            args = (now[0], snap, valid, lost_, 0 if forced is None else int(forced), float(self.range), self._block)
            if self._deliver_kernel is None:  # the arguments' types never change: looked up once
                self._deliver_kernel = _deliver_block.compile(tuple(numba.typeof(a) for a in args))
            self._deliver_kernel(*args)
            return
        self._distances(now)
        self._deliver(sample, lost, forced)

    def initialize(self, t0: float) -> None:
        if self._ring is not None:  # every slot the initial sample, as the list below holds it
            assert self._snap_view is not None and self._valid_view is not None  # where there is a ring
            snaps, valids = self._ring
            snaps[:], valids[:] = self._snap_view, self._valid_view[:, 0]
            self._w[0] = 0
            self._ring_step(self._no_loss, 0)
            return
        snap = self._snapshot()
        self._buffer = [snap] * self.p["latency_steps"]  # after each append, [0] is k - latency
        self._step_outputs(snap, snap, None, None)

    def do_step(self, t: float, h: float) -> None:
        p = self.p
        loss = p["loss_probability"]
        if p["burst_probability"] > loss and p["burst_start"] <= t < p["burst_stop"]:
            loss = p["burst_probability"]
        lost = self._rng.random(self.n) < loss if loss else None
        forced = p["fault_uav"] if (0 < p["fault_uav"] <= self.n and p["fault_start"] <= t < p["fault_stop"]) else None
        if self._ring is not None:
            self._w[0] = (self._w[0] + 1) % self._ring[0].shape[0]
            self._ring_step(self._no_loss if lost is None else lost, 0 if forced is None else int(forced))
            return
        now = self._snapshot()
        self._buffer.append(now)
        snap = self._buffer.pop(0)
        self._step_outputs(now, snap, lost, forced)

    def _ring_step(self, lost: np.ndarray, forced: int) -> None:
        """This point's sample into the ring's slot ``_w``, and the outputs from it and from the sample
        ``latency`` steps old, in one compiled call (:func:`_ring_step`)."""
        if self._ring_kernel is None:  # the arguments' types never change: looked up once, bound to the arrays
            assert self._ring is not None and self._snap_view is not None and self._valid_view is not None
            fixed = (self._snap_view, self._valid_view, *self._ring, float(self.range), self._block)
            kernel = _ring_step.compile(tuple(numba.typeof(a) for a in (*fixed, 0, lost, forced)))
            self._ring_kernel = functools.partial(kernel, *fixed)
        self._ring_kernel(int(self._w[0]), lost, forced)

    def compiled_part(self) -> Any:
        """:meth:`do_step` as a part of a compiled run of steps (:mod:`cosim.core.compiled_run`), where the
        samples go through the ring and no step draws a loss or forces a link down (no loss, no burst,
        no link fault: the same step at every point), else None."""
        p = self.p
        if (
            self._ring is None
            or p["loss_probability"] > 0
            or p["burst_probability"] > 0
            or 0 < p["fault_uav"] <= self.n
        ):
            return None
        assert self._snap_view is not None and self._valid_view is not None  # where there is a ring
        assert self._block is not None
        snaps, valids = self._ring
        fixed = (self._snap_view, self._valid_view, snaps, valids, float(self.range), self._block)
        step = NativeFunction(_ring_step, tuple(numba.typeof(a) for a in (*fixed, 0, self._no_loss, 0)))
        return RingPart(step, *fixed, self._w, self._no_loss)


class RingPart(NamedTuple):
    """A network's step as a part (:meth:`NetworkComponent.compiled_part`): :func:`_ring_step` (called by
    address: ``cosim/native_call.py``) and its arrays, ``w`` (1,) the slot written last, ``lost`` (n,)
    no loss."""

    step: NativeFunction
    states: np.ndarray
    valid: np.ndarray
    snaps: np.ndarray
    valids: np.ndarray
    comm_range: float
    out: np.ndarray
    w: np.ndarray
    lost: np.ndarray


@part_step_for(RingPart)
def _ring_part_step(w, k, t, h):  # pragma: no cover (compiled)
    slot = (w.w[0] + 1) % w.snaps.shape[0]  # do_step's, then its _ring_step
    w.w[0] = slot
    call_native(w.step, (w.states, w.valid, w.snaps, w.valids, w.comm_range, w.out, slot, w.lost, 0))
    return -1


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


@njit(cache=True)
def _ring_step(states, valid, snaps, valids, comm_range, out, w, lost, forced):  # pragma: no cover (compiled)
    """:meth:`NetworkComponent.do_step` after the loss draw: the inputs ``states`` (n + 1, 3, 6) and
    ``valid`` (n + 1, 1) copied into slot ``w`` of the ring ``snaps`` (L + 1, n + 1, 3, 6), ``valids``
    (L + 1, n + 1), then :func:`_deliver_block` with that sample as ``now`` and the one in the next slot,
    written ``L`` steps before (this one when L = 0), as the delivered sample."""
    for i in range(states.shape[0]):  # loops, not slice assignment: a smaller kernel, quicker to load
        valids[w, i] = valid[i, 0]
        for q in range(3):
            for k in range(6):
                snaps[w, i, q, k] = states[i, q, k]
    d = (w + 1) % snaps.shape[0]
    _deliver_block(snaps[w], snaps[d], valids[d], lost, forced, comm_range, out)


@njit(cache=True)
def _deliver_block(now, snap, valid, lost, forced, comm_range, out):  # pragma: no cover (compiled)
    """:meth:`NetworkComponent._distances` and ``_deliver`` in one loop over the UAVs: ``now``, ``snap``
    (n + 1, 3, 6) states (row 0 the reference), ``valid`` (n + 1,), ``lost`` (n,) bool, ``forced`` the
    UAV whose link is forced down (0: none), ``out`` (n, 21) the outputs (``BLOCK``)."""
    n = out.shape[0]
    for i in range(n):
        dx = now[i + 1, 0, 0] - now[i, 0, 0]
        dy = now[i + 1, 0, 1] - now[i, 0, 1]
        dz = now[i + 1, 0, 2] - now[i, 0, 2]
        out[i, 19] = np.sqrt(dx * dx + dy * dy + dz * dz)  # the true distance at t
        dx = snap[i + 1, 0, 0] - snap[i, 0, 0]
        dy = snap[i + 1, 0, 1] - snap[i, 0, 1]
        dz = snap[i + 1, 0, 2] - snap[i, 0, 2]
        up = np.sqrt(dx * dx + dy * dy + dz * dz) <= comm_range and not lost[i]  # measured at sending
        if i == 0:
            up = True  # UAV 1 follows the reference itself: no range or loss applies to it
        if i == forced - 1:
            up = False
        if up:  # row i of snap is UAV i + 1's predecessor; its flag travels with its sample
            for q in range(3):
                for k in range(6):
                    out[i, 6 * q + k] = snap[i, q, k]
            out[i, 20] = valid[i]
        out[i, 18] = 1.0 if up else 0.0

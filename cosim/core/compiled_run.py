"""Runs of macro steps in one compiled call, where every part of a step has a compiled form.

The orchestrator's loop (:meth:`~cosim.core.orchestrator.Orchestrator.run`) calls, at every point
``k``, each sampled group's transfer and step, then the observers, then the continuous groups'
transfers and steps: a few microseconds of Python around each compiled call, about 15 us of a 50 us
step of the paper's platoon. Where every group and every observer that sees each point offers a
*part*, :func:`_advance` makes the same calls, in the same order, for many points at a time, and
returns to Python only where Python is needed:

* at a point where an observer without a part observes (a log written in the run's own process at
  its every tenth point, a progress bar): after the sampled groups and the parts of the observers,
  before the continuous groups, where the loop calls the observers;
* where an observer's part asks for its Python (a monitor's new event; a log's hand-off to its process,
  :class:`~cosim.core.log_process.SnapshotPart`, with 16 points to send or its ring full);
* where a group's part fails (its code, which the group turns into its own exception);
* after at most :data:`SEGMENT` points, so that a stop request is seen within a few milliseconds.

A part is a NamedTuple of the arrays and numbers its group's step works on. Its :func:`part_step`
``(w, k, t, h) -> int`` (an overload chosen by the part's class, :func:`is_part`; declared with
:func:`part_step_for`) is the compiled code that its group's ``step(t, h)`` (or its observer's
``observe``) calls, on the same arrays: -1 to go on, else a code that stops the run of steps there.
The loop in Python stays the reference: ``Orchestrator(..., compiled_run=False)`` takes it, and
tests/test_compiled_run.py holds the two to the same bits.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any, NamedTuple

import numba
import numpy as np
from numba import literal_unroll, types
from numba.extending import overload

from ..kernel_cache import njit
from .exchange import _copy

__all__ = [
    "AFTER",
    "BEFORE",
    "DONE",
    "OBSERVE",
    "SEGMENT",
    "NoWork",
    "copy_part",
    "is_part",
    "part_step",
    "part_step_for",
    "parts_type",
]

#: where :func:`_advance` returned: a sampled group's part failed, the observers are to run in Python,
#: a continuous group's part failed, or the run's last point is done
BEFORE, OBSERVE, AFTER, DONE = 0, 1, 2, 3

#: the most points one call runs (about 30 ms of the paper's platoon): a stop request waits no longer
SEGMENT = 512


def part_step(w, k, t, h):  # pragma: no cover (its implementations are numba overloads, by w's type)
    """The compiled step of part ``w`` at point ``k``, time ``t``, over ``h``: -1, or a code that stops."""
    raise NotImplementedError(f"no compiled step for {type(w).__name__}")


#: a step with nothing to do (a constant reference): the orchestrator leaves it out of the parts
NoWork = object()


class CopyPart(NamedTuple):
    """A group's inputs' transfer ``inbuf[dst] = outbuf[src]`` as a part."""

    inbuf: np.ndarray  # (N,) float64
    outbuf: np.ndarray  # (M,) float64
    dst: np.ndarray  # (m,) intp
    src: np.ndarray  # (m,) intp


def copy_part(inbuf: np.ndarray, outbuf: np.ndarray, dst: np.ndarray, src: np.ndarray) -> CopyPart:
    """The transfer of :func:`~cosim.core.exchange.bind_copy` (which checked the arrays) as a part."""
    return CopyPart(inbuf, outbuf, dst, src)


def is_part(w, cls: type) -> bool:
    """Whether numba type ``w`` is that of a part of the NamedTuple class ``cls`` (what a ``part_step``
    overload dispatches on). Parts are NamedTuples rather than structs: a struct needs a compiled
    constructor, whose load (3-4 ms each) every run would pay; a NamedTuple's arrays are unwrapped at
    each call, about 1 us for a platoon's parts, once in many points."""
    return isinstance(w, types.BaseNamedTuple) and getattr(w, "instance_class", None) is cls


def part_step_for(cls: type) -> Callable[[Callable[..., int]], Callable[..., int]]:
    """``@part_step_for(Part)`` over ``step(w, k, t, h) -> int``: ``step`` is the compiled
    :func:`part_step` of the parts of NamedTuple class ``Part`` (a numba overload chosen by
    :func:`is_part`); it is compiled into its caller, :func:`_advance`."""

    def register(step: Callable[..., int]) -> Callable[..., int]:
        @overload(part_step)
        def _part_step(w, k, t, h):
            return step if is_part(w, cls) else None

        return step

    return register


@part_step_for(CopyPart)
def _copy_step(w, k, t, h):  # pragma: no cover (compiled)
    _copy(w.inbuf, w.outbuf, w.dst, w.src)
    return -1


@njit(cache=True)
def _parts(parts, k, t, h):  # pragma: no cover (compiled)
    """Each of ``parts`` in order until one returns a code: ``(its index, its code)``, or ``(-1, -1)``."""
    i = 0
    at = -1
    code = -1
    for w in literal_unroll(parts):
        if at < 0:
            c = part_step(w, k, t, h)
            if c >= 0:
                at = i
                code = c
        i += 1
    return at, code


@njit(cache=True)
def _observers(parts, k, t, h):  # pragma: no cover (compiled)
    """Every one of ``parts`` (the observers' parts) at this point: a bit mask of those that returned a code."""
    i = 0
    asked = 0
    for w in literal_unroll(parts):
        if part_step(w, k, t, h) >= 0:
            asked |= 1 << i
        i += 1
    return asked


@njit(cache=True)
def _advance(before, observe, after, k, resume, k_stop, n_steps, t0, h):  # pragma: no cover (compiled)
    """Points ``k``, ``k + 1``, ... as the orchestrator's loop steps them: ``before`` (the sampled groups'
    transfers and steps, in order), ``observe`` (the observers' parts), ``after`` (the continuous groups'
    transfers and steps); with ``resume``, point ``k``'s ``after`` first (its observers ran in Python).
    Returns ``(k, where, index, code)``: ``BEFORE`` or ``AFTER`` with the failing part's index and code,
    ``OBSERVE`` with the observers' mask of those that asked (at ``k_stop`` at the latest), or ``DONE``
    at ``k = n_steps``. Each tuple holds at least one part (a :class:`NoWorkPart` where none)."""
    if resume:
        at, code = _parts(after, k, t0 + k * h, h)
        if at >= 0:
            return k, AFTER, at, code
        k += 1
    while k < n_steps:
        t = t0 + k * h
        at, code = _parts(before, k, t, h)
        if at >= 0:
            return k, BEFORE, at, code
        asked = _observers(observe, k, t, h)
        if asked or k == k_stop:
            return k, OBSERVE, 0, asked
        at, code = _parts(after, k, t, h)
        if at >= 0:
            return k, AFTER, at, code
        k += 1
    return k, DONE, 0, 0


class NoWorkPart(NamedTuple):
    """A part that does nothing: what fills a tuple of :func:`_advance` that would be empty."""

    unused: np.ndarray


@part_step_for(NoWorkPart)
def _no_work_step(w, k, t, h):  # pragma: no cover (compiled)
    return -1


def no_work_part() -> NoWorkPart:
    return NoWorkPart(np.zeros(0))


def parts_type(parts: tuple) -> types.BaseTuple:
    """numba's type of a tuple of parts (``numba.typeof(parts)``), made from the parts' fields' types:
    ``numba.typeof`` of a part looks its class up among the types it knows first (a
    ``functools.singledispatch`` whose checks against abstract base classes, for a class it has not
    seen, took 64 ms for a run's part classes), where its fields are arrays, numbers and structs."""
    return types.BaseTuple.from_types(
        [types.BaseTuple.from_types([numba.typeof(x) for x in p], type(p)) for p in parts]
    )


def advance_entry(before: tuple, observe: tuple, after: tuple):
    """:func:`_advance`'s compiled entry for these parts' types (looked up once: numba's typing of a
    tuple of structs at every call costs about 25 us)."""
    sig: tuple[Any, ...] = tuple(parts_type(p) for p in (before, observe, after))
    sig += (numba.int64, numba.boolean, numba.int64, numba.int64, numba.float64, numba.float64)
    return _advance.compile(sig)


class CompiledRun:
    """An orchestrator's points run by :func:`_advance`: ``before`` and ``after`` the parts of the sampled
    and the continuous groups with their transfers, in step order, each ``(part, its group)`` (None for a
    transfer); ``observed`` the observers with a part, ``(part, observer)``; ``others`` the ``every`` of the
    observers without one, at whose points the call returns."""

    def __init__(
        self,
        before: Sequence[tuple[Any, Any]],
        observed: Sequence[tuple[Any, Any]],
        after: Sequence[tuple[Any, Any]],
        others: list[int],
        t0: float,
        h: float,
    ):
        self.groups = ([g for _, g in before], [g for _, g in after])
        self.parts = tuple(tuple(p for p, _ in x) or (no_work_part(),) for x in (before, observed, after))
        self.observed = {id(o): j for j, (_, o) in enumerate(observed)}
        self._objects = [o for _, o in observed]  # alive while their ids are keys
        self.others, self.t0, self.h = others, t0, h
        self._entry = advance_entry(*self.parts)
        self.k = 0  #: the next point to step
        self.pending = False  #: point k's continuous groups are still to step (its observers ran in Python)
        self._asked = 0
        self._failure: tuple[object, int] | None = None

    def __contains__(self, observer: object) -> bool:
        return id(observer) in self.observed

    def _next_stop(self, k: int, n_steps: int) -> int:
        """The first point from ``k`` at which an observer without a part observes (at most a segment on)."""
        stop = min(n_steps - 1, k + SEGMENT)
        for every in self.others:
            stop = min(stop, -(-k // every) * every)
        return stop

    def advance(self, n_steps: int) -> tuple[int, Any]:
        """Step on from :attr:`k`: ``(k, None)`` at a point whose observers are to run in Python
        (:attr:`pending` then), or ``k = n_steps`` after the last; ``(k, group)`` where ``group``'s part
        failed at point ``k`` (then :meth:`raise_failure`)."""
        resume = self.pending
        first = self.k + 1 if resume else self.k
        k, where, at, code = self._entry(
            *self.parts, self.k, resume, self._next_stop(first, n_steps), n_steps, self.t0, self.h
        )
        self.k = k
        self.pending = where == OBSERVE
        if where == OBSERVE:  # its continuous groups come first in the next call
            self._asked = code
            return k, None
        if where == DONE:
            return k, None
        group = self.groups[0 if where == BEFORE else 1][at]
        self._failure = (group, code)
        return k, group

    def raise_failure(self, t: float) -> None:
        """Raise the failed group's error for its part's code, as its step would (it names the member)."""
        assert self._failure is not None
        group, code = self._failure
        group.part_failed(code, t, self.h)  # type: ignore[attr-defined]  # a group that made a part

    def resume(self, observer: object, k: int, t: float, system: object) -> None:
        """``observer``'s Python at point ``k``, where its part asked for it (a new event), or at every
        return to Python where the observer says so (``resume_at_every_return``: a log's hand-off, whose
        points go to its process with the events made at the returns)."""
        if self._asked >> self.observed[id(observer)] & 1 or getattr(observer, "resume_at_every_return", False):
            observer.resume(k, t, system)  # type: ignore[attr-defined]  # an observer that made a part

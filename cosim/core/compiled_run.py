"""Runs of macro steps in one call of the compiled core, where every part of a step has a compiled form.

The orchestrator's loop (:meth:`~cosim.core.orchestrator.Orchestrator.run`) calls, at every point
``k``, each sampled group's transfer and step, then the observers, then the continuous groups'
transfers and steps. Where every group and every observer that sees each point offers a *part*, the
core's ``Run`` (cosim/compiled_core/run.hpp) makes the same calls, in the same order, for many points at
a time, and returns to Python only where Python is needed:

* at a point where an observer without a part observes (a log written in the run's own process at
  its every tenth point, a progress bar): after the sampled groups and the parts of the observers,
  before the continuous groups, where the loop calls the observers;
* where an observer's part asks for its Python (a monitor's new event; a log's hand-off to its process
  with 16 points to send or its ring full);
* where a group's part fails (its code, which the group turns into its own exception);
* after at most :data:`SEGMENT` points, so that a stop request is seen within a few milliseconds.

A part (:class:`Part`) is an object of the core and its C entry point (``step_address``: the object, the
point ``k``, ``t``, ``h``; -1 to go on, else a code that stops the run of steps there), the same object
its group's ``step(t, h)`` (or its observer's ``observe``) calls. The loop in Python stays:
``Orchestrator(..., compiled_run=False)`` takes it, and tests/test_compiled_run.py holds the two to the
same bits.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, NamedTuple

from .. import compiled_core

__all__ = ["AFTER", "BEFORE", "DONE", "OBSERVE", "SEGMENT", "NoWork", "Part", "CompiledRun", "part_of"]

#: where a run of steps returned: a sampled group's part failed, the observers are to run in Python,
#: a continuous group's part failed, or the run's last point is done (run.hpp's Where)
BEFORE, OBSERVE, AFTER, DONE = 0, 1, 2, 3

#: the most points one call runs (about 30 ms of the paper's platoon): a stop request waits no longer
SEGMENT = 512

#: a step with nothing to do (a constant reference): the orchestrator leaves it out of the parts
NoWork = object()


class Part(NamedTuple):
    """A step of the core's as a part of a run of steps: its C entry point's address, the address of
    the object it steps, and that object (alive as long as the part)."""

    step: int
    address: int
    core: Any


def part_of(core: Any) -> Part:
    """The part of a core object that has a C entry point (``step_address``) and an ``address``."""
    return Part(int(core.step_address), int(core.address), core)


class CompiledRun:
    """An orchestrator's points run by the core: ``before`` and ``after`` the parts of the sampled and the
    continuous groups with their transfers, in step order, each ``(part, its group)`` (None for a
    transfer); ``observed`` the observers with a part, ``(part, observer)``; ``others`` the ``every`` of the
    observers without one, at whose points the call returns."""

    def __init__(
        self,
        before: Sequence[tuple[Part, Any]],
        observed: Sequence[tuple[Part, Any]],
        after: Sequence[tuple[Part, Any]],
        others: list[int],
        t0: float,
        h: float,
    ):
        self.groups = ([g for _, g in before], [g for _, g in after])
        self.parts = tuple(tuple(p for p, _ in x) for x in (before, observed, after))
        self.observed = {id(o): j for j, (_, o) in enumerate(observed)}
        self._objects = [o for _, o in observed]  # alive while their ids are keys
        self.others, self.t0, self.h = others, t0, h
        self._run = compiled_core.core().Run(*([(p.step, p.address) for p in x] for x in self.parts), t0, h)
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
        k, where, at, code = self._run.advance(self.k, resume, self._next_stop(first, n_steps), n_steps)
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

"""Fixed-step master: steps the components of a :class:`~cosim.core.system.System` and calls observers.

Time points are ``t_k = t0 + k h`` (never accumulated). At each point ``k``:

* Gauss-Seidel (default): the *sampled* components (network, controllers) step first, in data-flow
  order, each reading the newest outputs: the network samples the plants at ``t_k``, the
  controllers compute ``tau_k`` from those samples, then the plants integrate ``[t_k, t_k+1]``
  with ``tau_k`` (no delay).
* Jacobi: every input is set from the outputs at the start of the step, then every component
  steps (as OSP libcosim does): the plant applies ``tau_{k-1}``, one step of extra delay.

Observers see point ``k`` after the sampled components stepped and before the plants did, so
the controllers' diagnostics and the plants' states they read belong to the same ``t_k``.
A failing component stops the run; observers are always finished (logs closed and valid); an observer
that cannot finish (a log on a full disk) fails a run that was ok, after the others are finished.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, replace
from typing import Any, Callable, Literal, Protocol, Sequence

import numpy as np

from .compiled_run import CompiledRun, NoWork, part_of
from .component import Batch, Component
from .errors import ComponentFailure, RunConfigError, SimulationTerminated, WiringError
from .exchange import bind_copy
from .signals import StopRequest, held
from .system import MASTERS, Master, System, Transform, validate
from .timegrid import whole_steps
from .variables import Causality, vector_index

#: how a run ended
Status = Literal["ok", "failed", "interrupted"]


@dataclass
class RunResult:
    status: Status
    steps: int  # macro steps completed
    t_end: float  # time reached [s]
    wall_time: float  # [s], setup included
    failure: ComponentFailure | None = None
    #: the component that ended the run before t_stop by asking to (status stays "ok")
    terminated_by: str | None = None
    #: [s] of ``wall_time`` before the first step: the observers' start (a log's file, its process),
    #: the components' setup, the initial exchange and the compiled runs' parts (their kernels' loads);
    #: ``wall_time - setup_time`` is the stepping itself
    setup_time: float = 0.0
    #: ``time.perf_counter()`` when the run began (its setup's start): the first step began at
    #: ``started + setup_time``. On Linux that clock is the machine's (``CLOCK_MONOTONIC``), so a
    #: process that started this one finds from it how long the start-up before the run took
    started: float = 0.0

    @property
    def real_time_factor(self) -> float:
        return self.t_end / self.wall_time if self.wall_time > 0 else math.inf


class Observer(Protocol):
    """What watches a run. It may also have ``ready()``, called once after the run's setup and before
    its first step: an observer whose start went on elsewhere (a log's process opening its file)
    raises there why it failed."""

    every: int  # observe every k-th point

    def start(self, system: System, t0: float, h: float, n_steps: int) -> None: ...
    def observe(self, k: int, t: float, system: System) -> None: ...
    def finish(self, result: RunResult) -> None: ...


def gauss_seidel_order(system: System) -> list[Component]:
    """Sampled components in data-flow order (topological over their connections), then the rest."""
    comps = system.components
    sampled = [n for n, c in comps.items() if c.sampled]
    deps = {
        n: {con.src for con in system.connections if con.dst == n and con.src in sampled and con.src != n}
        for n in sampled
    }
    order: list[str] = []
    while deps:
        ready = [n for n, d in deps.items() if not d - set(order)]
        if not ready:
            raise WiringError(f"algebraic loop between sampled components: {sorted(deps)}")
        for n in ready:
            order.append(n)
            del deps[n]
    return [comps[n] for n in order] + [c for n, c in comps.items() if not c.sampled]


def _layout(comps: list[Component], causality: Causality) -> dict[tuple[str, str], tuple[int, int]]:
    """Offsets of every variable in one flat buffer: components in step order, variables in
    declaration order, so consecutive components of one class have same-shaped rows."""
    out, k = {}, 0
    for c in comps:
        for v in c.of(causality):
            out[(c.name, v.name)] = (k, k + v.size)
            k += v.size
    return out


class Orchestrator:
    """Steps a system on the grid ``t0 + k h`` with one of the masters.

    Fast paths, none of which changes a number: every component's inputs and outputs become views of
    two flat buffers, so each exchange (a Gauss-Seidel level, or the whole Jacobi step) is one
    indexed copy; consecutive components of one class with equal :meth:`Component.batch_key` that do
    not feed each other are stepped by one :class:`~cosim.core.component.Batch` (``batch=False``
    steps every component on its own, for tests that hold the two equal).
    """

    def __init__(
        self,
        system: System,
        h: float,
        t_start: float,
        t_stop: float,
        master: Master = "gauss-seidel",
        observers: Sequence[Observer] = (),
        batch: bool = True,
        compiled_run: bool = True,
        grid_steps: bool = False,
    ):
        if master not in MASTERS:
            raise RunConfigError(f"master = {master!r}: allowed values are {', '.join(MASTERS)}")
        if not (h > 0 and math.isfinite(h)):
            raise RunConfigError(f"macro step h = {h!r}: must be > 0")
        n = whole_steps(t_stop - t_start, h)
        #: ``grid_steps``: each step spans from its point to the next, ``t0 + (k + 1) h - t_k`` (not ``h``,
        #: which differs from it in the last bits), and a span that is no whole number of steps ends
        #: with a shorter one at ``t_stop``: FMPy's ``simulate_fmu`` (FMI allows any step size). Else
        #: every step is ``h`` and the span a whole number of them.
        self.grid_steps = grid_steps
        self.t_stop = float(t_start) + (n or 0) * float(h)  # the last grid point (a whole number of steps)
        if n is None and grid_steps and math.isfinite(t_stop - t_start) and t_stop - t_start > 0:
            n, self.t_stop = math.ceil((t_stop - t_start) / h), float(t_stop)
        if n is None:
            raise RunConfigError(f"t_stop - t_start = {t_stop - t_start} s must be a positive multiple of h = {h} s")
        problems = validate(system)
        if problems:
            raise WiringError("the system's wiring is wrong:\n  " + "\n  ".join(problems))
        for c in system.components.values():  # an input is set only where a connection feeds it
            c.connect_inputs(frozenset(vector_index(con.dst_var)[0] for con in system.connections if con.dst == c.name))
        self.system, self.h, self.t0, self.master = system, float(h), float(t_start), master
        self.n_steps = n
        self.observers = list(observers)
        self.order = gauss_seidel_order(system)
        self._m = {c.name: self._decimation(c) for c in self.order}
        slower = [c.name for c in self.order if self._m[c.name] != 1]
        if grid_steps and slower:
            raise RunConfigError(
                f"{', '.join(slower)} step slower than h: steps to the grid points need every component at h"
            )
        self._bind_flat()
        sampled = [c for c in self.order if c.sampled]
        continuous = [c for c in self.order if not c.sampled]
        self._sampled = self._groups(sampled, batch)
        self._continuous = self._groups(continuous, batch)
        self._plans = {id(g): self._plan(g.members) for g in self._sampled + self._continuous}
        # each group with its step multiple m: it steps at k % m == 0 over m h (one period)
        self._sampled_m = [(g, self._m[g.members[0].name]) for g in self._sampled]
        self._continuous_m = [(g, self._m[g.members[0].name]) for g in self._continuous]
        self._jacobi_plan = self._plan(self.order)
        self._copies: dict[int, Callable[[], None] | None] = {}
        #: runs of steps in one compiled call where every part has one (cosim/core/compiled_run.py);
        #: False: this loop steps every point (the reference the compiled run is held to)
        self.compiled_run = compiled_run
        #: how the last run's points were stepped: "compiled runs" (of many points a call) or "loop"
        self.stepped_by = "loop"

    def _copy_of(self, plan: list[tuple[int, np.ndarray, np.ndarray, Transform | None]]) -> Callable[[], None] | None:
        """The plan's transfer as one compiled copy (:func:`~cosim.core.exchange.bind_copy`) where it is one
        untransformed entry at every step (one rate everywhere: the common case), a no-op where it is
        empty, else None (:meth:`_transfer` then walks it). Bound on first use, at the run's start."""
        key = id(plan)
        if key not in self._copies:
            if not plan:
                self._copies[key] = _nothing
            elif len(plan) == 1 and plan[0][0] == 1 and plan[0][3] is None and plan[0][1].size:
                self._copies[key] = bind_copy(self.inbuf, self.outbuf, plan[0][1], plan[0][2])
            else:
                self._copies[key] = None
        return self._copies[key]

    def _compiled(
        self,
        sampled: list[tuple[Batch[Any], int, Callable[[], None] | None]],
        continuous: list[tuple[Batch[Any], int, Callable[[], None] | None]],
        watchers: list[tuple[Observer, int]],
    ) -> CompiledRun | None:
        """The Gauss-Seidel loop's points as runs of compiled calls (:mod:`cosim.core.compiled_run`), or
        None where some of a point's work has no compiled part: a group without one, a rate other than
        the macro step's, a transfer that is not one compiled copy, an observer of every point without
        one. Called after the groups' setup (the parts are made of the arrays it made)."""

        def steps(groups):
            parts: list[tuple[Any, Batch[Any] | None]] = []
            for g, m, copy in groups:
                part = g.compiled_part()
                if m != 1 or part is None or (copy is None):
                    return None
                if copy is not _nothing:
                    parts.append((part_of(copy), None))
                if part is not NoWork:
                    parts.append((part, g))
            return parts

        before, after = steps(sampled), steps(continuous)
        if before is None or after is None:
            return None
        observed = []
        for o, every in watchers:
            part = getattr(o, "compiled_part", lambda: None)()
            if part is not None:
                observed.append((part, o))
            elif every == 1:
                return None  # it would stop the compiled call at every point
        others = [every for o, every in watchers if all(o is not p for _, p in observed)]
        return CompiledRun(before, observed, after, others, self.t0, self.h)

    def _span(self, k: int, m: int) -> float:
        """The step from point ``k`` over ``m`` macro steps."""
        if not self.grid_steps:
            return m * self.h
        end = self.t_stop if k + m >= self.n_steps else self.t0 + (k + m) * self.h
        return end - (self.t0 + k * self.h)

    def _decimation(self, c: Component) -> int:
        """How many macro steps one step of ``c`` spans (its period / h, a whole number)."""
        p = getattr(c, "period", None)
        if p is None:
            return 1
        m = whole_steps(p, self.h)
        if m is None:
            raise RunConfigError(
                f"component {c.name!r}: period {p!r} s is not a whole multiple of the macro step h = {self.h} s"
            )
        return m

    # --- flat buffers and batches ---------------------------------------------------------------
    def _bind_flat(self) -> None:
        self._in_at = _layout(self.order, "input")
        self._out_at = _layout(self.order, "output")
        self.inbuf = np.zeros(max((b for _, b in self._in_at.values()), default=0))
        self.outbuf = np.zeros(max((b for _, b in self._out_at.values()), default=0))
        for c in self.order:
            for name, arr in list(c.inputs.items()):
                a, b = self._in_at[(c.name, name)]
                self.inbuf[a:b] = arr
                c.inputs[name] = self.inbuf[a:b]
            for name, arr in list(c.outputs.items()):
                a, b = self._out_at[(c.name, name)]
                self.outbuf[a:b] = arr
                c.outputs[name] = self.outbuf[a:b]
            c.rebind()

    def _rows(self, members: list[Component], causality: Causality, buf: np.ndarray) -> np.ndarray:
        at = self._in_at if causality == "input" else self._out_at
        names = [v.name for v in members[0].of(causality)]
        if not names:
            return np.zeros((len(members), 0))
        a, b = at[(members[0].name, names[0])][0], at[(members[-1].name, names[-1])][1]
        return buf[a:b].reshape(len(members), -1)

    def _groups(self, comps: list[Component], batch: bool) -> list[Batch[Any]]:
        linked: dict[str, set[str]] = {}  # each component's connected neighbours, either way
        for con in self.system.connections:
            linked.setdefault(con.src, set()).add(con.dst)
            linked.setdefault(con.dst, set()).add(con.src)
        groups: list[list[Component]] = []
        for c in comps:
            g = groups[-1] if groups else None
            key = c.batch_key() if batch else None
            if (
                g is not None
                and key is not None
                and type(g[0]) is type(c)
                and g[0].batch_key() == key
                and self._m[g[0].name] == self._m[c.name]
                and linked.get(c.name, set()).isdisjoint(m.name for m in g)  # c does not feed the group
            ):
                g.append(c)
            else:
                groups.append([c])
        out: list[Batch[Any]] = []
        for g in groups:
            if len(g) == 1 or g[0].batch_key() is None or not batch:
                out.append(_Single(g[0]))
            else:
                out.append(
                    type(g[0]).make_batch(g, self._rows(g, "input", self.inbuf), self._rows(g, "output", self.outbuf))
                )
        return out

    @staticmethod
    def _range(at: dict[tuple[str, str], tuple[int, int]], comp: str, var: str) -> range:
        """Flat-buffer indices of ``comp.var``: a whole vector (``eta``) or one entry (``eta[3]``)."""
        if (comp, var) in at:
            return range(*at[(comp, var)])
        base, idx = vector_index(var)
        a, _ = at[(comp, base)]
        assert idx is not None  # not a whole variable (above), so an entry of a vector
        return range(a + idx, a + idx + 1)

    def _plan(self, members: list[Component]) -> list[tuple[int, np.ndarray, np.ndarray, Transform | None]]:
        """``(L, dst, src, transform)``: indices into the flat buffers of every scalar connected into
        ``members``, by the period ``L`` (in macro steps) at which the connection transfers and the
        transformation it applies (None: a copy).

        A connection transfers when both its ends are at a common point of their grids, every
        ``lcm(m_src, m_dst)`` macro steps (as OSP libcosim's fixed-step algorithm does): a slower
        component's inputs are sampled at its own steps, and its outputs, which hold the values at
        the end of its step, reach the others only once time has caught up with them. With one rate
        everywhere and no transformation this is one plan entry with ``L = 1``."""
        names = {m.name for m in members}
        by: dict[tuple[int, Transform | None], tuple[list[int], list[int]]] = {}
        for con in self.system.connections:
            if con.dst in names:
                L = math.lcm(self._m[con.src], self._m[con.dst])
                dst, src = by.setdefault((L, con.transform), ([], []))
                dst.extend(self._range(self._in_at, con.dst, con.dst_var))
                src.extend(self._range(self._out_at, con.src, con.src_var))
        plain = sorted((k for k in by if k[1] is None), key=lambda k: k[0])
        return [
            (L, np.array(by[(L, tr)][0], dtype=np.intp), np.array(by[(L, tr)][1], dtype=np.intp), tr)
            for L, tr in plain + [k for k in by if k[1] is not None]
        ]

    def _transfer(self, plan: list[tuple[int, np.ndarray, np.ndarray, Transform | None]], k: int) -> None:
        for L, dst, src, tr in plan:
            if k % L == 0 and dst.size:
                self.inbuf[dst] = self.outbuf[src] if tr is None else tr(self.outbuf[src])

    def _pull(self, group: Batch[Any], k: int = 0) -> None:
        self._transfer(self._plans[id(group)], k)

    def _outputs(self) -> np.ndarray:
        return self.outbuf.copy()

    def _initial_exchange(self, t0: float) -> None:
        """FMI initialization mode: pull inputs and ``initialize`` in data-flow order, repeated until no
        output changes (at most one pass per component, as OSP libcosim iterates), so that e.g. a
        follower's first command sees its predecessor's acceleration under the predecessor's first
        command rather than free fall. Every component is inside initialization mode for the whole
        exchange and leaves it once, after it settled (FMI 2.0 section 4.2.4, FMI 3.0 section 4.2.2)."""
        self._settle(t0)
        for c in self.order:
            c.exit_initialization(t0)

    def _settle(self, t0: float) -> None:
        before = self._outputs()
        singles = {c.name: _Single(c) for c in self.order}
        for g in singles.values():
            self._plans[id(g)] = self._plan(g.members)
        for _ in range(len(self.order) + 1):
            for c in self.order:
                self._pull(singles[c.name])
                c.initialize(t0)
            after = self._outputs()
            if np.array_equal(after, before):
                return
            changed, before = after != before, after
        moving = [f"{c}.{v}" for (c, v), (a, b) in self._out_at.items() if changed[a:b].any()]
        raise WiringError(
            "initial values do not settle: an algebraic loop in the initialization data flow; still "
            f"changing after {len(self.order) + 1} passes: {', '.join(moving)}"
        )

    def run(self) -> RunResult:
        wall0 = time.perf_counter()
        h, t0, N = self.h, self.t0, self.n_steps
        jacobi = self.master == "jacobi"
        grid = self.grid_steps  # steps to the grid points (a lone FMU's run): else every step is m h
        jacobi_plan = self._jacobi_plan
        # each group with its step multiple and its inputs' transfer in one compiled copy, where it is one
        sampled = [(g, m, self._copy_of(self._plans[id(g)])) for g, m in self._sampled_m]
        continuous = [(g, m, self._copy_of(self._plans[id(g)])) for g, m in self._continuous_m]
        jacobi_copy = self._copy_of(jacobi_plan)
        watchers = [(o, max(1, int(o.every))) for o in self.observers]
        k, t, current, group = 0, t0, None, None
        setup: float | None = None  # set before the first step (a run failing in its setup: all its wall time)
        fast: CompiledRun | None = None
        status: Status = "ok"
        failure = None
        terminated_by = None
        stop = StopRequest()
        try:
            stop.install()
            for o, _ in watchers:  # first, so a log exists even when setup fails
                o.start(self.system, t0, h, N)
            for current in self.order:
                current.setup(t0)
            current = None
            for g in self._sampled + self._continuous:
                g.setup(t0)
            self._initial_exchange(t0)
            current = None
            # the compiled runs step by h
            fast = (
                self._compiled(sampled, continuous, watchers)
                if self.compiled_run and not (jacobi or self.grid_steps)
                else None
            )
            self.stepped_by = "compiled runs" if fast is not None else "loop"
            for o, _ in watchers:  # what an observer started elsewhere is ready (a log's process: its file)
                ready = getattr(o, "ready", None)
                if ready is not None:
                    ready()
            setup = time.perf_counter() - wall0
            k = 0
            while k < N or (fast is not None and fast.pending):
                if stop.requested is not None:  # Ctrl-C or SIGTERM: stop here, between two steps
                    raise KeyboardInterrupt
                if fast is not None:  # many points in one compiled call, up to where Python is needed
                    k, group = fast.advance(N)
                    t = t0 + k * h
                    if group is not None:
                        fast.raise_failure(t)  # the group's own error, as its step raises it
                    if k >= N:
                        break
                else:
                    t = t0 + k * h
                    if jacobi:
                        if jacobi_copy is not None:
                            jacobi_copy()
                        else:
                            self._transfer(jacobi_plan, k)
                    for group, m, copy in sampled:
                        if k % m:
                            continue  # between its steps a slower component's outputs hold
                        if not jacobi:  # its inputs are sampled at its own step
                            if copy is not None:
                                copy()
                            else:
                                self._pull(group, k)
                        group.step(t, self._span(k, m) if grid else m * h)
                    group = None
                for o, every in watchers:
                    if fast is not None and o in fast:
                        fast.resume(o, k, t, self.system)  # its part saw this point; its Python, if it asked
                    elif k % every == 0:
                        o.observe(k, t, self.system)
                if fast is not None:  # its next call begins with this point's continuous groups
                    k += 1
                    continue
                for group, m, copy in continuous:
                    if k % m:
                        continue
                    if not jacobi:
                        if copy is not None:
                            copy()
                        else:
                            self._pull(group, k)
                    group.step(t, self._span(k, m) if grid else m * h)
                group = None
                k += 1
            k, t = N, self.t_stop
        except SimulationTerminated as exc:  # a component asked to end here: a success
            terminated_by, t = exc.component, exc.t
        except KeyboardInterrupt:
            status = "interrupted"
        except Exception as exc:  # any component error ends the run cleanly
            status = "failed"
            if group is not None:
                current = group.current or (group.members[0] if len(group.members) == 1 else None)
            name = current.name if current is not None else "orchestrator"
            failure = (
                exc
                if isinstance(exc, ComponentFailure)
                else ComponentFailure(name, t, f"{type(exc).__name__}: {exc}", k)
            )
        finally:
            try:
                wall = time.perf_counter() - wall0
                result = RunResult(status, k, t, wall, failure, terminated_by, wall if setup is None else setup, wall0)
                finish_failed: ComponentFailure | None = None
                with held():  # a second Ctrl-C (or a SIGTERM) must not cut the logs' finishing short
                    for o, _ in watchers:
                        try:
                            o.finish(result)
                        except Exception as exc:  # one observer failing must not keep the others from closing
                            if finish_failed is None:
                                finish_failed = ComponentFailure(type(o).__name__, t, f"{type(exc).__name__}: {exc}", k)
                    for c in self.order:
                        try:
                            c.terminate()
                        except Exception:
                            pass
                if status == "ok" and finish_failed is not None:  # the run's work is not all kept (a log)
                    result = replace(result, status="failed", failure=finish_failed)
            finally:
                stop.restore()  # after the logs are closed: no signal can cut them short
        return result


def _nothing() -> None:
    """The transfer of a group that has no connected input."""


class _Single(Batch[Component]):
    """One component stepped on its own."""

    def __init__(self, c: Component):
        super().__init__([c])
        self._c = c

    def step(self, t: float, h: float) -> None:
        self._c.do_step(t, h)

    def compiled_part(self) -> Any:
        """The component's own ``compiled_part()``, where it has one (a step of the same arrays)."""
        make = getattr(self._c, "compiled_part", None)
        return make() if make is not None else None

    @property
    def current(self) -> Component:  # type: ignore[override]  # the base's attribute, read-only: the one member
        return self._c

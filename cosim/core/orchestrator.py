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
A failing component stops the run; observers are always finished (logs closed and valid).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Literal, Protocol, Sequence

import numpy as np

from .component import Component
from .errors import ComponentFailure, RunConfigError, WiringError
from .system import MASTERS, Master, System, copy_plan, validate


@dataclass
class RunResult:
    status: Literal["ok", "failed", "interrupted"]
    steps: int  # macro steps completed
    t_end: float  # time reached [s]
    wall_time: float  # [s], setup included
    failure: ComponentFailure | None = None

    @property
    def real_time_factor(self) -> float:
        return self.t_end / self.wall_time if self.wall_time > 0 else math.inf


class Observer(Protocol):
    every: int  # observe every k-th point

    def start(self, system: System, t0: float, h: float, n_steps: int) -> None: ...
    def observe(self, k: int, t: float, system: System) -> None: ...
    def finish(self, result: RunResult) -> None: ...


def gauss_seidel_order(system: System) -> list[Component]:
    """Sampled components in data-flow order (topological over their connections), then the rest."""
    comps = system.components
    sampled = [n for n, c in comps.items() if c.sampled]
    deps = {n: {con.src for con in system.connections if con.dst == n and con.src in sampled and con.src != n}
            for n in sampled}
    order: list[str] = []
    while deps:
        ready = [n for n, d in deps.items() if not d - set(order)]
        if not ready:
            raise WiringError(f"algebraic loop between sampled components: {sorted(deps)}")
        for n in ready:
            order.append(n)
            del deps[n]
    return [comps[n] for n in order] + [c for n, c in comps.items() if not c.sampled]


class Orchestrator:
    def __init__(
        self,
        system: System,
        h: float,
        t_start: float,
        t_stop: float,
        master: Master = "gauss-seidel",
        observers: Sequence[Observer] = (),
    ):
        if master not in MASTERS:
            raise RunConfigError(f"master = {master!r}: allowed values are {', '.join(MASTERS)}")
        if not (h > 0 and math.isfinite(h)):
            raise RunConfigError(f"macro step h = {h!r}: must be > 0")
        n = (t_stop - t_start) / h
        if not (math.isfinite(n) and n >= 1 and abs(n - round(n)) < 1e-6):
            raise RunConfigError(f"t_stop - t_start = {t_stop - t_start} s must be a positive multiple of h = {h} s")
        problems = validate(system)
        if problems:
            raise WiringError("the system's wiring is wrong:\n  " + "\n  ".join(problems))
        self.system, self.h, self.t0, self.master = system, float(h), float(t_start), master
        self.n_steps = int(round(n))
        self.observers = list(observers)
        self.order = gauss_seidel_order(system)
        plan = copy_plan(system)
        self._incoming = {c.name: [(d, s) for dst, d, s in plan if dst == c.name] for c in self.order}
        self._all = [(d, s) for _, d, s in plan]

    def _pull(self, comp: Component) -> None:
        for d, s in self._incoming[comp.name]:
            np.copyto(d, s)

    def _outputs(self) -> np.ndarray:
        return np.concatenate([a for c in self.order for a in c.outputs.values()] or [np.zeros(0)])

    def _initial_exchange(self, t0: float) -> None:
        """FMI initialization mode: pull inputs and ``initialize`` in data-flow order, repeated until no
        output changes (at most one pass per component, as OSP libcosim iterates), so that e.g. a
        follower's first command sees its predecessor's acceleration under the predecessor's first
        command rather than free fall."""
        before = self._outputs()
        for _ in range(len(self.order) + 1):
            for c in self.order:
                self._pull(c)
                c.initialize(t0)
            after = self._outputs()
            if np.array_equal(after, before):
                return
            before = after
        raise WiringError("initial values do not settle: an algebraic loop in the initialization data flow")

    def run(self) -> RunResult:
        wall0 = time.perf_counter()
        h, t0, N = self.h, self.t0, self.n_steps
        sampled = [c for c in self.order if c.sampled]
        continuous = [c for c in self.order if not c.sampled]
        jacobi = self.master == "jacobi"
        watchers = [(o, max(1, int(o.every))) for o in self.observers]
        k, t, current = 0, t0, None
        status: str = "ok"
        failure = None
        try:
            for o, _ in watchers:  # first, so a log exists even when setup fails
                o.start(self.system, t0, h, N)
            for current in self.order:
                current.setup(t0)
            self._initial_exchange(t0)
            current = None
            for k in range(N):
                t = t0 + k * h
                if jacobi:
                    for d, s in self._all:
                        np.copyto(d, s)
                for current in sampled:
                    if not jacobi:
                        self._pull(current)
                    current.do_step(t, h)
                current = None
                for o, every in watchers:
                    if k % every == 0:
                        o.observe(k, t, self.system)
                for current in continuous:
                    if not jacobi:
                        self._pull(current)
                    current.do_step(t, h)
                current = None
            k, t = N, t0 + N * h
        except KeyboardInterrupt:
            status = "interrupted"
        except Exception as exc:  # any component error ends the run cleanly
            status = "failed"
            name = current.name if current is not None else "orchestrator"
            failure = exc if isinstance(exc, ComponentFailure) else ComponentFailure(
                name, t, f"{type(exc).__name__}: {exc}", k)
        finally:
            result = RunResult(status, k, t, time.perf_counter() - wall0, failure)  # type: ignore[arg-type]
            for o, _ in watchers:
                try:
                    o.finish(result)
                except Exception:  # one observer failing must not keep the others from closing
                    if status == "ok":
                        raise
            for c in self.order:
                try:
                    c.terminate()
                except Exception:
                    pass
        return result

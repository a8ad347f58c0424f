"""Run metrics and events, computed at every communication point (never decimated).

The monitor is an observer: it reads component outputs through the platoon's handles, never
changes them. Metrics follow the paper's claims (docs/control-law.md §8): funnel ratio against the
*enforced* bounds (< 1 inside), breaches, ``|delta|`` at ``T`` and at the end, the time after which
``|delta|`` stays inside ``lambda1 rho(T)``, input bounds, neighbour distances, link-down time, collisions.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from controllers import funnel
from controllers.params import ControllerParams, per_axis

from ... import compiled_core as compiled
from ...core.compiled_run import part_of
from ...core.orchestrator import RunResult
from ...core.outputs_log import fmu_events
from ...core.system import System
from ...core.variables import stacked
from ...vehicle.eta import AXES
from .assembly import Platoon

if False:  # typing only
    from .views import PlatoonViews


@dataclass
class Event:
    t: float
    level: str  # "INFO" | "WARNING" | "ERROR"
    kind: str  # funnel_breach, link_down, link_up, collision, convergence, component_failure, run_end
    message: str
    uav: int | None = None


@dataclass
class Monitor:
    """Collects metrics and appends events to ``events`` (the run's one event list, which the log
    reads too). ``every = 1``: it sees every point."""

    platoon: Platoon
    params: ControllerParams
    safety_distance: float
    info: dict = field(default_factory=dict)  # scenario name, preset, master, backend
    events: list[Event] = field(default_factory=list)
    every: int = 1
    views: "PlatoonViews | None" = None  # started before the monitor; None: every component is ours
    started: bool = field(default=False, init=False)  # start() ran: a log reading its events comes after it

    def start(self, system: System, t0: float, h: float, n_steps: int) -> None:
        self.n = n = self.platoon.n
        self.dynamics = self.platoon.vehicles  # the plants' true models, for G(eta)
        v = self.views
        self._ctrl = v.controllers if v else [c.outputs for c in self.platoon.controllers]
        self._plant = v.plants if v else [c.outputs for c in self.platoon.plants]
        net = v.network if v else self.platoon.network.outputs
        self._dist = [net[f"distance_{i}"] for i in range(1, n + 1)]
        self._up = [net[f"link_up_{i}"] for i in range(1, n + 1)]
        # (n, size) readers: a view of the flat exchange buffer when the rows are evenly spaced
        # there (a batched platoon), else a copy per point
        self._read = {}
        for key, rows in (
            ("delta", [o["delta"] for o in self._ctrl]),
            ("s", [o["s"] for o in self._ctrl]),
            ("breach", [o["breach"] for o in self._ctrl]),
            ("tau", [o["tau"] for o in self._ctrl]),
            ("eta", [o["eta"] for o in self._plant]),
            ("dist", self._dist),
            ("up", self._up),
            ("sat", [o["saturated"] for o in self._plant]),
        ):
            self._read[key] = _reader(rows)
        # the axes the law controls: all six, but roll and pitch of a UAV flown through the cascade
        # (there the attitude loop sets them; docs/control-law.md §9)
        self.active = np.ones((n, 6), bool)
        for i in self.platoon.attitudes:
            self.active[i - 1, 3:5] = False
        self._att = {i: c.outputs for i, c in self.platoon.attitudes.items()}
        for key in ("attitude_error", "tilt_limited"):
            self._read[key] = _reader([o[key] for o in self._att.values()]) if self._att else None
        self.max_att_error = np.full(n, np.nan)
        self.tilt_limited_time = np.zeros(n)
        margins = [o.get("thrust_margin") for o in self._plant]  # a foreign plant may not publish one
        published = [m for m in margins if m is not None]
        self._margin = _reader(published) if len(published) == len(margins) else None
        self._some_margins = [(i, m) for i, m in enumerate(margins) if m is not None] if self._margin is None else []
        self.min_margin = np.full(n, np.nan)
        self._no_margin = np.full((n, 1), np.nan)  # what the kernel takes where not every plant publishes one
        desc = self.platoon.description
        same = all("G" in o for o in self._ctrl) and _nominal_is_true_model(desc, n)
        self._read["G"] = _reader([o["G"] for o in self._ctrl]) if same else None
        self.faults = _faults_of(desc)
        self._fault_marks = sorted(
            [(f["start"], "start", f) for f in self.faults] + [(f["stop"], "stop", f) for f in self.faults],
            key=lambda x: x[0],
        )
        self.t0, self.h = t0, h
        self.H = per_axis(self.params.H, "H")
        self.T = self.params.T
        self.k_T = int(round((self.T - t0) / h))
        _, _, self.bound_T = funnel.funnel_at(  # lambda1 rho(T), (6,)
            self.T,
            per_axis(self.params.rho_0, "rho_0"),
            per_axis(self.params.rho_inf, "rho_inf"),
            per_axis(self.params.l, "l"),
            per_axis(self.params.lambda1, "lambda1"),
            self.H,
        )
        self.max_ratio = np.full((n, 6), -np.inf)
        self.breach_steps = np.zeros((n, 6), int)
        self.breach_events = np.zeros((n, 6), int)
        self._breach_prev = np.zeros((n, 6), bool)
        self._rising = np.zeros((n, 6), bool)
        self._up_changed = np.zeros(n, bool)
        self._coll_new = np.zeros(n, bool)
        self.delta_T = np.full((n, 6), np.nan)
        self.delta_end = np.full((n, 6), np.nan)
        self.last_outside = np.full((n, 6), -np.inf)
        self.max_tau = np.zeros((n, 6))
        self.max_tau_G = np.zeros((n, 6))
        self.min_dist = np.full(n, np.inf)
        self.max_dist = np.zeros(n)
        self.link_down_time = np.zeros(n)
        self.saturated_time = np.zeros(n)
        self._up_prev = np.ones(n, bool)
        self.collisions = np.zeros(n, int)
        self._coll_prev = np.zeros(n, bool)
        self.converged_at: float | None = None
        # the points seen and the last one's time, in arrays that a compiled part advances too
        self._progress = np.array([0.0, t0])
        self._counts = np.zeros(4, np.int64)  # the last point's rising breaches, link changes, collisions, outside
        self._asks = np.array([float(self.k_T), math.inf, 0.0, t0])  # k_T, the next fault mark, converged, t0
        arrays = dict(
            max_ratio=self.max_ratio,
            last_outside=self.last_outside,
            max_tau=self.max_tau,
            max_tau_G=self.max_tau_G,
            delta_end=self.delta_end,
            breach_steps=self.breach_steps,
            breach_events=self.breach_events,
            min_dist=self.min_dist,
            max_dist=self.max_dist,
            link_down_time=self.link_down_time,
            saturated_time=self.saturated_time,
            min_margin=self.min_margin,
            max_att_error=self.max_att_error,
            tilt_limited_time=self.tilt_limited_time,
            collisions=self.collisions,
            breach_prev=self._breach_prev,
            rising=self._rising,
            active=self.active,
            up_prev=self._up_prev,
            coll_prev=self._coll_prev,
            up_changed=self._up_changed,
            coll_new=self._coll_new,
            H=np.ascontiguousarray(self.H, dtype=float),
            bound_T=np.ascontiguousarray(self.bound_T, dtype=float),
            progress=self._progress,
            counts=self._counts,
            asks=self._asks,
        )
        #: the statistics of a point in the core (monitor.hpp), on these arrays in place
        self._stats = compiled.core().MonitorStats(n, float(h), float(self.safety_distance), arrays)
        #: the rows it reads are the exchange buffer's own at every point (a batched platoon): bound once
        self._bound_once = self._views()
        if self._bound_once:
            self._bind_point()
        self.started = True

    @property
    def points(self) -> int:
        """The points observed."""
        return int(self._progress[0])

    @property
    def t_last(self) -> float:
        """The last point's time."""
        return float(self._progress[1])

    def observe(self, k: int, t: float, system: System) -> None:
        self._fault_events(t)
        if not self._bound_once:
            self._bind_point()
        self._stats.accumulate(float(t))
        self._progress[0] += 1
        self._progress[1] = t
        c = self._counts
        self._point_events(k, t, (int(c[0]), int(c[1]), int(c[2]), int(c[3])))

    def _views(self) -> bool:
        """Whether every reader is a view of the exchange buffer (a batched platoon): the same arrays at
        every point."""
        keys = ("delta", "s", "breach", "tau", "G", "dist", "up", "sat")
        attitude = all(hasattr(self._read[key], "view") for key in ("attitude_error", "tilt_limited"))
        views = all(hasattr(self._read[key], "view") for key in keys) and hasattr(self._margin, "view")
        return views and (attitude or not self._att)

    def _bind_point(self) -> None:
        """The rows the core's statistics read at this point: views of the exchange buffer, or this point's
        copies (a foreign component's outputs apart; ``G`` of the plants' true models where the
        controllers' nominal one is not it)."""
        r = self._read
        G = r["G"]() if r["G"] is not None else np.array([d.G(eta) for d, eta in zip(self.dynamics, r["eta"]())])
        margin = self._margin() if self._margin is not None else self._no_margin
        rows = [r["delta"](), r["s"](), r["breach"](), r["tau"](), G, r["dist"](), r["up"](), r["sat"](), margin]
        self._stats.bind(*(np.asarray(x, dtype=float) for x in rows))
        if self._att:
            error, tilt = (np.asarray(r[key](), dtype=float) for key in ("attitude_error", "tilt_limited"))
            self._stats.bind_attitude(error, tilt, [uav - 1 for uav in self._att])

    def compiled_part(self) -> Any:
        """:meth:`observe` as a part of a compiled run of steps (:mod:`cosim.core.compiled_run`): the
        statistics of every point in the core, asking for :meth:`resume` where :meth:`observe` has more
        to do (an event, the point at ``T``, a fault's mark, convergence); None where some of its work is
        Python at every point (outputs that are not views of the exchange buffer)."""
        if not self._bound_once:
            return None
        self._asks[1] = self._next_mark()
        self._asks[2] = float(self.converged_at is not None)
        return part_of(self._stats)

    def _next_mark(self) -> float:
        return self._fault_marks[0][0] if self._fault_marks else math.inf

    def resume(self, k: int, t: float, system: System) -> None:
        """The rest of :meth:`observe` at point ``k``, whose statistics its compiled part accumulated."""
        self._fault_events(t)
        c = self._counts
        self._point_events(k, t, (int(c[0]), int(c[1]), int(c[2]), int(c[3])))
        self._asks[1] = self._next_mark()
        self._asks[2] = float(self.converged_at is not None)

    def _fault_events(self, t: float) -> None:
        """The events of the faults that begin or end by ``t``."""
        while self._fault_marks and self._fault_marks[0][0] <= t:
            at, what, f = self._fault_marks.pop(0)
            self.events.append(
                Event(
                    t,
                    "WARNING" if what == "start" else "INFO",
                    "fault",
                    f"fault {f['kind']} {'begins' if what == 'start' else 'ends'}: {f['what']}",
                    f.get("uav"),
                )
            )

    def _point_events(self, k: int, t: float, counts: tuple[int, int, int, int]) -> None:
        """What :meth:`observe` does after the statistics: ``delta`` at ``T``, the thrust margins of
        plants that publish one apart from the others, and the point's events."""
        r = self._read
        n_rising, n_up, n_coll, any_outside = counts
        if k == self.k_T:
            self.delta_T = r["delta"]().copy()
        for k, m in self._some_margins:
            self.min_margin[k] = np.fmin(self.min_margin[k], m[0])
        if n_rising:
            delta, s = r["delta"](), r["s"]()
            for i, j in zip(*np.nonzero(self._rising)):
                self.events.append(
                    Event(
                        t,
                        "WARNING",
                        "funnel_breach",
                        f"UAV {i + 1}: delta_{AXES[j]} = {delta[i, j]:.4g} left its funnel (s = {s[i, j]:.4g})",
                        int(i + 1),
                    )
                )
        if self.converged_at is None and t >= self.t0 and not any_outside:
            self.converged_at = t
            self.events.append(
                Event(
                    t,
                    "INFO",
                    "convergence",
                    f"every |delta| is inside lambda1 rho(T) = {np.round(self.bound_T, 4).tolist()}",
                )
            )
        if n_up:
            dist = r["dist"]()[:, 0]
            for i in np.flatnonzero(self._up_changed):
                up = bool(self._up_prev[i])
                self.events.append(
                    Event(
                        t,
                        "WARNING" if not up else "INFO",
                        "link_up" if up else "link_down",
                        f"UAV {i + 1}: link to its predecessor {'up' if up else 'down'} (distance {dist[i]:.4g} m)",
                        int(i + 1),
                    )
                )
        if n_coll:
            dist = r["dist"]()[:, 0]
            for i in np.flatnonzero(self._coll_new):
                self.events.append(
                    Event(
                        t,
                        "ERROR",
                        "collision",
                        f"UAV {i + 1} and UAV {i}: distance {dist[i]:.4g} m < safety distance {self.safety_distance} m",
                        int(i + 1),
                    )
                )

    def finish(self, result: RunResult) -> None:
        self.result = result
        for t, level, comp, msg in fmu_events(self.platoon.system):  # what the FMUs logged as warnings
            self.events.append(Event(t, level, "fmu_log", f"{comp}: {msg}"))
        if result.terminated_by is not None:
            self.events.append(
                Event(
                    result.t_end,
                    "INFO",
                    "terminated",
                    f"terminated by {result.terminated_by} at t = {result.t_end:.6g} s",
                )
            )
        if result.failure is not None:
            f = result.failure
            self.events.append(Event(f.t, "ERROR", "component_failure", str(f)))
        self.events.append(
            Event(
                result.t_end,
                "INFO" if result.status == "ok" else "ERROR",
                "run_end",
                f"run {result.status} at t = {result.t_end:.6g} s after {result.steps} steps",
            )
        )

    # --- results ------------------------------------------------------------------------------
    def metrics(self) -> dict:
        r = self.result
        converged_after = np.where(np.isfinite(self.last_outside), self.last_outside + self.h, self.t0)
        converged_after = np.where(self.last_outside >= self.t_last, np.nan, converged_after)  # still outside
        off = ~self.active  # not the law's axes: no entry (None in the JSON)
        conv_active = converged_after[self.active]
        delta_T, delta_end = np.where(off, 0.0, self.delta_T), np.where(off, 0.0, self.delta_end)
        converged_after = np.where(off, np.nan, converged_after)
        neigh = slice(1, self.n)  # distances between vehicles (entry 1 is to the reference)

        def lst(a):  # non-finite entries become None in the final _finite_or_none pass
            return np.asarray(a, float).tolist()

        per_uav = []
        for i in range(self.n):
            per_uav.append(
                {
                    "uav": i + 1,
                    "max_funnel_ratio": lst(np.where(off[i], np.nan, self.max_ratio[i])),
                    "breach_events": self.breach_events[i].tolist(),
                    "breach_steps": self.breach_steps[i].tolist(),
                    "delta_at_T": lst(np.where(off[i], np.nan, self.delta_T[i])),
                    "delta_end": lst(np.where(off[i], np.nan, self.delta_end[i])),
                    "converged_after_s": lst(converged_after[i]),
                    "max_abs_tau": lst(self.max_tau[i]),
                    "max_abs_tau_minus_G": lst(self.max_tau_G[i]),
                    "min_distance": float(self.min_dist[i]),
                    "max_distance": float(self.max_dist[i]),
                    "link_down_time_s": float(self.link_down_time[i]),
                    "saturated_time_s": float(self.saturated_time[i]),
                    "collisions": int(self.collisions[i]),
                    "min_thrust_margin": float(self.min_margin[i]),
                    **(
                        {
                            "attitude_loop": True,
                            "max_attitude_error": float(self.max_att_error[i]),
                            "tilt_limited_time_s": float(self.tilt_limited_time[i]),
                        }
                        if (i + 1) in self._att
                        else {}
                    ),
                }
            )
        conv = float(np.max(conv_active)) if conv_active.size and not np.isnan(conv_active).any() else None
        platoon = {
            "delta_norm_at_T": float(np.linalg.norm(delta_T)) if not np.isnan(delta_T).any() else None,
            "delta_norm_end": float(np.linalg.norm(delta_end)) if self.points else None,
            "max_funnel_ratio": float(np.max(self.max_ratio)) if self.points else None,
            "breach_events": int(self.breach_events.sum()),
            "converged_after_s": conv,
            "max_abs_tau": float(np.max(self.max_tau)),
            "max_abs_tau_minus_G": float(np.max(self.max_tau_G)),
            "min_neighbour_distance": float(np.min(self.min_dist[neigh])) if self.n > 1 else None,
            "max_neighbour_distance": float(np.max(self.max_dist[neigh])) if self.n > 1 else None,
            "link_down_time_s": float(self.link_down_time.sum()),
            "saturated_time_s": float(self.saturated_time.sum()),
            "min_thrust_margin": float(np.nanmin(self.min_margin)) if not np.isnan(self.min_margin).all() else None,
            "attitude_loops": len(self._att),
            "collisions": int(self.collisions.sum()),
            "faults": [{k: v for k, v in f.items() if k != "what"} for f in self.faults],
            "fault_time_s": float(sum(max(0.0, min(f["stop"], self.t_last + self.h) - f["start"]) for f in self.faults))
            if self.points
            else 0.0,
            "lambda1_rho_T": self.bound_T.tolist(),
            "T": self.T,
        }
        return _finite_or_none(
            {
                **self.info,
                "status": r.status,
                "steps": r.steps,
                "t_end": r.t_end,
                "failure": str(r.failure) if r.failure else None,
                "terminated_by": r.terminated_by,
                "wall_time_s": r.wall_time,
                "setup_time_s": r.setup_time,
                "started_perf_counter_s": r.started,
                "real_time_factor": r.real_time_factor,
                "platoon": platoon,
                "per_uav": per_uav,
            }
        )


def _nominal_is_true_model(desc, n: int) -> bool:
    """Whether every controller's nominal model is its plant's own (same URDF and mass scale): then the
    controller's G(eta) is the plant's, and the monitor need not evaluate it again."""
    for i in range(1, n + 1):
        plant, ctrl = desc.component(f"plant_{i}"), desc.component(f"controller_{i}")
        if plant.kind != "plant" or ctrl.kind != "controller":
            return False
        p, c = plant.parameters, ctrl.parameters
        if p["vehicle"] != c["vehicle"] or p["mass_scale"] != c["nominal_mass_scale"]:
            return False
    return True


def _faults_of(desc) -> list[dict]:
    """The injected faults of a system description (network and plant fault parameters)."""
    out = []
    for c in desc.components:
        p = c.parameters
        if c.kind == "network":
            if p.get("fault_uav"):
                out.append(
                    {
                        "kind": "link_down",
                        "uav": p["fault_uav"],
                        "start": p["fault_start"],
                        "stop": p["fault_stop"],
                        "what": f"UAV {p['fault_uav']}'s link forced down",
                    }
                )
            if p.get("burst_probability"):
                out.append(
                    {
                        "kind": "loss_burst",
                        "uav": None,
                        "start": p["burst_start"],
                        "stop": p["burst_stop"],
                        "probability": p["burst_probability"],
                        "what": f"every link loses samples with probability {p['burst_probability']:g}",
                    }
                )
        elif c.kind == "plant" and p.get("fault_axis", -1) >= 0:
            i = int(c.name.rsplit("_", 1)[1])
            out.append(
                {
                    "kind": "actuator",
                    "uav": i,
                    "start": p["fault_start"],
                    "stop": p["fault_stop"],
                    "axis": AXES[p["fault_axis"]],
                    "scale": p["fault_scale"],
                    "what": f"UAV {i}'s {AXES[p['fault_axis']]} axis gives {p['fault_scale']:g} of its command",
                }
            )
    return sorted(out, key=lambda f: f["start"])


def _reader(rows: list[np.ndarray]):
    """A function returning the rows as one (n, size) array: a view if they are evenly spaced in one
    buffer (read-only, valid at the time of the call), else a new array each call."""
    view = stacked(rows)
    if view is not None:

        def read() -> np.ndarray:
            return view

        read.view = view  # type: ignore[attr-defined]  # marks a reader that returns the same array
        return read
    return lambda: np.array(rows)


def _finite_or_none(x):
    """JSON has no NaN/inf: a metric that has no value (run failed before it) becomes null."""
    if isinstance(x, float):
        return x if math.isfinite(x) else None
    if isinstance(x, dict):
        return {k: _finite_or_none(v) for k, v in x.items()}
    if isinstance(x, list):
        return [_finite_or_none(v) for v in x]
    return x


def format_table(m: dict) -> str:
    """The metrics as a plain-text table (one row per UAV, then the platoon)."""
    p = m["platoon"]

    def f(x, fmt="{:.3g}"):
        """A table cell: '-' for no value, scientific notation where fixed would not fit the column."""
        if x is None or (isinstance(x, float) and not math.isfinite(x)):
            return "-"
        if isinstance(x, float) and abs(x) >= 1e5 and "e" not in fmt:
            return f"{x:.2e}"
        return fmt.format(x)

    rows = [
        f"scenario {m.get('scenario')}  preset {m.get('preset')}  master {m.get('master')}  backend {m.get('backend')}"
        + (f"  dynamics {m['dynamics']}" if "dynamics" in m else "")
        + f"  status {m['status']}",
        f"{'UAV':>4} {'max ratio':>10} {'breaches':>8} {'|delta|(T)':>11} {'|delta|(end)':>12} {'conv. [s]':>9} "
        f"{'max|tau|':>9} {'max|tau-G|':>10} {'min dist':>9} {'max dist':>9} {'link down':>9}",
    ]
    for u in m["per_uav"]:
        law_axes = (0, 1, 2, 5) if u.get("attitude_loop") else range(6)  # the cascade's law: no roll, pitch

        def vmax(v):
            v = [v[k] for k in law_axes]
            return None if None in v else max(v)

        def vnorm(v):
            v = [v[k] for k in law_axes]
            return None if None in v else float(np.linalg.norm(v))

        rows.append(
            f"{u['uav']:>4} {f(vmax(u['max_funnel_ratio']), '{:.3f}'):>10} {sum(u['breach_events']):>8d} "
            f"{f(vnorm(u['delta_at_T']), '{:.3e}'):>11} {f(vnorm(u['delta_end']), '{:.3e}'):>12} "
            f"{f(vmax(u['converged_after_s']), '{:.3f}'):>9} {f(vmax(u['max_abs_tau']), '{:.2f}'):>9} "
            f"{f(vmax(u['max_abs_tau_minus_G']), '{:.2f}'):>10} {f(u['min_distance'], '{:.3f}'):>9} "
            f"{f(u['max_distance'], '{:.3f}'):>9} {u['link_down_time_s']:>9.3f}"
        )
    rows.append(
        f"{'all':>4} {f(p['max_funnel_ratio'], '{:.3f}'):>10} {p['breach_events']:>8d} "
        f"{f(p['delta_norm_at_T'], '{:.3e}'):>11} {f(p['delta_norm_end'], '{:.3e}'):>12} "
        f"{f(p['converged_after_s'], '{:.3f}'):>9} {f(p['max_abs_tau'], '{:.2f}'):>9} "
        f"{f(p['max_abs_tau_minus_G'], '{:.2f}'):>10} {f(p['min_neighbour_distance'], '{:.3f}'):>9} "
        f"{f(p['max_neighbour_distance'], '{:.3f}'):>9} {p['link_down_time_s']:>9.3f}"
    )
    rows.append(
        f"T = {p['T']} s, lambda1 rho(T) = {np.round(p['lambda1_rho_T'], 4).tolist()}; collisions {p['collisions']}; "
        f"wall {m['wall_time_s']:.2f} s, real-time factor {f(m['real_time_factor'], '{:.2f}')}"
    )
    rows.append(
        "dist: UAV i to UAV i-1; UAV 1's is to the reference point it tracks (0 once there), so the "
        "'all' row's neighbour distances are over UAVs 2..n"
    )
    loops = [u for u in m["per_uav"] if u.get("attitude_loop")]
    if loops:  # the cascade: the law's funnels are on x, y, z, psi; the attitude loop's own figures
        rows.append(
            "cascade (roll and pitch set by the attitude loop): "
            + "; ".join(
                f"UAV {u['uav']} max Psi {f(u['max_attitude_error'], '{:.2e}')}, rotors saturated "
                f"{u['saturated_time_s']:.3f} s, tilt limited {u['tilt_limited_time_s']:.3f} s, min thrust margin "
                f"{f(u['min_thrust_margin'], '{:.3f}')}"
                for u in loops
            )
        )
    return "\n".join(rows)


def to_json(m: dict) -> str:
    return json.dumps(m, indent=2, allow_nan=False, default=str)

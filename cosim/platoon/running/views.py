"""What the monitor and the log read of each UAV, in our variable names, whoever computes it.

For our own components a view is the component's ``outputs``. For an FMU that replaces one
(:mod:`cosim.platoon.scenario.replacements`) it is built from the FMU's outputs through the variable map
(the FMU's array itself when our vector is a whole vector of the FMU's, else gathered at each
point), and what the FMU does not publish is derived where the platoon's own state defines it:

- a controller's platoon error and funnel (``delta``, ``s``, ``lower``, ``upper``, ``breach``), from
  the plants' states (the true predecessor state, not the sample as received), the desired offset
  and the scenario's funnel parameters (eq. 6, 10): so a foreign controller is measured against
  the same funnel as ours;
- a plant's ``position`` and ``quaternion`` from its ``eta`` (ZYX Euler angles), ``saturated`` 0;
- the network's ``distance_i`` from the plants' positions and ``link_up_i`` from the range.

Everything else it lacks (a foreign controller's ``zeta``, ``eps``, ``tau_hat``, ``gamma``,
``w_hat_norm``) is absent from its view: the log leaves those fields out of that UAV's messages
and the report says so. :class:`PlatoonViews` is an observer placed before the monitor and the log.
"""

from __future__ import annotations

from typing import Mapping

import numpy as np

from controllers import funnel
from controllers.params import per_axis
from controllers.platoon_errors import spacing_error

from ...core.system import ComponentSpec
from ...core.variables import vector_index
from ..components import KINDS
from ..components.controller import controller_params
from .assembly import Platoon

DERIVED = {
    "controller": ("delta", "s", "lower", "upper", "breach"),
    "plant": ("position", "quaternion", "saturated"),
    "network": ("distance_*", "link_up_*"),
}


class _View:
    """One replaced component's outputs in our names: aliases, gathers and derived arrays."""

    def __init__(self, spec: ComponentSpec, outputs: Mapping[str, np.ndarray]):
        self.spec = spec
        old = spec.replaced
        assert old is not None  # a view is of a replaced component
        self.kind = old.kind
        self.values: dict[str, np.ndarray] = {}
        self.gathers: list[tuple[np.ndarray, list[tuple[np.ndarray, int]]]] = []
        self.missing: list[str] = []
        for v in KINDS[old.kind].declare(**old.structure):
            if v.causality != "output":
                continue
            mapped = [spec.variable_map.get(s) for s in v.scalar_names()]
            theirs = [t for t in mapped if t is not None]
            if len(theirs) < len(mapped):
                self.missing.append(v.name)
                continue
            parts = [vector_index(t) for t in theirs]
            base = parts[0][0]
            whole = (
                base in outputs
                and outputs[base].size == v.size
                and all(b == base and (j if j is not None else 0) == k for k, (b, j) in enumerate(parts))
            )
            if whole:
                self.values[v.name] = outputs[base]  # the FMU's own array (a view of the exchange buffer)
            else:
                arr = np.zeros(v.size)
                self.values[v.name] = arr
                self.gathers.append((arr, [(outputs[b], 0 if j is None else j) for b, j in parts]))

    def gather(self) -> None:
        for arr, src in self.gathers:
            for k, (a, j) in enumerate(src):
                arr[k] = a[j]


class PlatoonViews:
    """Observer: ``controllers``, ``plants``, ``network`` (lists of mappings, our names) for the others.

    ``derived``: for each replaced component, which outputs are computed here from the platoon's state;
    ``missing``: which it does not have at all."""

    every = 1

    def __init__(self, platoon: Platoon, comm_range: float):
        self.platoon = platoon
        self.range = comm_range
        self.derived: dict[str, list[str]] = {}
        self.missing: dict[str, list[str]] = {}

    def start(self, system, t0: float, h: float, n_steps: int) -> None:
        p, desc = self.platoon, self.platoon.description
        n = p.n
        self._views: list[_View] = []

        def view(comp) -> dict[str, np.ndarray]:
            spec = desc.component(comp.name)
            if spec.replaced is None:
                return comp.outputs
            v = _View(spec, comp.outputs)
            self._views.append(v)
            return v.values

        self.reference = view(p.reference)
        self.plants = [view(c) for c in p.plants]
        self.network = view(p.network)
        self.controllers = [view(c) for c in p.controllers]
        self._plant_derive, self._ctrl_derive, self._net_derive = [], [], False
        for i, v in enumerate(self.plants):
            if "position" not in v:
                v["position"] = np.zeros(3)
                v["quaternion"] = np.array([0.0, 0.0, 0.0, 1.0])
                self._plant_derive.append(i)
            v.setdefault("saturated", np.zeros(1))
        if any(f"distance_{i}" not in self.network for i in range(1, n + 1)):
            for i in range(1, n + 1):
                self.network[f"distance_{i}"] = np.zeros(1)
                self.network[f"link_up_{i}"] = np.ones(1)
            self._net_derive = True
        for i, c in enumerate(p.controllers):
            v = self.controllers[i]
            if "delta" in v:
                continue
            spec = desc.component(c.name).replaced
            assert spec is not None  # our controller derives its own outputs
            law = controller_params(spec.parameters)
            for key, size in (("delta", 6), ("s", 6), ("lower", 6), ("upper", 6), ("breach", 6)):
                v[key] = np.zeros(size)
            self._ctrl_derive.append(
                (
                    i,
                    np.asarray(spec.parameters["offset"], dtype=float),
                    per_axis(law.rho_0, "rho_0"),
                    per_axis(law.rho_inf, "rho_inf"),
                    per_axis(law.l, "l"),
                    per_axis(law.lambda1, "lambda1"),
                    per_axis(law.H, "H"),
                )
            )
        for vw in self._views:
            name = vw.spec.name
            derived = [
                k
                for k in DERIVED.get(vw.kind, ())
                if k in vw.missing or (k.endswith("_*") and any(m.startswith(k[:-1]) for m in vw.missing))
            ]
            self.derived[name] = derived
            self.missing[name] = [
                m
                for m in vw.missing
                if m not in derived and not any(d.endswith("_*") and m.startswith(d[:-1]) for d in derived)
            ]
        self.observe(0, t0, system)

    def observe(self, k: int, t: float, system) -> None:
        for vw in self._views:
            vw.gather()
        vehicles = self.platoon.vehicles
        for i in self._plant_derive:
            v = self.plants[i]
            eta = v["eta"]
            v["position"][:] = eta[:3]
            v["quaternion"][:] = vehicles[i].quaternion(eta)
        if self._net_derive:
            pos = [self.reference["eta"][:3]] + [v["position"] for v in self.plants]
            for i in range(1, len(pos)):
                d = float(np.linalg.norm(pos[i] - pos[i - 1]))
                self.network[f"distance_{i}"][0] = d
                self.network[f"link_up_{i}"][0] = 1.0 if d <= self.range else 0.0
        for i, offset, rho_0, rho_inf, l, lambda1, H in self._ctrl_derive:
            v = self.controllers[i]
            pred = self.reference["eta"] if i == 0 else self.plants[i - 1]["eta"]
            delta = spacing_error(self.plants[i]["eta"], pred, offset)  # eq. 5, the true predecessor state
            rho, _ = funnel.rho(t, rho_0, rho_inf, l)  # eq. 6
            s = funnel.normalized_error(delta, rho, lambda1)  # eq. 10
            v["delta"][:] = delta
            v["s"][:] = s
            v["lower"][:], v["upper"][:] = funnel.bounds(rho, lambda1, H)
            v["breach"][:] = funnel.clamp(s, H, 0.0)[1]  # s outside (-H, 1)

    def finish(self, result) -> None:
        pass

    def report(self) -> dict:
        """For the metrics: per replaced component, what is derived here and what is missing."""
        return {name: {"derived": self.derived[name], "missing": self.missing[name]} for name in self.derived}

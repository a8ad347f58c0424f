"""One follower behind a fixed reference (the paper's eta_0), real Pinocchio plant, no orchestrator.

``python -m tests.single_follower`` prints the final error and max |tau| of each preset.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

import controllers as ctl
import robots
from controllers.law import Measurement
from cosim.vehicle.dynamics import VehicleDynamics
from cosim.vehicle.plant import PlantParams

from .oracle.plant import RigidBodyPlant

ETA_0 = np.array([0.2 * np.pi, 0.3 * np.pi, 0.1 * np.pi, 0.6, 0.3, 0.5])


@dataclass
class History:
    t: np.ndarray  # (N,)
    delta: np.ndarray  # (N, 6)
    ratio: np.ndarray  # (N, 6) funnel ratio max(s, -s/H)
    upper: np.ndarray  # (N, 6)
    tau: np.ndarray  # (N, 6)
    tau_hat: np.ndarray  # (N, 6)
    W_norm: np.ndarray  # (N,)
    breach: np.ndarray  # (N,) any axis
    finite: bool


def run(
    params: ctl.ControllerParams,
    t_end: float,
    h: float = 1e-3,
    check_gains: bool = True,
    plant_params: PlantParams = PlantParams(),
    extra=None,
    eta_init=None,
) -> History:
    dyn = VehicleDynamics(robots.path("paper_uav"))
    c = ctl.PlatoonController(params, VehicleDynamics(robots.path("paper_uav")), h, check_gains=check_gains)
    plant = RigidBodyPlant(dyn, plant_params, np.zeros(6) if eta_init is None else eta_init, np.zeros(6))
    ref = Measurement(ETA_0, np.zeros(6), np.zeros(6))
    N = int(round(t_end / h))
    out = {k: np.full((N, 6), np.nan) for k in ("delta", "ratio", "upper", "tau", "tau_hat")}
    W = np.full(N, np.nan)
    breach = np.zeros(N, bool)
    H = np.broadcast_to(np.asarray(params.H, float), (6,))
    finite = True
    for k in range(N):
        t = k * h
        tau, d = c.step(t, Measurement(plant.eta, plant.eta_dot, plant.eta_ddot), ref, True, validate=False)
        out["delta"][k], out["upper"][k], out["tau"][k], out["tau_hat"][k] = d.delta, d.upper, tau, d.tau_hat
        out["ratio"][k] = np.maximum(d.s, -d.s / H)
        W[k], breach[k] = d.W_hat_norm, d.breach.any()
        with np.errstate(all="ignore"):
            plant.set_input(tau, extra)
            plant.step(t, h)
        if not (np.all(np.isfinite(plant.q)) and np.all(np.isfinite(tau))):
            finite = False
            break
    return History(
        np.arange(N) * h, out["delta"], out["ratio"], out["upper"], out["tau"], out["tau_hat"], W, breach, finite
    )


if __name__ == "__main__":
    print(
        f"{'preset':10s} {'|delta|(20 s)':>14s} {'|delta|(30 s)':>14s} {'max ratio':>10s} {'max |tau| per axis':>40s}"
    )
    for name in ctl.PRESETS:
        hist = run(ctl.preset(name, lumped_error="absolute"), 30.0)
        k20 = int(round(20.0 / 1e-3))
        print(
            f"{name:10s} {np.linalg.norm(hist.delta[k20]):14.3e} {np.linalg.norm(hist.delta[-1]):14.3e} "
            f"{np.nanmax(hist.ratio):10.3f} {str(np.round(np.nanmax(np.abs(hist.tau), axis=0), 1).tolist()):>40s}"
        )

"""Attitude loop of the cascade for under-actuated multirotors (docs/control-law.md §9).

A quadrotor's rotors give a thrust along its body z axis and three body torques: four of the six
generalized forces the paper's law commands. The cascade keeps the law on the channels the vehicle
realises directly, position and yaw, and lets this loop realise the rest (Lee, Leok and McClamroch,
*Geometric tracking control of a quadrotor UAV on SE(3)*, CDC 2010, eqs. 11-16):

* the law's translational command ``F_d = tau[0:3]`` (a world-frame force, gravity included) gives the
  desired thrust axis ``b3_d = F_d / |F_d|``, tilted at most ``max_tilt`` from the vertical;
* the desired attitude ``R_d = [b1_d, b3_d x b1_d, b3_d]`` with ``b1_d`` along ``b2 x b3_d`` (``b2`` the
  current body y axis) keeps the current heading: ``R_d = R`` once the thrust axis is aligned, so the
  loop never turns the vehicle about its thrust axis; yaw is the law's channel, not this loop's;
* roll and pitch torques ``m = -J (omega_n^2 e_R + 2 damping omega_n e_Omega) + Omega x J Omega``
  (``e_R = vee(R_d^T R - R^T R_d) / 2``, ``e_Omega = Omega - R^T R_d Omega_d``), gains per axis in
  proportion to the inertia ``J`` so one ``omega_n`` fits any airframe;
* the collective thrust ``f = F_d . R e3`` (the part of ``F_d`` the current thrust axis can give);
* the body yaw torque ``m_z = tau[5] / J_b[5, 5]``: the law's yaw force through the body z axis (the
  roll and pitch torques' share of the generalized yaw force is the law's to compensate).

The body wrench ``w = [0, 0, f, m_x, m_y, m_z]`` (at the root link origin) goes to the plant as the
generalized force ``J_b^T w``; the plant's rotor allocation realises it within the thrust limits.
The loop is the compiled core's (cosim/compiled_core/cascade.hpp: each equation there once); this
module holds the cascade's design rules and :func:`command`, one step of the core's loop for the checks.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from .. import compiled_core

#: the cascade's time-scale separation: the law's fastest rate is capped at omega_n / SEPARATION
SEPARATION = 6.0
#: the funnel's rate is kept below the position's right-half-plane zero divided by this (measured, §9)
ZERO_MARGIN = 3.0


def position_zero(com: np.ndarray, g: float = 9.81) -> float:
    """The right-half-plane zero [rad/s] of the cascade's position, measured at the root link origin,
    ``com`` (3,) the centre of mass in the body frame: ``sqrt(g / c)`` with ``c = com[2] > 0`` the height
    of the centre of mass above the origin (inf when it is not above it).

    Tilting by ``phi`` to accelerate the centre of mass by ``g phi`` swings the origin ``c`` below it the
    other way: ``y'' = -g phi + c phi''``, zeros at ``s = +-sqrt(g / c)``, which bound the bandwidth any
    position loop measuring the origin can have (docs/control-law.md §9)."""
    c = float(com[2])
    return math.sqrt(g / c) if c > 1e-9 else math.inf


class Command(NamedTuple):
    """One step of the attitude loop."""

    tau: np.ndarray  # (6,) generalized force for the plant, J_b^T w
    wrench: np.ndarray  # (6,) body wrench [0, 0, f, m] at the root link origin
    R_d: np.ndarray  # (3, 3) desired attitude
    Psi: float  # attitude error function tr(I - R_d^T R) / 2
    tilt_limited: bool  # the desired thrust axis was limited to max_tilt
    attitude_d: np.ndarray  # (3,) R_d as ZYX Euler angles [phi, theta, psi]


def command(
    tau_law: np.ndarray,
    eta: np.ndarray,
    eta_dot: np.ndarray,
    J: np.ndarray,
    omega_n: float,
    damping: float,
    max_tilt: float,
    R_d_prev: np.ndarray | None = None,
    h: float = 0.001,
) -> Command:
    """The cascade's generalized force from the law's ``tau_law`` (6,) at the state ``eta``, ``eta_dot``
    (6,); ``J`` (3, 3) the inertia about the root link origin in the body frame. ``R_d_prev`` (3, 3): the
    desired attitude one step ``h`` earlier, for the desired body rate (none: ``Omega_d = 0``)."""
    tau, wrench, R_d, Psi, limited, angles = compiled_core.core().attitude_command(
        tau_law, eta, eta_dot, J, omega_n, damping, max_tilt, h, R_d_prev
    )
    return Command(np.asarray(tau), np.asarray(wrench), np.asarray(R_d), float(Psi), bool(limited), np.asarray(angles))

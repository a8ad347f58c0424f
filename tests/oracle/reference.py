"""The reference path as plain numpy: the transcription the core's ``reference_path`` (reference.hpp) is
held to (tests/test_native_fmus.py)."""

from __future__ import annotations

import math

import numpy as np


def reference(kind, eta_0, velocity, center, radius, speed, t):
    """``(eta_0, eta_0', eta_0'')`` at ``t`` of a constant, line or circle path, (6,) each."""
    e = np.array(eta_0, dtype=float)
    d = np.zeros(6)
    a = np.zeros(6)
    if kind == "line":
        v = np.array(velocity, dtype=float)
        return e + v * t, v, a
    if kind == "circle":
        w = speed / radius
        c, s = math.cos(w * t), math.sin(w * t)
        e[0], e[1] = center[0] + radius * c, center[1] + radius * s
        d[0], d[1] = -radius * w * s, radius * w * c
        a[0], a[1] = -radius * w * w * c, -radius * w * w * s
    return e, d, a

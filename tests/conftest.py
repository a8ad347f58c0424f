"""Shared test helpers."""

from __future__ import annotations

import numpy as np
import pytest

import robots

ALL_URDFS = robots.available()


def random_states(seed: int, n: int = 5, pitch_max: float = 1.2):
    """Seeded random (eta, eta_dot, tau) triples, pitch kept away from the Euler singularity."""
    rng = np.random.default_rng(seed)
    for _ in range(n):
        eta = np.concatenate([rng.uniform(-3, 3, 3), rng.uniform(-np.pi, np.pi, 1),
                              rng.uniform(-pitch_max, pitch_max, 1), rng.uniform(-np.pi, np.pi, 1)])
        yield eta, rng.normal(0, 2, 6), rng.normal(0, 10, 6)


def assert_close(actual, desired, atol, what=""):
    """Compare two arrays and print both sides on failure (as Pinocchio's tests do)."""
    actual, desired = np.asarray(actual), np.asarray(desired)
    err = np.max(np.abs(actual - desired)) if actual.size else 0.0
    if not err <= atol:
        pytest.fail(f"{what}: max abs difference {err:.3e} > {atol:.1e}\nactual:\n{actual}\ndesired:\n{desired}")

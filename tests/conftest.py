"""Shared test helpers."""

from __future__ import annotations

import numpy as np
import pytest

import robots


@pytest.hookimpl(trylast=True)  # after -m has deselected: ``items`` is what runs
def pytest_collection_modifyitems(config, items):
    """A test marked ``covered_by_slow("name")`` is the short twin of the slow test ``name`` (the same run,
    shorter, the same assertions): it runs where that slow test does not (``-m "not slow"``), and is
    skipped, naming it, where both would run (CI), since the slow one asserts everything it does."""
    selected = {item.name for item in items}
    for item in items:
        m = item.get_closest_marker("covered_by_slow")
        if m and m.args[0] in selected:
            item.add_marker(pytest.mark.skip(reason=f"{m.args[0]} runs too and asserts what this short twin does"))


ALL_URDFS = robots.available()


def random_states(seed: int, n: int = 5, pitch_max: float = 1.2):
    """Seeded random (eta, eta_dot, tau) triples, pitch kept away from the Euler singularity."""
    rng = np.random.default_rng(seed)
    for _ in range(n):
        eta = np.concatenate(
            [
                rng.uniform(-3, 3, 3),
                rng.uniform(-np.pi, np.pi, 1),
                rng.uniform(-pitch_max, pitch_max, 1),
                rng.uniform(-np.pi, np.pi, 1),
            ]
        )
        yield eta, rng.normal(0, 2, 6), rng.normal(0, 10, 6)


def assert_close(actual, desired, atol, what=""):
    """Compare two arrays and print both sides on failure (as Pinocchio's tests do)."""
    actual, desired = np.asarray(actual), np.asarray(desired)
    err = np.max(np.abs(actual - desired)) if actual.size else 0.0
    if not err <= atol:
        pytest.fail(f"{what}: max abs difference {err:.3e} > {atol:.1e}\nactual:\n{actual}\ndesired:\n{desired}")

"""The compiled core's law step (cosim/compiled_core/law.hpp, controller_batch.hpp) against the
plain numpy transcription of the paper's equations (tests/oracle/law.py), on random states for every
preset and for another airframe; and what a batch promises: one UAV alone steps as in a batch, an
invalid member commands ``G`` and keeps its state, rows of any strides are read and written in place,
bad rows are refused by name."""

from __future__ import annotations

import numpy as np
import pytest

import controllers as ctl
import robots
from controllers.batch import INPUTS, OUTPUTS, LawBatch
from controllers.controller import resolve
from cosim.vehicle.dynamics import VehicleDynamics

from .oracle import law as oracle

CASES = [(p, {}) for p in ctl.PRESETS] + [
    ("ppc_pt", {"lumped_error": "absolute", "adaptive_law": "paper"}),
    ("ppc", {"lumped_error": "absolute"}),
    ("ppc_pt", {"H": 1.0, "gamma_cap": True, "rbf_count": 4}),
    ("ppc_pt", {"rate_cap": 40.0}),
]
OUT_AT: dict[str, slice] = {}
_k = 0
for _name, _size in OUTPUTS:
    OUT_AT[_name] = slice(_k, _k + _size)
    _k += _size


def rows(n: int) -> tuple[np.ndarray, np.ndarray]:
    return np.zeros((n, 39)), np.zeros((n, 63))


def bound(law, offsets: np.ndarray, dyn) -> tuple[LawBatch, np.ndarray, np.ndarray]:
    """A batch of ``len(offsets)`` UAVs bound to plain rows of INPUTS' and OUTPUTS' layout."""
    n = len(offsets)
    batch, (rows_in, rows_out) = LawBatch(law, 1e-3, offsets, [dyn] * n), rows(n)
    batch.bind(rows_in, rows_out, list(INPUTS), list(OUTPUTS))
    return batch, rows_in, rows_out


def write_inputs(rows_in: np.ndarray, own: np.ndarray, pred: np.ndarray, up, valid=None) -> None:
    """own, pred (n, 3, 6) into the rows in INPUTS' layout."""
    for q in range(3):
        rows_in[:, 12 * q : 12 * q + 6], rows_in[:, 12 * q + 6 : 12 * q + 12] = own[:, q], pred[:, q]
    rows_in[:, 36] = up
    rows_in[:, 37] = 1.0 if valid is None else valid
    rows_in[:, 38] = 1.0


def assert_scaled(got: np.ndarray, want: np.ndarray, what: str) -> None:
    """Equal to 1e-12 of the vector's own scale (at least 1): the law mixes its axes through M and M^-1."""
    tol = 1e-12 * max(1.0, float(np.max(np.abs(want))))
    np.testing.assert_allclose(got, want, rtol=0, atol=tol, err_msg=what)


def check_against_oracle(vehicle: str, preset: str, changes: dict, axes=None, steps: int = 300) -> None:
    dyn = VehicleDynamics(robots.path(vehicle))
    p = ctl.preset(preset, **changes)
    n = 3
    rng = np.random.default_rng(len(preset) + len(changes) + len(vehicle))
    offsets = rng.normal(size=(n, 6)) * 0.2
    law = resolve(p, dyn, 1e-3, check_gains=False)
    batch = LawBatch(law, 1e-3, offsets, [dyn] * n, axes)
    rows_in, rows_out = rows(n)
    batch.bind(rows_in, rows_out, list(INPUTS), list(OUTPUTS))
    laws = [resolve(p, dyn, 1e-3, offsets[i], check_gains=False) for i in range(n)]
    states = [oracle.initial_state(x) for x in laws]
    on = np.ones(6, bool) if axes is None else np.asarray(axes, bool)
    for k in range(steps):
        t = 19.8 + k * 1e-3  # across T: the capped predefined-time gain and its switch
        own = rng.normal(size=(n, 3, 6)) * 0.2
        pred = rng.normal(size=(n, 3, 6)) * 0.2
        if k % 50 == 0:
            own[0, 0, 0] += 3.0  # far out of the funnel: clamped and flagged on both sides
        up = rng.random(n) > 0.2
        write_inputs(rows_in, own, pred, up)
        assert batch.step(t, True) == -1
        own, pred = np.where(on, own, 0.0), np.where(on, pred, 0.0)
        for i in range(n):
            M, Ce, G = dyn.terms(own[i, 0], own[i, 1])
            states[i], ref = oracle.step(
                laws[i],
                states[i],
                t,
                1e-3,
                oracle.Measurement(*own[i]),
                oracle.Measurement(*pred[i]),
                bool(up[i]),
                M,
                Ce,
                G,
            )
            for name in ("tau", "delta", "s", "zeta", "lower", "upper", "eps", "tau_hat", "G"):
                assert_scaled(rows_out[i, OUT_AT[name]], getattr(ref, name), f"{name}, step {k}, UAV {i}")
            np.testing.assert_array_equal(rows_out[i, OUT_AT["breach"]] > 0.5, ref.breach, f"breach, step {k}")
            assert rows_out[i, OUT_AT["held"]][0] == (1.0 if ref.held else 0.0)
            assert rows_out[i, OUT_AT["gamma"]][0] == ref.gamma
            np.testing.assert_allclose(rows_out[i, OUT_AT["w_hat_norm"]][0], ref.w_hat_norm, rtol=1e-12, atol=1e-15)
        W, kappa = batch.W_hat, batch.kappa
        for i in range(n):  # and the state carried to the next step (M^-1 mixes the axes: to the vector's scale)
            assert_scaled(W[i], states[i].W_hat, f"W_hat, step {k}, UAV {i}")
            if states[i].kappa is not None:
                assert_scaled(kappa[i], states[i].kappa, f"kappa, step {k}, UAV {i}")


@pytest.mark.parametrize("preset, changes", CASES, ids=[f"{p}-{'-'.join(c) or 'default'}" for p, c in CASES])
def test_the_core_law_equals_the_oracle(preset, changes):
    """Random states and link drops over 300 steps, state carried: every output and the state to 1e-12
    of the numpy transcription (Cholesky against numpy's LU, sums in another order: not the same bits)."""
    check_against_oracle("paper_uav", preset, changes)


@pytest.mark.parametrize("vehicle", ["quad_x", "cf2x"])
def test_the_core_law_equals_the_oracle_on_other_airframes(vehicle):
    check_against_oracle(vehicle, "ppc_pt", {}, steps=60)


def test_the_core_law_on_masked_axes_is_the_oracle_on_zeros():
    """The cascade's controllers leave roll and pitch to the attitude loop: on those axes the law sees 0."""
    check_against_oracle("paper_uav", "ppc_pt", {}, axes=[1, 1, 1, 0, 0, 1], steps=60)


def test_one_uav_alone_and_in_a_batch_are_bit_identical():
    """The core's arithmetic per UAV does not depend on the batch around it."""
    dyn = VehicleDynamics(robots.path("paper_uav"))
    law = resolve(ctl.preset("ppc_pt"), dyn, 1e-3)
    rng = np.random.default_rng(5)
    n = 6
    offsets = rng.normal(size=(n, 6))
    batch, b_in, b_out = bound(law, offsets, dyn)
    alone = [bound(law, offsets[i : i + 1], dyn) for i in range(n)]
    for k in range(100):
        own, pred = rng.normal(size=(n, 3, 6)) * 0.3, rng.normal(size=(n, 3, 6)) * 0.3
        up = rng.random(n) > 0.3
        write_inputs(b_in, own, pred, up)
        batch.step(k * 1e-3, True)
        for i in range(n):
            one, one_in, one_out = alone[i]
            write_inputs(one_in, own[i : i + 1], pred[i : i + 1], up[i : i + 1])
            one.step(k * 1e-3, True)
            np.testing.assert_array_equal(b_out[i], one_out[0], f"step {k}, UAV {i}")


def test_an_invalid_member_keeps_its_state_and_commands_G():
    """A member whose inputs did not come from their sources (``valid`` 0) commands its ``G`` and keeps
    its law's state; the others step exactly as in a batch with all valid; a non-finite command is
    reported by its row."""
    dyn = VehicleDynamics(robots.path("paper_uav"))
    law = resolve(ctl.preset("ppc_pt"), dyn, 1e-3)
    n = 4
    rng = np.random.default_rng(11)
    offsets = rng.normal(size=(n, 6)) * 0.2
    (a, ai, ao), (b, bi, bo) = bound(law, offsets, dyn), bound(law, offsets, dyn)
    valid = np.array([1.0, 0.0, 1.0, 1.0])
    for k in range(20):
        own, pred = rng.normal(size=(n, 3, 6)) * 0.2, rng.normal(size=(n, 3, 6)) * 0.2
        write_inputs(ai, own, pred, 1.0)
        write_inputs(bi, own, pred, 1.0, valid)
        assert a.step(1.0 + k * 1e-3, True) == -1 and b.step(1.0 + k * 1e-3, True) == -1
        np.testing.assert_array_equal(bo[1, OUT_AT["tau"]], dyn.terms(own[1, 0], own[1, 1])[2])
        for i in (0, 2, 3):
            np.testing.assert_array_equal(bo[i], ao[i])
    assert not b.W_hat[1].any() and b.W_hat[0].any()
    np.testing.assert_array_equal(b.W_hat[[0, 2, 3]], a.W_hat[[0, 2, 3]])
    bi[2, 0] = np.nan  # a non-finite own state: the command of row 2 is not finite
    assert b.step(1.1, True) == 2


def test_rows_of_any_strides_are_read_and_written_in_place():
    """Bound to views of wider buffers (an exchange buffer's rows, in another column order), the step
    reads and writes exactly what it does on plain rows; a reset makes it a fresh batch."""
    dyn = VehicleDynamics(robots.path("paper_uav"))
    law = resolve(ctl.preset("baseline"), dyn, 1e-3)
    n = 3
    rng = np.random.default_rng(2)
    offsets = rng.normal(size=(n, 6)) * 0.2
    (plain, pi, po), strided = bound(law, offsets, dyn), LawBatch(law, 1e-3, offsets, [dyn] * n)
    wide_in, wide_out = np.zeros((n, 2, 50)), np.zeros((2 * n, 70))
    layout_out = list(reversed(OUTPUTS))  # another order of the output columns
    strided.bind(wide_in[:, 1, 5:], wide_out[::2, 3:], list(INPUTS), layout_out)
    for k in range(30):
        own, pred = rng.normal(size=(n, 3, 6)) * 0.2, rng.normal(size=(n, 3, 6)) * 0.2
        write_inputs(pi, own, pred, k % 4 != 1)
        wide_in[:, 1, 5:44] = pi
        assert plain.step(k * 1e-3, k % 5 != 0) == strided.step(k * 1e-3, k % 5 != 0) == -1
        col = 3
        for name, size in layout_out:
            np.testing.assert_array_equal(wide_out[::2, col : col + size], po[:, OUT_AT[name]], name)
            col += size
    assert not wide_out[1::2].any()  # the rows between were never written
    strided.reset()
    fresh, fi, _ = bound(law, offsets, dyn)
    fi[:] = pi
    fresh.step(0.5, True), strided.step(0.5, True)
    np.testing.assert_array_equal(strided.W_hat, fresh.W_hat)


def test_bad_rows_are_refused_by_name():
    dyn = VehicleDynamics(robots.path("paper_uav"))
    batch = LawBatch(resolve(ctl.preset("ppc_pt"), dyn, 1e-3), 1e-3, np.zeros((2, 6)), [dyn] * 2)
    i, o = rows(2)
    with pytest.raises(ValueError, match="outputs: must be a float64 array"):
        batch.bind(i, o.astype(np.float32), list(INPUTS), list(OUTPUTS))
    with pytest.raises(ValueError, match=r"inputs: must be \(2, >= 39\)"):
        batch.bind(i[:1], o, list(INPUTS), list(OUTPUTS))
    o.flags.writeable = False
    with pytest.raises(ValueError, match="outputs: is read-only"):
        batch.bind(i, o, list(INPUTS), list(OUTPUTS))
    with pytest.raises(ValueError, match="the law's input 'valid'"):
        batch.bind(i, np.zeros((2, 63)), [x for x in INPUTS if x[0] != "valid"], list(OUTPUTS))
    with pytest.raises(RuntimeError, match="before bind"):
        batch.step(0.0, True)
    with pytest.raises(ValueError, match="2 offsets for 1 nominal models"):
        LawBatch(batch.law, 1e-3, np.zeros((2, 6)), [dyn])

"""cosim/native_call.py: a loaded kernel called from compiled code by its address, its signature in its type."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap

import numba
import numpy as np
import pytest
from numba.core.errors import TypingError

from cosim.native_call import NativeFunction, NativeFunctionType, call_native


@numba.njit
def _axpy(a, x, y):
    """y += a x; returns the sum of y, or raises where a is negative."""
    if a < 0:
        raise ValueError("a is negative")
    for i in range(x.shape[0]):
        y[i] += a * x[i]
    return y.sum()


@numba.njit
def _caller(fn, a, x, y):
    return call_native(fn, (a, x, y))


SIG = (numba.float64, numba.float64[:], numba.float64[:])


def test_the_call_is_the_direct_call() -> None:
    fn = NativeFunction(_axpy, SIG)
    assert numba.typeof(fn) == NativeFunctionType(fn.signature)
    x = np.arange(5.0)
    y1, y2 = np.ones(5), np.ones(5)
    assert _caller(fn, 0.5, x, y1) == _axpy(0.5, x, y2)
    np.testing.assert_array_equal(y1, y2)  # the callee wrote the caller's array


def test_arguments_are_cast_to_the_signature() -> None:
    fn = NativeFunction(_axpy, SIG)
    y = np.zeros(3)
    assert _caller(fn, 2, np.ones(3), y) == 6.0  # an int64 where the signature has float64
    assert fn.signature.args[0] == numba.float64


def test_the_callees_error_is_raised_in_the_caller() -> None:
    fn = NativeFunction(_axpy, SIG)
    with pytest.raises(ValueError, match="a is negative"):
        _caller(fn, -1.0, np.ones(2), np.zeros(2))


def test_arguments_that_do_not_fit_the_signature_are_refused_at_compile_time() -> None:
    fn = NativeFunction(_axpy, SIG)

    @numba.njit
    def too_few(fn, x):
        return call_native(fn, (1.0, x))

    @numba.njit
    def wrong_type(fn, x):
        return call_native(fn, (x, x, x))

    with pytest.raises(TypingError, match="2 arguments given, 3 expected"):
        too_few(fn, np.ones(2))
    with pytest.raises(TypingError, match="argument 0 is array"):
        wrong_type(fn, np.ones(2))


def test_a_cached_caller_calls_the_address_of_its_own_process(tmp_path) -> None:
    """The caller's cached code holds no address: each process passes its own."""
    (tmp_path / "mod.py").write_text(
        textwrap.dedent(
            """
            import numba
            import numpy as np
            from cosim.native_call import NativeFunction, call_native

            @numba.njit(cache=True)
            def callee(a, x):
                return a * x.sum()

            @numba.njit(cache=True)
            def caller(fn, a, x):
                return call_native(fn, (a, x))

            fn = NativeFunction(callee, (numba.float64, numba.float64[::1]))
            print(caller(fn, 3.0, np.arange(4.0)), caller.stats.cache_hits[caller.signatures[0]])
            """
        )
    )
    path = os.pathsep.join(p for p in (str(tmp_path), os.environ.get("PYTHONPATH", "")) if p)
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "cache"), "PYTHONPATH": path}
    runs = [
        subprocess.run([sys.executable, "-c", "import mod"], env=env, capture_output=True, text=True, check=True)
        for _ in range(2)
    ]
    (v1, hits1), (v2, hits2) = (r.stdout.split() for r in runs)
    assert (v1, v2) == ("18.0", "18.0")
    assert (hits1, hits2) == ("0", "1")  # compiled in the first, loaded from the cache in the second

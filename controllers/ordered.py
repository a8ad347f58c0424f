"""Small products summed in a fixed order (compiled): the same bits for one UAV alone, in a batch, and in
the readable law (BLAS picks its summation order by size and machine)."""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True)
def matvec(A: np.ndarray, x: np.ndarray) -> np.ndarray:
    """``A x`` (r,) for ``A`` (r, c), ``x`` (c,), each row summed from the first column on."""
    y = np.empty(A.shape[0])
    for k in range(A.shape[0]):
        acc = 0.0
        for j in range(A.shape[1]):
            acc += A[k, j] * x[j]
        y[k] = acc
    return y


@njit(cache=True)
def frobenius(A: np.ndarray) -> float:
    """``||A||_F`` of ``A`` (r, c), summed row by row."""
    acc = 0.0
    for j in range(A.shape[0]):
        for k in range(A.shape[1]):
            acc += A[j, k] * A[j, k]
    return math.sqrt(acc)

"""Small products summed in a fixed order (compiled): the same bits for one UAV alone, in a batch, and in
the readable law (BLAS picks its summation order by size and machine)."""

from __future__ import annotations

import math

import numpy as np

from cosim.kernel_cache import njit


@njit(cache=True)
def matvec_into(A: np.ndarray, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """``y = A x`` (r,) for ``A`` (r, c), ``x`` (c,), each row summed from the first column on; ``y``
    (r,) written and returned (the batched kernel's scratch: no array made per UAV)."""
    for k in range(A.shape[0]):
        acc = 0.0
        for j in range(A.shape[1]):
            acc += A[k, j] * x[j]
        y[k] = acc
    return y


@njit(cache=True)
def matvec(A: np.ndarray, x: np.ndarray) -> np.ndarray:
    """``A x`` (r,) for ``A`` (r, c), ``x`` (c,), each row summed from the first column on."""
    return matvec_into(A, x, np.empty(A.shape[0]))


@njit(cache=True)
def all_finite(A: np.ndarray) -> bool:
    """Every entry of ``A`` (any shape) finite: ``np.all(np.isfinite(A))`` without its (A.shape) bool array."""
    for a in A.flat:
        if not np.isfinite(a):
            return False
    return True


@njit(cache=True)
def frobenius(A: np.ndarray) -> float:
    """``||A||_F`` of ``A`` (r, c), summed row by row."""
    acc = 0.0
    for j in range(A.shape[0]):
        for k in range(A.shape[1]):
            acc += A[j, k] * A[j, k]
    return math.sqrt(acc)


@njit(cache=True)
def spd_solve_into(A: np.ndarray, b: np.ndarray, L: np.ndarray, x: np.ndarray) -> np.ndarray:
    """``x = A^{-1} b`` (r,) for a symmetric positive-definite ``A`` (r, r), a mass matrix, as
    :func:`spd_solve`, in the caller's scratch: ``L`` (r, r) receives the Cholesky factor's lower
    triangle (nothing above it is read), ``x`` (r,) the solution (NaN where a pivot is not positive);
    returns ``x``."""
    r = A.shape[0]
    for j in range(r):
        d = A[j, j]
        for k in range(j):
            d -= L[j, k] * L[j, k]
        if not d > 0.0:
            x[:] = np.nan
            return x
        d = math.sqrt(d)
        L[j, j] = d
        for i in range(j + 1, r):
            v = A[i, j]
            for k in range(j):
                v -= L[i, k] * L[j, k]
            L[i, j] = v / d
    for i in range(r):
        v = b[i]
        for k in range(i):
            v -= L[i, k] * x[k]
        x[i] = v / L[i, i]
    for i in range(r - 1, -1, -1):
        v = x[i]
        for k in range(i + 1, r):
            v -= L[k, i] * x[k]
        x[i] = v / L[i, i]
    return x


@njit(cache=True)
def spd_solve(A: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``A^{-1} b`` (r,) for a symmetric positive-definite ``A`` (r, r), a mass matrix: Cholesky
    ``A = L L^T`` from ``A``'s lower triangle, then ``L y = b`` and ``L^T x = y``, each sum in order
    (:func:`spd_solve_into`). 0.22 us for 6 x 6 where ``np.linalg.solve`` (LAPACK's LU through numba's
    wrappers) takes 0.61, and the same bits wherever it runs. A pivot that is not positive (``A`` not
    positive definite, or not finite) gives NaN rather than an exception.
    """
    r = A.shape[0]
    return spd_solve_into(A, b, np.zeros((r, r)), np.empty(r))

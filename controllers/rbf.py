"""Radial-basis-function network (docs/control-law.md §5, paper eqs. 13-16).

``S_j(X) = exp(-||X - c_j||^2 / (2 b_j^2))``, ``Z_hat = W_hat^T S(X)`` with ``W_hat`` (m, 6).
:func:`activations` and :func:`estimate` are compiled (numba): the readable law and the batched kernel
call them both.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cosim.kernel_cache import njit

from .ordered import matvec


@njit(cache=True)
def activations(X: np.ndarray, centres: np.ndarray, widths: np.ndarray) -> np.ndarray:
    """``S(X)`` (m,) for ``X`` (d,), centres ``c`` (m, d), widths ``b`` (m,) (eq. 13); ``||X - c_j||^2``
    summed axis by axis in order."""
    S = np.empty(centres.shape[0])
    for j in range(centres.shape[0]):
        d = X[0] - centres[j, 0]
        acc = d * d
        for k in range(1, centres.shape[1]):
            d = X[k] - centres[j, k]
            acc = acc + d * d
        S[j] = np.exp(-acc / (2.0 * widths[j] * widths[j]))
    return S


@njit(cache=True)
def estimate(W_hat: np.ndarray, S: np.ndarray) -> np.ndarray:
    """``Z_hat = W_hat^T S`` (6,) for ``W_hat`` (m, 6), ``S`` (m,) (eq. 16)."""
    return matvec(W_hat.T, S)


@dataclass(frozen=True)
class RBFNetwork:
    """Centres ``c`` (m, d) and widths ``b`` (m,)."""

    centres: np.ndarray
    widths: np.ndarray

    @staticmethod
    def diagonal(
        count: int = 9, low: float = -2.0, high: float = 2.0, width: float = 1.5, dim: int = 6
    ) -> "RBFNetwork":
        """Default layout: ``count`` centres ``c_j [1, ..., 1]`` with ``c_j`` evenly spaced in ``[low, high]``."""
        if count < 1:
            raise ValueError(f"rbf_count must be >= 1, got {count}")
        if not width > 0:
            raise ValueError(f"rbf_width must be > 0, got {width}")
        c = np.linspace(low, high, count) if count > 1 else np.array([(low + high) / 2])
        return RBFNetwork(np.outer(c, np.ones(dim)), np.full(count, float(width)))

    @property
    def count(self) -> int:
        return self.centres.shape[0]

    def __call__(self, X: np.ndarray) -> np.ndarray:
        """``S(X)`` (m,) for ``X`` (d,)."""
        return activations(np.asarray(X, dtype=float), self.centres, self.widths)

"""Radial-basis-function network (docs/control-law.md §5, paper eqs. 13-16).

``S_j(X) = exp(-||X - c_j||^2 / (2 b_j^2))``, ``Z_hat = W_hat^T S(X)`` with ``W_hat`` (m, 6).
:func:`activations` and :func:`estimate` are compiled (numba): the readable law calls them, the batched kernel
their ``_into`` forms, which write into its scratch arrays (the same arithmetic).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cosim.kernel_cache import njit

from .ordered import matvec_into


@njit(cache=True)
def activations_into(X: np.ndarray, centres: np.ndarray, widths: np.ndarray, S: np.ndarray) -> np.ndarray:
    """``S(X)`` (m,) for ``X`` (d,), centres ``c`` (m, d), widths ``b`` (m,) (eq. 13); ``||X - c_j||^2``
    summed axis by axis in order; ``S`` (m,) written and returned."""
    for j in range(centres.shape[0]):
        d = X[0] - centres[j, 0]
        acc = d * d
        for k in range(1, centres.shape[1]):
            d = X[k] - centres[j, k]
            acc = acc + d * d
        S[j] = np.exp(-acc / (2.0 * widths[j] * widths[j]))
    return S


@njit(cache=True)
def activations(X: np.ndarray, centres: np.ndarray, widths: np.ndarray) -> np.ndarray:
    """``S(X)`` (m,) for ``X`` (d,), centres ``c`` (m, d), widths ``b`` (m,) (eq. 13): :func:`activations_into`."""
    return activations_into(X, centres, widths, np.empty(centres.shape[0]))


@njit(cache=True)
def estimate_into(W_hat: np.ndarray, S: np.ndarray, Z_hat: np.ndarray) -> np.ndarray:
    """``Z_hat = W_hat^T S`` (6,) for ``W_hat`` (m, 6), ``S`` (m,) (eq. 16), written into ``Z_hat``."""
    return matvec_into(W_hat.T, S, Z_hat)


@njit(cache=True)
def estimate(W_hat: np.ndarray, S: np.ndarray) -> np.ndarray:
    """``Z_hat = W_hat^T S`` (6,) for ``W_hat`` (m, 6), ``S`` (m,) (eq. 16)."""
    return estimate_into(W_hat, S, np.empty(W_hat.shape[1]))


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

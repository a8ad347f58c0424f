"""The radial-basis-function network's layout (docs/control-law.md §5, paper eqs. 13-16).

``S_j(X) = exp(-||X - c_j||^2 / (2 b_j^2))``, ``Z_hat = W_hat^T S(X)`` with ``W_hat`` (m, 6): the
activations and the estimate are the compiled core's (cosim/compiled_core/law.hpp); here the
centres ``c_j`` and widths ``b_j`` they use.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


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

"""The exchange between components: one group's inputs copied from the outputs they are connected to.

A plan entry is a pair of index arrays into the two flat buffers (``inbuf[dst] = outbuf[src]``). numpy's
fancy-index copy of it allocates the gathered values and costs 0.6-1.1 us for the 30-200 numbers of a
platoon's groups; the compiled loop below, called through its entry point bound once to the buffers'
types, 0.3-0.45 us (measured in a loop of 200 000 copies). Both copy the same float64 values, so the
results are the same bits.
"""

from __future__ import annotations

import functools
from typing import Callable

import numpy as np

from ..kernel_cache import njit


@njit(cache=True)
def _copy(inbuf, outbuf, dst, src):  # pragma: no cover (compiled)
    """``inbuf[dst] = outbuf[src]``: ``inbuf``, ``outbuf`` (N,) float64; ``dst``, ``src`` (m,) intp."""
    for i in range(dst.shape[0]):
        inbuf[dst[i]] = outbuf[src[i]]


def bind_copy(inbuf: np.ndarray, outbuf: np.ndarray, dst: np.ndarray, src: np.ndarray) -> Callable[[], None]:
    """``copy()`` doing ``inbuf[dst] = outbuf[src]`` in one compiled call over these very arrays (which
    never change: the orchestrator's buffers and plan); numba's entry point for their types is looked
    up once, so a call skips the dispatcher's typing of its four arguments."""
    import numba

    if not (inbuf.dtype == outbuf.dtype == np.float64 and dst.dtype == src.dtype == np.intp):
        raise TypeError("bind_copy: float64 buffers and intp indices expected")
    if dst.shape != src.shape or dst.ndim != 1:
        raise ValueError(f"bind_copy: dst {dst.shape} and src {src.shape} must be one same-length axis")
    if dst.size and not (0 <= dst.min() and dst.max() < inbuf.size and 0 <= src.min() and src.max() < outbuf.size):
        raise IndexError("bind_copy: an index outside its buffer")  # the compiled loop checks no bounds
    args = (inbuf, outbuf, dst, src)
    kernel = _copy.compile(tuple(numba.typeof(a) for a in args))
    return functools.partial(kernel, *args)

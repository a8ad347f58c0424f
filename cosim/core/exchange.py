"""The exchange between components: one group's inputs copied from the outputs they are connected to.

A plan entry is a pair of index arrays into the two flat buffers (``inbuf[dst] = outbuf[src]``). numpy's
fancy-index copy of it allocates the gathered values; the compiled core's ``Copy`` (cosim/compiled_core/
run.hpp), bound once to the buffers and the plan, copies them in one call (and is a part of a compiled
run of steps). Both copy the same float64 values, so the results are the same bits.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .. import compiled_core


def bind_copy(inbuf: np.ndarray, outbuf: np.ndarray, dst: np.ndarray, src: np.ndarray) -> Any:
    """A callable core object: ``copy()`` does ``inbuf[dst] = outbuf[src]`` over these very arrays (the
    orchestrator's buffers and plan, which never change); its indices are checked once, here."""
    if not (inbuf.dtype == outbuf.dtype == np.float64 and dst.dtype == src.dtype == np.intp):
        raise TypeError("bind_copy: float64 buffers and intp indices expected")
    if dst.shape != src.shape or dst.ndim != 1:
        raise ValueError(f"bind_copy: dst {dst.shape} and src {src.shape} must be one same-length axis")
    if dst.size and not (0 <= dst.min() and dst.max() < inbuf.size and 0 <= src.min() and src.max() < outbuf.size):
        raise IndexError("bind_copy: an index outside its buffer")
    return compiled_core.core().Copy(inbuf, outbuf, np.ascontiguousarray(dst), np.ascontiguousarray(src))

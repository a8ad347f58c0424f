"""Many JSON messages of numbers, encoded together from one float64 buffer.

A log writes, at every logged point, a few dozen small JSON messages whose numbers all sit in the
run's output buffer (the outputs are views of it). Building a dict for each and handing it to
``orjson`` costs mostly Python, and so does any assembly of the messages out of
Python objects (a ``split`` and a ``join`` of a thousand number strings cost more than the dicts).
A :class:`JsonBatch` knows the messages' text in advance: their keys, brackets and commas are fixed,
only the numbers and booleans change. At each point the compiled core (json_assembly.hpp) gathers
every number of every message into one array (``t`` and the caller's extra numbers among them), one
``orjson`` call formats them all, and the core copies the fixed text and each formatted number (up to
its comma) into the messages and writes each boolean. ``orjson``
formats a float64 array's numbers as it formats Python floats, so every message is the bytes
``orjson.dumps`` gives the readable dict: a test holds them equal, NaN and infinities as ``null``,
``-0.0``, subnormals, the largest and smallest numbers.

A message is a list of ``(key, field)`` in the order of its JSON object; a field is :data:`TIME`
(the point's ``t``), :class:`Extra` (a number the caller computes at the point), :class:`Numbers`
(entries of the buffer, one number or an array) or :class:`Flags` (booleans from the buffer).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Sequence, Union

import numpy as np
import orjson

from .. import compiled_core


class _Time:
    def __repr__(self) -> str:
        return "TIME"


#: the point's time ``t``, as a number
TIME = _Time()


@dataclass(frozen=True)
class Extra:
    """The ``index``-th number given to :meth:`JsonBatch.encode` (one computed from several outputs)."""

    index: int


@dataclass(frozen=True)
class Numbers:
    """The buffer's entries ``at`` (int array, shape (k,)): one number if ``single`` (then k = 1),
    else an array of k numbers."""

    at: np.ndarray
    single: bool = False

    def __post_init__(self):
        if self.single and len(self.at) != 1:
            raise ValueError(f"a single number from {len(self.at)} entries")


@dataclass(frozen=True)
class Flags:
    """Booleans, one a group of the buffer's entries (``groups``: int arrays): true where the group's
    largest entry is above 0.5, as ``bool(x.max() > 0.5)`` (a NaN in the group makes it false). One
    boolean if ``single`` (then one group), else an array of them."""

    groups: Sequence[np.ndarray]
    single: bool = False

    def __post_init__(self):
        if self.single and len(self.groups) != 1:
            raise ValueError(f"a single flag from {len(self.groups)} groups")
        if any(len(g) == 0 for g in self.groups):
            raise ValueError("a flag of no entries")


Field = Union[_Time, Extra, Numbers, Flags]


def positions(buffer: np.ndarray, a: np.ndarray) -> np.ndarray:
    """The indices in ``buffer`` (flat float64, contiguous) of the entries of ``a``, a 1-D view of
    it (int array, shape (a.size,)); ValueError if ``a`` is not such a view."""
    if a.dtype != np.float64 or a.ndim != 1 or (a.base is not buffer and a is not buffer):
        raise ValueError("not a 1-D float64 view of the output buffer")
    start = a.__array_interface__["data"][0] - buffer.__array_interface__["data"][0]
    if start % 8 or a.strides[0] % 8:
        raise ValueError("a view of the output buffer not aligned on its entries")
    return start // 8 + (a.strides[0] // 8) * np.arange(a.size, dtype=np.intp)


_LIT, _NUMBER, _FLAG, _END = 0, 1, 2, 3  # the assembly's operations (json_assembly.hpp's)


class JsonBatch:
    """JSON messages of numbers read from ``buffer`` (flat float64), all encoded by one :meth:`encode`.

    ``n_extra``: how many numbers :meth:`encode` is given besides ``t`` (:class:`Extra` fields)."""

    def __init__(self, buffer: np.ndarray, n_extra: int = 0):
        if buffer.dtype != np.float64 or buffer.ndim != 1 or not buffer.flags.c_contiguous:
            raise ValueError("a JsonBatch reads a flat, contiguous float64 buffer")
        self.buffer, self.n_extra = buffer, n_extra
        self._messages: list[list[tuple[str, Field]]] = []
        self._encode: Callable[[float, Sequence[float]], list[bytes]] | None = None

    def message(self, fields: Sequence[tuple[str, Field]]) -> int:
        """Add a message (``(key, field)`` in the object's order); its index in :meth:`encode`'s list."""
        n = self.buffer.size
        for key, f in fields:
            if not isinstance(key, str):
                raise TypeError(f"a message's key is a str, not {key!r}")
            if isinstance(f, Extra) and not 0 <= f.index < self.n_extra:
                raise ValueError(f"{key!r}: Extra({f.index}) outside the batch's {self.n_extra} extra numbers")
            if not (f is TIME or isinstance(f, (Extra, Numbers, Flags))):
                raise TypeError(f"{key!r}: not a field: {f!r}")
            reads = [f.at] if isinstance(f, Numbers) else list(f.groups) if isinstance(f, Flags) else []
            if any(len(a) and (np.min(a) < 0 or np.max(a) >= n) for a in reads):
                raise ValueError(f"{key!r}: reads outside the buffer of {n} entries")
        self._messages.append(list(fields))
        self._encode = None
        return len(self._messages) - 1

    def _program(self) -> tuple[list[int], bytes, list[int], list[tuple[int, int]], list[np.ndarray]]:
        """What the core's assembly does: the numbers' sources (its ``take``), the fixed text
        and its pieces' offsets, the assembly's operations, the flags' groups."""
        take: list[int] = []
        lits, lit_at = b"", [0]
        ops: list[tuple[int, int]] = []
        groups: list[np.ndarray] = []
        text = b""  # fixed text not yet a piece

        def piece() -> None:
            nonlocal text, lits
            if text:
                lits += text
                lit_at.append(len(lits))
                ops.append((_LIT, len(lit_at) - 2))
                text = b""

        for fields in self._messages:
            text += b"{"
            for j, (key, f) in enumerate(fields):
                text += (b"," if j else b"") + orjson.dumps(key) + b":"
                if isinstance(f, (_Time, Extra)):
                    piece()
                    take.append(-2 - f.index if isinstance(f, Extra) else -1)
                    ops.append((_NUMBER, 0))
                elif isinstance(f, Numbers):
                    text += b"" if f.single else b"["
                    for i, at in enumerate(np.asarray(f.at, dtype=np.intp).tolist()):
                        text += b"," if i else b""
                        piece()
                        take.append(at)
                        ops.append((_NUMBER, 0))
                    text += b"" if f.single else b"]"
                elif isinstance(f, Flags):
                    text += b"" if f.single else b"["
                    for i, g in enumerate(f.groups):
                        text += b"," if i else b""
                        piece()
                        groups.append(np.asarray(g, dtype=np.intp))
                        ops.append((_FLAG, len(groups) - 1))
                    text += b"" if f.single else b"]"
            text += b"}"
            piece()
            ops.append((_END, 0))
        return take, lits, lit_at, ops, groups

    def _bind(self) -> Callable[[float, Sequence[float]], list[bytes]]:
        """The encoder of the messages added so far: the core's assembly bound to its arrays."""
        take, lits, lit_at, ops, groups = self._program()
        width = max((len(g) for g in groups), default=1)
        # each group padded with its own first entry: whether one is NaN or above 0.5 is unchanged
        group_idx = np.array([np.concatenate([g, np.full(width - len(g), g[0])]) for g in groups], dtype=np.intp)
        assembly = compiled_core.core().JsonAssembly(
            self.buffer,
            np.asarray(take, dtype=np.intp),
            lits,
            np.asarray(lit_at, dtype=np.intp),
            np.asarray(ops, dtype=np.intp).reshape(len(ops), 2),
            group_idx.reshape(len(groups), width),
            self.n_extra,
        )
        gather, assemble, dumps, option = assembly.gather, assembly.assemble, orjson.dumps, orjson.OPT_SERIALIZE_NUMPY

        def encode(t: float, extra: Sequence[float]) -> list[bytes]:
            return assemble(dumps(gather(float(t), list(extra)), option=option))

        return encode

    def encode(self, t: float, extra: Sequence[float] = ()) -> list[bytes]:
        """Every message at ``t`` with the buffer's numbers now (``extra``: the :class:`Extra` numbers),
        in the order they were added; each the bytes ``orjson.dumps`` gives the message as a dict."""
        if self._encode is None:
            self._encode = self._bind()
        return self._encode(t, extra)

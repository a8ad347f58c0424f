"""A log written by a second process, fed with snapshots of the run's output buffer.

A log's cost is formatting numbers (JSON's shortest round-trip digits) and handing messages to the
MCAP writer: tens of microseconds a step of the paper's platoon, on the core that steps the
platoon, while the machine's other core waits. :class:`LogProcess` forks the process at the log's
start: the child holds the same objects (the components, their outputs as views of the one
float64 output buffer, the log's channels), and at every logged point the parent copies the buffer
into a slot of a shared ring (one ``memcpy``) and sends ``(k, t)`` with what else the point needs
(the monitor's new events) through a pipe. The child copies the slot back into its own buffer and
runs the log's own ``observe``: the same code on the same numbers, so the same bytes (a test holds
the two logs equal, message by message). In compiled runs of steps (cosim/core/compiled_run.py) the
copy is compiled too (:class:`SnapshotPart`), and the points go to the pipe at the run's returns to
Python, with the events made up to each (a test holds that log to the loop's).

What stays as in one process: a failure to open the log (a bad path) is raised before the run's
first step (by :meth:`LogProcess.wait_started`, from the log's ``ready``); a write that fails in the
child (a full disk) is raised at the parent's next point or at ``finish``, naming the log; a killed
parent leaves the child the end of its pipe, and it exits leaving the partial file for ``cosim
recover``; Ctrl-C and SIGTERM are the parent's (the child ignores them and finishes when told). Only
where forking is safe: on a platform with ``fork``, more than one CPU for this process, a process
with a single Python thread (one holding a lock at the fork would hold it in the child forever; the
native pools of BLAS libraries, which stop and restart around a fork, are not Python threads), and
every array the log reads a view of the one buffer: :func:`unsafe_reason` says why not, and the log
is written in the run's own process instead.
"""

from __future__ import annotations

import atexit
import gc
import mmap
import os
import pickle
import signal
import struct
import threading
import time
import traceback
from typing import Any, Callable, Sequence

import numpy as np

from .. import compiled_core
from .compiled_run import Part, part_of

#: how many logged points may be in flight (the child behind the parent) before the parent waits;
#: None: :func:`ring_slots` of the output buffer's size
SLOTS: int | None = None
#: the ring's size: the child starts behind the run (its imports, the log's file and header, while
#: the run readies its components and takes its first steps), and a small ring made the run wait for
#: it; 1024 points (5 MB for the paper's five UAVs) let it catch up without a wait
RING_BYTES = 8 << 20
#: points written to the pipe at once (one system call for them; fewer than the slots)
BUNCH = 16


def ring_slots(nbytes: int) -> int:
    """The ring's slots for an output buffer of ``nbytes``: as many as :data:`RING_BYTES` hold, from
    64 (more than :data:`BUNCH`) to 1024."""
    return max(64, min(1024, RING_BYTES // max(nbytes, 1)))


_HEAD = struct.Struct("<BqdII")  # kind, k, t, slot, payload length
_POINT, _FINISH = 1, 2
#: COSIM_LOG_PROCESS=0 writes every log in the run's own process
ENV = "COSIM_LOG_PROCESS"


def unsafe_reason(buffer: np.ndarray | None, reads: Sequence[np.ndarray]) -> str | None:
    """Why a log reading ``reads`` cannot be written by a forked process fed with ``buffer``, or None."""
    if os.environ.get(ENV, "1") == "0":
        return f"{ENV}=0"
    if not hasattr(os, "fork") or not hasattr(os, "sched_getaffinity"):
        return "no fork on this platform"
    if len(os.sched_getaffinity(0)) < 2:
        return "one CPU"
    if buffer is None or buffer.dtype != np.float64 or buffer.ndim != 1 or not buffer.flags.c_contiguous:
        return "no flat output buffer"
    if any(a.base is not buffer for a in reads):
        return "outputs outside the output buffer"
    n = threading.active_count()
    if n > 1:  # a thread of ours holding a lock at the fork would hold it in the child forever
        return f"{n} Python threads in the process"
    return None


def _read_exactly(fd: int, n: int) -> bytes | None:
    """``n`` bytes from ``fd``, or None at its end (the other side is gone)."""
    parts, got = [], 0
    while got < n:
        b = os.read(fd, n - got)
        if not b:
            return None
        parts.append(b)
        got += len(b)
    return b"".join(parts)


def _size_at(data: bytes, at: int) -> int:
    """The payload length of the point whose header starts at ``at`` (0 if the header is not all there)."""
    return _HEAD.unpack_from(data, at)[4] if len(data) - at >= _HEAD.size else 0


def _write_all(fd: int, data: bytes) -> None:
    view = memoryview(data)
    while view:
        view = view[os.write(fd, view) :]


class LogProcessError(OSError):
    """The log's process failed (its message says how) or died."""


#: the log processes that had finished their logs and were still exiting when their parents went on
_EXITING: set[int] = set()


def reap_exited() -> None:
    """Reap the log processes of :data:`_EXITING` that have exited since (at each new log's start,
    and at the interpreter's exit; a process that ends first leaves the rest to the system)."""
    for pid in list(_EXITING):
        try:
            done, _ = os.waitpid(pid, os.WNOHANG)
        except ChildProcessError:
            done = pid
        if done:
            _EXITING.discard(pid)


atexit.register(reap_exited)


class LogProcess:
    """The parent's end of a log written by a forked child.

    ``start()`` runs in the child first (what :meth:`wait_started` waits for and raises the failure
    of: the log's file opened), then ``begin()`` if given (the log's header: its failure raised as a
    write's is, at the parent's next point or at the end), and ``point(k, t, extra)`` at each point,
    after the child's ``buffer`` holds the parent's numbers; ``finish(extra)`` once at the end, the
    same, and what it returns is what the parent's :meth:`finish` returns. ``extra`` is what the
    parent's :meth:`point` and :meth:`finish` were given (pickled: our own objects between our own
    processes, never user text)."""

    def __init__(
        self,
        buffer: np.ndarray,
        name: str,
        start: Callable[[], None],
        point: Callable[[int, float, Any], None],
        finish: Callable[[Any], Any],
        slots: int | None = None,
        begin: Callable[[], None] | None = None,
    ):
        if slots is None:  # (SLOTS read here: a test makes the ring small)
            slots = SLOTS if SLOTS is not None else ring_slots(buffer.nbytes)
        reap_exited()
        self.buffer, self.name, self.slots = buffer, name, slots
        self._ring = mmap.mmap(-1, max(1, slots * buffer.nbytes))  # shared with the child across fork
        rows = np.frombuffer(self._ring, dtype=np.float64, count=slots * buffer.size)
        self._rows = rows.reshape(slots, buffer.size)
        cmd_r, cmd_w = os.pipe()
        ack_r, ack_w = os.pipe()
        err_r, err_w = os.pipe()
        pid = os.fork()
        if pid == 0:  # the child: never returns
            os.close(cmd_w)
            os.close(ack_r)
            os.close(err_r)
            self._child(cmd_r, ack_w, err_w, start, begin, point, finish)
        os.close(cmd_r)
        os.close(ack_w)
        os.close(err_w)
        self.pid, self._cmd, self._ack, self._err = pid, cmd_w, ack_r, err_r
        #: (2,) int64: the next slot to write, and the slots free (the child acks a slot once it has read
        #: it); an array, so that a compiled part (:meth:`part_points`) takes slots as :meth:`point` does
        self.slot_state = np.array([0, slots], np.int64)
        #: seconds the run waited for the child to free a slot: where the log's process paces the run
        self.waited = 0.0
        self._pending: list[bytes] = []  # points not yet written to the pipe
        self._done = False
        self._starting = True  # the child's b"S" not yet read (:meth:`wait_started`)

    def wait_started(self) -> None:
        """Wait for the child's ``start()`` and raise why it failed (a bad path). Not at the fork: the
        run readies its components meanwhile (the child's start, its file and the log's header, would
        otherwise be the parent's start-up). The run calls this before its first step;
        the first read of the child's acks (a slot, the end) calls it at the latest."""
        if self._starting:
            self._starting = False
            if _read_exactly(self._ack, 1) != b"S":  # the child's start() failed: raise it here
                self._fail()

    # --- the child ------------------------------------------------------------------------------
    def _child(self, cmd: int, ack: int, err: int, start, begin, point, finish) -> None:
        code = 1
        # every object inherited from the parent out of the cyclic collector's reach: a full collection
        # in the child traversed the whole heap the parent had built, about 0.1 s during which the run
        # waited for free slots; the child's own objects are collected as before, and the inherited ones
        # it never frees
        gc.freeze()
        try:
            for sig in (signal.SIGINT, signal.SIGTERM):  # the parent's: it tells the child when to finish
                signal.signal(sig, signal.SIG_IGN)
            start()
            os.write(ack, b"S")
            if begin is not None:  # what may fail as a write may, raised as one is
                begin()
            data, at, acks = b"", 0, 0  # what the parent wrote and the child has not read; points not acked
            while True:
                if len(data) - at < _HEAD.size or len(data) - at < _HEAD.size + _size_at(data, at):
                    if acks:  # every point read so far is done: ack them at once, before waiting for more
                        os.write(ack, b"A" * acks)
                        acks = 0
                    chunk = os.read(cmd, 1 << 16)  # the parent writes points in bunches
                    if not chunk:  # the parent died: leave the partial file as it is
                        code = 0
                        break
                    data, at = data[at:] + chunk, 0
                    continue
                kind, k, t, slot, size = _HEAD.unpack_from(data, at)
                at += _HEAD.size
                extra = pickle.loads(data[at : at + size]) if size else None
                at += size
                np.copyto(self.buffer, self._rows[slot])
                if kind == _POINT:
                    point(k, t, extra)
                    acks += 1
                else:  # the end: what finish returns goes back to the parent on the ack pipe
                    reply = pickle.dumps(finish(extra), protocol=pickle.HIGHEST_PROTOCOL)
                    _write_all(ack, b"A" * acks + b"R" + struct.pack("<Q", len(reply)) + reply)
                    # the pipes' ends closed now: the parent reads to their ends without waiting for
                    # this process's exit (the teardown of the address space it was forked with)
                    os.close(ack)
                    os.close(err)
                    code = 0
                    break
        except BaseException as exc:
            msg = f"{type(exc).__name__}: {exc}"
            if not isinstance(exc, OSError):
                msg += "\n" + "".join(traceback.format_exception(exc)[-3:])
            try:
                _write_all(err, msg.encode(errors="replace"))
            except OSError:
                pass
        os._exit(code)  # no atexit handlers, no flush of the parent's inherited buffers

    # --- the parent -----------------------------------------------------------------------------
    def _fail(self) -> None:
        """Raise what the child said before it ended (and reap it)."""
        try:
            text = os.read(self._err, 65536).decode(errors="replace").strip()
        except OSError:
            text = ""
        status = self._reap()
        if not text:
            text = f"the log's process ended ({_how(status)})"
        raise LogProcessError(f"{self.name}: {text}")

    def _reap(self, wait: bool = True) -> int | None:
        """Close the parent's ends and reap the child: its exit status; with ``wait=False``, a child
        that has finished its log (its reply read) and is still exiting is left to
        :func:`reap_exited` (0: its status once it has exited)."""
        if self._done:
            return None
        self._done = True
        for fd in (self._cmd, self._ack, self._err):
            try:
                os.close(fd)
            except OSError:
                pass
        pid, status = os.waitpid(self.pid, 0 if wait else os.WNOHANG)
        if pid == 0:  # still exiting
            _EXITING.add(self.pid)
            return 0
        return status

    def _wait_for_slot(self) -> None:
        """The child is a ring of points behind: what is pending to it, then wait for its acks."""
        t0 = time.perf_counter()
        self._flush()
        self.wait_started()
        got = os.read(self._ack, self.slots)
        self.waited += time.perf_counter() - t0
        if not got:
            self._fail()
        self.slot_state[1] += len(got)

    def _send(self, kind: int, k: int, t: float, extra: Any) -> None:
        if self._done:
            raise LogProcessError(f"{self.name}: the log's process has already ended")
        state = self.slot_state
        if state[1] == 0:
            self._wait_for_slot()
        slot = int(state[0])
        state[0] = (slot + 1) % self.slots
        state[1] -= 1
        self._rows[slot] = self.buffer
        self._head(kind, k, t, slot, extra)
        if kind == _FINISH or len(self._pending) >= BUNCH:
            self._flush()

    def _head(self, kind: int, k: int, t: float, slot: int, extra: Any) -> None:
        payload = b"" if extra is None else pickle.dumps(extra, protocol=pickle.HIGHEST_PROTOCOL)
        self._pending.append(_HEAD.pack(kind, k, t, slot, len(payload)) + payload)

    def snapshot_part(self, every: int) -> Part:
        """:meth:`point`'s hand-off at every ``every``-th point as a part of a compiled run of steps
        (:mod:`cosim.core.compiled_run`): the snapshot into the next slot in compiled code, the headers
        sent by :meth:`part_points` at the returns to Python (:meth:`part_heads` says which)."""
        self._heads = (np.zeros(BUNCH, np.int64), np.zeros(BUNCH), np.zeros(BUNCH, np.int64), np.zeros(1, np.int64))
        # at every every-th point: the buffer into the free slot, the point noted; a code where Python is to
        # send the noted points (BUNCH of them) or free a slot (none left)
        snapshot = compiled_core.core().Snapshot(self.buffer, self._rows, self.slot_state, *self._heads, int(every))
        return part_of(snapshot)

    def part_heads(self) -> list[tuple[int, float, int]]:
        """The points the :meth:`snapshot_part` took since the last call, ``(k, t, slot)`` in order."""
        ks, ts, slots, count = self._heads
        n = int(count[0])
        count[0] = 0
        return [(int(ks[j]), float(ts[j]), int(slots[j])) for j in range(n)]

    def part_points(self, points: Sequence[tuple[int, float, int, Any]]) -> None:
        """Points ``(k, t, slot, extra)`` whose snapshots a compiled part copied into their slots, taking
        them from :attr:`slot_state` as :meth:`point` does (a slot only while one is free): their headers
        to the child, and with no slot left, wait for one, so that the part finds one at its next point."""
        if self._done:
            raise LogProcessError(f"{self.name}: the log's process has already ended")
        for k, t, slot, extra in points:
            self._head(_POINT, k, t, slot, extra)
        if len(self._pending) >= BUNCH:
            self._flush()
        if self.slot_state[1] == 0:
            self._wait_for_slot()

    def _flush(self) -> None:
        """Write the points not yet written: one pipe write for a bunch of them."""
        if not self._pending:
            return
        data = b"".join(self._pending)
        self._pending.clear()
        try:
            _write_all(self._cmd, data)
        except BrokenPipeError:
            self._fail()

    def point(self, k: int, t: float, extra: Any = None) -> None:
        self._send(_POINT, k, t, extra)

    def finish(self, extra: Any = None) -> Any:
        """The last point and the end: returns what the child's ``finish`` returned once it has
        finished the log, or raises why not."""
        self.wait_started()
        self._send(_FINISH, 0, 0.0, extra)
        os.close(self._cmd)
        self._cmd = -1
        acks = b""  # the acks of the last points, then b"R", the reply's length and the reply
        while chunk := os.read(self._ack, 65536):
            acks += chunk
        text = b""
        while chunk := os.read(self._err, 65536):
            text += chunk
        at = acks.find(b"R")
        size = struct.unpack("<Q", acks[at + 1 : at + 9])[0] if 0 <= at <= len(acks) - 9 else -1
        replied = size >= 0 and len(acks) == at + 9 + size and not text
        # a whole reply: the child closed its pipes and exits with 0, reaped without waiting for its exit
        status = self._reap(wait=not replied)
        if not replied or status != 0:
            msg = text.decode(errors="replace").strip() or f"the log's process ended ({_how(status)})"
            raise LogProcessError(f"{self.name}: {msg}")
        return pickle.loads(acks[at + 9 :])

    def abandon(self) -> None:
        """Stop the child without finishing the log (its partial file stays)."""
        if not self._done:
            self._reap()


def _how(status: int | None) -> str:
    if status is None:
        return "unknown"
    if os.WIFSIGNALED(status):
        return f"killed by signal {os.WTERMSIG(status)}"
    return f"exit status {os.WEXITSTATUS(status)}"

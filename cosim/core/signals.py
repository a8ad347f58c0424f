"""Ctrl-C (SIGINT) and SIGTERM, handled in one place: what a run, an FMU call and the CLI do with them.

* :class:`StopRequest`: during a run, a signal asks the orchestrator to stop at the next step
  boundary (a second one after 2 s raises at once);
* :func:`held`: while the observers finish the logs, both are ignored;
* :class:`SignalGate` (:data:`GATE`): during an FMU call both are held and delivered when it returns
  (a KeyboardInterrupt inside a pythonfmu slave's Python code would end the call with fmi2Fatal);
* :func:`sigterm_interrupts` and :func:`ignore`: the CLI's SIGTERM is a KeyboardInterrupt, and once
  a run ended as interrupted a further Ctrl-C changes nothing.

Every handler is installed in the main thread only (Python delivers signals there).
"""

from __future__ import annotations

import signal
import threading
import time
from contextlib import contextmanager
from typing import Any

#: the signals that end a run
STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)


class StopRequest:
    """SIGINT and SIGTERM during a run ask it to stop at the next step boundary instead of raising
    wherever the program happens to be (a KeyboardInterrupt inside an observer could cut an MCAP
    record in half). A signal that the run has not answered within 2 s (a component stuck in one
    step) raises at once. Main thread only; the previous handlers come back after the run."""

    PATIENCE = 2.0  # s

    def __init__(self) -> None:
        self.requested: float | None = None
        self.saved: dict[int, Any] = {}  # what signal.signal returned: a handler, SIG_DFL, SIG_IGN or None

    def _handle(self, signum, frame) -> None:
        now = time.monotonic()
        if self.requested is None:
            self.requested = now
        elif now - self.requested > self.PATIENCE:
            raise KeyboardInterrupt

    def install(self) -> None:
        if threading.current_thread() is threading.main_thread():
            for sig in STOP_SIGNALS:
                self.saved[sig] = signal.signal(sig, self._handle)

    def restore(self) -> None:
        for sig, handler in self.saved.items():
            signal.signal(sig, handler)
        self.saved.clear()


@contextmanager
def held():
    """Ignore SIGINT and SIGTERM while observers finish (main thread only), then restore them."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    saved = {sig: signal.signal(sig, signal.SIG_IGN) for sig in STOP_SIGNALS}
    try:
        yield
    finally:
        for sig, handler in saved.items():
            signal.signal(sig, handler)


class SignalGate:
    """Ctrl-C (SIGINT) and SIGTERM are held while an FMU call runs, and raised when it returns.

    A pythonfmu slave runs in our own interpreter: a KeyboardInterrupt raised inside its Python code
    reaches pythonfmu's C++ side, which ends the call with fmi2Fatal (and a later call into that
    instance can crash the process). Held, the signal is delivered to the handler that was in place
    (the CLI's: KeyboardInterrupt) in our code right after the FMU returns, so the run ends as
    interrupted with its log closed. Installed while FMU components exist, in the main thread only."""

    def __init__(self) -> None:
        self.depth = 0
        self.pending: list[int] = []
        self.users = 0
        self.saved: dict[int, Any] = {}  # what signal.signal returned: a handler, SIG_DFL, SIG_IGN or None

    def _hold(self, signum, frame) -> None:
        if self.depth > 0:
            self.pending.append(signum)
            return
        handler = self.saved.get(signum, signal.SIG_DFL)
        if callable(handler):
            handler(signum, frame)
        elif handler != signal.SIG_IGN:  # the default action (SIGTERM: end the process)
            signal.signal(signum, signal.SIG_DFL)
            signal.raise_signal(signum)

    def acquire(self) -> None:
        if threading.current_thread() is not threading.main_thread():
            return
        if self.users == 0:
            for sig in STOP_SIGNALS:
                self.saved[sig] = signal.getsignal(sig)
                signal.signal(sig, self._hold)
        self.users += 1

    def release(self) -> None:
        if self.users == 0 or threading.current_thread() is not threading.main_thread():
            return
        self.users -= 1
        if self.users == 0:
            for sig, handler in self.saved.items():
                if signal.getsignal(sig) == self._hold:
                    signal.signal(sig, handler)
            self.saved.clear()

    def deliver(self) -> None:
        """After an FMU call: raise what arrived during it."""
        if self.pending and self.depth == 0:
            signum = self.pending[0]
            self.pending.clear()
            self._hold(signum, None)


GATE = SignalGate()


def _raise_interrupt(signum, frame):
    raise KeyboardInterrupt


def sigterm_interrupts() -> None:
    """SIGTERM raises KeyboardInterrupt, as Ctrl-C does (the CLI's: both end a run as interrupted)."""
    signal.signal(signal.SIGTERM, _raise_interrupt)


def ignore() -> None:
    """Ignore SIGINT and SIGTERM from now on (a run ended as interrupted: its output is being written)."""
    for sig in STOP_SIGNALS:
        signal.signal(sig, signal.SIG_IGN)

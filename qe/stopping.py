"""SIGINT / SIGTERM: finish the current env step, keep the last checkpoint, and stop with a message.

``stop_on_signals()`` installs the handlers for a run; ``check()`` (called between env steps and between
generations) raises ``StopRequested`` once a signal came. A second signal stops at once, as usual.
"""

from __future__ import annotations

import contextlib
import signal
import threading

SIGNALS = (signal.SIGINT, signal.SIGTERM)
_received: int | None = None


class StopRequested(Exception):
    """A stop signal arrived; ``signum`` says which, ``exit_code`` is the shell's 128 + signum."""

    def __init__(self, signum: int) -> None:
        self.signum = signum
        self.exit_code = 128 + signum
        super().__init__(f"stopped by {signal.Signals(signum).name}")


def _handler(signum, frame) -> None:
    global _received
    if _received is not None:  # the second signal: the default behaviour, now
        signal.signal(signum, signal.SIG_DFL)
        signal.raise_signal(signum)
    _received = signum


def check() -> None:
    if _received is not None:
        raise StopRequested(_received)


@contextlib.contextmanager
def stop_on_signals():
    """Route SIGINT and SIGTERM to ``check`` for the duration (main thread only; elsewhere a no-op)."""
    global _received
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = {s: signal.signal(s, _handler) for s in SIGNALS}
    _received = None
    try:
        yield
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)
        _received = None

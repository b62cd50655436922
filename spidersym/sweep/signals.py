"""How a sweep meets Ctrl-C and SIGTERM: always at a point where its file can be closed.

While the rows come in, a signal only raises a flag (:func:`stop_flag`); the loop that collects the rows
checks it several times a second and stops there, so the signal never lands inside Dask's or pyarrow's own
code (or in a destructor, where Python would swallow it). Closing and renaming the file defers signals
(:func:`deferred_signals`). The local cluster's worker processes start with SIGINT ignored
(:func:`sigint_ignored`), so a terminal's Ctrl-C, sent to the whole process group, is the sweep's alone.
"""

from __future__ import annotations

import contextlib
import signal
import threading
from collections.abc import Iterator

from ..output_folder import Terminated

__all__ = ["StopFlag", "stop_flag", "deferred_signals", "sigint_ignored"]

_SIGNALS = (signal.SIGINT, signal.SIGTERM)


def _main_thread() -> bool:
    return threading.current_thread() is threading.main_thread()


class StopFlag:
    """The first SIGINT or SIGTERM that came, if any; :meth:`check` raises it as KeyboardInterrupt or Terminated."""

    def __init__(self) -> None:
        self.signum: int | None = None

    def __call__(self, signum: int, _frame) -> None:
        """The signal handler: remember the first signal."""
        if self.signum is None:
            self.signum = signum

    def check(self) -> None:
        """Raise the signal that came: KeyboardInterrupt (SIGINT) or :class:`~spidersym.output_folder.Terminated`."""
        if self.signum == signal.SIGINT:
            raise KeyboardInterrupt
        if self.signum is not None:
            raise Terminated(self.signum)


@contextlib.contextmanager
def stop_flag() -> Iterator[StopFlag]:
    """SIGINT and SIGTERM set a :class:`StopFlag` in the block (main thread only); a signal the block did not
    check is raised when it ends."""
    flag = StopFlag()
    if not _main_thread():
        yield flag
        return
    previous = {s: signal.signal(s, flag) for s in _SIGNALS}
    try:
        yield flag
    finally:
        for s, h in previous.items():
            signal.signal(s, h)
    flag.check()


@contextlib.contextmanager
def deferred_signals() -> Iterator[None]:
    """SIGINT and SIGTERM wait until the block ends (a file being closed or renamed), then act as they would have."""
    if not _main_thread():
        yield
        return
    pending: list[int] = []
    previous = {s: signal.signal(s, lambda signum, _f: pending.append(signum)) for s in _SIGNALS}
    try:
        yield
    finally:
        for s, h in previous.items():
            signal.signal(s, h)
        for s in pending[:1]:
            signal.raise_signal(s)


@contextlib.contextmanager
def sigint_ignored() -> Iterator[None]:
    """SIGINT ignored in the block (worker processes started in it inherit that; a Ctrl-C in it is lost)."""
    if not _main_thread():
        yield
        return
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)

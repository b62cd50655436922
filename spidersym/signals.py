"""How a run meets Ctrl-C (SIGINT), SIGTERM and SIGHUP (a closed terminal): as exceptions, so that its cleanups run.

One module for the command line, the output folders and the sweep (main thread only; elsewhere every block is a
no-op):

- :func:`signals_as_exceptions`: SIGTERM and SIGHUP raise :class:`Terminated`, SIGINT :class:`KeyboardInterrupt`;
  a signal whose exception Python swallowed on the way (in a finaliser, an import lock's release) is raised again
  by :func:`raise_received` before an output is put in place.
- :func:`deferred_signals`: the signals wait while a block runs (a temporary file made, a folder swapped in, a file
  closed), then act as they would have.
- :func:`stop_flag`: the signals only raise a flag, which a loop checks where it can stop cleanly (the sweep's loop
  over Dask's results, so that no signal lands inside Dask's or pyarrow's code).
- :func:`sigint_ignored`: SIGINT ignored, for worker processes started in the block (a terminal's Ctrl-C, sent to the
  whole process group, is then the parent's alone).
"""

from __future__ import annotations

import contextlib
import signal
import threading
from collections.abc import Iterator
from pathlib import Path

__all__ = ["Terminated", "TERMINATING", "signals_as_exceptions", "raise_received", "deferred_signals", "StopFlag",
           "stop_flag", "sigint_ignored"]

#: The signals that stop a run as :class:`Terminated` (SIGTERM; SIGHUP, a closed terminal, where there is one).
TERMINATING = tuple(getattr(signal, name) for name in ("SIGTERM", "SIGHUP") if hasattr(signal, name))
#: Every signal that stops a run: SIGINT (as KeyboardInterrupt) and :data:`TERMINATING`.
STOPPING = (signal.SIGINT, *TERMINATING)


class Terminated(BaseException):
    """A termination signal (SIGTERM, SIGHUP, or SIGINT while an output was put in place) stopped the program.

    A :class:`BaseException` like :class:`KeyboardInterrupt`, so that no ``except Exception`` on the way turns it
    into another error.

    Attributes:
        signum: the signal's number.
        written: the output that was already in place when the signal came (``None``: nothing was written).
    """

    def __init__(self, signum: int, written: Path | None = None):
        super().__init__(f"stopped by signal {signal.Signals(signum).name}")
        self.signum = signum
        self.written = written


def _main_thread() -> bool:
    return threading.current_thread() is threading.main_thread()


#: The signal records of the active :func:`signals_as_exceptions` blocks, one list each: a signal goes into every
#: record, and an exception Python ignored where it could not propagate is found there (:func:`raise_received`).
#: A record leaves with its block.
_ACTIVE: list[list[int]] = []


@contextlib.contextmanager
def signals_as_exceptions() -> Iterator[None]:
    """SIGTERM and SIGHUP raise :class:`Terminated` while this is active, SIGINT :class:`KeyboardInterrupt` as by
    default; each is recorded for :func:`raise_received` (SIGINT only where its handler was Python's default: a
    caller's own is left alone)."""
    if not _main_thread():
        yield
        return
    record: list[int] = []

    def terminate(signum, _frame):
        for r in _ACTIVE:
            r.append(signum)
        raise Terminated(signum)

    def interrupt(signum, frame):
        for r in _ACTIVE:
            r.append(signum)
        signal.default_int_handler(signum, frame)

    previous = {s: signal.getsignal(s) for s in TERMINATING}  # (read first: a signal from here on finds the finally)
    previous_int = signal.getsignal(signal.SIGINT)
    own_int = previous_int is signal.default_int_handler
    try:
        _ACTIVE.append(record)
        for s in TERMINATING:
            signal.signal(s, terminate)
        if own_int:
            signal.signal(signal.SIGINT, interrupt)
        yield
    finally:
        _restore(previous, previous_int if own_int else None, record)


def _restore(previous: dict, previous_int, record: list[int]) -> None:
    """The handlers as they were and ``record`` gone, to the end even where a signal comes meanwhile (its exception,
    the first of them, is raised once all is done)."""
    stopped: BaseException | None = None
    while True:
        try:
            for s, h in previous.items():
                signal.signal(s, h)
            if previous_int is not None:
                signal.signal(signal.SIGINT, previous_int)
            _ACTIVE[:] = [r for r in _ACTIVE if r is not record]
            break
        except (KeyboardInterrupt, Terminated) as exc:
            stopped = stopped or exc
    if stopped is not None:
        raise stopped


def raise_received() -> None:
    """Raise :class:`KeyboardInterrupt` (SIGINT) or :class:`Terminated` where a signal came while an active
    :func:`signals_as_exceptions` block was, even though the exception it raised was ignored on the way."""
    for record in _ACTIVE:
        if record:
            if record[0] == signal.SIGINT:
                raise KeyboardInterrupt
            raise Terminated(record[0])


@contextlib.contextmanager
def deferred_signals(written: Path | None = None) -> Iterator[None]:
    """SIGINT, SIGTERM and SIGHUP wait until the block ends; then the first of them acts as it would have (its
    handler runs: :class:`Terminated` or :class:`KeyboardInterrupt` under :func:`signals_as_exceptions`). With
    ``written`` (what the block has put in place) it raises :class:`Terminated` naming it instead, whichever it was."""
    if not _main_thread():
        yield
        return
    pending: list[int] = []
    previous = {s: signal.signal(s, lambda signum, _f: pending.append(signum)) for s in STOPPING}
    try:
        yield
    finally:
        for s, h in previous.items():
            signal.signal(s, h)
        if pending and written is None:
            signal.raise_signal(pending[0])
    if pending and written is not None:
        raise Terminated(pending[0], written)


class StopFlag:
    """The first stopping signal that came, if any; :meth:`check` raises it as KeyboardInterrupt or Terminated."""

    def __init__(self) -> None:
        self.signum: int | None = None

    def __call__(self, signum: int, _frame) -> None:
        """The signal handler: remember the first signal."""
        if self.signum is None:
            self.signum = signum

    def check(self) -> None:
        """Raise the signal that came: KeyboardInterrupt (SIGINT) or :class:`Terminated`."""
        if self.signum == signal.SIGINT:
            raise KeyboardInterrupt
        if self.signum is not None:
            raise Terminated(self.signum)


@contextlib.contextmanager
def stop_flag() -> Iterator[StopFlag]:
    """SIGINT, SIGTERM and SIGHUP set a :class:`StopFlag` in the block; a signal the block did not check is raised
    when it ends."""
    flag = StopFlag()
    if not _main_thread():
        yield flag
        return
    previous = {s: signal.signal(s, flag) for s in STOPPING}
    try:
        yield flag
    finally:
        for s, h in previous.items():
            signal.signal(s, h)
    flag.check()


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

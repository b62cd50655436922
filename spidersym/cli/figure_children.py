"""What runs in ``simulate``'s figure processes (forked by :mod:`spidersym.cli.figure_workers`).

The first figure process imports Matplotlib and :mod:`spidersym.walk_figures` while the command walks, then waits
for its work: ``(folder, shares)`` pickled, each share ``(names, pickled figures)`` pickled again on its own, so that
each process unpickles only what it draws (the four figures' plain arrays need none of the walk's modules; only the
animation's trajectory does). It forks one sibling per further share, draws its own, and reports to the command one
line per event on the results pipe:

- ``done NAME``, ``error NAME<TAB>message`` (``-`` for no figure), ``lost NAMES<TAB>how``.

Their stderr goes into an unnamed file the command made before the fork (Matplotlib's warnings, a crash's
report), which the command shows as warnings once they have drawn, and drops when it stops them (a user's mistake).
Where Matplotlib made itself a temporary configuration folder (its own folder not writable), the first process
removes it on its way out, which ``os._exit`` would otherwise leave behind (Matplotlib removes it at exit).

A figure process never returns into the command's stack: it ends by ``os._exit``.
"""

from __future__ import annotations

import contextlib
import gc
import io
import os
import pickle
import shutil
import signal
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

__all__ = ["Sent", "first", "ended", "one_line"]

#: A figure as sent to a figure process: its file's name, the function that draws it, and what that function takes.
Sent = tuple[str, Callable[[Any, Path], None], Any]


def ended(status: int | None) -> str:
    """How a process of wait status ``status`` ended, in words."""
    code = 0 if status is None else os.waitstatus_to_exitcode(status)
    return f"was killed by {signal.Signals(-code).name}" if code < 0 else f"ended with exit code {code}"


def one_line(exc: BaseException) -> str:
    """An exception as one line: its type and message."""
    return " ".join(f"{type(exc).__name__}: {exc}".split())


def _report(fd: int, line: str) -> None:
    """One line to the command (atomic: at most ``PIPE_BUF`` bytes); a command that has gone is no error here."""
    data = " ".join(line.split("\n")).encode("utf-8", "replace")[:4000].decode("utf-8", "ignore").encode() + b"\n"
    with contextlib.suppress(OSError):
        os.write(fd, data)


def _child_signals() -> None:
    signal.signal(signal.SIGTERM, signal.SIG_DFL)  # (killed: the command cleans up)
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # (Ctrl-C is the command's to handle)
    signal.signal(signal.SIGTTOU, signal.SIG_IGN)  # (a warning to the terminal from a background group goes out)


def _warm_up() -> None:
    """Matplotlib and the figures' module imported, its PNG writer and its font loaded: once, for every figure
    process (which imports nothing of the walk's to draw the four figures: they come as plain arrays)."""
    from matplotlib.figure import Figure

    from .. import walk_figures  # noqa: F401  (what the figures' work names)

    fig = Figure(figsize=(1.0, 1.0))
    fig.add_subplot().set_title("t [s]")
    fig.savefig(io.BytesIO(), format="png", dpi=30)


def first(data: int, results: int, log: int | None) -> None:
    """The first figure process: Matplotlib imported, then the work awaited, shared with its siblings and drawn;
    ``log`` the file its stderr goes to (``None``: the command's)."""
    code = 1
    before = os.environ.get("MPLCONFIGDIR")  # (Matplotlib sets it where it makes itself a temporary folder)
    try:
        _child_signals()
        with contextlib.suppress(OSError):
            os.setpgid(0, 0)
        if log is not None:
            sys.stderr.flush()
            os.dup2(log, 2)
        gc.disable()  # (Matplotlib's import makes no garbage worth a collection: 10-20 % quicker without)
        _warm_up()
        gc.freeze()  # (what is there now stays: no collection walks it, no page of it is copied into a sibling)
        gc.enable()
        chunks = []
        while chunk := os.read(data, 1 << 20):
            chunks.append(chunk)
        os.close(data)
        if not chunks:  # the command ended without figures to draw (or has gone)
            code = 0
            return
        folder, shares = pickle.loads(b"".join(chunks))
        siblings = []
        for names, share in shares[1:]:
            pid = os.fork()
            if pid == 0:
                _sibling(folder, share, results)  # never returns
            siblings.append((pid, names))
        code = _draw(folder, pickle.loads(shares[0][1]), results)
        for pid, names in siblings:
            status = os.waitpid(pid, 0)[1]
            if status != 0:
                _report(results, f"lost {', '.join(names)}\t{ended(status)}")
                code = 1
    except BaseException as exc:  # (to the command, as one line: a figure process never returns into its stack)
        _report(results, f"error -\t{one_line(exc)}")
    finally:
        made = os.environ.get("MPLCONFIGDIR")
        if made and made != before:
            shutil.rmtree(made, ignore_errors=True)
        with contextlib.suppress(BaseException):
            sys.stderr.flush()
        os._exit(code)


def _sibling(folder: Path, share: bytes, results: int) -> None:
    code = 1
    try:
        code = _draw(folder, pickle.loads(share), results)
    except BaseException as exc:  # (to the command, as one line)
        _report(results, f"error -\t{one_line(exc)}")
    finally:
        with contextlib.suppress(BaseException):
            sys.stderr.flush()  # (what it wrote, into the command's file: os._exit flushes nothing)
        os._exit(code)


def _draw(folder: Path, jobs: Sequence[Sent], results: int) -> int:
    """Draw ``jobs`` into ``folder``, each reported to the command; the exit code (1: one failed, the rest not drawn)."""
    for name, draw, what in jobs:
        try:
            draw(what, folder / name)
        except BaseException as exc:  # (to the command, as one line)
            _report(results, f"error {name}\t{one_line(exc)}")
            return 1
        _report(results, f"done {name}")
    return 0

"""``simulate``'s figures drawn beside the walk, in processes of their own.

Matplotlib's import (about 0.4 s) and the four figures (about 0.5 s) would take longer than the walk itself. So
at its start, before it imports the walk's modules, the command forks a figure process, which imports Matplotlib and
:mod:`spidersym.walk_figures` (and draws a tiny figure, to load its PNG writer and font) while the command imports
and walks. When the walk is done the figure process gets, pickled through a pipe, what each figure shows (plain
arrays, :func:`spidersym.gait.outputs.figure_data`; the trajectory itself only for the animation), forks one
sibling per further core, and each draws its share of the figures into the output folder's staging folder, which
is swapped in once every figure is there (:func:`spidersym.gait.outputs.write_outputs`).

- A figure process' error comes back as one line (:class:`FigureError`); the staged folder goes. What the figure
  processes write to stderr (Matplotlib's warnings, a crash's report) goes into a file made before the fork and
  comes back as warnings once they have gone (at most :data:`RELAYED` lines), before any error; a user's mistake
  caught after the fork ends them quietly, their stderr dropped (:mod:`spidersym.cli.figure_children`).
- Every other way out of the command (SIGTERM, Ctrl-C, an error once the work is sent) kills the figure processes
  (their own process group, SIGKILL); every way out waits until the last has gone before the staged folder is
  removed: nothing is left on disk.
- A figure process does not outlive the command for long: waiting, it reads the command's pipe, which ends when
  the command does; drawing, it finishes its share, and its report to the command fails. Ctrl-C at a terminal goes
  to the command only (the figure processes' own group), which stops them.
- Where the platform cannot fork, the figures are drawn in the command's process after the walk (said once, with
  the reason, when they are drawn: a mistake found before then is the one line said).
"""

from __future__ import annotations

import contextlib
import os
import pickle
import select
import signal
import sys
import tempfile
import time
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from ..defaults import usable_cores
from ..errors import SpiderSymError, SpiderSymWarning
from ..signals import deferred_signals
from .figure_children import ended, first, one_line

if TYPE_CHECKING:
    from ..gait.outputs import FigureJob
    from ..gait.trajectory import Trajectory

__all__ = ["FigureError", "FigureWorkers", "pack", "share", "start_figure_workers", "drawn_here", "GENTLE_WAIT"]


#: At most this many lines of what the figure processes wrote to stderr come back as warnings.
RELAYED = 20

#: How long [s] a figure process stopped by a user's mistake may take to end by itself (it is importing Matplotlib:
#: killed there, it would leave what Matplotlib removes at exit) before it is killed.
GENTLE_WAIT = 5.0


class FigureError(SpiderSymError):
    """A figure could not be drawn: its process' error, or how that process ended."""


def share(jobs: Sequence[FigureJob], n: int) -> list[list[FigureJob]]:
    """``jobs`` shared among at most ``n`` processes: the costliest first, each to the least loaded."""
    n = max(1, min(n, len(jobs)))
    shares: list[list[FigureJob]] = [[] for _ in range(n)]
    loads = [0.0] * n
    for job in sorted(jobs, key=lambda j: -j.cost):
        i = loads.index(min(loads))
        shares[i].append(job)
        loads[i] += job.cost
    return shares


def pack(traj: Trajectory, folder: Path, jobs: Sequence[FigureJob], n: int) -> bytes:
    """The work of ``n`` figure processes, pickled: ``(folder, shares)``, each share ``(names, pickled)`` where
    ``pickled`` is a list of :data:`~spidersym.cli.figure_children.Sent` pickled on its own (each process unpickles
    only its share; the four figures carry plain arrays, which import none of the walk's modules).

    Raises:
        FigureError: the work does not pickle.
    """
    from ..gait.outputs import job_inputs

    inputs = {job.name: what for job, what in zip(jobs, job_inputs(traj, jobs))}
    try:
        shares = [(tuple(job.name for job in part),
                   pickle.dumps([(job.name, job.draw, inputs[job.name]) for job in part], protocol=pickle.HIGHEST_PROTOCOL))
                  for part in share(jobs, n)]
        return pickle.dumps((Path(folder), shares), protocol=pickle.HIGHEST_PROTOCOL)
    except (pickle.PicklingError, TypeError, AttributeError) as exc:  # (e.g. a plan on a backend of its own)
        raise FigureError(f"the run cannot be sent to the figure processes: {one_line(exc)}") from exc


def _stderr_file():
    """An unnamed temporary file for the figure processes' stderr, or ``None`` (said nowhere: they then write to the
    command's stderr, as any process would) where none can be made."""
    try:
        return tempfile.TemporaryFile()
    except OSError:
        return None


def start_figure_workers() -> tuple[FigureWorkers | None, str | None]:
    """The figure processes, started now (to import Matplotlib while the walk runs), and ``None``; or ``None`` and
    the reason where no process can be forked: the figures are then drawn in this process (:func:`drawn_here`)."""
    if not hasattr(os, "fork"):
        return None, "os.fork is not available on this platform"
    try:
        return FigureWorkers(), None
    except OSError as exc:
        return None, f"no figure process could be started: {exc.strerror or exc}"


def drawn_here(reason: str) -> None:
    """Say (once, as a warning) that the figures are drawn in this process after the walk, and why."""
    warnings.warn(f"the figures are drawn after the walk, in this process, which takes longer ({reason})",
                  SpiderSymWarning, stacklevel=2)


class FigureWorkers:
    """The figure processes of one run (a :class:`~spidersym.gait.outputs.Painter`); a context manager whose exit
    stops them. Forks the first one when made.

    Raises:
        OSError: no pipe or process could be made.
    """

    def __init__(self):
        self.pid: int | None = None  # the first figure process; its process group holds them all
        self._jobs: list[str] = []
        self._done: set[str] = set()
        self._lost: list[str] = []
        self._status: int | None = None  # the first figure process' wait status, once reaped
        self._data: int | None = None  # the write end of the work's pipe, until the work is sent
        self._results: int | None = None  # the read end of the figure processes' reports
        self._log = None  # the figure processes' stderr, a file made just before the fork (None: the command's)
        sys.stdout.flush()
        sys.stderr.flush()
        import fcntl  # (POSIX: this far only where os.fork is)

        data_r, self._data = os.pipe()  # the command -> the first figure process: the work
        if hasattr(fcntl, "F_SETPIPE_SZ"):  # (Linux: room for a short run's work, which then never waits to be sent)
            with contextlib.suppress(OSError):
                fcntl.fcntl(self._data, fcntl.F_SETPIPE_SZ, 1 << 20)
        try:
            self._results, results_w = os.pipe()  # every figure process -> the command: one line per file
        except OSError:
            os.close(data_r)
            self._close_data()
            raise
        try:
            self._log = _stderr_file()
            with deferred_signals():  # (a figure process is never started without being known here)
                self.pid = os.fork()
                if self.pid == 0:
                    os.close(self._data)
                    os.close(self._results)
                    first(data_r, results_w, None if self._log is None else self._log.fileno())  # never returns
                with contextlib.suppress(OSError):  # (the child does the same: whichever comes first)
                    os.setpgid(self.pid, self.pid)
        except BaseException:
            os.close(data_r)
            os.close(results_w)
            self.cancel()
            raise
        os.close(data_r)
        os.close(results_w)

    def __enter__(self) -> FigureWorkers:
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        # a user's mistake before the work was sent: the figure processes end by themselves (quietly, their
        # temporary files removed); anything else (a signal, an error while drawing): killed at once
        self.cancel(gentle=exc_type is not None and issubclass(exc_type, SpiderSymError))

    def begin(self, traj: Trajectory, folder: Path, jobs: Sequence[FigureJob]) -> None:
        """Hand the figures to draw into ``folder`` to the figure processes: for each, its name, its ``draw`` and what
        it draws (:func:`~spidersym.gait.outputs.job_inputs`: plain arrays for the four figures)."""
        self._jobs = [job.name for job in jobs]
        view = memoryview(pack(traj, folder, jobs, usable_cores()))
        try:
            while view:
                view = view[os.write(self._data, view):]
        except BrokenPipeError:
            pass  # the first figure process has gone: finish() says how it ended
        finally:
            self._close_data()

    def finish(self) -> None:
        """Wait until every figure is written; what the figure processes wrote to stderr comes as warnings first.

        Raises:
            FigureError: a figure process' error, or a figure process that ended without its figures.
        """
        buffer, failure = b"", None
        while chunk := os.read(self._results, 1 << 16):  # (to the end: every figure process has gone)
            buffer += chunk
            *lines, buffer = buffer.split(b"\n")
            for line in lines:
                try:
                    self._take(line.decode("utf-8", "replace"))
                except FigureError as exc:
                    failure = failure or exc  # (the first error; the rest of the reports read all the same)
        self._reap()
        self._relay()
        if failure is not None:
            raise failure
        missing = [name for name in self._jobs if name not in self._done]
        if missing:
            how = "; ".join(self._lost) or f"the figure process drawing {'it' if len(missing) == 1 else 'them'} {ended(self._status)}"
            raise FigureError(f"could not draw {', '.join(missing)}: {how}")

    def _relay(self) -> None:
        """The figure processes' stderr as warnings: at most :data:`RELAYED` lines (and how many more there were)."""
        log, self._log = self._log, None
        if log is None:
            return
        shown, more = [], 0
        with log:
            log.seek(0)
            while raw := log.readline(1 << 12):  # (a line longer than this counts as several)
                line = raw.decode("utf-8", "replace").strip()
                if not line:
                    continue
                if len(shown) < RELAYED:
                    shown.append(line.removeprefix("spidersym: warning: "))  # (a warning of spidersym's own: said once)
                else:
                    more += 1
        for line in shown:
            warnings.warn(f"a figure process said: {line}", SpiderSymWarning, stacklevel=3)
        if more:
            warnings.warn(f"a figure process said {more} more line(s)", SpiderSymWarning, stacklevel=3)

    def _take(self, line: str) -> None:
        kind, _, rest = line.partition(" ")
        if kind == "done":
            self._done.add(rest)
        elif kind == "error":
            name, _, message = rest.partition("\t")
            raise FigureError(f"could not draw {name}: {message}" if name != "-" else f"a figure process failed: {message}")
        elif kind == "lost":
            names, _, how = rest.partition("\t")
            self._lost.append(f"the figure process drawing {names} {how}")

    def cancel(self, gentle: bool = False) -> None:
        """Stop the figure processes and return once the last has gone: SIGKILL to their group, or, ``gentle`` and
        the work not sent yet, first the end of the work's pipe, which they see once Matplotlib is imported, and end
        by themselves (the rest killed after :data:`GENTLE_WAIT` seconds, or at a signal meanwhile). What they
        wrote to stderr is dropped."""
        try:
            if gentle and self._data is not None and self.pid is not None and self._status is None:
                self._close_data()
                self._wait_gone(GENTLE_WAIT)
        finally:
            with deferred_signals():
                self._close_data()
                if self.pid is not None and self._status is None:  # (unreaped: its pid, the group's id, is still ours)
                    with contextlib.suppress(ProcessLookupError):
                        os.killpg(self.pid, signal.SIGKILL)
                    with contextlib.suppress(ProcessLookupError):
                        os.kill(self.pid, signal.SIGKILL)
                if self._results is not None:
                    while os.read(self._results, 1 << 16):  # the end of the pipe: every figure process has gone
                        pass
                self._reap()
                if self._log is not None:
                    self._log.close()
                    self._log = None

    def _close_data(self) -> None:
        fd, self._data = self._data, None  # (forgotten first: a signal between the two never closes it twice)
        if fd is not None:
            os.close(fd)

    def _wait_gone(self, timeout: float) -> None:
        """Wait until every figure process has ended (the end of the results pipe), ``timeout`` [s] at most; their
        reports are dropped."""
        if self._results is None:
            return
        poller = select.poll()
        poller.register(self._results, select.POLLIN)
        deadline = time.monotonic() + timeout
        while (left := deadline - time.monotonic()) > 0:
            if poller.poll(left * 1e3) and not os.read(self._results, 1 << 16):
                return

    def _reap(self) -> None:
        fd, self._results = self._results, None
        if fd is not None:
            os.close(fd)
        if self.pid is not None and self._status is None:
            self._status = os.waitpid(self.pid, 0)[1]

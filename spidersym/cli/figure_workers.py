"""``simulate``'s figures drawn beside the walk, in processes of their own.

Matplotlib's import (about 0.4 s) and the four figures (about 0.5 s) would take longer than the walk itself. So
at its start, before it imports the walk's modules, the command forks a figure process, which imports Matplotlib and
:mod:`spidersym.walk_figures` (and draws a tiny figure, to load its PNG writer and font) while the command imports
and walks. When the walk is done the figure process gets, pickled through a pipe, what each figure shows (plain
arrays, :func:`spidersym.gait.outputs.figure_data`; the trajectory itself only for the animation), forks one
sibling per further core, and each draws its share of the figures into the output folder's staging folder, which
is swapped in once every figure is there (:func:`spidersym.gait.outputs.write_outputs`).

- A figure process' error comes back as one line (:class:`FigureError`); the staged folder goes.
- Every way out of the command (an error, SIGTERM, Ctrl-C) kills the figure processes (their own process group,
  SIGKILL) and waits until the last has gone before the staged folder is removed: nothing is left on disk.
- A figure process does not outlive the command for long: waiting, it reads the command's pipe, which ends when
  the command does; drawing, it finishes its share, and its report to the command fails. Ctrl-C at a terminal goes
  to the command only (the figure processes' own group), which stops them.
- Where the platform cannot fork, the figures are drawn in the command's process after the walk (said once, with
  the reason).
"""

from __future__ import annotations

import contextlib
import gc
import io
import os
import pickle
import signal
import sys
import warnings
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ..errors import SpiderSymError, SpiderSymWarning
from ..output_folder import deferred_signals

if TYPE_CHECKING:
    from ..gait.outputs import FigureJob
    from ..gait.trajectory import Trajectory

__all__ = ["FigureError", "FigureWorkers", "pack", "share", "start_figure_workers"]


#: A figure as sent to a figure process: its file's name, the function that draws it, and what that function takes.
Sent = tuple[str, Callable[[Any, Path], None], Any]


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
    """The work of ``n`` figure processes, pickled: ``(folder, shares)``, each share a list of :data:`Sent` (the four
    figures carry plain arrays only, so that unpickling them imports none of the walk's modules).

    Raises:
        FigureError: the work does not pickle.
    """
    from ..gait.outputs import job_inputs

    inputs = {job.name: what for job, what in zip(jobs, job_inputs(traj, jobs))}
    shares = [[(job.name, job.draw, inputs[job.name]) for job in part] for part in share(jobs, n)]
    try:
        return pickle.dumps((Path(folder), shares), protocol=pickle.HIGHEST_PROTOCOL)
    except (pickle.PicklingError, TypeError, AttributeError) as exc:  # (e.g. a plan on a backend of its own)
        raise FigureError(f"the run cannot be sent to the figure processes: {_one_line(exc)}") from exc


def _cpus() -> int:
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1


def start_figure_workers() -> FigureWorkers | None:
    """The figure processes, started now (to import Matplotlib while the walk runs); ``None``, said once with the
    reason, where no process can be forked: the figures are then drawn in this process."""
    if not hasattr(os, "fork"):
        reason = "os.fork is not available on this platform"
    else:
        try:
            return FigureWorkers()
        except OSError as exc:
            reason = f"no figure process could be started: {exc.strerror or exc}"
    warnings.warn(f"the figures are drawn after the walk, in this process, which takes longer ({reason})",
                  SpiderSymWarning, stacklevel=2)
    return None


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
            os.close(self._data)
            self._data = None
            raise
        try:
            with deferred_signals():  # (a figure process is never started without being known here)
                self.pid = os.fork()
                if self.pid == 0:
                    os.close(self._data)
                    os.close(self._results)
                    _first(data_r, results_w)  # never returns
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

    def __exit__(self, *exc) -> None:
        self.cancel()

    def begin(self, traj: Trajectory, folder: Path, jobs: Sequence[FigureJob]) -> None:
        """Hand the figures to draw into ``folder`` to the figure processes: for each, its name, its ``draw`` and what
        it draws (:func:`~spidersym.gait.outputs.job_inputs`: plain arrays for the four figures)."""
        self._jobs = [job.name for job in jobs]
        view = memoryview(pack(traj, folder, jobs, _cpus()))
        try:
            while view:
                view = view[os.write(self._data, view):]
        except BrokenPipeError:
            pass  # the first figure process has gone: finish() says how it ended
        finally:
            os.close(self._data)
            self._data = None

    def finish(self) -> None:
        """Wait until every figure is written.

        Raises:
            FigureError: a figure process' error, or a figure process that ended without its figures.
        """
        buffer = b""
        while chunk := os.read(self._results, 1 << 16):
            buffer += chunk
            *lines, buffer = buffer.split(b"\n")
            for line in lines:
                self._take(line.decode("utf-8", "replace"))
        self._reap()
        missing = [name for name in self._jobs if name not in self._done]
        if missing:
            how = "; ".join(self._lost) or f"the figure process drawing {'it' if len(missing) == 1 else 'them'} {_ended(self._status)}"
            raise FigureError(f"could not draw {', '.join(missing)}: {how}")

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

    def cancel(self) -> None:
        """Stop the figure processes (SIGKILL to their group) and return once the last has gone."""
        with deferred_signals():
            if self._data is not None:
                os.close(self._data)
                self._data = None
            if self.pid is not None and self._status is None:  # (unreaped: its pid, the group's id, is still ours)
                with contextlib.suppress(ProcessLookupError):
                    os.killpg(self.pid, signal.SIGKILL)
                with contextlib.suppress(ProcessLookupError):
                    os.kill(self.pid, signal.SIGKILL)
            if self._results is not None:
                while os.read(self._results, 1 << 16):  # the end of the pipe: every figure process has gone
                    pass
            self._reap()

    def _reap(self) -> None:
        if self._results is not None:
            os.close(self._results)
            self._results = None
        if self.pid is not None and self._status is None:
            self._status = os.waitpid(self.pid, 0)[1]


def _ended(status: int | None) -> str:
    code = 0 if status is None else os.waitstatus_to_exitcode(status)
    return f"was killed by {signal.Signals(-code).name}" if code < 0 else f"ended with exit code {code}"


# ---------------------------------------------------------------------------------------------------- the children
def _report(fd: int, line: str) -> None:
    """One line to the command (atomic: at most ``PIPE_BUF`` bytes); a command that has gone is no error here."""
    data = " ".join(line.split("\n")).encode("utf-8", "replace")[:4000].decode("utf-8", "ignore").encode() + b"\n"
    with contextlib.suppress(OSError):
        os.write(fd, data)


def _one_line(exc: BaseException) -> str:
    return " ".join(f"{type(exc).__name__}: {exc}".split())


def _child_signals() -> None:
    signal.signal(signal.SIGTERM, signal.SIG_DFL)  # (killed: the command cleans up)
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # (Ctrl-C is the command's to handle)
    signal.signal(signal.SIGTTOU, signal.SIG_IGN)  # (a warning to the terminal from a background group goes out)


def _warm_up() -> None:
    """Matplotlib and the figures' module imported, its PNG writer and its font loaded: once, for every figure
    process (which imports nothing of the walk's to draw the four figures: they come as plain arrays)."""
    from matplotlib.figure import Figure

    from .. import walk_figures  # noqa: F401  (what the figures' payload names)

    fig = Figure(figsize=(1.0, 1.0))
    fig.add_subplot().set_title("t [s]")
    fig.savefig(io.BytesIO(), format="png", dpi=30)


def _first(data: int, results: int) -> None:
    """The first figure process: Matplotlib imported, then the work awaited, shared with its siblings and drawn."""
    code = 1
    try:
        _child_signals()
        with contextlib.suppress(OSError):
            os.setpgid(0, 0)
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
        for jobs in shares[1:]:
            pid = os.fork()
            if pid == 0:
                _sibling(folder, jobs, results)  # never returns
            siblings.append((pid, jobs))
        code = _draw(folder, shares[0], results)
        for pid, jobs in siblings:
            status = os.waitpid(pid, 0)[1]
            if status != 0:
                _report(results, f"lost {', '.join(name for name, _, _ in jobs)}\t{_ended(status)}")
                code = 1
    except BaseException as exc:  # (to the command, as one line: a figure process never returns into its stack)
        _report(results, f"error -\t{_one_line(exc)}")
    finally:
        os._exit(code)


def _sibling(folder: Path, jobs: Sequence[Sent], results: int) -> None:
    code = 1
    try:
        code = _draw(folder, jobs, results)
    finally:
        os._exit(code)


def _draw(folder: Path, jobs: Sequence[Sent], results: int) -> int:
    """Draw ``jobs`` into ``folder``, each reported to the command; the exit code (1: one failed, the rest not drawn)."""
    for name, draw, what in jobs:
        try:
            draw(what, folder / name)
        except BaseException as exc:  # (to the command, as one line)
            _report(results, f"error {name}\t{_one_line(exc)}")
            return 1
        _report(results, f"done {name}")
    return 0

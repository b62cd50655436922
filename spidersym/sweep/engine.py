"""Running a sweep on Dask: batches of rows as tasks, results streamed into Parquet as they finish.

By default a :class:`dask.distributed.LocalCluster` with one worker process per core (one thread each: the
simulator is single-threaded Python and C), never more than the machine's cores and memory or the sweep's
tasks allow; with ``scheduler`` an existing cluster (``dask scheduler`` and ``dask worker tcp://HOST:PORT``, see
``docs/sweeps.md``); or the caller's own ``Client``. Every worker loads the one compiled library (the model's
parameters enter it at run time), so no design compiles anything.

The rows are generated lazily and fed to the cluster a few tasks per worker at a time (:data:`IN_FLIGHT`): the
memory before the first row, and what a stop has to cancel, do not grow with the sweep's size.
"""

from __future__ import annotations

import ast
import contextlib
import itertools
import logging
import math
import os
import signal
import sys
import time
import traceback
import warnings
from collections import Counter
from collections.abc import Callable, Iterable, Iterator, Mapping
from typing import TYPE_CHECKING, Any

from ..defaults import usable_cores
from ..errors import SpiderSymWarning
from ..signals import StopFlag, sigint_ignored, signals_as_exceptions, stop_flag
from .errors import SweepError, require
from .sampling import Task, iter_tasks
from .spec import Spec, load_spec

if TYPE_CHECKING:
    import pandas as pd

__all__ = ["run", "default_workers", "local_workers", "batch_size", "check_main_guard", "worker_compiler_runs"]

#: How long to wait for a scheduler to answer, and for a cluster to have a worker [s].
CONNECT_TIMEOUT = 10.0
WORKER_TIMEOUT = 60.0
#: How often the collecting loop looks for a stop signal [s].
POLL_S = 0.1
#: Tasks submitted per worker and not yet collected (one running, the next ones queued on it).
IN_FLIGHT = 3
#: How often the workers of a cluster not started here are counted (they may come and go) [s].
COUNT_S = 2.0
#: The memory a local worker takes, its nanny included, with room for a walk [bytes] (about 150 MB measured).
WORKER_BYTES = 256 * 2**20


def default_workers() -> int:
    """The cores this process may use (one worker process per core; :func:`spidersym.defaults.usable_cores`)."""
    return usable_cores()


def local_workers(requested: int | None, rows: int, batch: int | None = None) -> tuple[int, str]:
    """How many workers a local cluster starts for ``rows`` rows: ``requested`` (default one per core), at most
    one per core, as many as the available memory holds (:data:`WORKER_BYTES` each) and one per task (``rows``
    in batches of ``batch``, default 1); returns the number and, when a ``requested`` number is cut, why."""
    psutil = require("psutil")
    cores = usable_cores()
    memory = max(1, psutil.virtual_memory().available // WORKER_BYTES)
    tasks = max(1, math.ceil(rows / (batch or 1)))
    n = min(requested or cores, cores, memory, tasks)
    if requested is None or n == requested:
        return n, ""
    limits = [f"this machine has {cores} usable core{'s' * (cores > 1)}" if n == cores else "",
              f"its free memory holds {memory} (about {WORKER_BYTES >> 20} MB each)" if n == memory else "",
              f"the sweep has {tasks:,} task{'s' * (tasks > 1)} ({rows:,} row{'s' * (rows > 1)}"
              + (f" in batches of {batch})" if batch and batch > 1 else ")") if n == tasks else ""]
    return n, f"workers={requested} cut to {n}: {' and '.join(x for x in limits if x)}"


def batch_size(rows: int, workers: int) -> int:
    """Rows per task: about 16 tasks per worker (for balance at the end), at most 8 rows (about a second each)."""
    return max(1, min(8, math.ceil(rows / (16 * max(1, workers)))))


def worker_compiler_runs(client) -> dict[str, int]:
    """How many times each of ``client``'s workers compiled the C library (0 when it found the compiled one)."""
    from .evaluate import compiler_runs

    return client.run(compiler_runs)


def _positive_int(value: Any, name: str) -> int | None:
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, int) or value < 1:
        raise SweepError(f"{name} must be an integer >= 1, got {value!r}")
    return value


@contextlib.contextmanager
def _cluster(client, workers: int, scheduler: str | None, stop: StopFlag) -> Iterator[tuple[Any, int]]:
    """The client to submit to, and how many workers it has (``workers``: a local cluster's size)."""
    dd = require("dask.distributed")
    if client is not None:
        yield client, _wait_for_workers(client, "the client's cluster", stop)
        return
    if scheduler is not None:
        try:
            remote = dd.Client(scheduler, timeout=CONNECT_TIMEOUT)
        except (OSError, ValueError) as exc:
            raise SweepError(f"cannot reach the Dask scheduler {scheduler!r}: {exc}. Start one with `dask scheduler` "
                             "and its workers with `dask worker tcp://HOST:8786` (see docs/sweeps.md)") from exc
        with remote:
            yield remote, _wait_for_workers(remote, f"the scheduler {scheduler!r}", stop)
        return
    from ..model import SpiderModel

    SpiderModel.default().backend  # noqa: B018  (compiles the library once, if no cache has it, before the workers start)
    with sigint_ignored():  # Ctrl-C reaches the sweep, not each worker
        cluster = dd.LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None,
                                  silence_logs=logging.ERROR,  # (no dashboard; its health page on a free port, not 8787)
                                  scheduler_kwargs={"dashboard": False, "dashboard_address": ":0"})
    with cluster, dd.Client(cluster) as local:
        pids = local.run(os.getpid)
        try:
            yield local, workers
        except BaseException:  # a stop or an error: the rows in flight are dropped, not waited for (a row can take minutes)
            _kill(pids.values())
            raise


def _kill(pids: Iterable[int]) -> None:
    """End the local cluster's worker processes at once (their nannies then close without waiting for a row)."""
    for pid in pids:
        with contextlib.suppress(OSError):  # (gone already)
            os.kill(pid, getattr(signal, "SIGKILL", signal.SIGTERM))


def check_main_guard() -> None:
    """Refuse to start a local cluster from the top level of a script without ``if __name__ == "__main__":``.

    Dask starts its worker processes by "spawn" (and Python does on Windows and macOS): each imports the
    calling script again, which without the guard would run the sweep again in every worker. Found by the
    script's syntax tree: the line of its top-level code that led here is not in such a guarded block.

    Raises:
        SweepError: the script needs the guard (the message names the script and the line).
    """
    dask = require("dask")
    if dask.config.get("distributed.worker.multiprocessing-method", "spawn") == "fork":
        return  # (forked workers do not import the script)
    main = sys.modules.get("__main__")
    path = getattr(main, "__file__", None)
    name = getattr(getattr(main, "__spec__", None), "name", None) or ""
    if path is None or name == "__main__" or name.endswith(".__main__"):
        return  # (an interactive session or a notebook, or a package's __main__, which spawn does not import again)
    top = next((line for frame, line in traceback.walk_stack(None)
                if frame.f_globals is main.__dict__ and frame.f_code.co_name == "<module>"), None)
    if top is None:
        return  # (not called from the script's top-level code: a thread, a callback)
    try:
        tree = ast.parse(open(path, encoding="utf-8").read(), path)
    except (OSError, SyntaxError, UnicodeDecodeError, ValueError):
        return  # (no source to read: nothing to say)
    if any(_is_main_guard(node) and node.body[0].lineno <= top <= node.body[-1].end_lineno
           for node in ast.walk(tree) if isinstance(node, ast.If)):
        return
    raise SweepError(f"{path} (line {top}) starts a sweep on a local cluster outside `if __name__ == \"__main__\":`; "
                     "its worker processes import the script again and would run the sweep again: put the call under "
                     "that guard (docs/sweeps.md), or pass a client or scheduler")


def _is_main_guard(node: ast.If) -> bool:
    """``if __name__ == "__main__":`` (either way round)."""
    test = node.test
    if not (isinstance(test, ast.Compare) and len(test.ops) == 1 and isinstance(test.ops[0], ast.Eq)):
        return False
    sides = [test.left, test.comparators[0]]
    return any(isinstance(a, ast.Name) and a.id == "__name__" and isinstance(b, ast.Constant) and b.value == "__main__"
               for a, b in (sides, sides[::-1]))


def _wait_for_workers(client, what: str, stop: StopFlag) -> int:
    deadline = time.monotonic() + WORKER_TIMEOUT
    while True:
        try:
            client.wait_for_workers(1, timeout=POLL_S)
            return len(client.scheduler_info()["workers"])
        except TimeoutError:
            stop.check()
            if time.monotonic() > deadline:
                raise SweepError(f"{what} has no workers after {WORKER_TIMEOUT:g} s; start some with "
                                 "`dask worker ADDRESS`") from None


def run(
    spec: str | os.PathLike[str] | Mapping[str, Any] | Spec,
    client=None,
    *,
    out: str | os.PathLike[str] | None = None,
    resume: bool = False,
    workers: int | None = None,
    scheduler: str | None = None,
    batch: int | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> pd.DataFrame:
    """Run a sweep; returns its rows as a pandas DataFrame, sorted by ``(design, condition)``.

    Args:
        spec: a TOML file's path, the parsed mapping, or a :class:`Spec` (see :mod:`spidersym.sweep.spec`).
        client: a ``dask.distributed.Client`` to run on (not closed here); default a new ``LocalCluster``.
        out: the Parquet file to write (``.parquet``; rows stream into it; always a valid file, even when stopped).
        resume: continue ``out``: compute only the rows it lacks (it must be of the same spec and version).
        workers: worker processes of the local cluster (default one per core); cut, with a
            :class:`~spidersym.SpiderSymWarning` saying why, to the cores, the free memory and the tasks.
        scheduler: the address of a running Dask scheduler, ``tcp://HOST:PORT``, instead of a local cluster.
        batch: rows per task (default :func:`batch_size`).
        progress: called as ``progress(rows_done, rows_to_do)``.

    A local cluster's worker processes import the calling script again where Python starts processes by
    "spawn" (Windows, macOS; Dask's default everywhere): a script calls ``run`` under
    ``if __name__ == "__main__":``, and one that does not is told so before anything starts.

    Raises:
        SpecError: a bad spec. SweepError: an ``out`` that exists (without ``resume``), is not ``.parquet`` or
            cannot be resumed, a scheduler that cannot be reached, a script without the guard, rows lost to the
            cluster (``exc.results`` holds the others, which are in ``out``: resume to compute the lost ones).
            MissingDependencyError: no Dask, pyarrow or pandas.
    """
    from .parquet import ResultWriter

    spec = load_spec(spec)
    workers, batch = _positive_int(workers, "workers"), _positive_int(batch, "batch")
    if sum(x is not None for x in (client, workers, scheduler)) > 1:
        raise SweepError("give at most one of client, workers (a local cluster's size) and scheduler")
    for module in ("pandas", "pyarrow", "dask.distributed"):  # all three, before anything is written
        require(module)
    local = client is None and scheduler is None
    if local:
        check_main_guard()
    writer = ResultWriter(out, spec, resume=resume)
    with signals_as_exceptions():  # SIGTERM stops the run like Ctrl-C: the rows so far stay in a valid file
        try:
            done = writer.open()
            n_todo = max(0, spec.n_rows - len(done))
            if local and n_todo:
                workers, why = local_workers(workers, n_todo, batch)
                if why:
                    warnings.warn(why, SpiderSymWarning, stacklevel=2)
            todo = (t for t in iter_tasks(spec) if t.id not in done)
            lost = _compute(todo, n_todo, client, workers, scheduler, batch, writer, progress) if n_todo else []
        except BaseException:
            writer.abort()
            raise
        table = writer.finish()
    df = table.to_pandas()
    df.attrs.update(spec=spec.to_dict(), version=table.schema.metadata[b"spidersym.version"].decode(), computed=n_todo)
    if lost:
        raise _lost_error(lost, n_todo, out, df)
    return df


def _batches(todo: Iterable[Task], size: int) -> Iterator[list[Task]]:
    """``todo`` in lists of ``size`` rows, generated as they are taken."""
    it = iter(todo)
    while chunk := list(itertools.islice(it, size)):
        yield chunk


def _compute(todo: Iterable[Task], n_todo: int, client, workers, scheduler, batch, writer,
             progress) -> list[tuple[list[Task], BaseException]]:
    """Feed the rows to the cluster in batches, :data:`IN_FLIGHT` tasks per worker at a time, and stream the
    results into ``writer``; returns the batches the cluster lost. A stop cancels only the tasks in flight."""
    from .evaluate import evaluate_batch

    dd = require("dask.distributed")
    lost: list[tuple[list[Task], BaseException]] = []
    if progress is not None:
        progress(0, n_todo)
    with stop_flag() as stop, _cluster(client, workers, scheduler, stop) as (cl, n_workers):
        batches = _batches(todo, batch or batch_size(n_todo, n_workers))
        pending: dict[str, tuple[Any, list[Task]]] = {}
        done = dd.as_completed()

        def submit(count: int) -> None:
            for chunk in itertools.islice(batches, count):
                fut = cl.submit(evaluate_batch, chunk, pure=False)
                pending[fut.key] = (fut, chunk)
                done.add(fut)

        finished, window, counted = 0, IN_FLIGHT * max(1, n_workers), time.monotonic()
        try:
            while True:
                submit(window - len(pending))
                if not pending:
                    break
                stop.check()
                if (client is not None or scheduler is not None) and time.monotonic() - counted > COUNT_S:
                    window, counted = IN_FLIGHT * max(1, len(cl.nthreads())), time.monotonic()  # (workers come and go)
                if not done.has_ready():
                    time.sleep(POLL_S / 2)
                    continue
                for fut in done.next_batch(block=False):
                    _, chunk = pending.pop(fut.key)
                    _collect(fut, chunk, writer, lost)
                    finished += len(chunk)
                    if progress is not None:
                        progress(finished, n_todo)
        except BaseException:
            writer.abort()  # the file in place first, then the cluster closes
            raise
        finally:
            if pending:
                cl.cancel([f for f, _ in pending.values()])
    return lost


def _collect(fut, chunk: list[Task], writer, lost: list) -> None:
    """A finished task's rows into the file, or the batch into ``lost``."""
    try:
        rows = fut.result()
    except Exception as exc:  # a worker died or the cluster failed: counted in the error at the end, rows not written
        lost.append((chunk, exc))
    else:
        writer.add(rows)


def _lost_error(lost, n_todo: int, out, df) -> SweepError:
    rows = sum(len(chunk) for chunk, _ in lost)
    kinds = Counter(type(exc).__name__ for _, exc in lost)
    first = lost[0][1]
    where = f"the other rows are in {str(out)!r}; run again with resume (--resume) to compute the lost ones" if out else \
        "exc.results holds the other rows"
    err = SweepError(f"{rows} of {n_todo} rows were lost to the cluster ({', '.join(f'{k} x{v}' for k, v in kinds.items())}; "
                     f"first: {first}); {where}")
    err.results = df
    return err

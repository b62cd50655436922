"""Running a sweep on Dask: batches of rows as tasks, results streamed into Parquet as they finish.

By default a :class:`dask.distributed.LocalCluster` with one worker process per core (one thread each: the
simulator is single-threaded Python and C); with ``scheduler`` an existing cluster (``dask scheduler`` and
``dask worker tcp://HOST:PORT``, see ``docs/sweeps.md``); or the caller's own ``Client``. Every worker loads
the one compiled library (the model's parameters enter it at run time), so no design compiles anything.
"""

from __future__ import annotations

import contextlib
import logging
import math
import os
import time
from collections import Counter
from collections.abc import Callable, Iterator, Mapping
from typing import TYPE_CHECKING, Any

from ..defaults import usable_cores
from ..signals import StopFlag, sigint_ignored, signals_as_exceptions, stop_flag
from .errors import SweepError, require
from .sampling import Task, tasks
from .spec import Spec, load_spec

if TYPE_CHECKING:
    import pandas as pd

__all__ = ["run", "default_workers", "batch_size", "worker_compiler_runs"]

#: How long to wait for a scheduler to answer, and for a cluster to have a worker [s].
CONNECT_TIMEOUT = 10.0
WORKER_TIMEOUT = 60.0
#: How often the collecting loop looks for a stop signal [s].
POLL_S = 0.1


def default_workers() -> int:
    """The cores this process may use (one worker process per core; :func:`spidersym.defaults.usable_cores`)."""
    return usable_cores()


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
def _cluster(client, workers: int | None, scheduler: str | None, stop: StopFlag) -> Iterator[tuple[Any, int]]:
    """The client to submit to, and how many workers it has."""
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
    n = workers or default_workers()
    with sigint_ignored():  # Ctrl-C reaches the sweep, not each worker
        cluster = dd.LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=None,
                                  silence_logs=logging.ERROR)
    with cluster, dd.Client(cluster) as local:
        yield local, n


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
        out: the Parquet file to write (rows stream into it; always a valid file, even when stopped).
        resume: continue ``out``: compute only the rows it lacks (it must be of the same spec and version).
        workers: worker processes of the local cluster (default one per core).
        scheduler: the address of a running Dask scheduler, ``tcp://HOST:PORT``, instead of a local cluster.
        batch: rows per task (default :func:`batch_size`).
        progress: called as ``progress(rows_done, rows_to_do)``.

    Raises:
        SpecError: a bad spec. SweepError: an ``out`` that exists (without ``resume``) or cannot be resumed, a
            scheduler that cannot be reached, rows lost to the cluster (``exc.results`` holds the others, which
            are in ``out``: resume to compute the lost ones). MissingDependencyError: no Dask, pyarrow or pandas.
    """
    from .parquet import ResultWriter

    spec = load_spec(spec)
    workers, batch = _positive_int(workers, "workers"), _positive_int(batch, "batch")
    if sum(x is not None for x in (client, workers, scheduler)) > 1:
        raise SweepError("give at most one of client, workers (a local cluster's size) and scheduler")
    for module in ("pandas", "pyarrow", "dask.distributed"):  # all three, before anything is written
        require(module)
    writer = ResultWriter(out, spec, resume=resume)
    with signals_as_exceptions():  # SIGTERM stops the run like Ctrl-C: the rows so far stay in a valid file
        try:
            done = writer.open()
            todo = [t for t in tasks(spec) if t.id not in done]
            lost = _compute(todo, client, workers, scheduler, batch, writer, progress) if todo else []
        except BaseException:
            writer.abort()
            raise
        table = writer.finish()
    df = table.to_pandas()
    df.attrs.update(spec=spec.to_dict(), version=table.schema.metadata[b"spidersym.version"].decode(), computed=len(todo))
    if lost:
        raise _lost_error(lost, len(todo), out, df)
    return df


def _compute(todo: list[Task], client, workers, scheduler, batch, writer, progress) -> list[tuple[list[Task], BaseException]]:
    """Submit the rows in batches and stream the results into ``writer``; returns the batches the cluster lost."""
    from .evaluate import evaluate_batch

    dd = require("dask.distributed")
    lost: list[tuple[list[Task], BaseException]] = []
    if progress is not None:
        progress(0, len(todo))
    with stop_flag() as stop, _cluster(client, workers, scheduler, stop) as (cl, n_workers):
        size = batch or batch_size(len(todo), n_workers)
        chunks = [todo[i : i + size] for i in range(0, len(todo), size)]
        futures = cl.map(evaluate_batch, chunks, pure=False)
        pending = {f.key: (f, chunk) for f, chunk in zip(futures, chunks)}
        done = dd.as_completed(futures)
        del futures
        finished = 0
        try:
            while not done.is_empty():
                stop.check()
                if not done.has_ready():
                    time.sleep(POLL_S / 2)
                    continue
                for fut in done.next_batch(block=False):
                    _, chunk = pending.pop(fut.key)
                    _collect(fut, chunk, writer, lost)
                    finished += len(chunk)
                    if progress is not None:
                        progress(finished, len(todo))
        except BaseException:
            writer.abort()  # the file in place first; the cluster may take a few seconds to close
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

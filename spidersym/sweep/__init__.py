"""Design-space sweeps: which design climbs best?

A TOML spec (:func:`load_spec`) names SpiderModel fields to vary and the conditions to walk every design
under; :func:`run` walks each design x condition on Dask (a local cluster by default, or an existing one) and
streams one row per walk into a Parquet file (:func:`read_results`); :mod:`spidersym.sweep.plot` draws the
Pareto front and tabulates the best designs. ``docs/sweeps.md`` is the guide.

Dask, pyarrow and pandas are imported only when a sweep runs (``pip install "spidersym[sweep]"``).
"""

from .columns import KEYS, METRICS, STATUS
from .engine import batch_size, check_main_guard, default_workers, local_workers, run, worker_compiler_runs
from .errors import MissingDependencyError, SpecError, SweepError
from .parquet import read_metadata, read_results
from .sampling import Task, condition_grid, designs, iter_designs, iter_tasks, row_id, tasks
from .spec import CONDITIONS, METHODS, MODEL_FIELDS, Range, Spec, load_spec

__all__ = [
    "CONDITIONS",
    "KEYS",
    "METHODS",
    "METRICS",
    "MODEL_FIELDS",
    "MissingDependencyError",
    "Range",
    "STATUS",
    "Spec",
    "SpecError",
    "SweepError",
    "Task",
    "batch_size",
    "check_main_guard",
    "condition_grid",
    "default_workers",
    "designs",
    "iter_designs",
    "iter_tasks",
    "load_spec",
    "local_workers",
    "read_metadata",
    "read_results",
    "row_id",
    "run",
    "tasks",
    "worker_compiler_runs",
]

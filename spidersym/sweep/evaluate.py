"""One row of a sweep: build a design, walk it under one condition, keep the figures of its summary.

The figures are read from the fields of :func:`spidersym.gait.outputs.summary`'s
:class:`~spidersym.gait.outputs.RunSummary` (what ``spidersym simulate`` writes to ``summary.json``; the columns in
:data:`spidersym.sweep.columns.FIGURES`), so a row re-simulated alone gives the same numbers. A design that cannot be built or
cannot walk is recorded in its row (``status`` the error's class, ``error`` its message, figures NaN) and
the sweep goes on. This is what the Dask workers run, a batch of rows per task.
"""

from __future__ import annotations

import math
import time
import traceback
import warnings
from collections.abc import Iterable, Mapping
from typing import Any

import numpy as np

from ..backends.c.build import BUILDS
from ..errors import SpiderSymError
from ..gait import GaitParams, simulate
from ..gait.outputs import summary
from ..model import SpiderModel
from ..surfaces import Cylinder, Terrain
from .columns import METRICS, figures
from .sampling import Task
from .spec import MODEL_FIELDS

__all__ = ["evaluate", "evaluate_batch", "model_of", "simulate_row", "compiler_runs"]


def compiler_runs() -> int:
    """How many times this process compiled the C library (0 where it found the compiled one in the cache)."""
    return BUILDS["count"]


def model_of(row: Mapping[str, Any]) -> SpiderModel:
    """The SpiderModel of a row (a :class:`Task`'s ``model``, or a results row: its model-field columns)."""
    return SpiderModel(**{k: _plain(row[k]) for k in MODEL_FIELDS if k in row})


def _plain(value: Any) -> Any:
    """Python values from a DataFrame cell (list columns arrive as arrays of arrays)."""
    if isinstance(value, np.ndarray):
        return [_plain(v) for v in value] if value.dtype == object else value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    return value


def simulate_row(model: SpiderModel, conditions: Mapping[str, Any]):
    """Walk ``model`` under one row's conditions; returns the :class:`~spidersym.gait.Trajectory`."""
    gait = conditions["gait"]
    kind = conditions.get("terrain", "plane")
    terrain, cycles, slope = None, int(conditions["cycles"]), math.radians(conditions["slope_deg"])
    if kind == "corner":  # (the floor onto a face: the run ends when every foot is on it)
        terrain = Terrain.corner(float(conditions["corner_distance"]), math.radians(conditions["corner_angle_deg"]))
        cycles, slope = None, 0.0
    elif kind == "cylinder":
        terrain = Cylinder.pole(float(conditions["radius"]), math.radians(conditions["axis_slope_deg"]))
        slope = 0.0
    return simulate(
        model, slope=slope, direction=math.radians(conditions["direction_deg"]) if terrain is None else 0.0,
        cycles=cycles, dt=float(conditions["dt"]), gait=None if gait == "default" else gait, terrain=terrain,
        params=GaitParams(stride=float(conditions["stride"]), slot_time=float(conditions["slot_time"]), **_window(conditions)),
    )


def _window(conditions: Mapping[str, Any]) -> dict[str, Any]:
    """The row's support window and lift-off angle as gait parameters [rad]."""
    lo, hi = math.radians(conditions["window_lo_deg"]), math.radians(conditions["window_hi_deg"])
    return {"window": (lo, hi), "liftoff_beta": math.radians(conditions["liftoff_deg"])}


def _failure(exc: BaseException) -> tuple[str, str]:
    """``(status, error)`` of a failed row; an unexpected error also names where it was raised."""
    if isinstance(exc, SpiderSymError):
        return type(exc).__name__, str(exc)
    frame = traceback.extract_tb(exc.__traceback__)[-1] if exc.__traceback__ else None
    where = f" (at {frame.filename}:{frame.lineno})" if frame else ""
    return type(exc).__name__, f"{exc}{where}"


def _build(model: Mapping[str, Any]) -> tuple[SpiderModel | BaseException, list[str]]:
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            built: SpiderModel | BaseException = SpiderModel(**model)
            built.backend  # noqa: B018  (loads the compiled library now: its cost is the first row's, not hidden)
        except Exception as exc:  # recorded in the design's rows with its class name
            built = exc
    return built, [str(w.message) for w in caught]


def evaluate(task: Task, model: SpiderModel | BaseException | None = None, notes: Iterable[str] = ()) -> dict[str, Any]:
    """The row of ``task``: its id and numbers, the design's fields, the conditions, status, error, figures,
    warnings and wall time [s]. ``model`` (with its build's warnings ``notes``) is the design when the caller
    built it already (or the error that building it raised)."""
    start = time.perf_counter()
    notes = list(notes)
    if model is None:
        model, notes = _build(task.model)
    row: dict[str, Any] = {"id": task.id, "design": task.design, "condition": task.condition, **task.model, **task.conditions}
    row_figures = dict.fromkeys(METRICS, math.nan)
    status, error = "ok", ""
    if isinstance(model, BaseException):
        status, error = _failure(model)
    else:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            try:
                row_figures = figures(summary(simulate_row(model, task.conditions)))
            except Exception as exc:  # recorded in the row with its class name; the sweep goes on
                status, error = _failure(exc)
        notes += [str(w.message) for w in caught]
    row.update(status=status, error=error, **row_figures)
    row["warnings"] = "; ".join(dict.fromkeys(notes))
    row["wall_s"] = time.perf_counter() - start
    return row


def evaluate_batch(batch: list[Task]) -> list[dict[str, Any]]:
    """The rows of a batch of tasks, each design built once (a Dask task)."""
    rows, built = [], {}
    for task in batch:
        if task.design not in built:
            t0 = time.perf_counter()
            built[task.design] = (*_build(task.model), time.perf_counter() - t0)
        model, notes, t_build = built[task.design]
        row = evaluate(task, model, notes)
        row["wall_s"] += t_build
        built[task.design] = (model, notes, 0.0)  # the build's time counts once, in the design's first row
        rows.append(row)
    return rows

"""From a spec to its rows: the designs (grid, uniform random, Latin hypercube), crossed with the conditions.

Every row is a :class:`Task`: a design's swept field values and one combination of the conditions, numbered
(``design``, ``condition``) in the spec's order and named by a stable ``id``, a hash of those values (the
k-th repeat of the same values, which random draws from short lists can give, adds k), so that a resumed
run knows which rows a results file already holds.
"""

from __future__ import annotations

import hashlib
import itertools
import json
from dataclasses import dataclass
from typing import Any

import numpy as np

from .spec import Range, Spec, load_spec

__all__ = ["Task", "designs", "condition_grid", "tasks", "row_id"]


@dataclass(frozen=True)
class Task:
    """One row to compute: a design under one condition.

    Attributes:
        id: the row's stable id (:func:`row_id`); design: the design's number (0-based, spec order);
        condition: the condition's number; model: the design's swept SpiderModel fields; conditions: every
        condition's value.
    """

    id: str
    design: int
    condition: int
    model: dict[str, Any]
    conditions: dict[str, Any]


def designs(spec: Spec) -> list[dict[str, Any]]:
    """The designs of ``spec``: a dict of its swept fields' values per design, in a fixed order.

    A grid crosses every field's values (the first field varies slowest; a range gives ``n`` evenly spaced
    points); ``random`` draws each field uniformly (from ``[min, max]``, or one of its listed values);
    ``lhs`` stratifies each field into ``n`` equal bins and draws one design from every bin, the bins of
    the fields paired at random (a listed field takes the value whose share of ``[0, 1)`` the draw falls in).
    Both draw from ``numpy.random.default_rng(seed)``: the same spec gives the same designs.
    """
    spec = load_spec(spec)
    names = list(spec.model)
    if spec.method == "grid":
        axes = [a.grid() if isinstance(a, Range) else list(a) for a in spec.model.values()]
        return [dict(zip(names, combo)) for combo in itertools.product(*axes)]
    rng = np.random.default_rng(spec.seed)
    n = int(spec.n)
    if spec.method == "random":
        u = rng.random((n, len(names)))
    else:
        u = np.empty((n, len(names)))
        for j in range(len(names)):  # one draw in each of the n bins of every field, the bins shuffled
            u[:, j] = (rng.permutation(n) + rng.random(n)) / n
    columns = [_column(axis, u[:, j]) for j, axis in enumerate(spec.model.values())]
    return [dict(zip(names, values)) for values in zip(*columns)]


def _column(axis, u: np.ndarray) -> list:
    """Values of one field for draws ``u`` in [0, 1)."""
    if isinstance(axis, Range):
        return [float(v) for v in axis.min + u * (axis.max - axis.min)]
    idx = np.minimum((u * len(axis)).astype(np.int64), len(axis) - 1)
    return [axis[i] for i in idx]


def condition_grid(spec: Spec) -> list[dict[str, Any]]:
    """Every combination of the conditions (the first condition varies slowest)."""
    spec = load_spec(spec)
    names = list(spec.conditions)
    return [dict(zip(names, combo)) for combo in itertools.product(*spec.conditions.values())]


def row_id(model: dict[str, Any], conditions: dict[str, Any], repeat: int = 0) -> str:
    """A stable id of a design's values under a condition (16 hex digits of a SHA-256)."""
    key = {"model": model, "conditions": conditions}
    if repeat:
        key["repeat"] = repeat
    return hashlib.sha256(json.dumps(key, sort_keys=True).encode()).hexdigest()[:16]


def tasks(spec: Spec) -> list[Task]:
    """Every row of ``spec``, design-major (a design's conditions are consecutive)."""
    spec = load_spec(spec)
    conds = condition_grid(spec)
    seen: dict[str, int] = {}
    out = []
    for d, model in enumerate(designs(spec)):
        key = json.dumps(model, sort_keys=True)
        repeat = seen.get(key, 0)
        seen[key] = repeat + 1
        out += [Task(row_id(model, c, repeat), d, i, model, c) for i, c in enumerate(conds)]
    return out

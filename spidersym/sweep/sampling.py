"""From a spec to its rows: the designs (grid, uniform random, Latin hypercube), crossed with the conditions.

Every row is a :class:`Task`: a design's swept field values and one combination of the conditions, numbered
(``design``, ``condition``) in the spec's order and named by a stable ``id``, a hash of those values (of a
random or Latin-hypercube design, with its draw's number: two draws may give the same values), so that a
resumed run knows which rows a results file already holds.

The rows are generated lazily (:func:`iter_tasks`, :func:`iter_designs`), a block of draws at a time: the
memory they take is independent of the sweep's size (up to :data:`~spidersym.sweep.spec.MAX_ROWS` rows).
"""

from __future__ import annotations

import hashlib
import itertools
import json
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any

import numpy as np

from .spec import Range, Spec, load_spec

__all__ = ["Task", "designs", "iter_designs", "condition_grid", "tasks", "iter_tasks", "row_id"]

#: Random designs drawn at a time (one block of uniform draws in memory).
BLOCK = 4096
#: Rounds of the keyed Feistel network of a Latin hypercube's bin permutations.
_ROUNDS = 6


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


def iter_designs(spec: Spec) -> Iterator[dict[str, Any]]:
    """The designs of ``spec``, one at a time: a dict of its swept fields' values per design, in a fixed order.

    A grid crosses every field's values (the first field varies slowest; a range gives ``n`` evenly spaced
    points); ``random`` draws each field uniformly (from ``[min, max]``, or one of its listed values);
    ``lhs`` stratifies each field into ``n`` equal bins and draws one design from every bin, the bins of
    the fields paired at random (a listed field takes the value whose share of ``[0, 1)`` the draw falls in).
    Both draw from ``numpy.random.default_rng(seed)``: the same spec gives the same designs.
    """
    spec = load_spec(spec)
    names, axes = list(spec.model), list(spec.model.values())
    if spec.method == "grid":
        sizes = [a.n if isinstance(a, Range) else len(a) for a in axes]
        for d in range(spec.n_designs):  # (the design's number in mixed radix, the first field slowest)
            digits = []
            for size in reversed(sizes):
                d, i = divmod(d, size)
                digits.append(i)
            yield {k: a.point(i) if isinstance(a, Range) else a[i] for k, a, i in zip(names, axes, reversed(digits))}
        return
    rng = np.random.default_rng(spec.seed)
    n = int(spec.n)
    perms = [_Permutation(n, rng) for _ in names] if spec.method == "lhs" else []
    for start in range(0, n, BLOCK):
        u = rng.random((min(BLOCK, n - start), len(names)))
        if perms:  # one draw in each of the n bins of every field, the bins permuted
            index = np.arange(start, start + len(u), dtype=np.uint64)
            for j, perm in enumerate(perms):
                u[:, j] = (perm(index).astype(np.float64) + u[:, j]) / n
        columns = [_column(axis, u[:, j]) for j, axis in enumerate(axes)]
        yield from (dict(zip(names, values)) for values in zip(*columns))


def designs(spec: Spec) -> list[dict[str, Any]]:
    """Every design of ``spec`` as a list (:func:`iter_designs`; a large sweep is better iterated)."""
    return list(iter_designs(spec))


def _column(axis, u: np.ndarray) -> list:
    """Values of one field for draws ``u`` in [0, 1)."""
    if isinstance(axis, Range):
        return [float(v) for v in axis.min + u * (axis.max - axis.min)]
    idx = np.minimum((u * len(axis)).astype(np.int64), len(axis) - 1)
    return [axis[i] for i in idx]


def _mix(x: np.ndarray) -> np.ndarray:
    """SplitMix64's finaliser: a well-mixed 64-bit hash of each element (uint64, wrapping)."""
    x = (x ^ (x >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    x = (x ^ (x >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    return x ^ (x >> np.uint64(31))


class _Permutation:
    """A pseudo-random bijection of ``range(n)``, evaluated at any indices without a table: a keyed Feistel
    network over the smallest even power of two >= n, applied again to any value >= n until it falls below
    (cycle walking: a permutation of the larger range restricted to ``range(n)`` stays one)."""

    def __init__(self, n: int, rng: np.random.Generator):
        self.n = np.uint64(n)
        self.half = np.uint64(max(1, ((n - 1).bit_length() + 1) // 2))
        self.mask = np.uint64((1 << int(self.half)) - 1)
        self.keys = [np.uint64(k) for k in rng.integers(0, 2**63, size=_ROUNDS)]

    def _round_trip(self, x: np.ndarray) -> np.ndarray:
        left, right = x >> self.half, x & self.mask
        for key in self.keys:
            left, right = right, left ^ (_mix(right ^ key) & self.mask)
        return (left << self.half) | right

    def __call__(self, index: np.ndarray) -> np.ndarray:
        out = self._round_trip(index)
        walk = out >= self.n
        while walk.any():
            out[walk] = self._round_trip(out[walk])
            walk = out >= self.n
        return out


def condition_grid(spec: Spec) -> list[dict[str, Any]]:
    """Every combination of the conditions (the first condition varies slowest)."""
    spec = load_spec(spec)
    names = list(spec.conditions)
    return [dict(zip(names, combo)) for combo in itertools.product(*spec.conditions.values())]


def row_id(model: dict[str, Any], conditions: dict[str, Any], draw: int | None = None) -> str:
    """A stable id of a design's values under a condition (16 hex digits of a SHA-256); ``draw``: the number of
    a random or Latin-hypercube design (two draws may give the same values)."""
    key: dict[str, Any] = {"model": model, "conditions": conditions}
    if draw is not None:
        key["draw"] = draw
    return hashlib.sha256(json.dumps(key, sort_keys=True).encode()).hexdigest()[:16]


def iter_tasks(spec: Spec) -> Iterator[Task]:
    """Every row of ``spec``, one at a time, design-major (a design's conditions are consecutive)."""
    spec = load_spec(spec)
    conds = condition_grid(spec)
    drawn = spec.method != "grid"
    for d, model in enumerate(iter_designs(spec)):
        for i, c in enumerate(conds):
            yield Task(row_id(model, c, d if drawn else None), d, i, model, c)


def tasks(spec: Spec) -> list[Task]:
    """Every row of ``spec`` as a list (:func:`iter_tasks`; a large sweep is better iterated)."""
    return list(iter_tasks(spec))

"""Swing legs: every free-flight IK branch along a swing, followed from branch to nearest branch."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ..backends import Backend
from ..model import SpiderModel
from ..pose import angle_difference
from .plan import PlanSamples
from .schedule import Phase

__all__ = ["branches", "follow_branches", "swing_candidates", "true_runs"]

Array = NDArray[np.float64]
TWO_PI = 2.0 * np.pi


def true_runs(mask: NDArray[np.bool_]) -> list[tuple[int, int]]:
    """``(first, last)`` index of every run of True in a 1-D mask."""
    m = np.concatenate([[False], np.asarray(mask, dtype=bool), [False]])
    starts = np.flatnonzero(m[1:] & ~m[:-1])
    ends = np.flatnonzero(~m[1:] & m[:-1]) - 1
    return list(zip(starts.tolist(), ends.tolist()))


#: Approach-angle changes [rad] tried, smallest first, where a swing foot's planned angle cannot be reached.
BETA_OFFSETS = np.radians(np.concatenate([[d, -d] for d in (1, 2, 3, 5, 7, 10, 14, 20, 28, 40)]))


def branches(model: SpiderModel, backend: Backend, leg: int, p_body: Array, betas: Array, n_body: Array) -> tuple[Array, NDArray[np.bool_]]:
    """Every free-flight IK candidate of ``leg`` for body-frame foot targets ``p_body (n, 3)`` at approach angles
    ``betas (n,)`` to surface normals ``n_body (n, 3)``: ``q (n, 8, 4)`` (item, candidate ``4 pitch + branch``
    with the pitch 0 out, 1 in, joint) and ``ok (n, 8)`` (the pitch exists, the target is reached, the joints
    are inside the limits). An approach angle of a swing foot is a plan, not a constraint: where no candidate
    reaches it, the nearest angle of :data:`BETA_OFFSETS` around it that one reaches is taken."""
    q, ok = _candidates(model, backend, leg, p_body, betas, n_body)
    for offset in BETA_OFFSETS:
        bad = np.flatnonzero(~ok.any(axis=1))
        if len(bad) == 0:
            break
        qb, okb = _candidates(model, backend, leg, p_body[bad], betas[bad] + offset, n_body[bad])
        fixed = okb.any(axis=1)
        q[bad[fixed]], ok[bad[fixed]] = qb[fixed], okb[fixed]
    return q, ok


def _candidates(model, backend, leg, p_body, betas, n_body):
    phi, reached = backend.pitch(leg, p_body, betas, n_body)
    q = np.empty((len(p_body), 8, 4))
    ok = np.empty((len(p_body), 8), dtype=bool)
    for pitch in range(2):
        qp, valid = backend.leg_ik(leg, p_body, phi[:, pitch])
        q[:, 4 * pitch : 4 * pitch + 4] = qp
        ok[:, 4 * pitch : 4 * pitch + 4] = valid & model.within_limits(qp, checked=False) & reached[:, None]
    return q, ok


def follow_branches(cand: Array, ok: NDArray[np.bool_], start: Array) -> Array:
    """The joints of a swing run along its nearest IK candidates: at each tick the valid candidate closest (largest
    joint difference, wrapped) to the previous tick's choice, the first tick's closest to ``start``.
    ``cand (n, c, 4)`` (tick, candidate, joint), ``ok (n, c)`` -> ``(n, 4)``, NaN from the first tick without a
    valid candidate on."""
    n, width = cand.shape[:2]
    out = np.full((n, 4), np.nan)

    def gap(a, b):  # the largest joint difference, wrapped: min(|d|, 2 pi - |d|) where no |d| exceeds 2 pi
        d = np.abs(a - b)
        if d.size and np.maximum.reduce(d, axis=None) > TWO_PI:
            return np.abs(angle_difference(a, b)).max(axis=-1)
        return np.maximum.reduce(np.minimum(d, TWO_PI - d), axis=-1)

    first = gap(cand[0], start).tolist()  # (c,)
    steps = gap(cand[1:, :, None, :], cand[:-1, None, :, :]).tolist()  # (n - 1, c, c): [t][i][j], i at t + 1
    valid = ok.tolist()
    choice: list[int] = []
    dist = first
    for t in range(n):
        if t:
            j = choice[-1]
            dist = [row[j] for row in steps[t - 1]]
        best = -1
        for b in range(width):
            if valid[t][b] and (best < 0 or dist[b] < dist[best]):
                best = b
        if best < 0:
            break
        choice.append(best)
    m = len(choice)
    out[:m] = cand[np.arange(m), choice]
    return out


def swing_candidates(model: SpiderModel, backend: Backend, samples: PlanSamples) -> tuple[Array, NDArray[np.bool_]]:
    """Every IK candidate of every leg off its foothold at every tick, for the planned body poses (:func:`branches`):
    ``q (T, n, 8, 4)`` (tick, leg, candidate, joint) and ``ok (T, n, 8)`` (reached and inside the limits)."""
    T = len(samples.t)
    n = model.n_legs
    q = np.zeros((T, n, 8, 4))
    ok = np.zeros((T, n, 8), dtype=bool)
    ti, legs = np.nonzero(samples.phase >= Phase.RETURN.code)
    if len(ti) == 0:
        return q, ok
    R = samples.body[ti, :3, :3]
    p_body = np.einsum("nji,nj->ni", R, samples.swing[ti, legs] - samples.body[ti, :3, 3])
    n_body = np.einsum("nji,nj->ni", R, samples.normal[ti, legs])
    betas = samples.swing_beta[ti, legs]
    for leg in np.unique(legs).tolist():
        sel = np.flatnonzero(legs == leg)
        q[ti[sel], leg], ok[ti[sel], leg] = branches(model, backend, leg, p_body[sel], betas[sel], n_body[sel])
    return q, ok

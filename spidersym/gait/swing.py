"""Swing legs: every free-flight IK branch along a swing, followed from branch to nearest branch."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..backends import Backend
from ..model import SpiderModel
from ..pose import angle_difference
from .plan import PlanSamples
from .schedule import Phase
from .swing_angle import (
    BETA_OFFSETS,
    JUMP,
    SEARCH,
    boundary_excess,
    ik_candidates,
    landing_blend,
    soft_excess,
    swing_band,
)

__all__ = ["SwingCandidates", "branches", "follow_branches", "swing_candidates", "true_runs"]

Array = NDArray[np.float64]
TWO_PI = 2.0 * np.pi
#: Two IK candidates within this of each other [rad] at a tick are where a swing moves from one to the other smoothly.
BRANCH_GAP = 0.02


def true_runs(mask: NDArray[np.bool_]) -> list[tuple[int, int]]:
    """``(first, last)`` index of every run of True in a 1-D mask."""
    m = np.concatenate([[False], np.asarray(mask, dtype=bool), [False]])
    starts = np.flatnonzero(m[1:] & ~m[:-1])
    ends = np.flatnonzero(~m[1:] & m[:-1]) - 1
    return list(zip(starts.tolist(), ends.tolist()))


def branches(model: SpiderModel, backend: Backend, leg: int, p_body: Array, betas: Array, n_body: Array) -> tuple[Array, NDArray[np.bool_]]:
    """Every free-flight IK candidate of ``leg`` for body-frame foot targets ``p_body (n, 3)`` at approach angles
    ``betas (n,)`` to surface normals ``n_body (n, 3)``: ``q (n, 8, 4)`` (item, candidate ``4 pitch + branch``
    with the pitch 0 out, 1 in, joint) and ``ok (n, 8)`` (the pitch exists, the target is reached, the joints
    are inside the limits). An approach angle of a swing foot is a plan, not a constraint: where no candidate
    reaches it, the nearest angle of :data:`~spidersym.gait.swing_angle.BETA_OFFSETS` around it that one reaches is
    taken (a step, where it varies along a swing)."""
    q, ok = ik_candidates(model, backend, leg, p_body, betas, n_body)
    for offset in BETA_OFFSETS:
        bad = np.flatnonzero(~ok.any(axis=1))
        if len(bad) == 0:
            break
        qb, okb = ik_candidates(model, backend, leg, p_body[bad], betas[bad] + offset, n_body[bad])
        fixed = okb.any(axis=1)
        q[bad[fixed]], ok[bad[fixed]] = qb[fixed], okb[fixed]
    return q, ok


def follow_branches(cand: Array, ok: NDArray[np.bool_], start: Array, jumps: list[int] | None = None) -> Array:
    """The joints of a swing run along its nearest IK candidates: at each tick the valid candidate closest (largest
    joint difference, wrapped) to the previous tick's choice, the first tick's closest to ``start``.
    ``cand (n, c, 4)`` (tick, candidate, joint), ``ok (n, c)`` -> ``(n, 4)``, NaN from the first tick without a
    valid candidate on. ``jumps`` collects the ticks where the choice moves to another candidate that is not where
    the last one is (a step: the last one left the limits or the reach there, more than :data:`BRANCH_GAP` away)."""
    n, width = cand.shape[:2]
    out = np.full((n, 4), np.nan)
    first = _gap(cand[0], start).tolist()  # (c,)
    steps = _gap(cand[1:, :, None, :], cand[:-1, None, :, :]).tolist()  # (n - 1, c, c): [t][i][j], i at t + 1
    here = _gap(cand[:, :, None, :], cand[:, None, :, :]).tolist() if jumps is not None else None  # (n, c, c): at each tick
    valid = ok.tolist()
    choice: list[int] = []
    dist, last = first, BRANCH_GAP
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
        if jumps is not None and t and best != choice[-1] and _jumps_to(here[t][best][choice[-1]], dist[best], last):
            jumps.append(t)
        last = dist[best]
        choice.append(best)
    m = len(choice)
    out[:m] = cand[np.arange(m), choice]
    return out


def _jumps_to(apart: float, moved: float, last: float) -> bool:
    """Whether moving to another candidate ``apart`` [rad] from the last one at this tick (NaN where the last one is
    gone: then by how far the joints ``moved`` against the ``last`` tick's move) is a step."""
    if apart == apart:  # (not NaN)
        return apart > BRANCH_GAP
    return moved > 2.0 * last + BRANCH_GAP


def _gap(a: Array, b: Array) -> Array:
    """The largest joint difference, wrapped: ``min(|d|, 2 pi - |d|)`` where no ``|d|`` exceeds 2 pi."""
    d = np.abs(a - b)
    if d.size and np.maximum.reduce(d, axis=None) > TWO_PI:
        return np.abs(angle_difference(a, b)).max(axis=-1)
    return np.maximum.reduce(np.minimum(d, TWO_PI - d), axis=-1)


def _moved_run(model, backend, leg, t, p_body, beta, n_body, first, times):
    """One swing's angles moved past the reachable ones (:mod:`~spidersym.gait.swing_angle`), its tick ``first`` the
    first unreached: the offsets, the law ``(half-width, start, landing, correction)``, the sign and the candidates
    there; ``None`` where the boundary is out of the search, the reach's (not a joint's limit), or jumps between ticks
    by more than :data:`~spidersym.gait.swing_angle.JUMP`."""
    one = slice(first, first + 1)
    sg = np.full(len(t), _ways(model, backend, leg, p_body[one], beta[one], n_body[one])[0])
    g, reach = boundary_excess(model, backend, leg, p_body, beta, n_body, sg, kinds=True)
    if np.isnan(g).any() or (reach & (g > -SEARCH)).any():  # (a stretched leg's boundary is singular: not followed)
        return None
    acc = float(model.acceleration_limits_per_leg[leg].min())
    eps = swing_band(g, t, acc)
    if _jumps(np.maximum(g, -eps), t, acc):  # (the reachable angles jump: another region)
        return None
    c = float(soft_excess(g[-1:], eps)[0][0] - max(g[-1], 0.0))  # (lands where the body solver holds it)
    for corr in (c, 0.0):  # (without the landing correction where it would leave the reach: a landing step)
        law = (eps, *times, corr)
        off = sg * (soft_excess(g, eps)[0] - landing_blend(t, *times) * corr)
        cand = ik_candidates(model, backend, leg, p_body, beta + off, n_body)
        if cand[1].any(axis=1).all():
            break
    return off, law, int(sg[0]), cand


def _sign_parts(model, backend, leg, run, bad, p_body, beta, n_body) -> list[tuple[NDArray[np.intp], int]]:
    """A swing ``run`` (indices) split where its unreached ticks ``bad`` need their angle moved the other way: each
    part (from the middle of the reached gap before its unreached ticks to the middle of the one after) and its first
    unreached tick; the whole run where every unreached tick needs the same way. Each part has its own law, where its
    offset is 0 at a cut (the soft maximum at 0 below its band: angle, rate and acceleration continuous across it)."""
    way = _ways(model, backend, leg, p_body[bad], beta[bad], n_body[bad])
    turns = np.flatnonzero(way[1:] != way[:-1])
    if not len(turns):
        return [(run, int(bad[0]))]
    cuts = [int(np.searchsorted(run, (bad[k] + bad[k + 1] + 1) // 2)) for k in turns.tolist()]  # (mid-gap)
    parts = np.split(run, cuts)
    firsts = [int(bad[0])] + [int(bad[k + 1]) for k in turns.tolist()]
    return list(zip(parts, firsts))


def _ways(model, backend, leg, p_body, beta, n_body) -> Array:
    """``(n,)`` the sign (+1 or -1) of the nearest offset of :data:`~spidersym.gait.swing_angle.BETA_OFFSETS` that
    reaches each item (the last offset's where none does)."""
    way = np.full(len(beta), 1.0 if BETA_OFFSETS[-1] > 0 else -1.0)
    left = np.arange(len(beta))
    for offset in BETA_OFFSETS:
        if not len(left):
            break
        hit = ik_candidates(model, backend, leg, p_body[left], beta[left] + offset, n_body[left])[1].any(axis=1)
        way[left[hit]] = 1.0 if offset > 0 else -1.0
        left = left[~hit]
    return way


def _jumps(h: Array, t: Array, acceleration: float) -> bool:
    """Whether the part ``h (m,)`` [rad] of a swing's boundary distance that moves its angle jumps between ticks ``t``:
    a change of more than :data:`~spidersym.gait.swing_angle.JUMP`, or a second difference beyond what the
    acceleration limit [rad/s^2] allows over the tick."""
    if len(h) < 3:
        return bool((np.abs(np.diff(h)) > JUMP).any())
    dt = float(np.diff(t).max())
    return bool((np.abs(np.diff(h)) > JUMP).any() or (np.abs(np.diff(h, 2)) > acceleration * dt**2 + 1e-9).any())


@dataclass(frozen=True)
class SwingCandidates:
    """Every IK candidate of every leg off its foothold at every tick: ``q (T, n, 8, 4)`` (tick, leg, candidate, joint),
    ``ok (T, n, 8)`` (reached and inside the limits) and the approach angles ``beta (T, n)`` [rad] they are at. Where
    a swing's planned angle is moved past its reachable boundary (:mod:`~spidersym.gait.swing_angle`), ``sign
    (T, n)`` is its sign (+1/-1; 0 where the angle is the plan's), ``law (T, n, 4)`` the swing's law: half-width
    [rad], start and landing times [s], landing correction [rad] (:func:`~spidersym.gait.swing_angle.offsets`).
    ``steps`` lists the ``(tick, leg)`` whose angle fell back to a nearest offset of
    :data:`~spidersym.gait.swing_angle.BETA_OFFSETS` instead (a step in the joints)."""

    q: Array
    ok: NDArray[np.bool_]
    beta: Array
    sign: NDArray[np.int8]
    law: Array
    steps: list[tuple[int, int]]


def swing_candidates(model: SpiderModel, backend: Backend, samples: PlanSamples) -> SwingCandidates:
    """Every leg's IK candidates off its foothold at every tick, for the planned body poses: at the plan's approach
    angles, or where a swing cannot reach them, moved past the reachable ones smoothly (along the sign of the
    nearest reaching offset of the swing's first such tick)."""
    T, n = len(samples.t), model.n_legs
    q = np.zeros((T, n, 8, 4))
    ok = np.zeros((T, n, 8), dtype=bool)
    beta = samples.swing_beta.copy()
    sign = np.zeros((T, n), dtype=np.int8)
    law_of = np.full((T, n, 4), np.nan)
    steps: list[tuple[int, int]] = []
    for leg in range(n):
        ti = np.flatnonzero(samples.phase[:, leg] >= Phase.RETURN.code)
        if not len(ti):
            continue
        R = samples.body[ti, :3, :3]
        p_body = np.einsum("nji,nj->ni", R, samples.swing[ti, leg] - samples.body[ti, :3, 3])
        n_body = np.einsum("nji,nj->ni", R, samples.normal[ti, leg])
        qs, oks = ik_candidates(model, backend, leg, p_body, beta[ti, leg], n_body)
        for a, b in true_runs(samples.phase[:, leg] >= Phase.RETURN.code):
            run = np.flatnonzero((ti >= a) & (ti <= b))
            bad = run[~oks[run].any(axis=1)]
            if not len(bad):
                continue
            times = (samples.t[a], samples.t[min(b + 1, T - 1)])
            parts = _sign_parts(model, backend, leg, run, bad, p_body, beta[ti, leg], n_body)
            for k, (part, first) in enumerate(parts):
                moved = _moved_run(model, backend, leg, samples.t[ti[part]], p_body[part], beta[ti[part], leg],
                                   n_body[part], int(np.searchsorted(part, first)), times)
                if moved is None or (k and moved[0][0] != 0.0) or (k < len(parts) - 1 and moved[0][-1] != 0.0):
                    continue  # (left to the per-tick offsets below; or its law would not meet its neighbours' at rest)
                off, law, sg, (qs[part], oks[part]) = moved
                beta[ti[part], leg] += off
                at = ti[part[off != 0.0]]  # (where the offset is 0 it is so at the stencil's shifts)
                sign[at, leg], law_of[at, leg] = sg, law
        bad = np.flatnonzero(~oks.any(axis=1))
        if len(bad):  # the rest: the nearest offset that reaches, tick by tick
            qs[bad], oks[bad] = branches(model, backend, leg, p_body[bad], beta[ti[bad], leg], n_body[bad])
            steps.extend((int(i), leg) for i in ti[bad])
            sign[ti[bad], leg] = 0
        q[ti, leg], ok[ti, leg] = qs, oks
    return SwingCandidates(q, ok, beta, sign, law_of, steps)

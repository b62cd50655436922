"""A foot's approach angle where one of its leg's joints is held at its limit.

A supporting leg whose joint the body solver holds at a limit has its approach angle set by that joint, not held
(:mod:`~spidersym.gait.rates`). When such a leg starts to detach, its angle ramps to the lift-off angle from that
moving angle, not from the one it had when the detach began: ``beta(t) = B(t) + (beta_detach - B(t)) ramp(t)``,
``B(t)`` the angle at which the joint stays at its limit with the foot on its point (:func:`pinned_beta`). So the
joints carry on from the support without a step, C^2 in time, and the ramp only moves the joint off its limit.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from ..backends import Backend
from ..model import SpiderModel
from ..optimize.terms.joint_limits import LIMIT_MARGIN

__all__ = ["PINNED", "Pin", "candidate_of", "held_path", "leaving_joint", "pinned_beta", "pinned_joint"]

Array = NDArray[np.float64]

#: A joint this close to its limit [rad] counts as held there by the body solver (which keeps it LIMIT_MARGIN = 1e-7
#: inside, its iterations ending at steps of 1e-6 rad: a held joint wanders by about that).
PINNED = 1e-5
#: Newton steps on the held joint's angle (along the leg's self-motion tangent).
_NEWTON = 8


class Pin(NamedTuple):
    """A detach's joint held at its limit: the contact IK's ``candidate``, the ``joint`` (0..3), the ``limit`` [rad]
    it is held at, and the last tick ``until`` it is (the detach's last, or the one before the held angle was lost)."""

    candidate: int
    joint: int
    limit: float
    until: int


def pinned_joint(model: SpiderModel, q: Array) -> tuple[int, float] | None:
    """The joint of ``q (4,)`` [rad] at a limit (within :data:`PINNED`) and that limit [rad], or ``None``."""
    lower, upper = model.lower, model.upper
    gap = np.minimum(q - lower, upper - q)
    j = int(np.argmin(gap))
    if gap[j] >= PINNED:
        return None
    return j, float(lower[j] if q[j] - lower[j] < upper[j] - q[j] else upper[j])


def _joints(backend: Backend, leg: int, p_body: Array, betas: Array, n_body: Array, candidate) -> Array:
    """The contact IK's ``candidate`` (``4 pitch + branch``, one or one per item) at ``betas (m,)``: joints
    ``(m, 4)``, NaN where it is not reached."""
    cand = np.broadcast_to(np.asarray(candidate), betas.shape)
    rows = np.arange(len(betas))
    phi, reached = backend.pitch(leg, p_body, betas, n_body)
    q, valid = backend.leg_ik(leg, p_body, phi[rows, cand // 4])
    out = q[rows, cand % 4].copy()
    out[~(valid[rows, cand % 4] & reached)] = np.nan
    return out


def pinned_beta(backend: Backend, leg: int, p_body: Array, n_body: Array, beta0: Array, candidate, joint, limit) -> Array:
    """The approach angles ``(m,)`` [rad] at which ``leg``'s ``joint`` is at ``limit`` [rad] with the foot at ``p_body
    (m, 3)`` on the surface of normal ``n_body (m, 3)`` (body frame), on the contact IK's ``candidate`` (each one value
    or one per item): Newton's method from ``beta0 (m,)`` along the leg's self-motion tangent, to rounding (the root
    it converges to, usually the nearest: see :func:`held_path`), NaN where it does not converge."""
    beta = np.array(beta0, dtype=float)
    joint = np.broadcast_to(np.asarray(joint), beta.shape)
    cand = np.broadcast_to(np.asarray(candidate), beta.shape)
    limit = np.broadcast_to(np.asarray(limit, dtype=float), beta.shape)
    live = np.isfinite(beta)  # (items whose iteration left the finite numbers drop out: NaN)
    for _ in range(_NEWTON + 1):
        idx = np.flatnonzero(live)
        if not len(idx):
            break
        q = _joints(backend, leg, p_body[idx], beta[idx], n_body[idx], cand[idx])
        f = q[np.arange(len(idx)), joint[idx]] - limit[idx]
        done = np.abs(f) <= 1e-13
        live[idx[~np.isfinite(f)]] = False
        if done[np.isfinite(f)].all():
            break
        slope = backend.stance_tangents(np.full(len(idx), leg, dtype=np.intc), np.nan_to_num(q), n_body[idx])[0]
        with np.errstate(divide="ignore", invalid="ignore"):
            step = f / slope[np.arange(len(idx)), joint[idx]]  # d q_joint / d beta
        step[done] = 0.0
        live[idx[~np.isfinite(step)]] = False
        beta[idx] = np.where(np.isfinite(step), beta[idx] - step, beta[idx])
    out = np.full(len(beta), np.nan)
    idx = np.flatnonzero(live)
    if len(idx):
        f = _joints(backend, leg, p_body[idx], beta[idx], n_body[idx], cand[idx])[np.arange(len(idx)), joint[idx]] - limit[idx]
        out[idx] = np.where(np.abs(f) < 1e-12, beta[idx], np.nan)
    return out


def candidate_of(backend: Backend, leg: int, p_body: Array, beta: float, n_body: Array, q: Array) -> int:
    """The contact IK candidate (``4 pitch + branch``) of joints ``q (4,)`` at ``beta`` (the nearest one)."""
    phi, _ = backend.pitch(leg, p_body[None], np.array([beta]), n_body[None])
    gaps = []
    for pitch in range(2):
        qp, _ = backend.leg_ik(leg, p_body[None], phi[:, pitch])
        gaps.extend(np.abs(qp[0] - q).max(axis=1).tolist())
    return int(np.nanargmin(gaps))


def leaving_joint(model: SpiderModel, backend: Backend, leg: int, p_body: Array, beta: float, n_body: Array,
                  candidate: int) -> tuple[int, float] | None:
    """The joint of the contact IK's ``candidate`` at ``beta`` (foot at ``p_body (3,)`` on normal ``n_body (3,)``, body
    frame) that is past a limit, and that limit made admissible (the body solver's ``LIMIT_MARGIN`` inside) [rad]; ``None`` where
    every joint is inside its limits (or the candidate is not reached)."""
    q = _joints(backend, leg, p_body[None], np.array([beta]), n_body[None], candidate)[0]
    out = np.maximum(model.lower - q, q - model.upper)
    if not np.isfinite(q).all() or out.max() <= 0.0:
        return None
    j = int(np.argmax(out))
    inside = LIMIT_MARGIN
    return j, float(model.lower[j] + inside if q[j] < model.lower[j] else model.upper[j] - inside)


#: The largest change of a held angle between ticks [rad] taken as the same root moving.
_HELD_JUMP = 0.05


def held_path(backend: Backend, leg: int, p_body: Array, n_body: Array, beta0: float, candidate: int, joint: int,
              limit: float) -> Array:
    """:func:`pinned_beta` along ``m`` consecutive ticks ``(m, 3)`` from ``beta0`` at the first: all at once from
    ``beta0``, and tick after tick from the previous tick's root where that root is not continuous with it (NaN from
    the first tick where none is)."""
    held = pinned_beta(backend, leg, p_body, n_body, np.full(len(p_body), beta0), candidate, joint, limit)
    prev = beta0
    for i in range(len(held)):
        if not (abs(held[i] - prev) <= _HELD_JUMP):
            held[i] = pinned_beta(backend, leg, p_body[i : i + 1], n_body[i : i + 1], np.array([prev]), candidate, joint,
                                  limit)[0]
            if not (abs(held[i] - prev) <= _HELD_JUMP):
                held[i:] = np.nan
                break
        prev = held[i]
    return held

"""Joint rates and accelerations of a walk, from its time laws: ``qd`` and ``qdd`` (T, n, 4) [rad/s, rad/s^2].

Every leg's joints satisfy four equations at every tick: its foot where the plan puts it, in the body frame
(``p_body(t) = R(t)^T (p_world(t) - c(t))``: a foothold for a leg in contact, the swing target else), and its
approach angle ``beta(q, n_body(t)) = beta(t)`` (the detach ramp, the swing's angle; a supporting foot holds its
angle, or, where the body solver holds one joint at its limit, that joint). Differentiated once and twice in time
(implicitly, through the foot Jacobian and the approach angle's gradient), they give ``qd`` and ``qdd``:
``A qd = b`` and ``A qdd = b' - c``, ``c`` the second derivative of the kinematics along ``qd`` (taken as a
central difference of the generated forward kinematics along ``q + s qd``, a derivative of the kinematics, not of
the walk). The time derivatives of the plan's targets (body pose, swing target, approach angle) are those of the
time laws, taken by a three-point stencil of :data:`STEP` on the plan itself (one-sided where a phase begins or
ends within it), independent of the tick. A joint-space swing gives its rates in closed form.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np
from numpy.typing import NDArray

from ..backends import Backend
from ..model import SpiderModel
from .held_angle import PINNED, pinned_beta
from .plan import GaitPlan, PlanSamples
from .schedule import Phase
from .swing_angle import offsets

__all__ = ["OFFSETS", "STEP", "JointRates", "PlanJets", "joint_rates", "PINNED"]

Array = NDArray[np.float64]

#: The stencil's step on the plan's time laws [s].
STEP = 1e-5
#: The largest change [rad] of a moved swing angle across the stencil (2e-5 s) taken as a smooth motion's.
_ROUGH = 1e-3
#: The stencil's shifts, in steps.
OFFSETS = np.arange(-2, 3)
#: Three-point weights of the first and second derivative: central (points -1..1), forward (0..2).
_C1, _C2 = np.array([-0.5, 0.0, 0.5]), np.array([1.0, -2.0, 1.0])
_F1, _F2 = np.array([-1.5, 2.0, -0.5]), np.array([1.0, -2.0, 1.0])


@dataclass(frozen=True)
class JointRates:
    """``qd (T, n, 4)`` [rad/s], ``qdd (T, n, 4)`` [rad/s^2]; ``off_plan (T,)``: ticks where the body is not where
    the plan put it (its rates there are the plan's); ``rough (T, n)``: a swing angle moved past its reach that jumps
    within the stencil (its rates there take the move as still), or a held detach's angle lost there (its rates the
    plain ramp's)."""

    qd: Array
    qdd: Array
    off_plan: NDArray[np.bool_]
    rough: NDArray[np.bool_]


class PlanJets:
    """The plan sampled at ``times + k STEP`` (k = -2..2), and the stencil each (tick, leg) takes."""

    def __init__(self, plan: GaitPlan, samples: PlanSamples):
        t = samples.t
        self.samples = samples
        near = {k: plan.sample(np.clip(t + k * STEP, 0.0, plan.duration)) for k in (-1, 1)}
        lo, hi = t - STEP >= 0.0, t + STEP <= plan.duration
        central = (near[-1].phase == samples.phase) & (near[1].phase == samples.phase) & lo[:, None] & hi[:, None]
        # the two outer shifts only where a one-sided stencil needs them (the plan elsewhere: unused)
        rows = np.flatnonzero(~central.all(axis=1))
        far = {k: _rows(samples, plan.sample(np.clip(t[rows] + k * STEP, 0.0, plan.duration)), rows) for k in (-2, 2)}
        self.shifted = [far[-2], near[-1], samples, near[1], far[2]]
        phase = np.stack([s.phase for s in self.shifted])  # (5, T, n)
        same = phase == samples.phase[None]
        forward = same[2:].all(axis=0) & (t + 2 * STEP <= plan.duration)[:, None]
        #: (T, n) -1 backward, 0 central, +1 forward
        self.kind = np.where(central, 0, np.where(forward, 1, -1))

    def derive(self, values: Array, kind: NDArray[np.int64]) -> tuple[Array, Array]:
        """First and second time derivatives of ``values (5, m, ...)`` (at the five shifts) with stencils ``kind
        (m,)``."""
        out1, out2 = np.empty(values.shape[1:]), np.empty(values.shape[1:])
        for code, pts, w1, w2, sign in ((0, slice(1, 4), _C1, _C2, 1.0), (1, slice(2, 5), _F1, _F2, 1.0),
                                        (-1, slice(2, None, -1), _F1, _F2, -1.0)):
            sel = kind == code
            if sel.any():
                v = values[pts][:, sel]
                out1[sel] = sign * np.tensordot(w1, v, axes=1) / STEP
                out2[sel] = np.tensordot(w2, v, axes=1) / STEP**2
        return out1, out2

    def body(self) -> Array:
        """``T_world_body`` at the five shifts ``(5, T, 4, 4)``."""
        return np.stack([s.body for s in self.shifted])


def _rows(base: PlanSamples, part: PlanSamples, rows: NDArray[np.intp]) -> PlanSamples:
    """``base`` with its ``rows`` replaced by ``part``'s."""
    out = {}
    for f in fields(PlanSamples):
        a = getattr(base, f.name).copy()
        a[rows] = getattr(part, f.name)
        out[f.name] = a
    return PlanSamples(**out)


def _solve(A: Array, b: Array) -> Array:
    return np.linalg.solve(A, b[..., None])[..., 0]


def joint_rates(model: SpiderModel, backend: Backend, plan: GaitPlan, jets: PlanJets, q: Array, T_world_body: Array,
                beta: Array, flights: dict, swing: tuple[NDArray[np.int8], Array] | None = None,
                pins: dict | None = None) -> JointRates:
    """The rates and accelerations of a solved walk (see the module docstring): joints ``q (T, n, 4)``, bodies,
    approach angles ``beta (T, n)``; ``flights`` maps ``(leg, first tick, last tick)`` of each joint-space flight to
    its closed form (``jets(t) -> (q, qd, qdd)``) or a straight descent's (``target(t) -> (p, v, a)``); a swing
    foot's angle with a sign in ``swing = (sign (T, n), law (T, n, 4))`` is the plan's moved past its reachable
    boundary (:func:`~spidersym.gait.swing_angle.offsets`, at each shift of the stencil); a detach in ``pins`` (by
    ``(leg, first tick)``: the contact-IK candidate, joint and limit it started held at) ramps from the angle that
    keeps that joint there (:mod:`~spidersym.gait.held_angle`)."""
    s = jets.samples
    ticks, n = q.shape[:2]
    qd, qdd = np.zeros_like(q), np.zeros_like(q)
    rough = np.zeros((ticks, n), dtype=bool)
    Tb = jets.body()  # (5, T, 4, 4)
    off_plan = ~np.isclose(T_world_body, s.body, rtol=0.0, atol=1e-12).all(axis=(1, 2))
    closed = np.zeros((ticks, n), dtype=bool)
    descent: dict[int, list] = {}
    for (k, i, j), f in flights.items():
        if hasattr(f, "jets"):
            qd[i : j + 1, k], qdd[i : j + 1, k] = f.jets(s.t[i : j + 1])[1:]
            closed[i : j + 1, k] = True
        else:
            descent.setdefault(k, []).append((i, j, f))
    p = plan.params
    for k in range(n):
        rows = np.flatnonzero(~closed[:, k])
        if not len(rows):
            continue
        kind = jets.kind[rows, k]
        Tk = Tb[:, rows]
        R, c = Tk[..., :3, :3], Tk[..., :3, 3]
        touching = s.phase[rows, k] <= Phase.DETACH.code
        pw = np.where(touching[None, :, None], s.contact[rows, k][None], np.stack([x.swing[rows, k] for x in jets.shifted]))
        nw = np.where(touching[None, :, None], s.normal[rows, k][None], np.stack([x.normal[rows, k] for x in jets.shifted]))
        bw = np.stack([x.swing_beta[rows, k] for x in jets.shifted])
        # the detach ramp's angle: from the angle the leg detached at to detach_beta
        detaching = s.phase[rows, k] == Phase.DETACH.code
        if detaching.any():
            ramp = np.stack([x.detach_ramp[rows] for x in jets.shifted])
            start = _detach_start(s.phase[:, k], beta[:, k])[rows]
            bw = np.where(detaching[None], start[None] + (p.detach_beta - start[None]) * ramp, bw)
        descending = np.zeros(len(rows), dtype=bool)
        for i, j, f in descent.get(k, []):  # a joint-space swing's straight descent: its own closed-form target
            sel = (rows >= i) & (rows <= j)
            descending |= sel
            for a, x in enumerate(OFFSETS):
                pw[a, sel] = f.target(s.t[rows[sel]] + x * STEP)[0]
            nw[:, sel], bw[:, sel] = f.normal, bw[2, sel]  # (at the landing angle, along the normal there)
        pb = np.einsum("ktji,ktj->kti", R, pw - c)
        nb = np.einsum("ktji,ktj->kti", R, nw)
        if swing is not None:
            rough[rows, k] = _moved_angles(model, backend, k, swing[0][rows, k], swing[1][rows, k], ~touching & ~descending,
                                           s.t[rows], pb, nb, bw, _used(kind))
        if detaching.any() and pins:
            rough[rows, k] |= _pinned_ramps(backend, k, pins, s.phase[:, k], rows, pb, nb, bw, ramp, start, p.detach_beta,
                                            _used(kind))
        dp, ddp = jets.derive(pb, kind)
        dn, ddn = jets.derive(nb, kind)
        db, ddb = jets.derive(bw, kind)
        support = s.phase[rows, k] == Phase.SUPPORT.code
        db[support] = ddb[support] = 0.0
        qd[rows, k], qdd[rows, k] = _leg(model, backend, k, q[rows, k], pb[2], nb[2], dp, ddp, dn, ddn, db, ddb, support)
    return JointRates(qd, qdd, off_plan, rough)


def _used(kind: NDArray[np.int64]) -> NDArray[np.bool_]:
    """``(5, m)`` the shifts each stencil ``kind (m,)`` reads: central 1..3, forward 2..4, backward 0..2."""
    a = np.arange(len(OFFSETS))[:, None]
    return np.where(kind == 0, (a >= 1) & (a <= 3), np.where(kind > 0, a >= 2, a <= 2))


def _moved_angles(model, backend, k, sign, law, off, t, pb, nb, bw, used) -> NDArray[np.bool_]:
    """``bw (5, m)`` of leg ``k``'s swing angles moved past their reach (``sign != 0``, ``off``: the leg off its
    foothold, outside a descent) at every shift of the stencil, in one call
    (:func:`~spidersym.gait.swing_angle.offsets`). Where a shift's change is no smooth motion's (NaN, or more than
    :data:`_ROUGH` from the tick's: the reachable angles jump), the tick's change at every shift, and True."""
    rows = np.flatnonzero((sign != 0) & off)
    rough = np.zeros(len(sign), dtype=bool)
    if not len(rows):
        return rough
    shifts = len(OFFSETS)
    idx = np.tile(rows, shifts)
    a = np.repeat(np.arange(shifts), len(rows))
    p, b = pb[a, idx], bw[a, idx]
    valid = used[a, idx] & np.isfinite(b) & np.isfinite(p).all(axis=1)  # (the shifts the stencil reads)
    o = np.full(len(idx), np.nan)
    o[valid] = offsets(model, backend, k, p[valid], b[valid], nb[a, idx][valid], sign[idx][valid], law[idx][valid],
                       t[idx][valid] + OFFSETS[a][valid] * STEP)
    o = o.reshape(shifts, len(rows))
    tick = o[2]
    bad = (np.abs(o - tick) > _ROUGH).any(axis=0) | ~np.isfinite(tick)
    o = np.where(np.isfinite(o) & ~bad, o, np.nan_to_num(tick))
    bw[:, rows] += np.where(valid.reshape(shifts, len(rows)), o, 0.0)
    rough[rows[bad]] = True
    return rough


def _pinned_ramps(backend, k, pins, phase, rows, pb, nb, bw, ramp, start, detach_beta, used) -> NDArray[np.bool_]:
    """``bw (5, m)`` of leg ``k``'s pinned detaches (up to each pin's ``until``) at every shift, in one call: ``B +
    (detach_beta - B) ramp``, ``B`` the angle holding the joint at its limit
    (:func:`~spidersym.gait.held_angle.pinned_beta`). Where that angle is lost at a shift, the plain ramp at every
    shift, and True."""
    rough = np.zeros(len(rows), dtype=bool)
    first = _detach_first(phase)[rows]
    sel = [(i, r) for r, i in enumerate(first.tolist())
           if i >= 0 and (k, i) in pins and rows[r] <= pins[(k, i)].until]
    if not sel:
        return rough
    items = np.array([r for _, r in sel])
    pin = [pins[(k, i)] for i, _ in sel]
    shifts = len(OFFSETS)
    idx, a = np.tile(items, shifts), np.repeat(np.arange(shifts), len(items))
    read = used[a, idx]  # (the shifts the stencil reads)
    held = np.full(len(idx), np.nan)
    held[read] = pinned_beta(backend, k, pb[a, idx][read], nb[a, idx][read], start[idx][read],
                             np.tile([p.candidate for p in pin], shifts)[read], np.tile([p.joint for p in pin], shifts)[read],
                             np.tile([p.limit for p in pin], shifts)[read])
    held = held.reshape(shifts, len(items))
    whole = (np.isfinite(held) | ~read.reshape(shifts, len(items))).all(axis=0)  # (held at every shift read, or none)
    ramped = held + (detach_beta - held) * ramp[:, items]
    bw[:, items] = np.where(whole & np.isfinite(held), ramped, bw[:, items])
    rough[items[~whole]] = True
    return rough


def _detach_first(phase: NDArray[np.int64]) -> NDArray[np.int64]:
    """For each tick of a detach, its first tick (-1 elsewhere)."""
    det = phase == Phase.DETACH.code
    out = np.full(len(phase), -1)
    starts = det & ~np.concatenate([[False], det[:-1]])
    idx = np.maximum.accumulate(np.where(starts, np.arange(len(phase)), -1))
    out[det] = idx[det]
    return out


def _detach_start(phase: NDArray[np.int64], beta: Array) -> Array:
    """For each tick of a detach, the approach angle at its first tick (NaN elsewhere)."""
    first = _detach_first(phase)
    return np.where(first >= 0, beta[np.maximum(first, 0)], np.nan)


def _leg(model, backend, k, q, pb, nb, dp, ddp, dn, ddn, db, ddb, support):
    """One leg's rates at m ticks: the four equations (foot position, approach angle or a pinned joint), solved."""
    Jp = backend.leg_jacobian(k, q)[0]  # (m, 3, 4), body frame
    beta, grad, _ = backend.leg_approach(k, q, nb)
    a = backend.leg_fk(k, q)[:, :3, 0]  # the approach vector, body frame
    cos = np.maximum(np.cos(beta), 1e-12)
    A = np.concatenate([Jp, grad[:, None, :]], axis=1)  # (m, 4, 4)
    rhs = np.concatenate([dp, (db + np.einsum("mi,mi->m", a, dn) / cos)[:, None]], axis=1)
    # a supporting leg the body solver holds at a joint limit: that joint still, the angle free
    gap = np.minimum(q - model.lower, model.upper - q)
    pinned = support & (gap.min(axis=1) < PINNED)
    if pinned.any():
        jmin = np.argmin(gap[pinned], axis=1)
        A[pinned, 3] = 0.0
        A[np.flatnonzero(pinned), 3, jmin] = 1.0
        rhs[pinned, 3] = 0.0
    qd = _solve(A, rhs)
    # the second derivative of the kinematics along qd, and of the angle along (qd, n_body's motion)
    sigma = 1e-4 / np.maximum(np.abs(qd).max(axis=1), 1e-3)  # [s]: each joint moves at most 1e-4 rad
    sg = sigma[:, None]
    fk = lambda x: backend.leg_fk(k, x)[:, :3, 3]  # noqa: E731

    def ang(x, u):
        n_ = nb + u * sg * dn + 0.5 * (u * sg) ** 2 * ddn
        return backend.leg_approach(k, x, n_ / np.linalg.norm(n_, axis=1)[:, None])[0]

    hess_p = (fk(q + sg * qd) - 2.0 * fk(q) + fk(q - sg * qd)) / sg**2
    hess_b = (ang(q + sg * qd, 1.0) - 2.0 * beta + ang(q - sg * qd, -1.0)) / sigma**2
    rhs2 = np.concatenate([ddp - hess_p, (ddb - hess_b)[:, None]], axis=1)
    if pinned.any():
        rhs2[pinned, 3] = 0.0
    qdd = _solve(A, rhs2)
    return qd, qdd

"""A swing foot's approach angle made reachable, C^2 in time.

A swing foot's approach angle is a plan, not a constraint. Where the plan's angle cannot be reached within the
joint limits (typically the metatarsus at its limit while the foot comes down and drags), the angle is moved past
the nearest reachable one, along one sign for the whole swing, by a soft maximum:

    beta(t) = beta_plan(t) + sign (f(g(t), eps) - w(t) c),

``g`` the signed distance from the planned angle to the boundary of the reachable angles (> 0: short of it by ``g``),
``f`` a C^2 soft maximum of ``g`` and 0 of half-width ``eps`` (:func:`soft_excess`), minus a constant correction
``c = f(g_land) - max(g_land, 0)`` blended in by a smoothstep ``w(t)`` over the swing's last moments
(:func:`landing_blend`), so the foot lands exactly at the angle the body solver then holds (the boundary, or the
plan's angle). The half-width is each swing's own: wide enough that the soft maximum's curvature, at the speed the
boundary moves, stays within the joints' acceleration limits (:func:`swing_band`). Every term is a function of the
plan's time, so the joint rates (:mod:`~spidersym.gait.rates`) differentiate it like the rest of the plan.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ..backends import Backend
from ..model import SpiderModel
from .held_angle import pinned_beta

__all__ = ["BETA_OFFSETS", "JUMP", "SEARCH", "boundary_excess", "ik_candidates", "landing_blend", "offsets", "soft_excess",
           "swing_band"]

Array = NDArray[np.float64]

#: Approach-angle changes [rad] tried, smallest first, where a swing foot's planned angle cannot be reached.
BETA_OFFSETS = np.radians(np.concatenate([[d, -d] for d in (1, 2, 3, 5, 7, 10, 14, 20, 28, 40)]))
#: How far behind a reached angle its boundary is searched [rad] (the widest half-width).
SEARCH = np.radians(3.0)
#: The largest change of a swing's boundary between ticks [rad] taken as the same boundary moving.
JUMP = np.radians(3.0)
#: The share of the acceleration limit the soft maximum's curvature may take.
_SHARE = 0.5
#: The time [s] over which the landing correction is blended in before a swing lands (at most half the swing).
_NARROWING = 0.2
#: Bisections of the boundary before Newton's method takes over (a 3 deg bracket to 0.012 deg), and in all.
_COARSE, _BISECTIONS = 8, 42


def ik_candidates(model: SpiderModel, backend: Backend, leg: int, p_body: Array, betas: Array,
                  n_body: Array) -> tuple[Array, NDArray[np.bool_]]:
    """Every free-flight IK candidate of ``leg`` for body-frame foot targets ``p_body (n, 3)`` [m] at approach angles
    ``betas (n,)`` [rad] to normals ``n_body (n, 3)``: ``q (n, 8, 4)`` (item, candidate ``4 pitch + branch``) and
    ``ok (n, 8)`` (the pitch exists, the target is reached, the joints are inside the limits)."""
    phi, reached = backend.pitch(leg, p_body, betas, n_body)
    q = np.empty((len(p_body), 8, 4))
    ok = np.empty((len(p_body), 8), dtype=bool)
    for pitch in range(2):
        qp, valid = backend.leg_ik(leg, p_body, phi[:, pitch])
        q[:, 4 * pitch : 4 * pitch + 4] = qp
        ok[:, 4 * pitch : 4 * pitch + 4] = valid & model.within_limits(qp, checked=False) & reached[:, None]
    return q, ok


def soft_excess(g: Array, band) -> tuple[Array, Array, Array]:
    """A C^2 soft maximum ``f(g) >= max(0, g)`` of half-width ``band`` (> 0, scalar or per item) and its first two
    derivatives in ``g``: 0 below ``-band``, ``g`` above ``band``, between them ``2 band (s^3 - s^4 / 2)``,
    ``s = (g + band) / (2 band)`` (whose slope is the cubic smoothstep of ``s``)."""
    g = np.asarray(g, dtype=float)
    s = np.clip((g + band) / (2.0 * band), 0.0, 1.0)
    f = np.where(s >= 1.0, g, 2.0 * band * (s**3 - 0.5 * s**4))
    return f, 3.0 * s**2 - 2.0 * s**3, (6.0 * s - 6.0 * s**2) / (2.0 * band)


def swing_band(g: Array, t: Array, acceleration: float) -> float:
    """A swing's half-width [rad]: the soft maximum's largest curvature (``0.75 / band``) at the boundary's fastest
    relative speed ``|dg/dt|`` (finite differences of ``g (m,)`` at times ``t (m,)``, where the boundary is within
    :data:`SEARCH`) within :data:`_SHARE` of ``acceleration`` [rad/s^2]; between the narrowest and :data:`SEARCH`."""
    near = np.isfinite(g) & (g > -SEARCH)
    both = near[1:] & near[:-1]
    speed = np.abs(np.diff(g) / np.diff(t))[both].max() if both.any() else 0.0
    return float(np.clip(0.75 * speed**2 / (_SHARE * acceleration), np.radians(0.25), SEARCH))


def landing_blend(t: Array, start: Array, end: Array) -> Array:
    """The weight ``w`` at times ``t`` of the landing correction of swings from ``start`` to landing at ``end`` [s]: 0
    until the last :data:`_NARROWING` s (at most half the swing), then the quintic smoothstep to 1 at the landing."""
    tau = np.minimum(_NARROWING, 0.5 * (end - start))
    s = np.clip((t - (end - tau)) / tau, 0.0, 1.0)
    return s**3 * (10.0 - 15.0 * s + 6.0 * s**2)


def offsets(model: SpiderModel, backend: Backend, leg: int, p_body: Array, betas: Array, n_body: Array, sign: Array,
            law: Array, t: Array) -> Array:
    """The change ``(n,)`` [rad] of the planned angles ``betas`` at times ``t`` that makes them reachable, by each
    swing's ``law (n, 4)`` (half-width [rad], start and landing time [s], landing correction [rad]): ``sign (f(g,
    band) - w(t) c)`` (see the module docstring), NaN where the boundary is not within 40 deg along ``sign``."""
    sign = np.asarray(sign, dtype=float)
    g = boundary_excess(model, backend, leg, p_body, betas, n_body, sign)
    return sign * (soft_excess(g, law[:, 0])[0] - landing_blend(t, law[:, 1], law[:, 2]) * law[:, 3])


def _reached(model, backend, leg, p_body, betas, n_body) -> NDArray[np.bool_]:
    """Whether any free-flight IK candidate reaches each item inside the limits."""
    return ik_candidates(model, backend, leg, p_body, betas, n_body)[1].any(axis=1)


def boundary_excess(model: SpiderModel, backend: Backend, leg: int, p_body: Array, betas: Array, n_body: Array,
                    sign: Array, *, kinds: bool = False):
    """``g (n,)`` [rad]: the signed distance along ``sign`` (+1 or -1 per item) from the planned angles ``betas`` to the
    boundary of the reachable ones (> 0: unreachable by ``g``; < 0: reached with ``-g`` to spare, searched to
    :data:`SEARCH`, ``-SEARCH`` beyond). NaN where no angle within 40 deg along ``sign`` is reached. With ``kinds``,
    also ``(n,)`` True where that boundary is the reach's (a stretched leg: singular), not a joint's limit."""
    n = len(betas)
    g = np.full(n, -SEARCH)
    reach = np.zeros(n, dtype=bool)
    ok = _reached(model, backend, leg, p_body, betas, n_body)
    near = np.zeros(n, dtype=bool)
    near[ok] = ~_reached(model, backend, leg, p_body[ok], betas[ok] - sign[ok] * SEARCH, n_body[ok])
    lo, hi = np.zeros(n), np.full(n, np.nan)
    hi[near] = -SEARCH  # reached within the search: the boundary behind, between 0 (reached) and -SEARCH (not)
    far = np.flatnonzero(~ok)  # not reached: the first magnitude of BETA_OFFSETS ahead that reaches, then between
    for d in np.unique(np.abs(BETA_OFFSETS)):
        if not len(far):
            break
        hit = _reached(model, backend, leg, p_body[far], betas[far] + sign[far] * d, n_body[far])
        hi[far[hit]] = d
        far = far[~hit]
    sel = np.flatnonzero(np.isfinite(hi))
    if len(sel):
        g[sel], reach[sel] = _boundary(model, backend, leg, p_body[sel], betas[sel], n_body[sel], sign[sel], lo[sel],
                                       hi[sel], ok[sel])
    g[~ok & ~np.isfinite(hi)] = np.nan
    return (g, reach) if kinds else g


def _boundary(model, backend, leg, p_body, betas, n_body, sign, a, b, ra) -> tuple[Array, NDArray[np.bool_]]:
    """The offsets along ``sign`` (from ``betas``) of the reachable boundary between ``a`` and ``b`` (``ra``: ``a`` is
    reached; larger offsets are): bisected eight times, then exact by Newton's method on the joint that leaves its
    limit there (:func:`~spidersym.gait.held_angle.pinned_beta`), the root checked (reached just past it, not just
    before); bisected to rounding elsewhere (a boundary no joint's limit makes, the reach's, or a root that fails the
    check: marked True)."""
    def bisect(a, b, ra, times, rows=slice(None)):  # (a keeps the side ra is on, b the other)
        for _ in range(times):
            m = 0.5 * (a + b)
            same = _reached(model, backend, leg, p_body[rows], betas[rows] + sign[rows] * m, n_body[rows]) == ra
            a, b = np.where(same, m, a), np.where(same, b, m)
        return a, b

    a, b = bisect(a, b, ra, _COARSE)
    r, u = np.where(ra, a, b), np.where(ra, b, a)  # the reached and the unreached offset
    qr, okr = ik_candidates(model, backend, leg, p_body, betas + sign * r, n_body)
    qu, oku = ik_candidates(model, backend, leg, p_body, betas + sign * u, n_body)
    rows = np.arange(len(r))
    cand = np.argmax(okr & ~oku, axis=1)
    q = qu[rows, cand]  # the candidate that leaves its limits, and by how much each joint is out
    out = np.nan_to_num(np.maximum(model.lower - q, q - model.upper), nan=-np.inf)
    joint = np.argmax(out, axis=1)
    limit = np.where(q[rows, joint] < model.lower[joint], model.lower[joint], model.upper[joint])
    g = np.full(len(r), np.nan)
    at = np.flatnonzero(out[rows, joint] > 0.0)  # (where a joint's limit is the boundary: Newton's method on it)
    if len(at):
        root = pinned_beta(backend, leg, p_body[at], n_body[at], (betas + sign * r)[at], cand[at], joint[at], limit[at])
        g[at] = sign[at] * (root - betas[at]) + 1e-12  # (on the reached side of the limit)
    lo, hi = np.minimum(r, u) - 1e-9, np.maximum(r, u) + 1e-9
    good = np.isfinite(g) & (g >= lo) & (g <= hi)
    if good.any():  # the boundary it is: reached just past it, not just before
        sel = np.flatnonzero(good)
        x = np.concatenate([g[sel] + 1e-9, g[sel] - 2e-9])
        both = np.concatenate([sel, sel])
        hit = _reached(model, backend, leg, p_body[both], betas[both] + sign[both] * x, n_body[both]).reshape(2, -1)
        good[sel] = hit[0] & ~hit[1]
    rest = np.flatnonzero(~good)
    if len(rest):
        a2, b2 = bisect(a[rest], b[rest], ra[rest], _BISECTIONS - _COARSE, rest)
        g[rest] = np.where(ra[rest], a2, b2)
    return g, ~good

"""Footholds: where each leg stands for each of its support intervals, on the surface and within reach.

The rule (:func:`stance_points`): from the surface point under the leg's hip, along its mount direction in the
surface's tangent plane there, as far as the stance radius puts it from the hip; on a plane with the body
parallel to it, simply ``stance_radius`` from the body centre along the mount direction. Where the rule's point
cannot be held through the support interval (near a terrain edge, on a thin pole), the nearest point of a
grid around it that can be is taken (:func:`settle`): a foothold is *held* when the leg reaches it at the body's
planned poses through its support interval, each at some approach angle of the support window, with
the metatarsus pitched out and the joints inside their limits (at five poses from touch-down to lift-off), and
where the leg lifts off it again, along the detach ramp and its hold until lift-off too. Where a foothold
cannot be reached, :func:`advice` says which one change of the body height, the stride or the stance radius
(each a ``simulate`` option) would reach it.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from ..backends import Backend
from ..model import SpiderModel
from ..surfaces import Surface, contact_rotation

__all__ = ["GRIDS", "stance_points", "reaches", "reachable", "settle", "touchdown", "advice", "gentler"]

Array = NDArray[np.float64]


#: Candidates scored at a time, nearest first (the search stops a chunk after the first held one).
CHUNK = 96


def _grid(step: float, rings: int, depth: float) -> Array:
    """Offsets ``(m, 3)`` [m] in a local frame (x, y tangent, z along the normal): a square of ``2 rings + 1`` steps
    a side, at the surface and ``depth`` off it either way; the centre first, then by distance."""
    r = np.arange(-rings, rings + 1) * step
    grid = np.array([(u, v, w) for w in (0.0, -depth, depth) for u in r for v in r])
    return grid[np.argsort(np.linalg.norm(grid, axis=1), kind="stable")]


#: The offsets tried around the rule's point, nearest first, each put on the surface (its nearest point: on a
#: plane, a square grid; at an edge or on a curved surface, points of the faces around): squares of 1 cm steps up
#: to 8 cm either way, then of 2 cm steps up to 16 cm, in the tangent plane and 4 cm off it either way.
GRIDS = (_grid(0.01, 8, 0.04), _grid(0.02, 8, 0.04))


def _candidates(surface: Surface, point: Array, grid: Array) -> Array:
    """The grid around ``point`` (in its tangent frame) on the surface, without repeats, nearest first."""
    R = contact_rotation(surface.normal_at(point))
    cand = np.unique(np.round(surface.nearest(point + grid @ R.T), 12), axis=0)
    return cand[np.argsort(np.linalg.norm(cand - point, axis=1), kind="stable")]


def stance_points(model: SpiderModel, surface: Surface, radius: float, leg: int, T: Array) -> Array:
    """The rule's footholds ``(t, 3)`` [m] of ``leg`` for body poses ``T (t, 4, 4)``."""
    a = model.mount_angles_array[leg]
    direction = np.array([math.cos(a), math.sin(a), 0.0])
    R, p = T[:, :3, :3], T[:, :3, 3]
    hip = p + model.len_hip * (R @ direction)
    n = surface.normal_at(hip)
    u = R @ direction
    u -= np.einsum("ij,ij->i", u, n)[:, None] * n
    u /= np.linalg.norm(u, axis=1)[:, None]
    return surface.nearest(surface.nearest(hip) + (radius - model.len_hip) * u)


def reaches(model: SpiderModel, backend: Backend, leg: int, bodies: Array, points: Array, betas: Array,
            surface: Surface) -> NDArray[np.bool_]:
    """``(M,)``: whether ``leg`` reaches each of ``points (M, 3)`` from bodies ``(M, 4, 4)`` at the approach angle
    ``betas (M,)`` [rad] to the surface there, pitched out, on some branch inside its joint limits."""
    R, p = bodies[:, :3, :3], bodies[:, :3, 3]
    p_body = np.einsum("kji,kj->ki", R, points - p)
    n_body = np.einsum("kji,kj->ki", R, surface.normal_at(points))
    phi, exists = backend.pitch(leg, p_body, betas, n_body)
    q, valid = backend.leg_ik(leg, p_body, phi[:, 0])
    return exists & (valid & model.within_limits(q, checked=False)).any(axis=-1)


def reachable(model: SpiderModel, backend: Backend, leg: int, bodies: Array, points: Array, betas: Array,
              surface: Surface) -> NDArray[np.bool_]:
    """``(M, B)``: :func:`reaches` at every angle of ``betas (B,)`` [rad]."""
    m, b = len(points), len(betas)
    return reaches(model, backend, leg, np.repeat(bodies, b, axis=0), np.repeat(points, b, axis=0), np.tile(betas, m),
                   surface).reshape(m, b)


def settle(model: SpiderModel, backend: Backend, surface: Surface, leg: int, rule: Array, support: Array,
           betas: Array, detach: Array | None, ramp: Array, drag: float = 0.0, centres: Array | None = None,
           attach: Array | None = None) -> Array:
    """Footholds ``(k, 3)``: each rule point ``rule (k, 3)`` where it is *held*, else a held point of :data:`GRIDS`
    around it (on the surface): of the candidates nearest it (in chunks of :data:`CHUNK`, to one chunk past the
    first held one), the one reached by the most pairs of pose and angle (the nearest among equals); else the rule
    point (the plan then says why).

    Held: reached at every body pose of ``support (k, c, 4, 4)`` at some angle of ``betas`` [rad] and at every pose
    of ``detach (k, d, 4, 4)`` (the detach after it; ``None`` rows of NaN: none) at the ramp's angle ``ramp (d,)``
    (the detach turns the metatarsus past the lift-off angle with the foot on its point), and where the foot comes down ``drag``
    [m] further out from the body's centre ``centres (k, 3)`` (NaN rows: it does not come down), at the poses
    ``attach (k, 3, 4, 4)`` of its attachment (touch-down, end of the preload, middle of the drag) its touch-down
    point :func:`touchdown` (twice) and the middle of the slide onto the foothold."""
    out = rule.copy()
    for i in range(len(rule)):
        det = None if detach is None or np.isnan(detach[i]).any() else detach[i]
        down = None if drag == 0.0 or centres is None or np.isnan(centres[i]).any() else (drag, centres[i], attach[i])
        if _score(model, backend, surface, leg, rule[i : i + 1], support[i], betas, det, ramp, down)[0] > 0:
            continue
        for grid in GRIDS:
            cand = _candidates(surface, rule[i], grid)
            found = None
            for start in range(0, len(cand), CHUNK):  # nearest first; a chunk past the first held point, then stop
                score = _score(model, backend, surface, leg, cand[start : start + CHUNK], support[i], betas, det, ramp, down)
                found = score if found is None else np.concatenate([found, score])
                if (found > 0).any() and start >= int(np.argmax(found > 0)) // CHUNK * CHUNK + CHUNK:
                    break
            if found is not None and found.max() > 0:
                near = np.linalg.norm(cand[: len(found)] - rule[i], axis=1)
                out[i] = cand[np.lexsort((near, -found))[0]]
                break
    return out


def touchdown(surface: Surface, foothold: Array, drag: float, centre: Array) -> Array:
    """Where a foot first touches the surface before sliding ``drag`` [m] onto ``foothold (..., 3)``: ``drag``
    further out from the body's ``centre (..., 3)`` in the tangent plane at the foothold, on the surface."""
    n = surface.normal_at(foothold)
    out = foothold - centre
    out -= np.einsum("...j,...j->...", out, n)[..., None] * n
    unit = out / np.maximum(np.linalg.norm(out, axis=-1), 1e-12)[..., None]
    return surface.nearest(foothold + drag * unit)


def _score(model, backend, surface, leg, cand: Array, support: Array, betas: Array, detach: Array | None,
           ramp: Array, down: tuple[float, Array, Array] | None = None) -> Array:
    """How many pairs (pose of ``support (c, 4, 4)``, angle of ``betas``) reach each candidate ``(s, 3)``, 0 where
    it is not held (see :func:`settle`)."""
    s, c = len(cand), len(support)
    pts = np.repeat(cand[:, None, :], c, axis=1).reshape(-1, 3)
    bodies = np.repeat(support[None], s, axis=0).reshape(-1, 4, 4)
    ok = np.zeros((s * c, len(betas)), dtype=bool)
    ok[:, :1] = reachable(model, backend, leg, bodies, pts, betas[:1], surface)
    rest = np.flatnonzero(~ok[:, 0])  # the usual angle first, the others where it fails
    if len(rest):
        ok[rest, 1:] = reachable(model, backend, leg, bodies[rest], pts[rest], betas[1:], surface)
    ok = ok.reshape(s, c, len(betas))
    held = ok.any(axis=2).all(axis=1)
    if detach is not None and held.any():
        d = len(detach)
        idx = np.flatnonzero(held)
        at = reaches(model, backend, leg, np.tile(detach, (len(idx), 1, 1)), np.repeat(cand[idx], d, axis=0),
                     np.tile(ramp, len(idx)), surface).reshape(len(idx), d)
        held[idx] = at.all(axis=1)
    if down is not None and held.any():
        idx = np.flatnonzero(held)
        first = touchdown(surface, cand[idx], down[0], np.broadcast_to(down[1], (len(idx), 3)))
        pts = np.stack([first, first, surface.nearest(0.5 * (first + cand[idx]))], axis=1).reshape(-1, 3)
        poses = np.tile(down[2], (len(idx), 1, 1))
        held[idx] = reachable(model, backend, leg, poses, pts, betas, surface).any(axis=1).reshape(len(idx), 3).all(axis=1)
    return np.where(held, ok.sum(axis=(1, 2)), 0)


#: The body heights [m], stride fractions and stance radii [m] :func:`advice` tries.
_HEIGHTS = np.arange(0.005, 0.2001, 0.001)
_STRIDES = np.linspace(0.0, 1.0, 51)[:-1]
_RADII = np.arange(0.05, 0.3001, 0.0025)


def advice(model: SpiderModel, backend: Backend, surface: Surface, feet: list[tuple[int, Array, Array]], betas: Array, *,
           height: float, stride: float, radius: float) -> str:
    """Which one change would let every ``(leg, body (4, 4), point (3,))`` of ``feet`` reach its foothold [m] from
    its body pose (at some angle of ``betas``): the body ``height`` [m] over the surface (moved along the normal
    there), the ``stride`` [m] (each foothold's offset from the stance rule's point under its body scaled with
    it), the stance ``radius`` [m] (the rule's points moved, the offsets kept); in the ``simulate`` options'
    words, the nominal height named (a walk's other steps go best near it)."""
    heights = np.ones(len(_HEIGHTS), dtype=bool)
    strides = np.ones(len(_STRIDES), dtype=bool)
    radii = np.ones(len(_RADII), dtype=bool)
    for leg, body, point in feet:
        rule = stance_points(model, surface, radius, leg, body[None])[0]
        offset = point - rule

        def ok(bodies: Array, points: Array, leg: int = leg) -> NDArray[np.bool_]:
            return reachable(model, backend, leg, bodies, points, betas, surface).any(axis=1)

        lifted = np.repeat(body[None], len(_HEIGHTS), axis=0)
        lifted[:, :3, 3] += (_HEIGHTS - height)[:, None] * surface.normal_at(point)
        heights &= ok(lifted, np.repeat(point[None], len(_HEIGHTS), axis=0))
        strides &= ok(np.repeat(body[None], len(_STRIDES), axis=0), rule + _STRIDES[:, None] * offset)
        moved = np.array([stance_points(model, surface, r, leg, body[None])[0] for r in _RADII]) + offset
        radii &= ok(np.repeat(body[None], len(_RADII), axis=0), moved)
    tips = []
    h, s, r = _HEIGHTS[heights], _STRIDES[strides] * stride, _RADII[radii]
    if len(h):
        tips.append(f"--height {h.min():.3g}..{h.max():.3g} m (now {height:.3g} m; the nominal {model.nominal_height:.3g} m)")
    if stride > 0 and len(s):
        tips.append(f"--stride at most about {s.max():.3g} m (now {stride:.3g} m)")
    if len(r):
        tips.append(f"--stance-radius {r.min():.3g}..{r.max():.3g} m (now {radius:.4g} m)")
    which = "this foothold is" if len(feet) == 1 else "these footholds are"
    if not tips:
        return (f"no one change of --height, --stride or --stance-radius reaches {which[:-3]} (the legs are too short "
                "for this surface here)")
    return f"{which} reached with " + ", or ".join(tips)


def gentler(stride: float, height: float, nominal_height: float) -> str:
    """The ``simulate`` options that make a walk's steps easier on its legs: a smaller stride [m], and a body
    height [m] nearer the nominal one where it is off it by more than a millimetre."""
    tip = f"try a smaller --stride (now {stride:.3g} m)"
    if abs(height - nominal_height) > 1e-3:
        tip += f" or a --height nearer the nominal {nominal_height:.3g} m (now {height:.3g} m)"
    return tip

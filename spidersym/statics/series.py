"""The statics of many poses at once: a gait's every tick.

:meth:`ContactForceSolver.solve_series <spidersym.statics.ContactForceSolver.solve_series>` takes the ticks' body
poses, joints, supporting feet, contact points and normals, and answers for all of them with a few batched
calls. On the C backend (exact solver) all the ticks of one set of supporting feet, in time order, are one call of its fused
statics (``spidersym_statics_batch``: each tick's kinematics, QP, warm-started solve, gauges and torques in C).
Elsewhere: the kinematics and gravity of every leg over every tick, the contact frames in one kernel call, one QP
per tick built for all ticks of one set of supporting feet at once (:func:`~spidersym.statics.qp.contact_qps`), each
solved by the backend's exact solver warm-started from the tick before. Frames, units and signs are those of
:mod:`spidersym.statics.forces`; each tick's figures equal :meth:`ContactForceSolver.solve`'s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from ..defaults import TIE
from ..surfaces import contact_rotation
from .pad import capacities_of, pads_for
from .qp import contact_qps, pyramid_gauge

if TYPE_CHECKING:
    from .forces import ContactForceSolver

__all__ = ["StaticsSeries", "solve_series", "feet_figures", "limit_name", "tol"]

Array = NDArray[np.float64]


@dataclass(frozen=True)
class StaticsSeries:
    """The statics of T poses (n legs); each field as in :class:`~spidersym.statics.ContactForces`, one row per
    pose: ``forces (T, n, 3)`` world [N], ``normal``, ``shear``, ``utilisation`` ``(T, n)``, ``load_factor (T,)``,
    ``binding`` (T,) ``(leg name, limit)`` or ``None``, ``balanced (T,)``, ``com (T, 3)`` world [m],
    ``contact_torques`` and ``torques`` ``(T, n, 4)`` [N m]."""

    forces: Array
    normal: Array
    shear: Array
    utilisation: Array
    load_factor: Array
    binding: list
    balanced: NDArray[np.bool_]
    com: Array
    contact_torques: Array
    torques: Array


def feet_figures(f: Array, frames: Array, pull: Array, shear: Array, mu: Array, balanced: NDArray[np.bool_], W: float,
                 facets: int) -> tuple[Array, Array, Array, Array, NDArray[np.intp]]:
    """For stance forces ``f (m, g, 3)`` [N] in frames ``(m, g, 3, 3)``: normal components and shear magnitudes
    ``(m, g)`` [N], utilisations ``(m, g)`` (inf where unbalanced), load factors ``(m,)`` and each pose's binding
    foot ``(m,)`` (its stance index, the first within :data:`~spidersym.defaults.TIE` of the largest utilisation;
    -1 where nothing binds)."""
    n = frames[..., 2]
    N = np.einsum("mij,mij->mi", f, n)
    shear_mag = np.linalg.norm(f - N[..., None] * n, axis=-1)
    rounding = tol(W, f)
    gauge = np.where(balanced[:, None], pyramid_gauge(f, frames, pull, shear, mu, facets, rounding[:, None]), np.inf)
    largest = gauge.max(axis=1)
    with np.errstate(divide="ignore"):
        load = np.where(~balanced, 0.0, np.where(largest <= 1e-12, math.inf, 1.0 / largest))
    first = np.argmax(gauge >= largest[:, None] * (1.0 - TIE), axis=1)  # (feet tied to rounding: the first names it)
    binding = np.where(balanced & (largest > 1e-12), first, -1)
    return N, shear_mag, gauge, load, binding


def limit_name(N: float, T: float, pull: float, shear: float, mu: float, s: float, tol: float = 0.0) -> str:
    """Which limit binds a foot at utilisation ``s``: the pull-off where ``-N / pull`` attains it, else the shear cone,
    named by what carries most of its tangential force: the pad's shear (``s * shear``) or friction (``mu * N``);
    the pull-off within :data:`~spidersym.defaults.TIE` of ``s`` ties, and names it. A zero pull-off exceeded by no
    more than ``tol`` [N] (rounding) is met."""
    pull_term = -N / pull if pull > 0 and N < 0 else (math.inf if N < -tol else 0.0)
    if pull_term >= s * (1.0 - TIE):
        return "pull_off"
    return "shear" if s * shear >= mu * max(N, 0.0) else "friction"


def tol(W: float, f: Array) -> Array:
    """The solver's rounding of a zero capacity [N] for forces ``f (..., g, 3)`` of a robot of weight ``W`` [N]: one
    figure per leading index."""
    return 1e-9 * np.maximum(W, np.abs(f).max(axis=(-2, -1), initial=0.0))


def solve_series(solver: ContactForceSolver, T: Array, Q: Array, contact: NDArray[np.bool_], points: Array,
                 normals: Array) -> StaticsSeries:
    """The statics of every pose: body poses ``T (m, 4, 4)``, joints ``Q (m, n, 4)``, the supporting feet
    ``contact (m, n)``, their contact points and outward normals ``(m, n, 3)`` (world; rows of swing legs
    unused). A pose with fewer than three supporting feet has no forces and a load factor of 0."""
    if solver.fused:
        return _fused_series(solver, T, Q, contact, points, normals)
    model, backend = solver.model, solver.backend
    m, n = contact.shape
    R, p = T[:, :3, :3], T[:, :3, 3]
    J, tau_g, com_body = backend.robots_statics(Q, np.einsum("mji,j->mi", R, solver.gravity))
    com = np.einsum("mij,mj->mi", R, com_body) + p
    forces = np.zeros((m, n, 3))
    normal, shear_mag, util = np.zeros((m, n)), np.zeros((m, n)), np.zeros((m, n))
    load, balanced, binding = np.zeros(m), np.zeros(m, dtype=bool), [None] * m
    frames = np.zeros((m, n, 3, 3))
    frames[contact] = contact_rotation(normals[contact])
    weight = solver.mass * solver.gravity
    sets, which = np.unique(contact, axis=0, return_inverse=True)
    for s, legs_mask in enumerate(sets):
        legs = np.flatnonzero(legs_mask).astype(np.intc)
        rows = np.flatnonzero(which.reshape(-1) == s)
        if len(legs) < 3:
            continue
        pads = pads_for(model, legs, solver.pad)
        pull, shear, mu = _capacities(solver, pads, legs, Q[rows], R[rows], normals[rows][:, legs])
        fr = frames[rows][:, legs]
        C, b, W, _ = contact_qps(points[rows][:, legs], fr, pull, shear, mu, com[rows], weight, solver.facets)
        d = np.zeros(C.shape[2])
        d[-1] = -1.0 / solver.eps
        x, ok = np.full((len(rows), C.shape[2]), np.nan), np.zeros(len(rows), dtype=bool)
        warm = solver.warm_start(tuple(legs.tolist()))
        for j in range(len(rows)):  # each tick warm-started from the one before
            xj, warm[:], _ = backend.qp_identity_warm(C[j], b[j], d, 6, warm)
            if xj is not None:
                x[j], ok[j] = xj, True
        f = np.where(ok[:, None, None], W * np.nan_to_num(x[:, :-1]).reshape(len(rows), len(legs), 3), 0.0)
        N, sh, gauge, lf, bind = feet_figures(f, fr, pull, shear, mu, ok, W, solver.facets)
        rounding = tol(W, f)
        forces[rows[:, None], legs] = f
        normal[rows[:, None], legs], shear_mag[rows[:, None], legs], util[rows[:, None], legs] = N, sh, gauge
        load[rows], balanced[rows] = lf, ok
        for j, (r, i) in enumerate(zip(rows.tolist(), bind.tolist())):
            if i >= 0:
                limit = limit_name(N[j, i], sh[j, i], pull[j, i], shear[j, i], mu[j, i], float(gauge[j, i]), float(rounding[j]))
                binding[r] = (model.leg_names[int(legs[i])], limit)
    contact_tau = np.einsum("mkij,mki->mkj", J, np.einsum("mkj,mji->mki", forces, R))  # J_body^T R^T f
    return StaticsSeries(forces, normal, shear_mag, util, load, binding, balanced, com, contact_tau, -(contact_tau + tau_g))


def _fused_series(solver: ContactForceSolver, T: Array, Q: Array, contact: NDArray[np.bool_], points: Array,
                  normals: Array) -> StaticsSeries:
    """:func:`solve_series` on the C backend: one call of its fused statics for all the ticks (in time order) of one set of
    supporting feet, each tick warm-started from the one before; ticks of fewer than three feet carry only the legs'
    weight."""
    from ..backends.c.statics import out_size, unpack

    model, backend = solver.model, solver.backend
    m, n = contact.shape
    out = np.zeros((m, out_size(n)))
    balanced, binding = np.zeros(m, dtype=bool), [None] * m
    sets, which = np.unique(contact, axis=0, return_inverse=True)
    light = np.zeros(m, dtype=bool)
    for s, legs_mask in enumerate(sets):
        legs = np.flatnonzero(legs_mask).astype(np.intc)
        rows = np.flatnonzero(which.reshape(-1) == s)
        if len(legs) < 3:
            light[rows] = True
            continue
        pads = pads_for(model, legs, solver.pad)
        n_legs = normals[rows][:, legs]
        caps = np.stack(_capacities(solver, pads, legs, Q[rows], T[rows, :3, :3], n_legs), axis=-1)
        fr = contact_rotation(n_legs)
        out[rows], balanced[rows] = backend.statics_batch(T[rows], Q[rows], legs, points[rows][:, legs], fr, caps,
                                                          solver.gravity, solver.mass, solver.facets, solver.eps,
                                                          solver.warm_start(tuple(legs.tolist())))
        u = unpack(out[rows], n)
        for j, (r, i) in enumerate(zip(rows.tolist(), out[rows, 1].astype(int).tolist())):
            if i >= 0:
                k = int(legs[i])
                binding[r] = (model.leg_names[k], limit_name(u["normal"][j, k], u["shear"][j, k], caps[j, i, 0], caps[j, i, 1],
                                                            caps[j, i, 2], float(u["utilisation"][j, k]), float(u["tol"][j])))
    u = unpack(out, n)
    if light.any():  # (no forces: the motors hold the legs' weight alone)
        R = T[light, :3, :3]
        _, tau_g, com_body = backend.robots_statics(Q[light], np.einsum("mji,j->mi", R, solver.gravity))
        u["com"][light] = np.einsum("mij,mj->mi", R, com_body) + T[light, :3, 3]
        u["torques"][light] = -tau_g
    return StaticsSeries(u["forces"], u["normal"], u["shear"], u["utilisation"], u["load_factor"], binding, balanced, u["com"],
                         u["contact_torques"], u["torques"])


def _capacities(solver, pads, legs, Q, R, normals) -> tuple[Array, Array, Array]:
    """Each pose's pad capacities ``(m, g)``: pull-off, shear [N], friction (the approach angles only where a pad has
    the factor)."""
    beta = np.zeros((len(Q), len(pads)))
    for i, (k, pad) in enumerate(zip(legs.tolist(), pads)):
        if pad.approach_factor:
            beta[:, i] = solver.backend.leg_approach(k, Q[:, k], np.einsum("mji,mj->mi", R, normals[:, i]))[0]
    return capacities_of(pads, beta)

"""The statics of many poses at once: a gait's every tick.

:meth:`ContactForceSolver.solve_series <spidersym.statics.ContactForceSolver.solve_series>` takes the ticks' body
poses, joints, supporting feet, contact points and normals, and answers for all of them: the kinematics and gravity of
every leg over every tick in one backend call, then, for each set of supporting feet, the statics of its ticks in time
order (:func:`~spidersym.statics.pipeline.solve_set`, each tick warm-started from the one before). Frames, units and
signs are those of :mod:`spidersym.statics.forces`; each tick's figures equal :meth:`ContactForceSolver.solve`'s.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from ..surfaces import contact_rotation
from .inertia import InertialLoads
from .pad import DirectionalPad, Pad, pads_for
from .pad_rows import PadRows
from .pipeline import solve_set
from .program import ProgramBuilder

if TYPE_CHECKING:
    from .forces import ContactForceSolver

__all__ = ["StaticsSeries", "solve_series", "solve_one", "pose_free_rows"]

Array = NDArray[np.float64]


@dataclass(frozen=True)
class StaticsSeries:
    """The statics of T poses (n legs); each field as in :class:`~spidersym.statics.ContactForces`, one row per
    pose: ``forces (T, n, 3)`` world [N], ``normal``, ``shear``, ``utilisation`` ``(T, n)``, ``load_factor (T,)``,
    ``binding`` (T,) ``(leg name, limit)`` or ``None`` (limit a pad's ``"pull_off"``, ``"shear"``, ``"friction"`` or a
    motor's joint ``"theta1"`` … ``"theta4"``), ``balanced (T,)``, ``com (T, 3)`` world [m], ``contact_torques`` and
    ``torques`` ``(T, n, 4)`` [N m], ``torque_utilisation (T, n, 4)``; ``limits`` and ``distribution`` as solved."""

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
    torque_utilisation: Array
    limits: tuple[str, ...]
    distribution: str


def hips_world(model, T: Array) -> Array:
    """Every hip's position ``(m, n, 3)`` [m, world] at body poses ``T (m, 4, 4)``."""
    a = np.asarray(model.mount_angles, dtype=np.float64)
    hips = model.len_hip * np.stack([np.cos(a), np.sin(a), np.zeros_like(a)], axis=1)
    return np.einsum("mij,kj->mki", T[:, :3, :3], hips) + T[:, None, :3, 3]


def solve_series(solver: ContactForceSolver, T: Array, Q: Array, contact: NDArray[np.bool_], points: Array,
                 normals: Array, frames: Array | None = None, inertia: InertialLoads | None = None) -> StaticsSeries:
    """The statics of every pose: body poses ``T (m, 4, 4)``, joints ``Q (m, n, 4)``, the supporting feet
    ``contact (m, n)``, their contact points and outward normals ``(m, n, 3)`` (world; rows of swing legs unused), and
    optionally their contact frames ``(m, n, 3, 3)`` (default :func:`~spidersym.surfaces.contact_rotation`). A pose
    with fewer than three supporting feet has no forces, a load factor of 0, and motors holding the legs' weight.
    With a motion's ``inertia`` (:class:`~spidersym.statics.inertia.InertialLoads`, one row per pose) the loads are
    gravity and the inertial forces, and the load factor the dynamic one."""
    model, backend = solver.model, solver.backend
    m, n = contact.shape
    R, p = T[:, :3, :3], T[:, :3, 3]
    Jb, tau_g, com_body = backend.robots_statics(Q, np.einsum("mji,j->mi", R, solver.gravity))
    J = np.matmul(R[:, None], Jb)  # world-frame foot Jacobians (m, n, 3, 4)
    com = np.einsum("mij,mj->mi", R, com_body) + p
    weight = solver.mass * solver.gravity
    force = moment = None  # (the loads beside the weight: a motion's)
    if inertia is not None:
        tau_g = tau_g + inertia.joint_torques
        force, moment = weight + inertia.force, inertia.about(com)
    forces, util = np.zeros((m, n, 3)), np.zeros((m, n))
    torques, motor = -tau_g, np.abs(tau_g) / solver.torque_limits
    load, balanced, binding = np.zeros(m), np.zeros(m, dtype=bool), [None] * m
    if frames is None:
        frames = np.zeros((m, n, 3, 3))
        frames[contact] = contact_rotation(normals[contact])
    hips = None  # (every hip, world: only where a pad is directed by its leg)
    for legs, rows in _support_sets(contact):
        if len(legs) < 3:
            continue
        pads = pads_for(model, legs, solver.pad)
        fr = frames[rows][:, legs]
        beta = _approach(solver, pads, legs, Q[rows], R[rows], normals[rows][:, legs])
        distal = None
        if any(isinstance(p, DirectionalPad) and p.direction is None for p in pads):
            hips = hips_world(model, T) if hips is None else hips
            distal = points[rows][:, legs] - hips[rows][:, legs]
        rows_of = PadRows.of(pads, fr, beta, distal, solver.cone, solver.facets)
        res = solve_set(solver, solver.seam, legs, rows_of, J[rows[:, None], legs], tau_g[rows], com[rows], points[rows][:, legs],
                        weight, solver.torque_limits, solver.stiffness, solver.warm_start(tuple(legs.tolist())),
                        None if force is None else force[rows], None if moment is None else moment[rows])
        forces[rows[:, None], legs] = res.forces
        util[rows[:, None], legs] = res.utilisation
        torques[rows], motor[rows], load[rows], balanced[rows] = res.torques, res.torque_utilisation, res.load_factor, res.ok
        for r, name in zip(rows.tolist(), res.binding):
            binding[r] = name
    normal = np.einsum("mkj,mkj->mk", forces, normals)
    shear = np.linalg.norm(forces - normal[..., None] * normals, axis=-1)
    normal[~contact], shear[~contact] = 0.0, 0.0
    contact_tau = -(torques + tau_g)
    return StaticsSeries(forces, normal, shear, util, load, binding, balanced, com, contact_tau, torques, motor,
                         solver.limits, solver.distribution)


def solve_one(solver: ContactForceSolver, T: Array, Q: Array, legs: NDArray[np.intc], points: Array, normals: Array,
              rows: PadRows, Jb: Array | None = None, builder: ProgramBuilder | None = None) -> StaticsSeries:
    """One pose's statics (a :class:`StaticsSeries` of one row) on a stance prepared once: stance legs ``legs (g,)``
    at ``points (g, 3)`` with outward ``normals (g, 3)`` (world) and their pad rows, pose-independent (no approach
    factor, no leg-directed pad); the kinematics in two backend calls (``Jb (n, 3, 4)``: the body-frame foot
    Jacobians where the caller has them; ``builder``: the program's builder kept with the rows). The same figures as
    :func:`solve_series`."""
    backend, n = solver.backend, solver.model.n_legs
    R = T[:3, :3]
    if Jb is None:
        Jb = backend.robot_kinematics(Q)[1]
    tau_g, com_body = backend.robot_gravity(Q, R.T @ solver.gravity)
    J = np.matmul(R, Jb[legs])[None]  # the stance legs' world-frame foot Jacobians (1, g, 3, 4)
    com = R @ com_body + T[:3, 3]
    res = solve_set(solver, solver.seam, legs, rows, J, tau_g[None], com[None], points[None], solver.weight,
                    solver.torque_limits, solver.stiffness, solver.warm_start(legs), builder=builder)
    forces, util, normal, shear = np.zeros((1, n, 3)), np.zeros((1, n)), np.zeros((1, n)), np.zeros((1, n))
    f = res.forces[0]
    forces[0, legs], util[0, legs] = f, res.utilisation[0]
    nf = np.einsum("kj,kj->k", f, normals)
    normal[0, legs] = nf
    shear[0, legs] = np.linalg.norm(f - nf[:, None] * normals, axis=-1)
    return StaticsSeries(forces, normal, shear, util, res.load_factor, res.binding, res.ok, com[None],
                         -(res.torques + tau_g[None]), res.torques, res.torque_utilisation, solver.limits,
                         solver.distribution)


def _support_sets(contact: NDArray[np.bool_]) -> list[tuple[NDArray[np.intc], NDArray[np.intp]]]:
    """Each distinct set of supporting legs of ``contact (m, n)``: its legs (indices, ascending) and its poses (in
    time order), sets in the order of their legs' bit patterns."""
    m, n = contact.shape
    if m == 0:
        return []
    keys = contact.astype(np.int64) @ (np.int64(1) << np.arange(n, dtype=np.int64))  # (n <= MAX_LEGS = 32 bits)
    order = np.argsort(keys, kind="stable")
    bounds = np.flatnonzero(np.diff(keys[order])) + 1
    return [(np.flatnonzero(contact[rows[0]]).astype(np.intc), rows) for rows in np.split(order, bounds)]


def pose_free_rows(solver: ContactForceSolver, legs: NDArray[np.intc], frames: Array) -> PadRows | None:
    """The pad rows of stance legs ``legs`` in contact ``frames (g, 3, 3)`` where they do not depend on the pose (no
    approach factor, no pad directed by its leg), else ``None``."""
    pads = pads_for(solver.model, legs, solver.pad)
    if any(getattr(p, "approach_factor", False) or (not isinstance(p, Pad) and p.direction is None) for p in pads):
        return None
    return PadRows.of(pads, frames[None], None, None, solver.cone, solver.facets)


def _approach(solver, pads, legs, Q, R, normals) -> Array | None:
    """Each pose's approach angles ``(m, g)`` [rad] where a pad scales with them (else ``None``)."""
    if not any(getattr(p, "approach_factor", False) for p in pads):
        return None
    beta = np.zeros((len(Q), len(pads)))
    for i, (k, pad) in enumerate(zip(legs.tolist(), pads)):
        if getattr(pad, "approach_factor", False):
            beta[:, i] = solver.backend.leg_approach(k, Q[:, k], np.einsum("mji,mj->mi", R, normals[:, i]))[0]
    return beta

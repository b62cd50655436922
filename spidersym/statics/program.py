"""The statics as one program, built once for every path (one pose, pose after pose, a gait's every tick; C or NumPy).

Forces in units of the robot's weight ``W = M |g|`` (``phi_i = f_i / W``, world frame), moment arms in units of
``L`` (the farthest foot from the centre of mass ``c``), and ``s = 1 / lambda`` the largest utilisation of the limits
that count (``lambda``: the load factor, the largest multiple of gravity the robot holds):

    minimise    s + (eps / 2) (|phi|^2 + s^2)
    subject to  sum_i phi_i = -F / W,  sum_i ((p_i - c) / L) x phi_i = -M_c / (W L)   (the loads balanced)
                each stance foot's force in s x its pad's set                 (the pads: :mod:`.pad`'s rows)
                |tau_g,k / W + J_k^T phi_k| <= s tau_max,k / W  (each joint)   (the motors, ``"motors"`` in the limits;
                                                                               swing legs: |tau_g,k| <= s tau_max,k)
                s >= 0

The loads are the weight ``F = M g`` (no moment about ``c``) or, for a motion, the weight plus the inertial
force and its moment ``M_c`` about ``c`` (:mod:`.inertia`, ``tau_g`` then the generalised force of both). Every limit
scales with the load: the pads' capacities, the motors' torque and the gravity on the body and the legs'
links alike (the program is homogeneous in ``(phi, s)``), so ``1 / s`` is the load factor. The rows are returned as
``C x >= b`` (the first six equalities), each of unit length, for the backend's exact dual active-set solver
(:attr:`~spidersym.backends.accelerators.Accelerators.qp_identity_warm`, objective times ``1 / eps``) or, as a
``qpsolvers.Problem``, for any qpsolvers backend. ``eps`` makes the solution unique (the least-norm optimum of the linear program, for
``eps`` small enough).

An isotropic pad's cone ``|T| <= S + mu N`` is a second-order cone: ``cone="exact"`` writes it as facets tangent to
the cone (an outer polygon, refined by cuts along each foot's tangential force until no foot exceeds its cone:
:mod:`.cone`); ``cone="pyramid"`` as a fixed inscribed pyramid of ``facets`` facets (the error bound of that option,
measured: ``docs/statics.md``).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:
    import qpsolvers

    from .pad_rows import PadRows

__all__ = ["EPS", "FACETS", "OUTER_FACETS", "ProgramBuilder", "StaticsProgram", "build_programs", "facet_directions", "problem_of"]

#: The regulariser of the distribution.
EPS = 1e-6
#: Facets of the fixed inscribed pyramid (``cone="pyramid"``) by default.
FACETS = 8
#: Facets of the outer polygon an exact cone starts from (the cuts refine it).
OUTER_FACETS = 8

Array = NDArray[np.float64]


@cache
def facet_directions(K: int, offset: float = 0.0) -> Array:
    """``K`` unit directions ``(K, 2)`` at ``offset + 2 pi k / K`` in a contact frame's tangents (read-only)."""
    a = offset + 2.0 * np.pi * np.arange(K) / K
    out = np.stack([np.cos(a), np.sin(a)], axis=1)
    out.setflags(write=False)
    return out


@dataclass(frozen=True)
class StaticsProgram:
    """The programs of ``m`` poses of one set of ``g`` stance feet (see the module docstring).

    Attributes:
        C: (m, nc, nv) rows of unit length, ``x = (phi (3 g), s)``; the first six are equalities.
        b: (m, nc) right-hand sides.
        W: the robot's weight [N]; L: (m,) each pose's unit of length [m].
        n_feet: g.
    """

    C: Array
    b: Array
    W: float
    L: Array
    n_feet: int

    @property
    def n_vars(self) -> int:
        """``3 g + 1``."""
        return self.C.shape[2]

    def d(self, eps: float = EPS) -> Array:
        """The unconstrained minimum of ``1/2 |x|^2 + s / eps``: ``-e_s / eps``."""
        d = np.zeros(self.n_vars)
        d[-1] = -1.0 / eps
        return d

    def problem(self, j: int = 0, eps: float = EPS) -> qpsolvers.Problem:
        """Pose ``j``'s program as a ``qpsolvers.Problem`` in ``x = (phi, s)``: ``min s + eps/2 |x|^2``."""
        return problem_of(self.C[j], self.b[j], eps)


def problem_of(C: Array, b: Array, eps: float = EPS) -> qpsolvers.Problem:
    """Rows ``C x >= b`` (the first six equalities) as a ``qpsolvers.Problem``: ``min s + eps/2 |x|^2``."""
    import qpsolvers
    from scipy import sparse

    n = C.shape[1]
    q = np.zeros(n)
    q[-1] = 1.0
    return qpsolvers.Problem(sparse.csc_matrix(eps * np.eye(n)), q, sparse.csc_matrix(-C[6:]), -b[6:],
                             sparse.csc_matrix(C[:6]), b[:6])


def build_programs(points: Array, com: Array, weight: Array, pads: PadRows | None, J: Array | None = None,
                   tau_g: Array | None = None, tau_max: Array | None = None, legs: NDArray[np.intc] | None = None,
                   load: Array | None = None, moment: Array | None = None) -> StaticsProgram:
    """The programs of ``m`` poses of ``g`` stance feet at ``points (m, g, 3)`` [m], centre of mass ``com (m, 3)``
    [m], weight ``weight = M g (3,)`` [N] (world frame): :meth:`ProgramBuilder.build` of a builder made for them.

    Args:
        load: (m, 3) the force [N, world] to balance where it is not the weight alone (weight plus inertia).
        moment: (m, 3) its moment about ``com`` [N m] (default none).
        pads: the stance feet's pad rows (:meth:`~spidersym.statics.pad.PadRows`), or ``None`` (pads do not count).
        J: (m, n, 3, 4) every leg's foot-position Jacobian in the world frame (motors count where given).
        tau_g: (m, n, 4) gravity's generalised force on every leg's joints [N m].
        tau_max: (n, 4) each motor's torque limit [N m].
        legs: (g,) the stance legs' indices (into the ``n`` legs of ``J``).
    """
    builder = ProgramBuilder(weight, points.shape[1], pads, tau_max if J is not None else None, legs)
    return builder.build(points, com, None if J is None else J[:, legs], tau_g, load, moment)


class ProgramBuilder:
    """The programs of one set of ``g`` stance feet, pose after pose: what does not change with the pose (the force
    rows, the motors' capacities, the pads' rows where they are pose-free: a single pose's ``PadRows``) written once
    into a template, the rest per pose by :meth:`build`.

    Args:
        weight: ``M g (3,)`` [N, world]; g: the stance feet.
        pads: their pad rows (``None``: pads do not count).
        tau_max: (n, 4) every motor's torque limit [N m] (``None``: motors do not count).
        legs: (g,) the stance legs' indices (into the ``n`` legs).
    """

    def __init__(self, weight: Array, g: int, pads: PadRows | None, tau_max: Array | None,
                 legs: NDArray[np.intc] | None):
        self.W = W = float(np.sqrt(weight @ weight))
        self.g, self.pads, nv = g, pads, 3 * g + 1
        n_pad = 0 if pads is None else pads.n_rows
        self.at = at = 6 + n_pad
        self.motors = tau_max is not None
        n_motor = 8 * g if self.motors else 0
        C0, b0 = np.zeros((at + n_motor + 1, nv)), np.zeros(at + n_motor + 1)
        force, motor_rows, self.motor_cols = _layout(g)
        C0[:3, :-1] = force
        b0[:3] = -weight / W
        self.pads_fixed = pads is not None and pads.frames.shape[0] == 1
        if self.pads_fixed:
            C_pad, b_pad = pads.rows(W)
            C0[6:at], b0[6:at] = C_pad[0], b_pad[0]
        C0[-1, -1] = 1.0  # s >= 0, and >= every swing leg's motors' share of its own links' weight
        if self.motors:
            self.legs = np.asarray(legs, dtype=np.intp)
            self.motor_rows = at + motor_rows
            self.cap = tau_max[self.legs] / W  # (g, 4): each motor's capacity in units of W [N m]
            C0[at:at + n_motor, -1] = np.repeat(self.cap, 2, axis=0).reshape(-1)
            swing = np.ones(len(tau_max), dtype=bool)
            swing[self.legs] = False
            self.swing = np.flatnonzero(swing)
            self.tau_max_swing = tau_max[self.swing]
        self.force_norm = float(_normalise(C0[None, :3], b0[None, :3])[0, 0])  # (the rows the pose does not change;
        if self.pads_fixed:  # the last row, s >= 0, is of unit length)
            _normalise(C0[None, 6:at], b0[None, 6:at])
        self.C0, self.b0 = C0, b0

    def build(self, points: Array, com: Array, J: Array | None = None, tau_g: Array | None = None,
              load: Array | None = None, moment: Array | None = None) -> StaticsProgram:
        """The programs of ``m`` poses: feet at ``points (m, g, 3)`` [m], centres of mass ``com (m, 3)`` [m], the
        stance legs' world foot Jacobians ``J (m, g, 3, 4)`` and every leg's gravity torques ``tau_g (m, n, 4)`` [N m]
        (where the motors count), the loads ``load (m, 3)`` [N] and their ``moment (m, 3)`` [N m] about ``com`` where not the weight
        alone (world frame)."""
        m, g, W = points.shape[0], self.g, self.W
        r = points - com[:, None, :]
        L = np.sqrt(np.einsum("mij,mij->mi", r, r).max(axis=1))
        np.maximum(L, 1e-12, out=L)
        C = np.empty((m, *self.C0.shape))
        C[:] = self.C0
        b = np.empty((m, len(self.b0)))
        b[:] = self.b0
        # (r x phi) = [r]x phi, foot by foot: the moment rows from r / L
        C[:, 3:6, :-1] = np.einsum("mgk,kab->magb", r, _SKEW).reshape(m, 3, 3 * g) / L[:, None, None]
        if load is not None:
            b[:, :3] = -load / W / self.force_norm
        if moment is not None:
            b[:, 3:6] = -moment / (W * L[:, None])
        _normalise(C[:, 3:6], b[:, 3:6])
        if self.pads is not None and not self.pads_fixed:
            if self.pads.uniform:  # (the same pads at every pose: their rows once)
                C[:, 6:self.at], b[:, 6:self.at] = self.pads.first_rows(W)
            else:
                C[:, 6:self.at], b[:, 6:self.at] = self.pads.rows(W)
                _normalise(C[:, 6:self.at], b[:, 6:self.at])
        if self.motors:  # each motor's two rows, -J^T phi + cap s >= tau_g / W and +J^T phi + cap s >= -tau_g / W,
            JT = J.transpose(0, 1, 3, 2)  # normalised by their common length; (m, g, 4, 3): J^T phi in units of W [N m]
            norm = np.sqrt(np.einsum("mgjc,mgjc->mgj", JT, JT) + self.cap**2)  # (m, g, 4), > 0 (cap > 0)
            JTn = JT / norm[..., None]
            C[:, self.motor_rows, self.motor_cols] = np.concatenate([-JTn, JTn], axis=2).reshape(m, -1)
            capn = self.cap / norm
            C[:, self.at:-1, -1] = np.concatenate([capn, capn], axis=2).reshape(m, -1)
            tg = tau_g[:, self.legs] / (W * norm)
            b[:, self.at:-1] = np.concatenate([tg, -tg], axis=2).reshape(m, -1)
            if len(self.swing):  # (the swing legs hold their links' weight alone: max |tau_g| / tau_max)
                b[:, -1] = (np.abs(tau_g[:, self.swing]) / self.tau_max_swing).max(axis=(1, 2))
        return StaticsProgram(C, b, W, L, g)


def _normalise(C: Array, b: Array) -> Array:
    """Rows ``C (m, r, nv)`` and right-hand sides ``b (m, r)`` divided in place by the rows' lengths (a zero row kept);
    returns the lengths ``(m, r)``."""
    norms = np.sqrt(np.einsum("mij,mij->mi", C, C))
    norms[norms == 0] = 1.0
    C /= norms[..., None]
    b /= norms
    return norms


@cache
def _layout(g: int) -> tuple[Array, NDArray[np.intp], NDArray[np.intp]]:
    """Where ``g`` feet's balance and motor rows sit: the force rows ``(3, 3 g)`` and each motor row's foot columns
    (rows ``8 i + j`` of foot ``i``'s three columns ``3 i + c``: ``j < 4`` for ``-J^T``, ``4 + j`` for ``+J^T``), flat
    in ``(i, j, c)`` order (read-only)."""
    i, j, c = np.meshgrid(np.arange(g), np.arange(8), np.arange(3), indexing="ij")
    out = np.tile(np.eye(3), g), (8 * i + j).reshape(-1), (3 * i + c).reshape(-1)
    for a in out:
        a.setflags(write=False)
    return out


#: ``[e_k]x`` for the three unit vectors: ``[r]x = sum_k r_k [e_k]x``.
_SKEW = np.array([[[0.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]],
                  [[0.0, 0.0, 1.0], [0.0, 0.0, 0.0], [-1.0, 0.0, 0.0]],
                  [[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 0.0]]])

"""What the terms are built from: the kinematics linearised at one iterate (full QP), or the stance legs'
self-motion with the body held (held QP)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, NamedTuple

import numpy as np
from numpy.typing import NDArray

from ..backends.base import beta_room
from ..pose import difference

if TYPE_CHECKING:
    from .problem import BodyPoseProblem

__all__ = ["Linearization", "HeldState", "linearize", "skew_batch"]

Array = NDArray[np.float64]


def skew_batch(v: Array) -> Array:
    """``[v]x`` of each row of ``v (..., 3)``."""
    out = np.zeros(v.shape[:-1] + (3, 3))
    out[..., 0, 1], out[..., 0, 2] = -v[..., 2], v[..., 1]
    out[..., 1, 0], out[..., 1, 2] = v[..., 2], -v[..., 0]
    out[..., 2, 0], out[..., 2, 1] = -v[..., 1], v[..., 0]
    return out


@dataclass(frozen=True)
class Linearization:
    """The kinematics at one iterate ``(T, Q)``, world frame.

    Attributes:
        problem: the problem.
        T: the body pose (4x4).
        Q: (n_legs, 4) joints [rad].
        foot: (n_legs, 3) foot positions [m].
        J: (n_legs, 3, 10): each foot's ``d foot / d (xi, q_k)``.
        beta: (g,) the stance legs' approach angles to their own surfaces [rad].
        dbeta: (g, 10): ``d beta / d (xi, q_k)`` of each stance leg (the symbolic program's gradient).
        error: (6,) the tangent increment from the body to the target (``difference(T_target, T)``).
        trust: the trust region's scale in this step (1: its full size).
    """

    problem: BodyPoseProblem
    T: Array
    Q: Array
    foot: Array
    J: Array
    beta: Array
    dbeta: Array
    error: Array
    trust: float = 1.0

    @property
    def n_vars(self) -> int:
        """Variables of the full QP: 6 body + 4 per leg."""
        return 6 + 4 * self.problem.model.n_legs

    def expand(self, rows: Array, legs: NDArray[np.intc]) -> Array:
        """Rows ``(m, 10)`` on ``(xi, q_k)``, leg ``legs[i]`` for row i, as rows ``(m, n_vars)`` of the full QP."""
        out = np.zeros((len(rows), self.n_vars))
        out[:, :6] = rows[:, :6]
        cols = 6 + 4 * np.asarray(legs)[:, None] + np.arange(4)
        out[np.arange(len(rows))[:, None], cols] = rows[:, 6:]
        return out


def linearize(problem: BodyPoseProblem, T: Array, Q: Array, trust: float = 1.0) -> Linearization:
    """Feet, their Jacobians, the stance approach angles and their gradients at ``(T, Q)``."""
    backend = problem.backend
    st = problem.stance
    R, p = T[:3, :3], T[:3, 3]
    Tb, Jb, _ = backend.robot_kinematics(Q)
    foot = Tb[:, :3, 3] @ R.T + p
    n = len(Q)
    J = np.empty((n, 3, 10))
    J[:, :, :3] = np.eye(3)
    J[:, :, 3:6] = -skew_batch(foot - p)  # w x (x - p) = -[x - p]x w
    J[:, :, 6:] = R @ Jb
    beta, grad_q, grad_w = backend.legs_approach(st.legs, Q[st.legs], st.normals @ R)
    dbeta = np.zeros((len(st), 10))
    dbeta[:, 3:6] = grad_w @ R.T  # a world-frame rotation w of the body is R^T w in the body frame
    dbeta[:, 6:] = grad_q
    return Linearization(problem, T, Q, foot, J, beta, dbeta, difference(problem.T_target, T), trust)


class HeldState(NamedTuple):
    """The stance legs with the body held at the target: each leg's one redundant DOF, its approach angle.

    Attributes:
        problem: the problem.
        q: (g, 4) stance joints [rad] (exact: feet on their points at the target).
        beta: (g,) their approach angles [rad].
        tangent: (g, 4) self-motion tangents ``dq/dbeta`` [rad/rad] (none is zero: a singular self-motion has no
            held state).
        trust: the trust region's scale (1: its full size).
        rooms: the joint-limit room of beta along the tangents, by margin (:meth:`room`; a cache, filled on use).
    """

    problem: BodyPoseProblem
    q: Array
    beta: Array
    tangent: Array
    trust: float = 1.0
    rooms: dict | None = None

    def room(self, margin: float) -> Array:
        """``(g, 2)``: the changes of beta along the tangents that keep every joint inside its limits tightened by
        ``margin`` [rad], linearised (``lower <= 0 <= upper``)."""
        out = None if self.rooms is None else self.rooms.get(margin)
        if out is None:
            model = self.problem.model
            out = beta_room(model.lower, model.upper, self.q, self.tangent, margin)
            if self.rooms is not None:
                self.rooms[margin] = out
        return out

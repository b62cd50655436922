"""The outcome of a body-pose solve."""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import Enum
from functools import cached_property
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from ..pose import difference, transform_to_pose
from ..statics import ContactForces, solve_contact_forces
from .terms import COMPONENTS

if TYPE_CHECKING:
    from .problem import BodyPoseProblem

__all__ = ["Status", "BodyPoseResult"]


class Status(Enum):
    """Outcome of :func:`~spidersym.optimize.solve_body_pose`."""

    OPTIMAL = "optimal"
    TARGET_UNREACHABLE = "target_unreachable"
    INFEASIBLE = "infeasible"


@dataclass(frozen=True)
class BodyPoseResult:
    """The solution of a body-pose problem.

    Attributes:
        status: optimal (target met), target_unreachable (the nearest feasible pose) or infeasible.
        T_world_body: the body pose (4x4); ``pose`` gives it as ZYZ ``(x, y, z, phi_B, theta_B, psi_B)``.
        q: (n_legs, 4) joints [rad].
        approach: (n_legs,) approach angles of the stance legs to their own surfaces [rad] (NaN for swing legs).
        candidates: (g,) the stance legs' contact-IK candidates, in the stance's leg order.
        stance: stance leg names.
        iterations: SQP iterations (QPs solved).
        solve_time: wall time [s].
        problem: the validated problem.
        reason: why it is infeasible, or what keeps the target out of reach (for target_unreachable: the joint
            limit, window or reach that binds at the target, leg by leg); empty when optimal.

    ``residuals``, ``active`` and ``forces`` are computed on first access.
    """

    status: Status
    T_world_body: NDArray[np.float64]
    q: NDArray[np.float64]
    approach: NDArray[np.float64]
    candidates: NDArray[np.intc]
    stance: tuple[str, ...]
    iterations: int
    solve_time: float
    problem: BodyPoseProblem = field(repr=False)
    reason: str = ""

    @cached_property
    def residuals(self) -> dict[str, float]:
        """Target position/orientation error [m, rad], max stance foot error [m] (from the forward kinematics of
        ``q`` at ``T_world_body``), approach window violation [rad], joint limit violation [rad] (0 when inside)."""
        problem = self.problem
        model = problem.model
        st = problem.stance
        e = difference(problem.T_target, self.T_world_body)
        lo, hi = problem.window
        beta = self.approach[st.legs]
        window = float(np.max(np.maximum(lo - beta, beta - hi), initial=0.0))
        R, p = self.T_world_body[:3, :3], self.T_world_body[:3, 3]
        feet = problem.backend.robot_fk(self.q)[st.legs] @ R.T + p
        d = feet - st.points
        return {
            "target_position": float(np.linalg.norm(e[:3])),
            "target_orientation": float(np.linalg.norm(e[3:])),
            "foot": float(np.sqrt(np.max(np.einsum("ij,ij->i", d, d), initial=0.0))),
            "approach_window": max(window, 0.0),
            "joint_limits": float(max(-model.limit_margin(self.q).min(), 0.0)) + 0.0,  # (+ 0.0: no -0.0)
        }

    @cached_property
    def active(self) -> list[str]:
        """Names of the active constraints (within 1e-6), e.g. ``"L1.theta3 upper"``, ``"R2.beta lower"``, ``"hard x"``."""
        problem = self.problem
        model = problem.model
        Q = self.q
        out = [
            f"{model.leg_names[k]}.theta{j + 1} {side}"
            for side, gap in (("lower", Q - model.lower), ("upper", model.upper - Q))
            for k, j in zip(*np.nonzero(gap < 1e-6))
        ]
        lo, hi = problem.window
        for k in problem.stance.index:
            if self.approach[k] - lo < 1e-6:
                out.append(f"{model.leg_names[k]}.beta lower")
            if hi - self.approach[k] < 1e-6:
                out.append(f"{model.leg_names[k]}.beta upper")
        out += [f"hard {COMPONENTS[i]}" for i in np.flatnonzero(problem.hard)]
        return out

    @cached_property
    def forces(self) -> ContactForces:
        """The contact forces, load factor and joint torques of this pose with the default pad and gravity
        (:meth:`statics` for others)."""
        return self.statics()

    def statics(self, pad=None, **kwargs) -> ContactForces:
        """The statics of this pose (:func:`spidersym.statics.solve_contact_forces`: ``pad`` one pad, a mapping leg
        -> pad or ``None`` for the default; ``gravity``, ``facets``, ``solver``, ``eps`` as there)."""
        return solve_contact_forces(self.problem.model, self.T_world_body, self.q, self.problem.stance.stance, pad=pad,
                                    backend=self.problem.backend, **kwargs)

    @property
    def pose(self) -> NDArray[np.float64]:
        """The body pose as ZYZ ``(x, y, z, phi_B, theta_B, psi_B)`` [m, rad]."""
        return transform_to_pose(self.T_world_body)

    def to_dict(self) -> dict:
        """JSON-ready form (radians, metres)."""
        names = self.problem.model.leg_names
        return {
            "status": self.status.value,
            "pose": self.pose.tolist(),
            "T_world_body": self.T_world_body.tolist(),
            "q": {names[k]: self.q[k].tolist() for k in range(len(names))},
            "approach": {names[k]: (None if np.isnan(self.approach[k]) else float(self.approach[k])) for k in range(len(names))},
            "stance": list(self.stance),
            "candidates": {names[k]: int(c) for k, c in zip(self.problem.stance.index, self.candidates)},
            "iterations": self.iterations,
            "residuals": self.residuals,
            "active": self.active,
            "solve_time": self.solve_time,
            "reason": self.reason,
        }

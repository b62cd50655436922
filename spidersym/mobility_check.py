"""Mobility of the model checked numerically: the rank of the closed-chain constraint Jacobian.

With g stance legs, the unknowns are the body's 6 DOF and each stance leg's 7 joints (theta1…theta4
and the spherical theta5…theta7); each stance foot's contact frame 7 is fixed in the world (6
constraints). The mobility is ``6 + 7 g - rank(J_c)``, which Kutzbach predicts as
``M(7, g) = 6 + g`` wherever the constraints are independent; at singular configurations the rank
drops and the true (instantaneous) mobility is higher.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

import numpy as np
from numpy.typing import NDArray

from .kernels import kernel
from .mobility import robot_leg_dof, system_mobility
from .model import SpiderModel
from .pose import compose, skew, so3_exp

__all__ = ["constraint_jacobian", "numeric_mobility", "MobilityCheck", "ModelCheckReport", "model_check"]


def constraint_jacobian(
    model: SpiderModel,
    T_world_body: NDArray[np.float64],
    legs: list[int],
    q: NDArray[np.float64],
    spherical: NDArray[np.float64],
) -> NDArray[np.float64]:
    """Jacobian of the stance feet's contact-frame twists with respect to the body and the joints.

    Columns: the body increment ``(v, w)`` (6, world frame, see :func:`spidersym.pose.retract`),
    then 7 joints per stance leg in ``legs`` order. Rows: 6 per stance leg, the twist
    ``(linear velocity of the contact point, angular velocity)`` of its frame 7, world frame.
    """
    g = len(legs)
    J = np.zeros((6 * g, 6 + 7 * g))
    for i, leg in enumerate(legs):
        out = kernel("leg_contact_frames")(model.mount_angles[leg], q[i], spherical[i], model.lengths)
        frames = [T_world_body @ out[f"F{k}"] for k in range(7)]  # frames 0…6 in the world
        p7 = frames[4][:3, 3]
        rows = slice(6 * i, 6 * i + 6)
        # body increment: the point moves by v + w x (p7 - p_body), the frame turns by w
        J[rows, 0:3] = np.vstack([np.eye(3), np.zeros((3, 3))])
        r = p7 - T_world_body[:3, 3]
        J[rows, 3:6] = np.vstack([-skew(r), np.eye(3)])
        for j in range(7):  # joint j+1 turns about z of frame j
            z = frames[j][:3, 2]
            o = frames[j][:3, 3]
            J[rows, 6 + 7 * i + j] = np.concatenate([np.cross(z, p7 - o), z])
    return J


def numeric_mobility(J: NDArray[np.float64], rtol: float = 1e-9) -> int:
    """Columns of ``J`` minus its numerical rank (SVD, singular values below ``rtol · s_max`` dropped)."""
    s = np.linalg.svd(J, compute_uv=False)
    rank = int(np.sum(s > rtol * s[0])) if s.size else 0
    return J.shape[1] - rank


@dataclass(frozen=True)
class MobilityCheck:
    """One configuration's mobility by rank and by Kutzbach."""

    g: int
    kutzbach: int
    numeric: int
    description: str
    legs: list[str] = field(default_factory=list)

    @property
    def agree(self) -> bool:
        """Whether the rank-based mobility equals Kutzbach's."""
        return self.kutzbach == self.numeric


@dataclass(frozen=True)
class ModelCheckReport:
    """Generic poses for g = 1…8 and the singular configurations found."""

    generic: list[MobilityCheck]
    singular: list[MobilityCheck]

    def to_dict(self) -> dict:
        """JSON-ready form."""
        return {
            "generic": [asdict(c) | {"agree": c.agree} for c in self.generic],
            "singular": [asdict(c) | {"agree": c.agree} for c in self.singular],
        }


def _generic_config(model: SpiderModel, rng: np.random.Generator, g: int):
    T = compose(so3_exp(rng.normal(size=3) * 0.3), rng.normal(size=3) * 0.02)
    legs = list(range(g))
    lo, hi = model.lower, model.upper
    q = rng.uniform(lo + 0.1 * (hi - lo), hi - 0.1 * (hi - lo), size=(g, 4))
    q[:, 2] = np.clip(q[:, 2], -2.6, -0.3)  # keep the knee away from stretched/folded
    spherical = rng.uniform([-3, 0.3, -3], [3, 2.8, 3], size=(g, 3))
    return T, legs, q, spherical


def model_check(model: SpiderModel | None = None, *, seed: int = 0) -> ModelCheckReport:
    """Compare the rank-based mobility with Kutzbach's ``M(7, g)`` for g = 1…n_legs legs in contact at
    seeded random generic poses, and at candidate singular configurations: fully stretched legs
    (hip, knee, ankle and foot on one line), a foot on its hip's yaw axis, and a gimbal-locked
    spherical joint (theta6 = 0)."""
    model = model or SpiderModel.default()
    rng = np.random.default_rng(seed)
    d = robot_leg_dof(contact=True)
    generic = []
    for g in range(1, model.n_legs + 1):
        T, legs, q, sph = _generic_config(model, rng, g)
        m = numeric_mobility(constraint_jacobian(model, T, legs, q, sph))
        generic.append(MobilityCheck(g, system_mobility(d, g, n_legs=model.n_legs), m, "generic pose", [model.leg_names[k] for k in legs]))
    singular = []
    n = model.n_legs
    cases = (
        (4, "one stance leg fully stretched (theta3 = theta4 = 0)"),
        (n - 2, "every stance leg fully stretched"),
        (n - 1, "every stance leg fully stretched"),
        (n, "every stance leg fully stretched"),
        (n, "every stance foot on its hip's yaw axis"),
        (n, "every spherical joint gimbal-locked (theta6 = 0)"),
    )
    for g, what in cases:
        T, legs, q, sph = _generic_config(model, rng, g)
        if what.startswith("one stance leg"):
            q[0, 2:] = 0.0
        elif "stretched" in what:
            q[:, 2:] = 0.0
        elif "yaw axis" in what:
            for i, leg in enumerate(legs):
                hip = model.leg_points(leg, q[i])[0]
                q[i] = model.leg_ik(leg, hip + (0.0, 0.0, -0.08), -np.pi / 2)[0]
        else:
            sph[:, 1] = 0.0
        m = numeric_mobility(constraint_jacobian(model, T, legs, q, sph))
        singular.append(MobilityCheck(g, system_mobility(d, g, n_legs=n), m, what, [model.leg_names[k] for k in legs]))
    return ModelCheckReport(generic, singular)

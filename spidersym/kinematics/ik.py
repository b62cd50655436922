"""Free-flight inverse kinematics of one leg (paper IV-A-2), on top of the symbolic program.

The closed form lives in :mod:`spidersym.symbolic.ik`; this module validates input, evaluates
it through :mod:`spidersym.numeric`, and turns its ``valid`` flags into solutions or errors.
"""

from __future__ import annotations

from enum import Enum
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .. import numeric
from .._validate import scalar, unit_vector, vector
from ..errors import UnreachableError, ValidationError
from ..symbolic.ik import C3_SNAP

if TYPE_CHECKING:
    from ..model import Leg, SpiderModel

__all__ = ["Branch", "leg_ik_branches", "leg_ik", "pitch_for_approach", "approach_angle"]


class Branch(Enum):
    """The four IK branches of a leg, in the order every IK output uses."""

    FACING_KNEE_UP = 0
    FACING_KNEE_DOWN = 1
    FOLDED_KNEE_UP = 2
    FOLDED_KNEE_DOWN = 3

    @property
    def index(self) -> int:
        """Position of the branch in IK outputs (0…3)."""
        return self.value


def _target(p_body: ArrayLike, batch: bool) -> NDArray[np.float64]:
    return vector(p_body, "p_body", 3, batch=batch)


def leg_ik_branches(
    model: SpiderModel, leg: Leg, p_body: ArrayLike, phi: ArrayLike
) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
    """All four IK branches, batched, as the generated C computes them.

    Args:
        model: the robot model.
        leg: index or name.
        p_body: foot targets in the body frame [m], ``(..., 3)``.
        phi: metatarsus pitch in the facing leg plane [rad], broadcasting with ``p_body[..., 0]``.

    Returns:
        ``q`` of shape ``(..., 4, 4)`` (``q[..., j, :]`` is branch j) and ``valid`` ``(..., 4)``: True
        where the branch reaches the target (geometry only, limits not checked). An unreachable
        target gives the nearest stretched or folded configuration with ``valid`` False.
    """
    theta0 = model.mount_angles[model.leg_index(leg)]
    p = _target(p_body, batch=True)
    ph = scalar(phi, "phi", batch=True)
    out = numeric.leg_ik_fn()(theta0, p, ph, model.lengths)
    return np.swapaxes(out["q"], -1, -2), out["valid"] > 0.5


def pitch_for_approach(
    model: SpiderModel, leg: Leg, p_body: ArrayLike, beta: float, normal_body: ArrayLike = (0.0, 0.0, 1.0)
) -> float:
    """The metatarsus pitch (facing leg plane) that gives approach angle ``beta`` [rad] on a
    substrate of outward unit normal ``normal_body`` (body frame); level floor: ``-beta``.

    Raises:
        UnreachableError: no pitch in the facing leg plane gives ``beta`` (the plane is too
            oblique to the substrate); ``distance`` is the excess of ``|beta|`` [rad].
    """
    name = model.leg_name(leg)
    p = _target(p_body, batch=False)
    b = scalar(beta, "beta")
    n = unit_vector(normal_body, "normal_body")
    out = numeric.pitch_fn()(model.mount_angles[model.leg_index(leg)], p, b, n, model.lengths)
    if out["valid"][0] < 0.5:
        theta1 = np.arctan2(*(_hip_xy(model, leg, p)[::-1]))
        yaw = model.mount_angles[model.leg_index(leg)] + theta1
        reach = float(np.hypot(np.cos(yaw) * n[0] + np.sin(yaw) * n[1], n[2]))
        best = float(np.arcsin(min(reach, 1.0)))
        raise UnreachableError(
            f"leg {name}: approach angle beta = {np.degrees(b):.4g} deg is not reachable in the leg plane facing "
            f"p_body = {np.round(p, 6).tolist()}: |beta| must be <= {np.degrees(best):.4g} deg there",
            distance=abs(b) - best,
            leg=name,
        )
    return float(out["phi"][0])


def _hip_xy(model: SpiderModel, leg: Leg, p: NDArray[np.float64]) -> NDArray[np.float64]:
    t0 = model.mount_angles[model.leg_index(leg)]
    c, s = np.cos(t0), np.sin(t0)
    return np.array([c * p[0] + s * p[1] - model.len_hip, -s * p[0] + c * p[1]])


def leg_ik(
    model: SpiderModel,
    leg: Leg,
    p_body: ArrayLike,
    phi: float | None = None,
    *,
    beta: float | None = None,
    normal_body: ArrayLike = (0.0, 0.0, 1.0),
    within_limits: bool = False,
) -> NDArray[np.float64]:
    """Every free-flight IK solution of one leg for a foot target.

    Args:
        model: the robot model.
        leg: index or name.
        p_body: foot tip target in the body frame [m], shape ``(3,)``.
        phi: metatarsus pitch [rad], measured in the leg plane that faces the target.
        beta: instead of ``phi``, the approach angle [rad] to a substrate of unit normal
            ``normal_body`` (body frame, default the body's +z).
        normal_body: see ``beta``.
        within_limits: keep only solutions inside the joint limits.

    Returns:
        ``(m, 4)`` joints (theta1…theta4) [rad] wrapped to (-pi, pi], in the order facing/knee up,
        facing/knee down, folded/knee up, folded/knee down; a stretched or fully folded knee
        (sin theta3 = 0) gives each side's solution once. ``m`` may be 0 with ``within_limits``.

    Raises:
        UnreachableError: the target is outside the reachable annulus (``distance`` says by how
            far [m]) or the approach angle cannot be produced.
        ValidationError: bad shapes, NaN/inf, both or neither of ``phi`` and ``beta``.
    """
    name = model.leg_name(leg)
    p = _target(p_body, batch=False)
    if (phi is None) == (beta is None):
        raise ValidationError("give exactly one of phi (metatarsus pitch) and beta (approach angle)")
    ph = pitch_for_approach(model, leg, p, beta, normal_body) if phi is None else scalar(phi, "phi")
    out = numeric.leg_ik_fn()(model.mount_angles[model.leg_index(leg)], p, ph, model.lengths)
    if out["valid"][0] < 0.5:
        lo, hi = model.reach
        radius = float(out["ankle_radius"][0])
        distance = radius - hi if radius > hi else lo - radius
        raise UnreachableError(
            f"leg {name}: target p_body = {np.round(p, 6).tolist()} m with phi = {np.degrees(ph):.4g} deg is out of reach: "
            f"the ankle P4 would be {radius:.6g} m from the hip, {distance:.3g} m outside the reachable annulus "
            f"[{lo:.6g}, {hi:.6g}] m",
            distance=distance,
            leg=name,
        )
    q = out["q"].T  # row j = branch j
    if abs(float(out["c3"][0])) >= 1.0 - C3_SNAP:
        # sin(theta3) = 0 (stretched or folded knee): knee up and knee down coincide
        q = q[[Branch.FACING_KNEE_UP.index, Branch.FOLDED_KNEE_UP.index]]
    if within_limits:
        q = q[model.within_limits(q)]
    return q


def approach_angle(
    model: SpiderModel, leg: Leg, q: ArrayLike, T_world_body: ArrayLike, normal: ArrayLike
) -> NDArray[np.float64] | float:
    """Approach angle ``beta = asin(-a · n)`` [rad] of a leg's metatarsus to a substrate of unit
    outward normal ``normal`` (world frame), for joints ``q`` ``(..., 4)`` and the body pose."""
    from ..pose import as_transform

    T = as_transform(T_world_body, "T_world_body")
    n = unit_vector(normal, "normal")
    a_body = model.leg_fk(leg, q)[..., :3, 0]
    a_world = a_body @ T[:3, :3].T
    value = np.arcsin(np.clip(-(a_world @ n), -1.0, 1.0))
    return float(value) if np.ndim(value) == 0 else value

"""Free-flight inverse kinematics of one leg (paper IV-A-2), and the approach angle.

The closed form is a symbolic program (:mod:`spidersym.symbolic.ik`) that the model's backend evaluates;
this module validates input and turns the backend's ``valid`` flags into solutions or errors.
"""

from __future__ import annotations

import math
from enum import Enum

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._validate import joints, scalar, unit_vector, vector
from ..backends.base import ModelLike
from ..defaults import C3_SNAP
from ..errors import JointLimitError, UnreachableError, ValidationError
from ..kernels import kernel
from ..pose import as_transform

__all__ = ["Branch", "Pitch", "leg_ik_branches", "leg_ik", "pitch_for_approach", "approach_angle", "best_beta", "ankle_offset"]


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


class Pitch(Enum):
    """The two metatarsus pitches that give an approach angle in the facing leg plane."""

    OUT = 0  #: the metatarsus pointing further out from the hip (larger cos(phi)); the documented first choice
    IN = 1  #: the other one

    @property
    def index(self) -> int:
        """0 (out) or 1 (in)."""
        return self.value


def leg_ik_branches(model: ModelLike, leg, p_body: ArrayLike, phi: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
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
    k = model.leg_index(leg)
    p = vector(p_body, "p_body", 3, batch=True)
    ph = scalar(phi, "phi", batch=True)
    try:
        np.broadcast_shapes(p.shape[:-1], np.shape(ph))
    except ValueError:
        raise ValidationError(
            f"p_body {p.shape} and phi {np.shape(ph)} do not broadcast: give p_body (..., 3) and phi (...) with the same leading shape"
        ) from None
    return model.backend.leg_ik(k, p, ph)


def pitch_for_approach(
    model: ModelLike, leg, p_body: ArrayLike, beta: float, normal_body: ArrayLike = (0.0, 0.0, 1.0), *, pitch: Pitch = Pitch.OUT
) -> float:
    """The metatarsus pitch (facing leg plane) that gives approach angle ``beta`` [rad] on a substrate of
    outward unit normal ``normal_body`` (body frame); of the two, ``pitch`` (default the one pointing
    further out; level floor: ``-beta``).

    Raises:
        UnreachableError: no pitch in the facing leg plane gives ``beta`` (the plane is too oblique to the
            substrate); ``distance`` is the excess of ``|beta|`` [rad].
    """
    name = model.leg_name(leg)
    k = model.leg_index(leg)
    p = vector(p_body, "p_body", 3)
    b = scalar(beta, "beta")
    n = unit_vector(normal_body, "normal_body")
    phi, valid = model.backend.pitch(k, p, b, n)
    if not valid:
        best = best_beta(model, k, p, n)
        raise UnreachableError(
            f"leg {name}: approach angle beta = {np.degrees(b):.4g} deg is not reachable in the leg plane facing "
            f"p_body = {np.round(p, 6).tolist()}: |beta| must be <= {np.degrees(best):.4g} deg there",
            distance=abs(b) - best,
            leg=name,
        )
    return float(phi[pitch.index])


def best_beta(model: ModelLike, k: int, p: NDArray[np.float64], n: NDArray[np.float64]) -> float:
    """The largest |beta| [rad] the leg plane facing ``p`` (body frame) allows on a substrate of normal ``n``."""
    t0 = model.mount_angles[k]
    c, s = np.cos(t0), np.sin(t0)
    x, y = c * p[0] + s * p[1] - model.lengths[0], -s * p[0] + c * p[1]
    yaw = t0 + np.arctan2(y, x)
    reach = float(np.hypot(np.cos(yaw) * n[0] + np.sin(yaw) * n[1], n[2]))
    return float(np.arcsin(min(reach, 1.0)))


def leg_ik(
    model: ModelLike,
    leg,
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
        beta: instead of ``phi``, the approach angle [rad] to a substrate of unit normal ``normal_body`` (body
            frame, default the body's +z); the pitch pointing further out (:class:`Pitch`) is used.
        normal_body: see ``beta``.
        within_limits: keep only solutions inside the joint limits.

    Returns:
        ``(m, 4)`` joints (theta1…theta4) [rad] wrapped to (-pi, pi], ``m >= 1``, in the order facing/knee up,
        facing/knee down, folded/knee up, folded/knee down; a stretched or fully folded knee (sin theta3 = 0)
        gives each side's solution once.

    Raises:
        UnreachableError: the target is outside the reachable annulus (``distance`` says by how far [m]) or the
            approach angle cannot be produced.
        JointLimitError: with ``within_limits``, every solution leaves the joint limits (the message says by how
            much the nearest misses).
        ValidationError: bad shapes, NaN/inf, both or neither of ``phi`` and ``beta``.
    """
    k = model.leg_index(leg)
    p = vector(p_body, "p_body", 3)
    if (phi is None) == (beta is None):
        raise ValidationError("give exactly one of phi (metatarsus pitch) and beta (approach angle)")
    ph = pitch_for_approach(model, k, p, beta, normal_body) if phi is None else scalar(phi, "phi")
    q, valid = model.backend.leg_ik(k, p, ph)
    if not valid[0]:
        raise _out_of_reach(model, k, p, ph)
    c3 = math.cos(q[0, 2])
    if abs(abs(c3) - 1.0) <= C3_SNAP:  # sin(theta3) = 0 (stretched or folded knee): knee up and down coincide
        q = q[[Branch.FACING_KNEE_UP.index, Branch.FOLDED_KNEE_UP.index]]
    if within_limits:
        name = model.leg_names[k]
        inside = model.within_limits(q, checked=False)
        if not inside.any():
            margin = np.minimum(q - model.lower, model.upper - q)
            worst = margin.min(axis=1)
            best = int(np.argmax(worst))
            j = int(np.argmin(margin[best]))
            raise JointLimitError(
                f"leg {name}: no IK solution for p_body = {np.round(p, 6).tolist()} m lies inside the joint limits "
                f"(the nearest misses theta{j + 1}'s by {np.degrees(-worst[best]):.3g} deg)"
            )
        q = q[inside]
    return q


def ankle_offset(model: ModelLike, k: int, p_body: NDArray[np.float64], phi: float) -> tuple[float, float]:
    """``(radius, distance)`` [m]: how far the ankle P4 of leg ``k`` would be from the hip for the body-frame foot
    target ``p_body`` at pitch ``phi``, and by how much that lies outside the reachable annulus :attr:`reach`
    (positive outside)."""
    lo, hi = model.reach
    radius = float(kernel("leg_ik")(model.mount_angles[k], p_body, phi, model.lengths)["ankle_radius"][0])
    return radius, (radius - hi if radius > hi else lo - radius)


def _out_of_reach(model: ModelLike, k: int, p: NDArray[np.float64], phi: float) -> UnreachableError:
    """The free-flight target ``p`` (body frame) with pitch ``phi`` puts the ankle outside its annulus: by how far [m]."""
    lo, hi = model.reach
    radius, distance = ankle_offset(model, k, p, phi)
    name = model.leg_names[k]
    return UnreachableError(
        f"leg {name}: target p_body = {np.round(p, 6).tolist()} m with phi = {np.degrees(phi):.4g} deg is out of reach: "
        f"the ankle P4 would be {radius:.6g} m from the hip, {distance:.3g} m outside the reachable annulus "
        f"[{lo:.6g}, {hi:.6g}] m",
        distance=distance,
        leg=name,
    )


def approach_angle(model: ModelLike, leg, q: ArrayLike, T_world_body: ArrayLike, normal: ArrayLike) -> NDArray[np.float64] | float:
    """Approach angle ``beta = asin(-a · n)`` [rad] of a leg's metatarsus to a substrate of unit outward normal
    ``normal`` (world frame), for joints ``q (..., 4)`` and the body pose (the symbolic program's formula)."""
    T = as_transform(T_world_body, "T_world_body")
    n = unit_vector(normal, "normal")
    beta = model.backend.leg_approach(model.leg_index(leg), joints(q), T[:3, :3].T @ n)[0]
    return float(beta) if np.ndim(beta) == 0 else beta

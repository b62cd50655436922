"""Contact kinematics (paper IV-B): stance legs whose feet are fixed on a substrate.

A stance leg's chain runs body -> frame 4 (the foot tip, Table II) -> frame 7 (Table III), the
contact frame fixed to the substrate with z7 along the outward normal and x7 the substrate's
"uphill" reference (:func:`spidersym.plane.plane_rotation`). The leg's one redundant DOF is the
approach angle ``beta``: given the body pose, the contact point and ``beta``, the closed form gives
the four leg joints and the three passive spherical angles.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Union

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .. import numeric
from .._validate import scalar, unit_vector, vector
from ..errors import ContactError, JointLimitError, SpiderSymError, UnreachableError, ValidationError
from ..plane import Plane, plane_rotation
from ..pose import as_transform, invert, make_transform, so3_log
from .ik import Branch

if TYPE_CHECKING:
    from ..model import Leg, SpiderModel

__all__ = [
    "ContactSolution",
    "contact_frame",
    "nominal_stance",
    "contact_ik",
    "contact_fk",
    "BodyEstimate",
    "body_from_contacts",
    "robot_ik",
    "DEFAULT_BETA",
]

#: The optimum approach angle, 30 deg [rad] (Gao's peel angle).
DEFAULT_BETA = float(np.radians(30.0))

BetaSpec = Union[float, Mapping["Leg", float]]


@dataclass(frozen=True)
class ContactSolution:
    """One stance leg's contact IK.

    Attributes:
        q: leg joints theta1…theta4 [rad].
        spherical: theta5, theta6, theta7 [rad], ZYZ of the contact frame 7 in frame 4.
        phi: the metatarsus pitch used, in the facing leg plane [rad].
        branch: the IK branch of ``q``.
    """

    q: NDArray[np.float64]
    spherical: NDArray[np.float64]
    phi: float
    branch: Branch


def nominal_stance(model: SpiderModel, plane: Plane) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The body parallel to ``plane`` (``R_world_body`` = the plane's frame) at the nominal height over
    the plane's point, every leg in the nominal posture: ``(T_world_body, feet (8, 3) [m])``."""
    T = make_transform(plane.rotation, np.array(plane.point) + plane.n * model.nominal_height)
    feet = model.robot_fk(model.nominal_robot_q())[:, :3, 3] @ T[:3, :3].T + T[:3, 3]
    return T, feet


def contact_frame(p_world: ArrayLike, normal: ArrayLike) -> NDArray[np.float64]:
    """``T_world_contact`` (frame 7) at a contact point [m] with outward unit ``normal``."""
    return make_transform(plane_rotation(normal), vector(p_world, "p_world", 3))


def contact_ik(
    model: SpiderModel,
    leg: Leg,
    T_world_body: ArrayLike,
    p_world: ArrayLike,
    beta: float,
    normal: ArrayLike = (0.0, 0.0, 1.0),
    *,
    branch: Branch = Branch.FACING_KNEE_UP,
) -> ContactSolution:
    """Joints that put a leg's foot tip on ``p_world`` with approach angle ``beta``.

    Args:
        model: the robot model.
        leg: index or name.
        T_world_body: body pose, a 4x4 transform or a ZYZ pose 6-vector [m, rad].
        p_world: contact point, world frame [m].
        beta: approach angle [rad] to the substrate.
        normal: the substrate's outward unit normal, world frame.
        branch: which IK branch (default facing, knee up, as the generated C).

    Raises:
        UnreachableError: the foot cannot reach ``p_world`` with that ``beta`` (the message names the leg).
    """
    name = model.leg_name(leg)
    T = as_transform(T_world_body, "T_world_body")
    p = vector(p_world, "p_world", 3)
    b = scalar(beta, "beta")
    n = unit_vector(normal, "normal")
    if not isinstance(branch, Branch):
        raise ValidationError(f"branch must be a spidersym.kinematics.Branch, got {branch!r}")
    theta0 = model.mount_angles[model.leg_index(leg)]
    out = numeric.contact_ik_fn(branch.index)(T.reshape(16, order="F"), theta0, p, b, n, model.lengths)
    if out["valid"][0] < 0.5:
        # Re-run the free-flight pieces for a precise message (reach or approach angle).
        from .ik import leg_ik

        R = T[:3, :3]
        leg_ik(model, leg, R.T @ (p - T[:3, 3]), beta=b, normal_body=R.T @ n)
        raise UnreachableError(f"leg {name}: no contact solution at p_world = {p.tolist()}", leg=name)
    return ContactSolution(q=out["q"], spherical=out["spherical"], phi=float(out["phi"][0]), branch=branch)


def contact_fk(
    model: SpiderModel, leg: Leg, q: ArrayLike, spherical: ArrayLike, T_world_contact: ArrayLike
) -> NDArray[np.float64]:
    """Direct contact kinematics (IV-B-1): the body pose from one stance leg.

    ``T_world_body = T_world_7 · (T_body_4(q) · T_4_7(spherical))^-1``.

    Args:
        model: the robot model.
        leg: index or name.
        q: the leg's joints (4,) [rad].
        spherical: theta5, theta6, theta7 [rad].
        T_world_contact: the contact frame 7 in the world (see :func:`contact_frame`).
    """
    T_b4 = model.leg_fk(leg, vector(q, "q", 4))
    R47 = numeric.spherical_fn()(vector(spherical, "spherical", 3))["R"]
    T_b7 = T_b4 @ make_transform(R47, np.zeros(3))
    return as_transform(T_world_contact, "T_world_contact") @ invert(T_b7)


@dataclass(frozen=True)
class BodyEstimate:
    """The body pose from several stance legs and how well they agree.

    Attributes:
        T_world_body: the pose from the first leg.
        per_leg: leg name -> that leg's ``T_world_body``.
        position_spread: largest distance between two legs' body origins [m].
        angle_spread: largest rotation angle between two legs' body orientations [rad].
        consistent: both spreads within the tolerances asked for.
    """

    T_world_body: NDArray[np.float64]
    per_leg: dict[str, NDArray[np.float64]]
    position_spread: float
    angle_spread: float
    consistent: bool


def body_from_contacts(
    model: SpiderModel,
    stance: Mapping[Leg, tuple[ArrayLike, ArrayLike, ArrayLike]],
    *,
    tol_position: float = 1e-9,
    tol_angle: float = 1e-9,
    raise_on_mismatch: bool = False,
) -> BodyEstimate:
    """Direct contact kinematics over several stance legs, with a consistency check.

    Args:
        model: the robot model.
        stance: leg -> ``(q, spherical, T_world_contact)``.
        tol_position: largest accepted spread of the body origins [m].
        tol_angle: largest accepted spread of the body orientations [rad].
        raise_on_mismatch: raise :class:`ContactError` instead of returning ``consistent=False``.
    """
    if not stance:
        raise ValidationError("stance must name at least one leg")
    per_leg = {model.leg_name(leg): contact_fk(model, leg, *value) for leg, value in stance.items()}
    poses = list(per_leg.values())
    pos = max((float(np.linalg.norm(a[:3, 3] - b[:3, 3])) for a in poses for b in poses), default=0.0)
    ang = max((float(np.linalg.norm(so3_log(a[:3, :3] @ b[:3, :3].T))) for a in poses for b in poses), default=0.0)
    ok = pos <= tol_position and ang <= tol_angle
    if not ok and raise_on_mismatch:
        raise ContactError(
            f"stance legs {list(per_leg)} disagree on the body pose by {pos:.3g} m and {np.degrees(ang):.3g} deg "
            f"(tolerances {tol_position:g} m, {tol_angle:g} rad)"
        )
    return BodyEstimate(poses[0], per_leg, pos, ang, ok)


def _beta_for(model: SpiderModel, beta: BetaSpec, leg: Leg) -> float:
    if isinstance(beta, Mapping):
        by_name = {model.leg_name(k): v for k, v in beta.items()}
        return scalar(by_name.get(model.leg_name(leg), DEFAULT_BETA), f"beta[{model.leg_name(leg)}]")
    return scalar(beta, "beta")


def robot_ik(
    model: SpiderModel,
    T_world_body: ArrayLike,
    contacts: Mapping[Leg, ArrayLike],
    *,
    beta: BetaSpec = DEFAULT_BETA,
    normal: ArrayLike = (0.0, 0.0, 1.0),
    swing_q: ArrayLike | None = None,
    check_limits: bool = True,
) -> NDArray[np.float64]:
    """Joints of the whole robot for a body pose and a set of stance feet.

    Args:
        model: the robot model.
        T_world_body: body pose (4x4 or ZYZ 6-vector).
        contacts: stance leg -> contact point in the world [m] (any subset of legs).
        beta: approach angle [rad] for every stance leg, or a mapping leg -> angle (others 30 deg).
        normal: substrate outward unit normal, world frame.
        swing_q: joints of the legs not in ``contacts``: ``(4,)`` for all or ``(8, 4)``
            (rows of stance legs ignored); default the nominal posture.
        check_limits: choose, per stance leg, the first branch (in the standard order) inside the
            joint limits, and fail when there is none; without it, always facing/knee up.

    Returns:
        ``(8, 4)`` joints [rad] in index order.

    Raises:
        UnreachableError, JointLimitError: one error listing every failing leg by name.
    """
    T = as_transform(T_world_body, "T_world_body")
    n = unit_vector(normal, "normal")
    Q = model.nominal_robot_q()
    if swing_q is not None:
        sq = np.asarray(swing_q, dtype=np.float64)
        Q = np.tile(vector(sq, "swing_q", 4), (8, 1)) if sq.shape == (4,) else model._joints(sq, "swing_q").copy()
        if Q.shape != (8, 4):
            raise ValidationError(f"swing_q must have shape (4,) or (8, 4), got {sq.shape}")
    failures: list[tuple[str, SpiderSymError]] = []
    for leg, point in contacts.items():
        name = model.leg_name(leg)
        b = _beta_for(model, beta, leg)
        branches = list(Branch) if check_limits else [Branch.FACING_KNEE_UP]
        chosen = None
        error: SpiderSymError | None = None
        for br in branches:
            try:
                sol = contact_ik(model, leg, T, point, b, n, branch=br)
            except UnreachableError as exc:
                error = exc
                break
            if not check_limits or model.within_limits(sol.q):
                chosen = sol
                break
        if chosen is None:
            if error is None:
                margins = model.limit_margin(contact_ik(model, leg, T, point, b, n).q)
                worst = int(np.argmin(margins))
                error = JointLimitError(
                    f"leg {name}: no IK branch within the joint limits (facing/knee up misses theta{worst + 1}'s "
                    f"by {np.degrees(-margins[worst]):.3g} deg)"
                )
            failures.append((name, error))
            continue
        Q[model.leg_index(leg)] = chosen.q
    if failures:
        kind = UnreachableError if any(isinstance(e, UnreachableError) for _, e in failures) else JointLimitError
        lines = "; ".join(str(e) for _, e in failures)
        raise kind(f"robot_ik failed for {len(failures)} leg(s) [{', '.join(n for n, _ in failures)}]: {lines}")
    return Q

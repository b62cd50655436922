"""Contact kinematics (paper IV-B): stance legs whose feet are fixed on a substrate.

A stance leg's chain runs body -> frame 4 (the foot tip, Table II) -> frame 7 (Table III), the contact frame
fixed to the substrate with z7 along the outward normal and x7 the "uphill" reference
(:func:`spidersym.surfaces.contact_rotation`). The leg's one redundant DOF is the approach angle ``beta``:
given the body pose, the contact point and ``beta``, two metatarsus pitches in the facing leg plane give
``beta`` (:class:`~spidersym.kinematics.Pitch`) and each has the four branches of the free-flight IK, so a
stance leg has eight *candidates*, ``4 * pitch + branch``; the closed form gives each one's joints and the
three passive spherical angles.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from functools import cached_property
from typing import Union

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._validate import joints, scalar, unit_vector, vector
from ..backends.base import ModelLike, Status
from ..defaults import SUPPORT_BETA
from ..errors import ContactError, JointLimitError, SpiderSymError, UnreachableError, ValidationError
from ..kernels import kernel
from ..pose import as_transform, compose, invert, so3_log
from ..surfaces import Plane, contact_rotation
from .ik import Branch, Pitch, ankle_offset, best_beta

__all__ = [
    "ContactSolution",
    "contact_frame",
    "nominal_stance",
    "contact_ik",
    "contact_ik_candidates",
    "preferred",
    "contact_fk",
    "BodyEstimate",
    "body_from_contacts",
    "robot_ik",
    "DEFAULT_BETA",
    "candidate_index",
]

#: The optimum approach angle, 30 deg [rad] (Gao's peel angle).
DEFAULT_BETA = SUPPORT_BETA

BetaSpec = Union[float, Mapping]


def candidate_index(pitch: Pitch, branch: Branch) -> int:
    """The candidate number ``4 * pitch + branch`` (0…7)."""
    return 4 * pitch.index + branch.index


@dataclass(frozen=True)
class ContactSolution:
    """One stance leg's contact IK.

    Attributes:
        q: leg joints theta1…theta4 [rad].
        spherical: theta5, theta6, theta7 [rad], ZYZ of the contact frame 7 in frame 4. For a body parallel to
            the substrate theta6 = 90 deg and the documented first choice has the paper's ``theta5 = beta + 90 deg``
            (wrapped; see ``docs/conventions.md``).
        phi: the metatarsus pitch used, in the facing leg plane [rad] (``theta2 + theta3 + theta4``; on the folded
            branches ``pi`` minus that), computed on first use.
        branch: the free-flight IK branch of ``q``.
        pitch: which of the two pitches giving ``beta``.
        within_limits: whether ``q`` lies inside the joint limits.
    """

    q: NDArray[np.float64]
    spherical: NDArray[np.float64]
    branch: Branch
    pitch: Pitch
    within_limits: bool

    @property
    def candidate(self) -> int:
        """``4 * pitch + branch``."""
        return candidate_index(self.pitch, self.branch)

    @cached_property
    def phi(self) -> float:
        """The metatarsus pitch used, in the facing leg plane [rad] (it follows from ``q`` and the branch)."""
        return _facing_pitch(self.q, self.branch.index)


def nominal_stance(model: ModelLike, plane: Plane) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The body parallel to ``plane`` (``R_world_body`` = the plane's frame) at the nominal height over the
    plane's point, every leg in the nominal posture: ``(T_world_body, feet (n_legs, 3) [m])``."""
    T = compose(plane.rotation, np.array(plane.point) + plane.n * model.nominal_height)
    feet = model.backend.robot_fk(model.nominal_robot_q()) @ T[:3, :3].T + T[:3, 3]
    return T, feet


def contact_frame(p_world: ArrayLike, normal: ArrayLike) -> NDArray[np.float64]:
    """``T_world_contact`` (frame 7) at a contact point [m] with outward unit ``normal``."""
    return compose(contact_rotation(unit_vector(normal, "normal")), vector(p_world, "p_world", 3))


def _inputs(model: ModelLike, leg, T_world_body, p_world, beta, normal):
    T = as_transform(T_world_body, "T_world_body")
    return model.leg_index(leg), T, vector(p_world, "p_world", 3), scalar(beta, "beta"), unit_vector(normal, "normal")


#: The default substrate normal (a level floor), and as an array.
UP = (0.0, 0.0, 1.0)
_UP = np.array(UP)
_UP.setflags(write=False)
_BRANCHES, _PITCHES = tuple(Branch), tuple(Pitch)
_ND, _F64 = np.ndarray, np.dtype(np.float64)


def _facing_pitch(q: NDArray[np.float64], branch: int) -> float:
    """The pitch [rad] in the facing leg plane of a branch's joints: ``theta2 + theta3 + theta4``, on the folded
    branches ``pi`` minus it (their own plane is turned by pi), wrapped to (-pi, pi]."""
    _, t2, t3, t4 = q.tolist()
    phi = t2 + t3 + t4 if branch < 2 else math.pi - (t2 + t3 + t4)
    return math.pi - (math.pi - phi) % (2.0 * math.pi)


def _solution(q: NDArray[np.float64], spherical: NDArray[np.float64], c: int, inside: bool) -> ContactSolution:
    """Candidate ``c``'s joints and spherical angles as a :class:`ContactSolution`."""
    b = c % 4
    sol = object.__new__(ContactSolution)  # the frozen dataclass's fields without its object.__setattr__ calls; phi
    sol.__dict__.update(q=q, spherical=spherical, branch=_BRANCHES[b], pitch=_PITCHES[c // 4], within_limits=inside)
    return sol  # on first use


def _solutions(model: ModelLike, k: int, T, p, b, n) -> list[ContactSolution]:
    """Every candidate that reaches, in candidate order."""
    cand = model.backend.contact_ik_candidates(k, T, p, b, n)
    return [_solution(cand.q[c], cand.spherical[c], c, bool(cand.inside[c])) for c in np.flatnonzero(cand.valid).tolist()]


def _unreachable(model: ModelLike, k: int, T, p, b, n) -> UnreachableError:
    """The true reason no candidate reaches: the approach angle, or the ankle's distance from the hip."""
    name = model.leg_names[k]
    R = T[:3, :3]
    p_body, n_body = R.T @ (p - T[:3, 3]), R.T @ n
    best = best_beta(model, k, p_body, n_body)
    if abs(np.sin(b)) > np.sin(best) + 1e-12:
        return UnreachableError(
            f"leg {name}: approach angle beta = {np.degrees(b):.4g} deg is not reachable in the leg plane facing "
            f"p_world = {np.round(p, 6).tolist()}: |beta| must be <= {np.degrees(best):.4g} deg there",
            distance=abs(b) - best,
            leg=name,
        )
    phi, _ = model.backend.pitch(k, p_body, b, n_body)
    lo, hi = model.reach
    radii, off = zip(*(ankle_offset(model, k, p_body, ph) for ph in phi))
    return UnreachableError(
        f"leg {name}: p_world = {np.round(p, 6).tolist()} m is out of reach at beta = {np.degrees(b):.4g} deg: with either "
        f"pitch ({np.degrees(phi[0]):.4g} or {np.degrees(phi[1]):.4g} deg) the ankle P4 would be {radii[0]:.6g} or "
        f"{radii[1]:.6g} m from the hip, outside the reachable annulus [{lo:.6g}, {hi:.6g}] m by at least {min(off):.3g} m",
        distance=min(off),
        leg=name,
    )


def preferred(model: ModelLike, leg, T_world_body, p_world, beta, normal) -> ContactSolution:
    """:func:`contact_ik` without restrictions: the backend's preference rule in one call. Plain arrays on a
    backend that checks its inputs go straight to it (its check failing, the inputs are checked here for the
    error that names the value); anything else is checked and converted first."""
    backend, T, p = model.backend, T_world_body, p_world
    n = _UP if type(normal) is tuple and normal == UP else normal
    b = beta if type(beta) is float else float(beta) if isinstance(beta, float) else None
    if (b is not None and backend.checks_inputs and type(T) is _ND and type(p) is _ND and type(n) is _ND
            and T.dtype is _F64 and p.dtype is _F64 and n.dtype is _F64 and T.shape == (4, 4) and p.shape == n.shape == (3,)):
        k = model.leg_index(leg)  # float64 arrays of the right shapes: the backend checks the values
        try:
            out = backend.contact_ik(k, T, p, b, n)
        except ValidationError:
            _inputs(model, leg, T, p, b, n)  # the error that names the value
            raise
    else:
        k, T, p, b, n = _inputs(model, leg, T, p, beta, n)
        out = backend.contact_ik(k, T, p, b, n)
    q, spherical, c, status = out
    if status == Status.UNREACHABLE:
        raise _unreachable(model, k, T, p, b, n)
    c = int(c)
    sol = object.__new__(ContactSolution)  # as _solution, inline: this is the one-call path
    sol.__dict__.update(q=q, spherical=spherical, branch=_BRANCHES[c & 3], pitch=_PITCHES[c >> 2], within_limits=bool(status == Status.OK))
    return sol


def contact_ik(
    model: ModelLike,
    leg,
    T_world_body: ArrayLike,
    p_world: ArrayLike,
    beta: float,
    normal: ArrayLike = UP,
    *,
    branch: Branch | None = None,
    pitch: Pitch | None = None,
    within_limits: bool = False,
) -> ContactSolution:
    """Joints that put a leg's foot tip on ``p_world`` with approach angle ``beta``.

    Of the eight candidates (both pitches × four branches; ``branch`` and ``pitch`` restrict them), in the
    order pitch out then in, branches 0…3 (the documented first choice, out/facing/knee up, first), the first
    that reaches inside the joint limits is returned; where none does, the first that reaches, flagged
    ``within_limits=False`` (or, with ``within_limits``, a :class:`~spidersym.JointLimitError`).

    Args:
        model: the robot model.
        leg: index or name.
        T_world_body: body pose, a 4x4 transform or a ZYZ pose 6-vector [m, rad].
        p_world: contact point, world frame [m].
        beta: approach angle [rad] to the substrate.
        normal: the substrate's outward unit normal, world frame.
        branch: only this IK branch.
        pitch: only this pitch.
        within_limits: raise instead of returning a solution outside the joint limits.

    Raises:
        UnreachableError: no candidate reaches ``p_world`` with that ``beta`` (the message names the leg and why).
        JointLimitError: with ``within_limits``, every candidate that reaches leaves the joint limits.
    """
    if branch is None and pitch is None and not within_limits:
        return preferred(model, leg, T_world_body, p_world, beta, normal)
    for value, kind, what in ((branch, Branch, "branch"), (pitch, Pitch, "pitch")):
        if value is not None and not isinstance(value, kind):
            raise ValidationError(f"{what} must be a spidersym.kinematics.{kind.__name__} or None, got {value!r}")
    k, T, p, b, n = _inputs(model, leg, T_world_body, p_world, beta, normal)
    solutions = _solutions(model, k, T, p, b, n)
    allowed = [s for s in solutions if (branch is None or s.branch is branch) and (pitch is None or s.pitch is pitch)]
    if not allowed:
        if solutions:
            raise UnreachableError(
                f"leg {model.leg_names[k]}: no candidate with branch={branch} and pitch={pitch} reaches p_world = "
                f"{np.round(p, 6).tolist()} m at beta = {np.degrees(b):.4g} deg (others do: "
                f"{', '.join(f'{s.pitch.name.lower()}/{s.branch.name.lower()}' for s in solutions)})",
                leg=model.leg_names[k],
            )
        raise _unreachable(model, k, T, p, b, n)
    inside = [s for s in allowed if s.within_limits]
    if inside:
        return inside[0]
    if within_limits:
        margins = [float(np.min(np.minimum(s.q - model.lower, model.upper - s.q))) for s in allowed]
        raise JointLimitError(
            f"leg {model.leg_names[k]}: {len(allowed)} contact-IK candidate(s) reach p_world = {np.round(p, 6).tolist()} m "
            f"at beta = {np.degrees(b):.4g} deg, none inside the joint limits (the nearest misses by "
            f"{np.degrees(-max(margins)):.3g} deg)"
        )
    return allowed[0]


def contact_ik_candidates(
    model: ModelLike, leg, T_world_body: ArrayLike, p_world: ArrayLike, beta: float, normal: ArrayLike = (0.0, 0.0, 1.0)
) -> list[ContactSolution]:
    """The contact-IK candidates that reach ``p_world`` with approach angle ``beta``, in candidate order
    (pitch out then in, branches 0…3), each flagged inside or outside the joint limits (see :func:`contact_ik`).

    Of the eight candidates (two pitches × four branches) only those that reach are returned: eight where
    both pitches put the ankle P4 within the leg's reach, four where only one does (a nominal foot on an
    incline: the four of ``Pitch.OUT``; ``Pitch.IN`` would put the ankle beyond the femur and tibia's
    reach), none where neither does (the list is then empty; :func:`contact_ik` says why).
    """
    k, T, p, b, n = _inputs(model, leg, T_world_body, p_world, beta, normal)
    return _solutions(model, k, T, p, b, n)


def contact_fk(model: ModelLike, leg, q: ArrayLike, spherical: ArrayLike, T_world_contact: ArrayLike) -> NDArray[np.float64]:
    """Direct contact kinematics (IV-B-1): the body pose from one stance leg.

    ``T_world_body = T_world_7 · (T_body_4(q) · T_4_7(spherical))^-1``.

    Args:
        model: the robot model.
        leg: index or name.
        q: the leg's joints (4,) [rad].
        spherical: theta5, theta6, theta7 [rad].
        T_world_contact: the contact frame 7 in the world (see :func:`contact_frame`).
    """
    T_b4 = model.backend.leg_fk(model.leg_index(leg), vector(q, "q", 4))
    R47 = kernel("spherical")(vector(spherical, "spherical", 3))["R"]
    T_b7 = T_b4 @ compose(R47, np.zeros(3))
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
    model: ModelLike,
    stance: Mapping,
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
    if not isinstance(stance, Mapping) or not stance:
        raise ValidationError("stance must map at least one leg to (q, spherical, T_world_contact)")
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


def _per_leg(model: ModelLike, value, leg, name: str, default, check):
    if isinstance(value, Mapping):
        by_name = {model.leg_name(k): v for k, v in value.items()}
        return check(by_name.get(model.leg_name(leg), default), f"{name}[{model.leg_name(leg)}]")
    return check(value, name)


def robot_ik(
    model: ModelLike,
    T_world_body: ArrayLike,
    contacts: Mapping,
    *,
    beta: BetaSpec = DEFAULT_BETA,
    normal: ArrayLike | Mapping = (0.0, 0.0, 1.0),
    swing_q: ArrayLike | None = None,
    check_limits: bool = True,
) -> NDArray[np.float64]:
    """Joints of the whole robot for a body pose and a set of stance feet.

    Args:
        model: the robot model.
        T_world_body: body pose (4x4 or ZYZ 6-vector).
        contacts: stance leg -> contact point in the world [m] (any subset of legs).
        beta: approach angle [rad] for every stance leg, or a mapping leg -> angle (others 30 deg).
        normal: the substrate's outward unit normal (world frame) for every stance leg, or a mapping leg -> normal
            (feet on different surfaces; others +z).
        swing_q: joints of the legs not in ``contacts``: ``(4,)`` for all or ``(n_legs, 4)`` (rows of stance legs
            ignored); default the nominal posture.
        check_limits: each stance leg's first contact-IK candidate inside the joint limits, failing where there
            is none; without it, the first that reaches (see :func:`contact_ik`).

    Returns:
        ``(n_legs, 4)`` joints [rad] in index order.

    Raises:
        UnreachableError, JointLimitError: one error listing every failing leg by name.
    """
    if not isinstance(contacts, Mapping):
        raise ValidationError(f"contacts must map stance legs (index or name) to world points [m], got {type(contacts).__name__}")
    T = as_transform(T_world_body, "T_world_body")
    Q = np.tile(model.nominal_q, (model.n_legs, 1)).astype(np.float64)
    if swing_q is not None:
        sq = np.asarray(swing_q, dtype=np.float64)
        Q = np.tile(vector(sq, "swing_q", 4), (model.n_legs, 1)) if sq.shape == (4,) else model.robot_joints(sq, "swing_q").copy()
        if Q.shape != (model.n_legs, 4):
            raise ValidationError(f"swing_q must have shape (4,) or ({model.n_legs}, 4), got {sq.shape}")
    failures: list[tuple[str, SpiderSymError]] = []
    for leg, point in contacts.items():
        name = model.leg_name(leg)
        b = _per_leg(model, beta, leg, "beta", DEFAULT_BETA, lambda v, n: scalar(v, n))
        nrm = _per_leg(model, normal, leg, "normal", (0.0, 0.0, 1.0), unit_vector)
        try:
            sol = contact_ik(model, leg, T, point, b, nrm, within_limits=check_limits)
        except (UnreachableError, JointLimitError) as exc:
            failures.append((name, exc))
            continue
        Q[model.leg_index(leg)] = sol.q
    if failures:
        kind = UnreachableError if any(isinstance(e, UnreachableError) for _, e in failures) else JointLimitError
        lines = "; ".join(str(e) for _, e in failures)
        raise kind(f"robot_ik failed for {len(failures)} leg(s) [{', '.join(n for n, _ in failures)}]: {lines}")
    return joints(Q, "Q")

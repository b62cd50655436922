"""The body-pose problem: validated inputs and the per-iterate linearisation data."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from functools import cache, cached_property

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._validate import finite, scalar, vector
from ..errors import ContactError, ValidationError
from ..model import N_LEGS, SpiderModel
from ..plane import Plane
from ..pose import as_transform

__all__ = ["COMPONENTS", "Weights", "BodyPoseProblem", "Linearization", "linearize", "engine"]

#: Names of the body's tangent-space components: translation (m), world rotation vector (rad).
COMPONENTS = ("x", "y", "z", "rx", "ry", "rz")

#: Largest distance of a contact point from the substrate [m].
CONTACT_TOL = 1e-6


@dataclass(frozen=True)
class Weights:
    """Objective weights (each multiplies a squared error).

    Attributes:
        pose: per tangent component (x, y, z [1/m^2], rx, ry, rz [1/rad^2]) of the body's error.
        approach: stance approach angle from its optimum [1/rad^2].
        swing_target: swing foot from its target [1/m^2].
        swing_posture: swing joints from their posture [1/rad^2].
        step: joint increments of every leg (regularisation) [1/rad^2].
    """

    pose: tuple[float, ...] = (1e4, 1e4, 1e4, 1e2, 1e2, 1e2)
    approach: float = 1.0
    swing_target: float = 1e3
    swing_posture: float = 1.0
    step: float = 1e-3

    def __post_init__(self) -> None:
        pose = vector(self.pose, "weights.pose", 6)
        if np.any(pose < 0):
            raise ValidationError(f"weights.pose must be >= 0, got {pose.tolist()}")
        object.__setattr__(self, "pose", tuple(pose.tolist()))
        for name in ("approach", "swing_target", "swing_posture", "step"):
            value = scalar(getattr(self, name), f"weights.{name}")
            if value < 0:
                raise ValidationError(f"weights.{name} must be >= 0, got {value}")
            object.__setattr__(self, name, value)


_DEFAULT_WEIGHTS = Weights()


@dataclass(frozen=True)
class BodyPoseProblem:
    """Everything :func:`solve_body_pose` is asked, validated once.

    Attributes:
        model: the robot model.
        T_target: the target body pose (4x4).
        stance: stance leg indices, sorted.
        contacts: (g, 3) contact points in the world [m], in ``stance`` order.
        substrate: the substrate plane.
        beta_window: (low, high) hard window of the stance approach angle [rad].
        beta_opt: the approach angle aimed at [rad].
        hard: mask over :data:`COMPONENTS` of target components held exactly.
        weights: objective weights.
        swing_targets: leg index -> world point [m] for swing feet to follow (soft).
        swing_posture: (8, 4) posture of the swing legs [rad].
        q0: (8, 4) initial joints [rad] (branch continuity, and the swing posture by default).
    """

    model: SpiderModel
    T_target: NDArray[np.float64]
    stance: tuple[int, ...]
    contacts: NDArray[np.float64]
    substrate: Plane
    beta_window: tuple[float, float]
    beta_opt: float
    hard: NDArray[np.bool_]
    weights: Weights
    swing_targets: dict[int, NDArray[np.float64]] = field(default_factory=dict)
    swing_posture: NDArray[np.float64] | None = None
    q0: NDArray[np.float64] | None = None

    @cached_property
    def swing(self) -> tuple[int, ...]:
        """Legs not in stance."""
        return tuple(k for k in range(N_LEGS) if k not in self.stance)

    @cached_property
    def swing_rest(self) -> NDArray[np.float64]:
        """(8, 4) the swing posture clipped into the joint limits: where the swing legs go without swing
        targets (read-only)."""
        out = np.clip(self.swing_posture, self.model.lower, self.model.upper)
        out.setflags(write=False)
        return out

    def retarget(self, T_target: NDArray[np.float64]) -> BodyPoseProblem:
        """The same problem for another target, a 4x4 transform already validated (no checks: for
        per-tick loops; see :class:`~spidersym.optimize.BodyPoseTracker`)."""
        new = object.__new__(BodyPoseProblem)
        new.__dict__.update(self.__dict__)
        new.__dict__["T_target"] = T_target
        return new

    @classmethod
    def create(
        cls,
        model: SpiderModel,
        target: ArrayLike,
        contacts: Mapping,
        *,
        substrate: Plane,
        q0: ArrayLike | None = None,
        beta_window: Sequence[float] = (np.radians(25.0), np.radians(35.0)),
        beta_opt: float = np.radians(30.0),
        hard: Sequence[str] = (),
        weights: Weights | None = None,
        swing_targets: Mapping | None = None,
        swing_posture: ArrayLike | None = None,
    ) -> BodyPoseProblem:
        """Validate the inputs (see :func:`spidersym.optimize.solve_body_pose`)."""
        if not isinstance(model, SpiderModel):
            raise ValidationError(f"model must be a SpiderModel, got {type(model).__name__}")
        if not isinstance(substrate, Plane):
            raise ValidationError(f"substrate must be a spidersym.Plane, got {type(substrate).__name__}")
        T = as_transform(target, "target")
        if weights is not None and not isinstance(weights, Weights):
            raise ValidationError(f"weights must be a spidersym.optimize.Weights, got {type(weights).__name__}")
        if not isinstance(contacts, Mapping):
            raise ValidationError("contacts must map stance legs (index or name) to world points")
        stance = sorted({model.leg_index(leg) for leg in contacts})
        if len(stance) != len(contacts):
            raise ValidationError("contacts names a leg twice (by index and by name)")
        index = {model.leg_index(leg): leg for leg in contacts}
        try:
            points = np.array([contacts[index[k]] for k in stance], dtype=np.float64).reshape(len(stance), 3)
            finite(points, "contacts")
        except (ValueError, TypeError):  # name the culprit
            for k in stance:
                vector(contacts[index[k]], f"contacts[{model.leg_names[k]}]", 3)
            raise
        off = (points - np.array(substrate.point)) @ substrate.n
        for k, p, d in zip(stance, points, off):
            if abs(d) > CONTACT_TOL:
                raise ContactError(
                    f"contact point of {model.leg_names[k]} {p.tolist()} is {d:.3g} m off the substrate (tolerance {CONTACT_TOL:g} m)"
                )
        hard_mask = np.zeros(6, dtype=bool)
        for name in hard:
            if name not in COMPONENTS:
                raise ValidationError(f"unknown hard component {name!r}; valid are {', '.join(COMPONENTS)}")
            hard_mask[COMPONENTS.index(name)] = True
        if len(stance) < 3 and not hard_mask.all():
            raise ValidationError(
                f"{len(stance)} stance leg(s): at least 3 are needed unless every pose component is hard (hard={list(COMPONENTS)})"
            )
        lo, hi = (scalar(b, "beta_window") for b in beta_window)
        if not -np.pi / 2 < lo < hi < np.pi / 2:
            raise ValidationError(f"beta_window must satisfy -pi/2 < low < high < pi/2 rad, got ({lo}, {hi})")
        bopt = scalar(beta_opt, "beta_opt")
        if not lo <= bopt <= hi:
            raise ValidationError(f"beta_opt = {bopt} rad must lie in beta_window [{lo}, {hi}] rad")
        q0_arr = None if q0 is None else model._joints(q0, "q0")
        if q0_arr is not None and q0_arr.shape != (N_LEGS, 4):
            raise ValidationError(f"q0 must have shape (8, 4), got {q0_arr.shape}")
        posture = q0_arr if swing_posture is None else model._joints(swing_posture, "swing_posture")
        if posture is not None and posture.shape == (4,):
            posture = np.tile(posture, (N_LEGS, 1))
        if posture is None:
            posture = model.nominal_robot_q()
        if posture.shape != (N_LEGS, 4):
            raise ValidationError(f"swing_posture must have shape (4,) or (8, 4), got {posture.shape}")
        targets = {}
        for leg, p in (swing_targets or {}).items():
            k = model.leg_index(leg)
            if k in stance:
                raise ValidationError(f"leg {model.leg_names[k]} is in stance and cannot have a swing target")
            targets[k] = vector(p, f"swing_targets[{model.leg_names[k]}]", 3)
        return cls(
            model=model,
            T_target=T,
            stance=tuple(stance),
            contacts=points,
            substrate=substrate,
            beta_window=(lo, hi),
            beta_opt=bopt,
            hard=hard_mask,
            weights=weights or _DEFAULT_WEIGHTS,
            swing_targets=targets,
            swing_posture=posture,
            q0=q0_arr,
        )


@dataclass(frozen=True)
class Linearization:
    """Kinematics of all eight legs at one iterate, world frame.

    Attributes:
        foot: (8, 3) foot positions [m]; approach: (8, 3) approach vectors;
        J: (8, 3, 3 + 3 + 4) d foot / d (v, w, q_k); Ja: (8, 3, 10) d approach / d (v, w, q_k);
        beta: (8,) approach angles to the substrate [rad].
    """

    foot: NDArray[np.float64]
    approach: NDArray[np.float64]
    J: NDArray[np.float64]
    Ja: NDArray[np.float64]
    beta: NDArray[np.float64]


def _skew_batch(v: NDArray[np.float64]) -> NDArray[np.float64]:
    out = np.zeros(v.shape[:-1] + (3, 3))
    out[..., 0, 1], out[..., 0, 2] = -v[..., 2], v[..., 1]
    out[..., 1, 0], out[..., 1, 2] = v[..., 2], -v[..., 0]
    out[..., 2, 0], out[..., 2, 1] = -v[..., 1], v[..., 0]
    return out


def _cross(a: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.float64]:
    """Row-wise cross product of (..., 3) arrays (cheaper than np.cross for small batches)."""
    return np.stack(
        [a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1], a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2], a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]],
        axis=-1,
    )


@cache
def engine(model: SpiderModel):
    """The kinematics the solver's inner loop uses: the compiled C where a compiler exists, else NumPy."""
    import warnings

    from ..fast import fast_kinematics

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            return fast_kinematics(model)
        except Exception:  # a broken compiler: the NumPy reference does the same job
            from ..fast import NumpyKinematics

            return NumpyKinematics(model)


def linearize(model: SpiderModel, T: NDArray[np.float64], Q: NDArray[np.float64], normal: NDArray[np.float64]) -> Linearization:
    """Feet, approach vectors, their Jacobians and approach angles of every leg.

    The approach vector's Jacobian is geometric: theta1 turns ``a`` about z_B, theta2…theta4 about
    z4 (= z1, the leg plane's normal), so ``d a / d theta1 = z_B × a`` and ``d a / d theta_j = z4 × a``.
    """
    R, p = T[:3, :3], T[:3, 3]
    Tb, Jb = engine(model).robot_kinematics(Q)
    foot = Tb[:, :3, 3] @ R.T + p
    a_b = Tb[:, :3, 0]
    z4 = Tb[:, :3, 2]
    Ja_b = np.zeros((N_LEGS, 3, 4))
    Ja_b[:, 0, 0], Ja_b[:, 1, 0] = -a_b[:, 1], a_b[:, 0]  # z_B x a
    Ja_b[:, :, 1] = _cross(z4, a_b)  # z4 x a, the same for theta2..theta4
    Ja_b[:, :, 2] = Ja_b[:, :, 1]
    Ja_b[:, :, 3] = Ja_b[:, :, 1]
    a = a_b @ R.T
    J = np.empty((N_LEGS, 3, 10))
    J[:, :, :3] = np.eye(3)
    J[:, :, 3:6] = -_skew_batch(foot - p)  # w x (x - p) = -[x - p]x w
    J[:, :, 6:] = R @ Jb
    Ja = np.zeros((N_LEGS, 3, 10))
    Ja[:, :, 3:6] = -_skew_batch(a)
    Ja[:, :, 6:] = R @ Ja_b
    beta = np.arcsin(np.clip(-(a @ normal), -1.0, 1.0))
    return Linearization(foot, a, J, Ja, beta)

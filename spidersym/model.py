"""The constant robot model: lengths, mount angles, joint limits, nominal posture, mass.

:class:`SpiderModel` is a frozen value: every field is checked when it is built, and it never
changes afterwards. Kinematics that depend only on the model and the joints (forward kinematics,
Jacobians, the leg's points) are methods; they evaluate the SymPy derivation through
:mod:`spidersym.numeric`.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field, fields
from functools import cached_property
from os import PathLike
from typing import Any, Union

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import kinematics as _kin
from . import numeric
from ._validate import as_float_array, finite
from .errors import UnknownLegError, ValidationError

__all__ = ["SpiderModel", "Leg", "LEG_NAMES", "GROUP_A", "GROUP_B", "N_LEGS", "N_JOINTS", "JOINT_NAMES"]

#: Number of legs and of actuated joints per leg.
N_LEGS = 8
N_JOINTS = 4
#: Leg names by index k (mount angle 22.5° + 45°·k, counter-clockwise seen from above).
LEG_NAMES: tuple[str, ...] = ("L1", "L2", "L3", "L4", "R4", "R3", "R2", "R1")
#: Joint names of one leg, q = (theta1, theta2, theta3, theta4).
JOINT_NAMES: tuple[str, ...] = ("theta1", "theta2", "theta3", "theta4")
#: Alternate-tetrapod groups (leg names).
GROUP_A: tuple[str, ...] = ("R1", "R3", "L2", "L4")
GROUP_B: tuple[str, ...] = ("R2", "R4", "L1", "L3")

#: A leg, by index 0…7 or by name ("L1" … "R1").
Leg = Union[int, str, np.integer]

_DEG = math.pi / 180.0


def _floats(value: Any, name: str, shape: tuple[int, ...]) -> tuple:
    arr = as_float_array(value, name)
    if arr.shape != shape:
        raise ValidationError(f"{name} must have shape {shape}, got shape {arr.shape}")
    finite(arr, name)
    return tuple(map(tuple, arr.tolist())) if len(shape) == 2 else tuple(arr.tolist())


@dataclass(frozen=True)
class SpiderModel:
    """Eight identical 4-DOF legs on a round body (paper section IV, Table II).

    Attributes:
        len_hip: body centre to hip, along the mount direction [m].
        len_f: femur length, hip to knee [m].
        len_t: tibia length, knee to the metatarsus joint P4 [m].
        len_m: metatarsus length, P4 to the foot tip [m].
        mount_angles: theta0 of each leg, index order [rad].
        joint_limits: ``(lower, upper)`` of theta1…theta4, the same for every leg [rad],
            each within [-pi, pi].
        nominal_q: the nominal posture (theta1…theta4) [rad], inside the limits.
        mass: total mass [kg].
        leg_names: the legs' names, index order.
    """

    len_hip: float = 0.050
    len_f: float = 0.060
    len_t: float = 0.060
    len_m: float = 0.050
    mount_angles: tuple[float, ...] = tuple((22.5 + 45.0 * k) * _DEG for k in range(N_LEGS))
    joint_limits: tuple[tuple[float, float], ...] = (
        (-30.0 * _DEG, 30.0 * _DEG),
        (-60.0 * _DEG, 90.0 * _DEG),
        (-150.0 * _DEG, 0.0),
        (-120.0 * _DEG, 30.0 * _DEG),
    )
    nominal_q: tuple[float, ...] = (0.0, 30.0 * _DEG, -80.0 * _DEG, 20.0 * _DEG)
    mass: float = 0.5
    leg_names: tuple[str, ...] = field(default=LEG_NAMES)

    def __post_init__(self) -> None:
        for name in ("len_hip", "len_f", "len_t", "len_m", "mass"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
                raise ValidationError(f"{name} must be a number, got {value!r}")
            if not math.isfinite(value) or value <= 0:
                unit = "kg" if name == "mass" else "m"
                raise ValidationError(f"{name} must be a positive finite length/mass in {unit}, got {value!r}")
            object.__setattr__(self, name, float(value))
        object.__setattr__(self, "mount_angles", _floats(self.mount_angles, "mount_angles", (N_LEGS,)))
        limits = _floats(self.joint_limits, "joint_limits", (N_JOINTS, 2))
        for j, (lo, hi) in enumerate(limits):
            if not lo < hi:
                raise ValidationError(
                    f"joint_limits of {JOINT_NAMES[j]}: lower {lo!r} rad must be below upper {hi!r} rad"
                )
            if lo < -math.pi or hi > math.pi:
                raise ValidationError(
                    f"joint_limits of {JOINT_NAMES[j]} must lie within [-pi, pi] rad, got ({lo!r}, {hi!r})"
                )
        object.__setattr__(self, "joint_limits", limits)
        nominal = _floats(self.nominal_q, "nominal_q", (N_JOINTS,))
        for j, value in enumerate(nominal):
            lo, hi = limits[j]
            if not lo <= value <= hi:
                raise ValidationError(
                    f"nominal_q {JOINT_NAMES[j]} = {value!r} rad lies outside its limits [{lo!r}, {hi!r}] rad"
                )
        object.__setattr__(self, "nominal_q", nominal)
        names = tuple(self.leg_names)
        if len(names) != N_LEGS or not all(isinstance(n, str) and n for n in names) or len(set(names)) != N_LEGS:
            raise ValidationError(f"leg_names must be {N_LEGS} distinct non-empty strings, got {names!r}")
        object.__setattr__(self, "leg_names", names)

    def __hash__(self) -> int:
        # computed once: models key the caches of compiled kinematics, looked up in inner loops
        value = self.__dict__.get("_hash")
        if value is None:
            value = hash(tuple(getattr(self, f.name) for f in fields(self)))
            object.__setattr__(self, "_hash", value)
        return value

    def __getstate__(self) -> dict[str, Any]:
        state = dict(self.__dict__)
        state.pop("_hash", None)  # (string hashes differ between processes)
        return state

    # ------------------------------------------------------------------ construction, I/O
    @classmethod
    def default(cls) -> SpiderModel:
        """The default model of the project's conventions."""
        return cls()

    def to_dict(self) -> dict[str, Any]:
        """Plain-JSON form (SI units, radians)."""
        return {f.name: _jsonable(getattr(self, f.name)) for f in fields(self)}

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> SpiderModel:
        """Build from :meth:`to_dict`'s form; missing fields take their defaults."""
        if not isinstance(data, dict):
            raise ValidationError(f"a model must be a JSON object, got {type(data).__name__}")
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(data) - known)
        if unknown:
            raise ValidationError(f"unknown model field(s) {unknown}; valid fields are {sorted(known)}")
        return cls(**data)

    def to_json(self) -> str:
        """JSON text of :meth:`to_dict`."""
        return json.dumps(self.to_dict(), indent=2)

    @classmethod
    def from_json(cls, path: str | PathLike[str]) -> SpiderModel:
        """Read a model from a JSON file (the form of :meth:`to_dict`)."""
        try:
            with open(path, encoding="utf-8") as fh:
                data = json.load(fh)
        except OSError as exc:
            raise ValidationError(f"cannot read model file {str(path)!r}: {exc.strerror}") from exc
        except json.JSONDecodeError as exc:
            raise ValidationError(f"model file {str(path)!r} is not valid JSON: {exc}") from exc
        return cls.from_dict(data)

    # ------------------------------------------------------------------ arrays and lookup
    @property
    def lengths(self) -> tuple[float, float, float, float]:
        """``(len_hip, len_f, len_t, len_m)`` [m]."""
        return (self.len_hip, self.len_f, self.len_t, self.len_m)

    @cached_property
    def mount_angles_array(self) -> NDArray[np.float64]:
        """Mount angles theta0, shape (8,) [rad] (read-only)."""
        return _frozen(np.array(self.mount_angles))

    @cached_property
    def lower(self) -> NDArray[np.float64]:
        """Lower joint limits, shape (4,) [rad] (read-only)."""
        return _frozen(np.array([lo for lo, _ in self.joint_limits]))

    @cached_property
    def upper(self) -> NDArray[np.float64]:
        """Upper joint limits, shape (4,) [rad] (read-only)."""
        return _frozen(np.array([hi for _, hi in self.joint_limits]))

    @cached_property
    def nominal(self) -> NDArray[np.float64]:
        """Nominal posture, shape (4,) [rad] (read-only)."""
        return _frozen(np.array(self.nominal_q))

    @cached_property
    def nominal_height(self) -> float:
        """Height of the body origin over the feet in the nominal posture [m] (0.04096 m by default)."""
        return float(-self.leg_fk(0, self.nominal)[2, 3])

    @property
    def reach(self) -> tuple[float, float]:
        """Inner and outer radius of the ankle's (P4's) annulus about the hip [m]."""
        return (abs(self.len_f - self.len_t), self.len_f + self.len_t)

    def leg_index(self, leg: Leg) -> int:
        """Index 0…7 of a leg given by index or name (names are case-insensitive)."""
        if isinstance(leg, (int, np.integer)) and not isinstance(leg, bool):
            if 0 <= int(leg) < N_LEGS:
                return int(leg)
            raise UnknownLegError(f"leg index {int(leg)} is out of range 0..{N_LEGS - 1}")
        if isinstance(leg, str):
            upper = [n.upper() for n in self.leg_names]
            if leg.upper() in upper:
                return upper.index(leg.upper())
            raise UnknownLegError(f"unknown leg {leg!r}; valid names are {', '.join(self.leg_names)}")
        raise UnknownLegError(f"a leg is an index 0..{N_LEGS - 1} or a name in {self.leg_names}, got {leg!r}")

    def leg_name(self, leg: Leg) -> str:
        """Name of a leg given by index or name."""
        return self.leg_names[self.leg_index(leg)]

    def within_limits(self, q: ArrayLike, tol: float = 0.0, *, checked: bool = True) -> NDArray[np.bool_]:
        """Whether joint vectors ``(..., 4)`` lie inside the limits (widened by ``tol`` rad).

        ``checked=False`` skips the input checks (for solvers' inner loops: ``q`` must be a finite float
        array of shape ``(..., 4)``).
        """
        arr = self._joints(q) if checked else q
        if tol:
            return ((arr >= self.lower - tol) & (arr <= self.upper + tol)).all(axis=-1)
        return ((arr >= self.lower) & (arr <= self.upper)).all(axis=-1)

    def limit_margin(self, q: ArrayLike) -> NDArray[np.float64]:
        """Signed distance of each joint to its nearest limit [rad], ``(..., 4)``; negative outside."""
        arr = self._joints(q)
        return np.minimum(arr - self.lower, self.upper - arr)

    # ------------------------------------------------------------------ forward kinematics
    def _joints(self, q: ArrayLike, name: str = "q") -> NDArray[np.float64]:
        arr = as_float_array(q, name)
        if arr.ndim == 0 or arr.shape[-1] != N_JOINTS:
            raise ValidationError(f"{name} must have shape (4,) or (N, 4) (theta1..theta4 in rad), got shape {arr.shape}")
        return finite(arr, name)

    def _eval(self, fn: numeric.ProgramFunction, leg: Leg, q: ArrayLike) -> dict[str, NDArray[np.float64]]:
        theta0 = self.mount_angles[self.leg_index(leg)]
        return fn(theta0, self._joints(q), self.lengths)

    def leg_fk(self, leg: Leg, q: ArrayLike) -> NDArray[np.float64]:
        """``T_body_foot``: frame 4 (foot tip, x = approach vector) in the body frame.

        Args:
            leg: index 0…7 or name.
            q: joints (theta1…theta4) [rad], shape ``(4,)`` or ``(N, 4)``.

        Returns:
            ``(4, 4)`` or ``(N, 4, 4)`` homogeneous transforms [m].
        """
        return self._eval(numeric.leg_fk_fn(), leg, q)["T"]

    def leg_points(self, leg: Leg, q: ArrayLike) -> NDArray[np.float64]:
        """Hip, knee, tibia end (P4) and foot tip in the body frame [m], ``(..., 4, 3)``."""
        return self._eval(numeric.leg_points_fn(), leg, q)["points"]

    def leg_jacobian(self, leg: Leg, q: ArrayLike) -> NDArray[np.float64]:
        """Foot-position Jacobian d p_body / d q [m/rad], ``(..., 3, 4)``."""
        return self._eval(numeric.leg_jacobian_fn(), leg, q)["J"]

    def approach_jacobian(self, leg: Leg, q: ArrayLike) -> NDArray[np.float64]:
        """Approach-vector Jacobian d a_body / d q [1/rad], ``(..., 3, 4)``."""
        return self._eval(numeric.leg_jacobian_fn(), leg, q)["Ja"]

    def robot_fk(self, Q: ArrayLike) -> NDArray[np.float64]:
        """Every foot's ``T_body_foot`` for the robot's joints ``Q`` of shape ``(8, 4)`` or
        ``(N, 8, 4)``; returns ``(8, 4, 4)`` or ``(N, 8, 4, 4)``.
        """
        arr = self._joints(Q, "Q")
        if arr.ndim < 2 or arr.shape[-2] != N_LEGS:
            raise ValidationError(f"Q must have shape (8, 4) or (N, 8, 4), got shape {arr.shape}")
        return numeric.leg_fk_fn()(self.mount_angles_array, arr, self.lengths)["T"]

    def nominal_robot_q(self) -> NDArray[np.float64]:
        """The nominal posture for every leg, shape (8, 4) [rad]."""
        return np.tile(self.nominal, (N_LEGS, 1))

    # ------------------------------------------------------------------ inverse kinematics
    def leg_ik(
        self,
        leg: Leg,
        p_body: ArrayLike,
        phi: float | None = None,
        *,
        beta: float | None = None,
        normal_body: ArrayLike = (0.0, 0.0, 1.0),
        within_limits: bool = False,
    ) -> NDArray[np.float64]:
        """Free-flight IK: every solution ``(m, 4)`` for a foot target; see :func:`spidersym.kinematics.leg_ik`."""
        return _kin.leg_ik(self, leg, p_body, phi, beta=beta, normal_body=normal_body, within_limits=within_limits)

    def leg_ik_branches(self, leg: Leg, p_body: ArrayLike, phi: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
        """All four branches, batched: ``q (..., 4, 4)``, ``valid (..., 4)``; see :func:`spidersym.kinematics.leg_ik_branches`."""
        return _kin.leg_ik_branches(self, leg, p_body, phi)

    def approach_angle(self, leg: Leg, q: ArrayLike, T_world_body: ArrayLike, normal: ArrayLike = (0.0, 0.0, 1.0)):
        """Approach angle [rad] of a leg to a substrate; see :func:`spidersym.kinematics.approach_angle`."""
        return _kin.approach_angle(self, leg, q, T_world_body, normal)

    def contact_ik(
        self,
        leg: Leg,
        T_world_body: ArrayLike,
        p_world: ArrayLike,
        beta: float,
        normal: ArrayLike = (0.0, 0.0, 1.0),
        *,
        branch: _kin.Branch = _kin.Branch.FACING_KNEE_UP,
    ) -> _kin.ContactSolution:
        """Contact IK of a stance leg; see :func:`spidersym.kinematics.contact_ik`."""
        return _kin.contact_ik(self, leg, T_world_body, p_world, beta, normal, branch=branch)

    def contact_fk(self, leg: Leg, q: ArrayLike, spherical: ArrayLike, T_world_contact: ArrayLike) -> NDArray[np.float64]:
        """Body pose from one stance leg; see :func:`spidersym.kinematics.contact_fk`."""
        return _kin.contact_fk(self, leg, q, spherical, T_world_contact)

    def robot_ik(self, T_world_body: ArrayLike, contacts: dict, **kwargs: Any) -> NDArray[np.float64]:
        """Whole-robot joints ``(8, 4)`` for a body pose and stance feet; see :func:`spidersym.kinematics.robot_ik`."""
        return _kin.robot_ik(self, T_world_body, contacts, **kwargs)


def _frozen(arr: NDArray[np.float64]) -> NDArray[np.float64]:
    arr.setflags(write=False)
    return arr


def _jsonable(value: Any) -> Any:
    if isinstance(value, tuple):
        return [_jsonable(v) for v in value]
    return value

"""The checks of a :class:`~spidersym.SpiderModel`'s fields: each takes what was given and returns it normalised
(plain floats and tuples) or raises :class:`~spidersym.ValidationError` naming the field, the value and the valid
range. The model calls them once, when it is built."""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence
from typing import Any

import numpy as np

from ._validate import as_float_array, finite, scalar
from .defaults import MAX_LEGS
from .dh import JOINT_NAMES, LENGTH_NAMES
from .errors import SpiderSymWarning, ValidationError

__all__ = ["N_JOINTS", "LINK_RADIUS", "PLAUSIBLE_LENGTH", "floats", "positive", "leg_count", "joint_limits",
           "nominal_posture", "leg_names", "fraction", "torque_limits", "per_joint", "check_mounts", "warn_implausible"]

#: Actuated joints per leg (:data:`spidersym.dh.JOINT_NAMES`).
N_JOINTS = len(JOINT_NAMES)
#: The legs' segments are capsules of this radius [m] (leg clearance, hip spacing, URDF/MJCF geometry).
LINK_RADIUS = 0.004
#: Lengths outside this range [m] draw a plausibility warning (millimetres given for metres, say).
PLAUSIBLE_LENGTH = (1e-3, 1.0)


def floats(value: Any, name: str, shape: tuple[int, ...]) -> tuple:
    """``value`` as finite floats of ``shape`` (one or two axes), as (nested) tuples."""
    arr = as_float_array(value, name)
    if arr.shape != shape:
        raise ValidationError(f"{name} must have shape {shape}, got shape {arr.shape}")
    finite(arr, name)
    return tuple(map(tuple, arr.tolist())) if len(shape) == 2 else tuple(arr.tolist())


def positive(value: Any, name: str, unit: str) -> float:
    """``value`` as a positive finite float, in ``unit``."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
        raise ValidationError(f"{name} must be a number in {unit}, got {value!r}")
    if not math.isfinite(value) or value <= 0:
        raise ValidationError(f"{name} must be a positive finite number in {unit}, got {value!r}")
    return float(value)


def leg_count(n_legs: Any, mount_angles: Any, names: Any) -> int:
    """The number of legs: ``n_legs``, else that of ``mount_angles`` or ``names``, else 8; even, 4 … MAX_LEGS."""
    n = n_legs
    for other in (mount_angles, names):
        if n is None and other is not None and not isinstance(other, str) and np.ndim(other) == 1:
            n = len(other)  # (anything else: its own check names it)
    if n is None:
        return 8
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 4 or n % 2 or n > MAX_LEGS:
        raise ValidationError(f"n_legs must be an even integer in 4..{MAX_LEGS}, got {n!r}")
    return int(n)


def joint_limits(value: Any) -> tuple[tuple[float, float], ...]:
    """``(lower, upper)`` of each joint [rad]: lower below upper, both within [-pi, pi]."""
    limits = floats(value, "joint_limits", (N_JOINTS, 2))
    for j, (lo, hi) in enumerate(limits):
        if not lo < hi:
            raise ValidationError(f"joint_limits of {JOINT_NAMES[j]}: lower {lo!r} rad must be below upper {hi!r} rad")
        if lo < -math.pi or hi > math.pi:
            raise ValidationError(f"joint_limits of {JOINT_NAMES[j]} must lie within [-pi, pi] rad, got ({lo!r}, {hi!r})")
    return limits


def nominal_posture(value: Any, limits: Sequence[tuple[float, float]]) -> tuple[float, ...]:
    """The nominal joints [rad], each inside its ``limits``."""
    nominal = floats(value, "nominal_q", (N_JOINTS,))
    for j, q in enumerate(nominal):
        lo, hi = limits[j]
        if not lo <= q <= hi:
            raise ValidationError(f"nominal_q {JOINT_NAMES[j]} = {q!r} rad lies outside its limits [{lo!r}, {hi!r}] rad")
    return nominal


def leg_names(value: Any, n: int, default: tuple[str, ...]) -> tuple[str, ...]:
    """``n`` distinct (case-insensitive) non-empty names; ``default`` where ``value`` is None."""
    if value is not None and (isinstance(value, str) or np.ndim(value) != 1):
        raise ValidationError(f"leg_names must be {n} distinct non-empty strings (case-insensitive), got {value!r}")
    names = default if value is None else tuple(value)
    if len(names) != n or not all(isinstance(s, str) and s for s in names) or len({s.upper() for s in names}) != n:
        raise ValidationError(f"leg_names must be {n} distinct non-empty strings (case-insensitive), got {names!r}")
    return names


def fraction(value: Any, name: str) -> float:
    """``value`` as a float in [0, 1]."""
    frac = scalar(value, name)
    if not 0.0 <= frac <= 1.0:
        raise ValidationError(f"{name} must be in [0, 1], got {frac!r}")
    return frac


def per_joint(value: Any, name: str, n_legs: int, unit: str) -> tuple:
    """A positive figure per joint [``unit``]: shape ``(4,)`` (every leg alike) or ``(n_legs, 4)``."""
    arr = as_float_array(value, name)
    if arr.shape not in ((N_JOINTS,), (n_legs, N_JOINTS)):
        raise ValidationError(f"{name} must have shape ({N_JOINTS},) or ({n_legs}, {N_JOINTS}) [{unit}], got shape {arr.shape}")
    if not np.isfinite(arr).all() or arr.min() <= 0:
        raise ValidationError(f"{name} must be finite and > 0 {unit} for every joint, got {arr.tolist()!r}")
    return tuple(float(v) for v in arr) if arr.ndim == 1 else tuple(tuple(float(v) for v in row) for row in arr)


def torque_limits(value: Any, n_legs: int = 8) -> tuple:
    """Each motor's torque limit [N m], positive: ``(4,)`` or ``(n_legs, 4)``."""
    return per_joint(value, "torque_limits", n_legs, "N m")


def check_mounts(mounts: Sequence[float], len_hip: float, names: Sequence[str]) -> None:
    """Mount angles counter-clockwise within one turn, neighbouring hips apart by more than a leg's thickness."""
    n = len(mounts)
    steps = [mounts[k + 1] - mounts[k] for k in range(n - 1)] + [mounts[0] + 2 * math.pi - mounts[-1]]
    for k, step in enumerate(steps):
        j = (k + 1) % n
        gap = 2.0 * len_hip * math.sin(max(step, 0.0) / 2.0)
        if step <= 0 or gap < 2.0 * LINK_RADIUS:
            raise ValidationError(
                f"mount angles of {names[k]} ({math.degrees(mounts[k]):.4g} deg) and {names[j]} "
                f"({math.degrees(mounts[j]):.4g} deg) put their hips {gap * 1e3:.3g} mm apart: they must increase "
                f"counter-clockwise within one turn, with neighbouring hips more than a leg's thickness "
                f"({2e3 * LINK_RADIUS:g} mm, two link radii) apart"
            )


def warn_implausible(lengths: Sequence[float], stacklevel: int) -> None:
    """A warning for each length outside :data:`PLAUSIBLE_LENGTH` (in the order of ``LENGTH_NAMES``); ``stacklevel``
    as for :func:`warnings.warn`, counted from this function."""
    lo, hi = PLAUSIBLE_LENGTH
    for name, value in zip(LENGTH_NAMES, lengths):
        if not lo <= value <= hi:
            warnings.warn(
                f"spidersym: {name} = {value:g} m is not a plausible leg segment (expected {lo:g}..{hi:g} m); "
                f"lengths are in metres (60 mm is 0.06)",
                SpiderSymWarning,
                stacklevel=stacklevel,
            )

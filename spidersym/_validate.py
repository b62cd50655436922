"""Input checks shared by the public API. Each raises :class:`ValidationError` naming the value."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .errors import ValidationError

#: Tolerance on |n| - 1 for a unit normal, and on R^T R - I for a rotation.
UNIT_TOL = 1e-6

_EYE3 = np.eye(3)
_LAST_ROW = np.array([0.0, 0.0, 0.0, 1.0])


def _fmt(value: object) -> str:
    text = np.array2string(np.asarray(value), precision=6, threshold=12) if not isinstance(value, str) else repr(value)
    return text


def as_float_array(value: ArrayLike, name: str) -> NDArray[np.float64]:
    """Convert ``value`` to a float64 array, rejecting non-numeric input."""
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValidationError(f"{name} must be numeric, got {value!r}") from exc
    return arr


def finite(arr: NDArray[np.float64], name: str) -> NDArray[np.float64]:
    """Reject NaN and inf entries."""
    if math.isfinite(arr.sum()):  # fast path: a finite sum means finite entries
        return arr
    if not np.isfinite(arr).all():
        bad = np.argwhere(~np.isfinite(arr))
        raise ValidationError(
            f"{name} must be finite; entry {tuple(int(i) for i in bad[0])} is "
            f"{float(arr[tuple(bad[0])])!r} (got {_fmt(arr)})"
        )
    return arr


def vector(value: ArrayLike, name: str, size: int, *, batch: bool = False) -> NDArray[np.float64]:
    """A finite float array of shape ``(size,)`` or, with ``batch``, ``(..., size)``."""
    arr = as_float_array(value, name)
    ok = arr.ndim >= 1 and arr.shape[-1] == size if batch else arr.shape == (size,)
    if not ok:
        expected = f"(..., {size})" if batch else f"({size},)"
        raise ValidationError(f"{name} must have shape {expected}, got shape {arr.shape}")
    return finite(arr, name)


def scalar(value: ArrayLike, name: str, *, batch: bool = False) -> NDArray[np.float64] | float:
    """A finite float (or, with ``batch``, a finite float array of any shape)."""
    arr = as_float_array(value, name)
    if not batch and arr.ndim != 0:
        raise ValidationError(f"{name} must be a scalar, got shape {arr.shape}")
    finite(arr, name)
    return float(arr) if arr.ndim == 0 else arr


def unit_vector(value: ArrayLike, name: str) -> NDArray[np.float64]:
    """A finite 3-vector of unit length (to :data:`UNIT_TOL`), renormalised exactly."""
    arr = vector(value, name, 3)
    norm = float(np.linalg.norm(arr))
    if abs(norm - 1.0) > UNIT_TOL:
        raise ValidationError(f"{name} must be a unit vector (|{name}| = 1 +- {UNIT_TOL:g}), got {_fmt(arr)} of norm {norm:.6g}")
    return arr / norm


def rotation(value: ArrayLike, name: str) -> NDArray[np.float64]:
    """A 3x3 proper rotation matrix (orthonormal to :data:`UNIT_TOL`, det +1)."""
    arr = as_float_array(value, name)
    if arr.shape != (3, 3):
        raise ValidationError(f"{name} must have shape (3, 3), got shape {arr.shape}")
    finite(arr, name)
    err = float(np.abs(arr.T @ arr - _EYE3).max())
    det = (
        arr[0, 0] * (arr[1, 1] * arr[2, 2] - arr[1, 2] * arr[2, 1])
        - arr[0, 1] * (arr[1, 0] * arr[2, 2] - arr[1, 2] * arr[2, 0])
        + arr[0, 2] * (arr[1, 0] * arr[2, 1] - arr[1, 1] * arr[2, 0])
    )
    if err > UNIT_TOL or det < 0:
        raise ValidationError(
            f"{name} must be a rotation matrix (R^T R = I to {UNIT_TOL:g}, det R = +1); "
            f"got max |R^T R - I| = {err:.3g}, det = {np.linalg.det(arr):.6g}"
        )
    return arr


def transform(value: ArrayLike, name: str) -> NDArray[np.float64]:
    """A 4x4 homogeneous rigid transform with a proper rotation and last row (0, 0, 0, 1)."""
    arr = as_float_array(value, name)
    if arr.shape != (4, 4):
        raise ValidationError(f"{name} must be a 4x4 homogeneous transform, got shape {arr.shape}")
    finite(arr, name)
    if float(np.abs(arr[3] - _LAST_ROW).max()) > UNIT_TOL:
        raise ValidationError(f"{name} must have last row (0, 0, 0, 1), got {_fmt(arr[3])}")
    rotation(arr[:3, :3], f"{name}[:3, :3]")
    out = arr.copy()
    out[3] = (0.0, 0.0, 0.0, 1.0)
    return out

"""Input checks shared by the public API. Each raises :class:`ValidationError` naming the value."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .errors import ValidationError

#: Tolerance on |n| - 1 for a unit normal, and on R^T R - I for a rotation.
UNIT_TOL = 1e-6

_LAST_ROW = np.array([0.0, 0.0, 0.0, 1.0])
_LAST_ROW_LIST = [0.0, 0.0, 0.0, 1.0]
_F64 = np.dtype(np.float64)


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
    if type(value) is np.ndarray and value.dtype is _F64 and value.shape == (size,) and math.isfinite(sum(value.tolist())):
        return value  # the one-call fast path (a non-finite sum takes the checks below)
    arr = as_float_array(value, name)
    ok = arr.ndim >= 1 and arr.shape[-1] == size if batch else arr.shape == (size,)
    if not ok:
        expected = f"(..., {size})" if batch else f"({size},)"
        raise ValidationError(f"{name} must have shape {expected}, got shape {arr.shape}")
    return finite(arr, name)


def scalar(value: ArrayLike, name: str, *, batch: bool = False) -> NDArray[np.float64] | float:
    """A finite float (or, with ``batch``, a finite float array of any shape)."""
    if type(value) is float and math.isfinite(value):  # the one-call fast path
        return value
    arr = as_float_array(value, name)
    if not batch and arr.ndim != 0:
        raise ValidationError(f"{name} must be a scalar, got shape {arr.shape}")
    finite(arr, name)
    return float(arr) if arr.ndim == 0 else arr


def joints(value: ArrayLike, name: str = "q") -> NDArray[np.float64]:
    """Joint vectors: a finite float array of shape ``(4,)`` or ``(..., 4)`` (theta1…theta4 [rad])."""
    if type(value) is np.ndarray and value.dtype is _F64 and value.shape == (4,) and math.isfinite(sum(value.tolist())):
        return value  # the one-call fast path (a non-finite sum, NaN or an overflow, takes the checks below)
    arr = as_float_array(value, name)
    if arr.ndim == 0 or arr.shape[-1] != 4:
        raise ValidationError(f"{name} must have shape (4,) or (..., 4) (theta1..theta4 in rad), got shape {arr.shape}")
    return finite(arr, name)


def unit_vector(value: ArrayLike, name: str) -> NDArray[np.float64]:
    """A finite 3-vector of unit length (to :data:`UNIT_TOL`), renormalised exactly."""
    arr = vector(value, name, 3)
    norm = float(np.linalg.norm(arr))
    if abs(norm - 1.0) > UNIT_TOL:
        raise ValidationError(f"{name} must be a unit vector (|{name}| = 1 +- {UNIT_TOL:g}), got {_fmt(arr)} of norm {norm:.6g}")
    return arr / norm


def _orthonormality(r: list[float]) -> tuple[float, float]:
    """``max |R^T R - I|`` and ``det R`` of a row-major 3x3 given as 9 floats (plain floats: cheaper
    than NumPy for one small matrix)."""
    a, b, c, d, e, f, g, h, i = r  # rows (a b c), (d e f), (g h i); columns (a d g), (b e h), (c f i)
    err = max(abs(a * a + d * d + g * g - 1.0), abs(b * b + e * e + h * h - 1.0), abs(c * c + f * f + i * i - 1.0),
              abs(a * b + d * e + g * h), abs(a * c + d * f + g * i), abs(b * c + e * f + h * i))
    return err, a * (e * i - f * h) - b * (d * i - f * g) + c * (d * h - e * g)


def rotation(value: ArrayLike, name: str) -> NDArray[np.float64]:
    """A 3x3 proper rotation matrix (orthonormal to :data:`UNIT_TOL`, det +1)."""
    arr = as_float_array(value, name)
    if arr.shape != (3, 3):
        raise ValidationError(f"{name} must have shape (3, 3), got shape {arr.shape}")
    finite(arr, name)
    err, det = _orthonormality(arr.ravel().tolist())
    if err > UNIT_TOL or det < 0:
        raise ValidationError(
            f"{name} must be a rotation matrix (R^T R = I to {UNIT_TOL:g}, det R = +1); "
            f"got max |R^T R - I| = {err:.3g}, det = {det:.6g}"
        )
    return arr


def transform(value: ArrayLike, name: str) -> NDArray[np.float64]:
    """A 4x4 homogeneous rigid transform with a proper rotation and last row (0, 0, 0, 1)."""
    arr = as_float_array(value, name)
    if arr.shape != (4, 4):
        raise ValidationError(f"{name} must be a 4x4 homogeneous transform, got shape {arr.shape}")
    v = arr.ravel().tolist()
    if not math.isfinite(sum(v)):  # (a finite sum: finite entries)
        finite(arr, name)
    if max(abs(v[12]), abs(v[13]), abs(v[14]), abs(v[15] - 1.0)) > UNIT_TOL:
        raise ValidationError(f"{name} must have last row (0, 0, 0, 1), got {_fmt(arr[3])}")
    err, det = _orthonormality(v[0:3] + v[4:7] + v[8:11])
    if err > UNIT_TOL or det < 0:
        raise ValidationError(
            f"{name}[:3, :3] must be a rotation matrix (R^T R = I to {UNIT_TOL:g}, det R = +1); "
            f"got max |R^T R - I| = {err:.3g}, det = {det:.6g}"
        )
    out = arr.copy()
    if v[12:] != _LAST_ROW_LIST:  # (within the tolerance: made exact)
        out[3] = _LAST_ROW
    return out

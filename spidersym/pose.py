"""Rotations and rigid transforms: ZYZ Euler angles, 4x4 transforms, SO(3)/SE(3) exp and log.

Body poses are ``pose = (x, y, z, phi_B, theta_B, psi_B)`` with
``R = Rz(phi_B) · Ry(theta_B) · Rz(psi_B)`` (the true product: the matrix printed in the paper has
sign errors, see ``docs/errata.md``). ZYZ is singular at ``theta_B = 0`` (a level body); there
:func:`matrix_to_zyz` returns ``theta_B = 0, psi_B = 0`` with the whole yaw in ``phi_B``. Every API
that takes a pose also takes a 4x4 transform (:func:`as_transform`).

Tangent-space increments are ``xi = (v, w)``: a translation ``v`` [m] and a world-frame rotation
vector ``w`` [rad] about the body origin (:func:`retract`, :func:`difference`).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._validate import as_float_array, finite, rotation, scalar, transform, vector
from .errors import ValidationError
from .kernels import kernel

__all__ = [
    "rot_x",
    "rot_y",
    "rot_z",
    "zyz_to_matrix",
    "matrix_to_zyz",
    "pose_to_transform",
    "transform_to_pose",
    "as_transform",
    "make_transform",
    "compose",
    "invert",
    "skew",
    "so3_exp",
    "so3_log",
    "retract",
    "difference",
    "angle_difference",
]


def angle_difference(a: ArrayLike, b: ArrayLike) -> NDArray[np.float64]:
    """``a - b`` wrapped to [-pi, pi) [rad], elementwise (joint angles compared across the wrap)."""
    return (np.asarray(a) - b + np.pi) % (2 * np.pi) - np.pi


def rot_x(a: float) -> NDArray[np.float64]:
    """Rotation about x by ``a`` [rad] (a finite scalar)."""
    c, s = _cos_sin(a, "rot_x angle")
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def rot_y(a: float) -> NDArray[np.float64]:
    """Rotation about y by ``a`` [rad] (a finite scalar)."""
    c, s = _cos_sin(a, "rot_y angle")
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def rot_z(a: float) -> NDArray[np.float64]:
    """Rotation about z by ``a`` [rad] (a finite scalar)."""
    c, s = _cos_sin(a, "rot_z angle")
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _cos_sin(a: float, name: str) -> tuple[float, float]:
    value = scalar(a, name)
    return math.cos(value), math.sin(value)


def zyz_to_matrix(phi: float, theta: float, psi: float) -> NDArray[np.float64]:
    """``Rz(phi) · Ry(theta) · Rz(psi)`` [rad]."""
    return rot_z(phi) @ rot_y(theta) @ rot_z(psi)


def matrix_to_zyz(R: ArrayLike) -> NDArray[np.float64]:
    """ZYZ angles ``(phi, theta, psi)`` of a rotation, ``theta`` in [0, pi], others in (-pi, pi].

    At the gimbal lock (``sin theta < 1e-12``) ``psi = 0``.
    """
    arr = as_float_array(R, "R")
    if arr.shape != (3, 3):
        raise ValidationError(f"R must have shape (3, 3), got shape {arr.shape}")
    finite(arr, "R")
    return kernel("zyz")(arr.reshape(9, order="F"))["angles"]


def make_transform(R: ArrayLike, p: ArrayLike) -> NDArray[np.float64]:
    """4x4 rigid transform from a rotation ``R`` (3x3, proper: ``R^T R = I``, ``det R = +1``) and a
    translation ``p`` [m] (3,); anything else is a :class:`~spidersym.ValidationError`."""
    return compose(rotation(R, "R"), vector(p, "p", 3))


def compose(R: NDArray[np.float64], p: NDArray[np.float64]) -> NDArray[np.float64]:
    """:func:`make_transform` without the checks (for arrays the caller has checked)."""
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = p
    return T


def pose_to_transform(pose: ArrayLike, name: str = "pose") -> NDArray[np.float64]:
    """``T_world_body`` from ``pose = (x, y, z, phi_B, theta_B, psi_B)`` [m, rad]."""
    p = vector(pose, name, 6)
    return compose(zyz_to_matrix(*p[3:]), p[:3])


def transform_to_pose(T: ArrayLike) -> NDArray[np.float64]:
    """``(x, y, z, phi_B, theta_B, psi_B)`` of a 4x4 transform."""
    arr = transform(T, "T")
    return np.concatenate([arr[:3, 3], matrix_to_zyz(arr[:3, :3])])


def as_transform(pose_or_T: ArrayLike, name: str = "pose") -> NDArray[np.float64]:
    """Accept a ZYZ pose 6-vector or a 4x4 transform; return a validated 4x4 transform."""
    arr = as_float_array(pose_or_T, name)
    if arr.shape == (6,):
        return pose_to_transform(arr, name)
    if arr.shape == (4, 4):
        return transform(arr, name)
    raise ValidationError(
        f"{name} must be a 6-vector (x, y, z, phi_B, theta_B, psi_B) or a 4x4 transform, got shape {arr.shape}"
    )


def invert(T: ArrayLike) -> NDArray[np.float64]:
    """Inverse of a rigid transform (4x4)."""
    arr = np.asarray(T, dtype=np.float64)
    R = arr[:3, :3]
    return compose(R.T, -R.T @ arr[:3, 3])


def skew(w: ArrayLike) -> NDArray[np.float64]:
    """``[w]x``, the cross-product matrix."""
    x, y, z = np.asarray(w, dtype=np.float64)
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


def so3_exp(w: ArrayLike) -> NDArray[np.float64]:
    """Rotation of the rotation vector ``w`` [rad] (Rodrigues)."""
    x, y, z = (float(v) for v in np.asarray(w, dtype=np.float64))
    angle = math.sqrt(x * x + y * y + z * z)
    K = np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])
    if angle < 1e-8:
        a, b = 1.0, 0.5
    else:
        a, b = math.sin(angle) / angle, (1.0 - math.cos(angle)) / angle**2
    return np.eye(3) + a * K + b * (K @ K)


def so3_log(R: ArrayLike) -> NDArray[np.float64]:
    """Rotation vector of a rotation matrix [rad], angle in [0, pi]."""
    R = np.asarray(R, dtype=np.float64)
    cos = min(1.0, max(-1.0, (R[0, 0] + R[1, 1] + R[2, 2] - 1.0) / 2.0))
    angle = math.acos(cos)
    vee = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    if angle < 1e-8:
        return 0.5 * vee
    if math.pi - angle < 1e-6:
        # near pi: axis from the symmetric part
        B = (R + np.eye(3)) / 2.0
        k = int(np.argmax(np.diag(B)))
        axis = B[:, k] / math.sqrt(max(B[k, k], 1e-300))
        axis = axis / np.linalg.norm(axis)
        if axis @ vee < 0:
            axis = -axis
        return angle * axis
    return angle / (2.0 * math.sin(angle)) * vee


def retract(T: ArrayLike, xi: ArrayLike) -> NDArray[np.float64]:
    """Apply a tangent increment ``xi = (v, w)`` [m, rad] to a transform.

    ``R' = so3_exp(w) · R`` (a rotation vector in the world frame, about the body origin) and
    ``p' = p + v``. A point fixed in the body moves to first order by ``v + w × (x - p)``.
    """
    arr = np.asarray(T, dtype=np.float64)
    xi = vector(xi, "xi", 6)
    return compose(so3_exp(xi[3:]) @ arr[:3, :3], arr[:3, 3] + xi[:3])


def difference(T: ArrayLike, T_ref: ArrayLike) -> NDArray[np.float64]:
    """The increment ``xi`` with ``retract(T_ref, xi) = T``: ``(p - p_ref, log(R R_ref^T))``."""
    a = np.asarray(T, dtype=np.float64)
    b = np.asarray(T_ref, dtype=np.float64)
    return np.concatenate([a[:3, 3] - b[:3, 3], so3_log(a[:3, :3] @ b[:3, :3].T)])

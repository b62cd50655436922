"""What the URDF and MJCF exporters share: link names, DH-derived joint placements, masses.

Mapping to the DH frames of ``docs/conventions.md``: every revolute joint ``<leg>_theta<i>`` sits at the
origin of DH frame i-1 and turns about its z axis; the fixed part of row i (``Tz(d) Tx(a) Rx(alpha)``) is
the placement of joint i+1 in the link that joint i moves. So the link after ``theta_i`` has the frame
``Rz(theta_i)`` in DH frame i-1, the placement of the next joint is DH frame i, and the ``<leg>_foot``
frame (a fixed frame in URDF, a site in MJCF) is DH frame 4: its x axis is the approach vector. The body
link is the body frame B. The hip's universal joint is two revolute joints through a massless link
(``<leg>_coxa``; MuJoCo needs a positive mass, so it gets 1e-9 kg there).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..model import SpiderModel

__all__ = ["SEGMENTS", "LegPlacement", "leg_placements", "segment_masses", "BODY_MASS_FRACTION", "RADIUS"]

#: Links moved by theta1..theta4 and the segment each carries (None: the massless coxa).
SEGMENTS = (("coxa", None), ("femur", "len_f"), ("tibia", "len_t"), ("metatarsus", "len_m"))
#: Share of the total mass in the body plate; the rest is split over the legs by segment length.
BODY_MASS_FRACTION = 0.5
#: Capsule radius of the leg segments [m] and the body plate's half-thickness.
RADIUS = 0.004
BODY_HALF_THICKNESS = 0.005


@dataclass(frozen=True)
class LegPlacement:
    """A leg's fixed placements (rotation, translation) as xyz / rpy and matrices.

    Attributes:
        mount: body frame -> DH frame 0 (the hip): ``Rz(theta0) Tx(len_hip)``.
        joints: for theta2..theta4 and the foot, the placement in the previous link:
            ``Tx(a) Rx(alpha)`` of the DH row before it.
    """

    mount: np.ndarray
    joints: tuple[np.ndarray, ...]


def _rz(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]])


def _tx_rx(a: float, alpha: float) -> np.ndarray:
    c, s = np.cos(alpha), np.sin(alpha)
    return np.array([[1, 0, 0, a], [0, c, -s, 0], [0, s, c, 0], [0, 0, 0, 1.0]])


def leg_placements(model: SpiderModel, leg: int) -> LegPlacement:
    """Fixed placements of one leg's joints, from the DH table (Table II)."""
    from .. import dh

    rows = dh.FREE_FLIGHT_TABLE
    lengths = dh.length_values(*model.lengths)
    vals = [(float(r.a.subs(lengths)), float(r.alpha)) for r in rows]
    mount = _rz(model.mount_angles[leg]) @ _tx_rx(*vals[0])
    # joint theta_{i+1} sits at DH frame i: placement in the link moved by theta_i = rest of row i
    joints = tuple(_tx_rx(*vals[i]) for i in (1, 2, 3, 4))  # -> theta2, theta3, theta4, foot
    return LegPlacement(mount, joints)


def segment_masses(model: SpiderModel) -> dict[str, float]:
    """Mass of the body and of each leg segment [kg]."""
    legs = (1.0 - BODY_MASS_FRACTION) * model.mass / 8.0
    total = model.len_f + model.len_t + model.len_m
    return {
        "body": BODY_MASS_FRACTION * model.mass,
        "femur": legs * model.len_f / total,
        "tibia": legs * model.len_t / total,
        "metatarsus": legs * model.len_m / total,
    }


def rpy(R: np.ndarray) -> tuple[float, float, float]:
    """URDF roll-pitch-yaw of a rotation, ``R = Rz(yaw) Ry(pitch) Rx(roll)``."""
    pitch = float(np.arcsin(-np.clip(R[2, 0], -1, 1)))
    if abs(np.cos(pitch)) > 1e-12:
        roll = float(np.arctan2(R[2, 1], R[2, 2]))
        yaw = float(np.arctan2(R[1, 0], R[0, 0]))
    else:
        roll, yaw = float(np.arctan2(-R[1, 2], R[1, 1])), 0.0
    return roll, pitch, yaw


def quat(R: np.ndarray) -> tuple[float, float, float, float]:
    """Unit quaternion (w, x, y, z) of a rotation (MuJoCo's order)."""
    w = np.sqrt(max(0.0, 1 + R[0, 0] + R[1, 1] + R[2, 2])) / 2
    x = np.sqrt(max(0.0, 1 + R[0, 0] - R[1, 1] - R[2, 2])) / 2
    y = np.sqrt(max(0.0, 1 - R[0, 0] + R[1, 1] - R[2, 2])) / 2
    z = np.sqrt(max(0.0, 1 - R[0, 0] - R[1, 1] + R[2, 2])) / 2
    x = np.copysign(x, R[2, 1] - R[1, 2])
    y = np.copysign(y, R[0, 2] - R[2, 0])
    z = np.copysign(z, R[1, 0] - R[0, 1])
    q = np.array([w, x, y, z])
    return tuple(float(v) for v in q / np.linalg.norm(q))


def cylinder_inertia(mass: float, length: float, radius: float) -> tuple[float, float]:
    """(about the axis, about a transverse axis through the centre) [kg m^2]."""
    return 0.5 * mass * radius**2, mass * (3 * radius**2 + length**2) / 12.0

"""What the URDF and MJCF exporters share: link names, the DH rows' placements, the model's masses, XML escaping.

Mapping to the DH frames of ``docs/conventions.md``: every revolute joint ``<leg>_theta<i>`` sits at the origin of
DH frame i-1 and turns about its z axis; the fixed part of row i (``Tz(d) Tx(a) Rx(alpha)``, from
:meth:`spidersym.dh.DHRow.fixed_part`) is the placement of joint i+1 in the link that joint i moves. So the link
after ``theta_i`` has the frame ``Rz(theta_i)`` in DH frame i-1, the next joint sits at DH frame i, and the
``<leg>_foot`` frame (a fixed frame in URDF, a site in MJCF) is DH frame 4: its x axis is the approach vector. The
body link is the body frame B. The hip's universal joint is two revolute joints through a massless link
(``<leg>_coxa``; MuJoCo needs a positive mass, so it gets 1e-9 kg there). Masses are the model's one distribution
(:attr:`spidersym.SpiderModel.link_masses`, :attr:`~spidersym.SpiderModel.body_mass`), the statics' too.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from xml.sax.saxutils import quoteattr

import numpy as np

from ..defaults import BODY_CLEARANCE
from ..dh import FREE_FLIGHT_TABLE, LENGTH_NAMES
from ..model import LINK_RADIUS, SpiderModel

__all__ = ["SEGMENTS", "LegPlacement", "leg_placements", "segment_masses", "RADIUS", "BODY_HALF_THICKNESS", "attr"]

#: Links moved by theta1..theta4 and the length each carries (None: the massless coxa).
SEGMENTS = (("coxa", None), ("femur", "len_f"), ("tibia", "len_t"), ("metatarsus", "len_m"))
#: Capsule radius of the leg segments [m] and the body plate's half-thickness [m] (the body origin's least clearance).
RADIUS = LINK_RADIUS
BODY_HALF_THICKNESS = BODY_CLEARANCE


def attr(value: str) -> str:
    """A string as a quoted XML attribute value (``<``, ``&`` and quotes escaped)."""
    return quoteattr(str(value))


@dataclass(frozen=True)
class LegPlacement:
    """A leg's fixed placements as 4x4 matrices.

    Attributes:
        mount: body frame -> DH frame 0 (the hip): ``Rz(theta0)`` then row B->0's fixed part.
        joints: for theta2..theta4 and the foot, the placement in the previous link: the fixed part of the DH row
            before it.
    """

    mount: np.ndarray
    joints: tuple[np.ndarray, ...]


def _rz(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]])


def leg_placements(model: SpiderModel, leg: int) -> LegPlacement:
    """Fixed placements of one leg's joints, from the DH rows of :mod:`spidersym.dh` (Table II)."""
    lengths = dict(zip(LENGTH_NAMES, model.lengths))
    fixed = [np.array(row.fixed_part(lengths)) for row in FREE_FLIGHT_TABLE]
    return LegPlacement(_rz(model.mount_angles[leg]) @ fixed[0], tuple(fixed[1:]))


def segment_masses(model: SpiderModel) -> dict[str, float]:
    """Mass of the body and of each leg segment [kg] (the model's distribution)."""
    femur, tibia, metatarsus = model.link_masses
    return {"body": model.body_mass, "femur": femur, "tibia": tibia, "metatarsus": metatarsus}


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

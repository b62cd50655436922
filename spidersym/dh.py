"""The Denavit–Hartenberg tables of one leg, defined once (paper Tables II and III), as plain data.

Standard (distal) DH: ``A_i = Rz(theta_i) · Tz(d_i) · Tx(a_i) · Rx(alpha_i)``. A row names its joint
angle (``"theta0"`` … ``"theta7"``; theta0 is the leg's fixed mount angle), gives ``d`` and ``a`` as a
length parameter of :class:`spidersym.SpiderModel` (``"len_hip"``, ``"len_f"``, ``"len_t"``,
``"len_m"``) or a number [m], and ``alpha`` as a multiple of pi. Everything else derives from these rows:
:mod:`spidersym.symbolic` turns them into SymPy matrices (and from there NumPy and C), the exporters
into URDF and MJCF placements (:func:`DHRow.fixed_part`). Nothing here needs SymPy.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from fractions import Fraction

__all__ = ["DHRow", "LENGTH_NAMES", "JOINT_NAMES", "SPHERICAL_NAMES", "FREE_FLIGHT_TABLE", "CONTACT_TABLE"]

#: The model's length parameters [m], in the order of :attr:`spidersym.SpiderModel.lengths`.
LENGTH_NAMES: tuple[str, ...] = ("len_hip", "len_f", "len_t", "len_m")
#: The leg's four actuated joints q = (theta1, theta2, theta3, theta4).
JOINT_NAMES: tuple[str, ...] = ("theta1", "theta2", "theta3", "theta4")
#: The virtual spherical joint at the foot (theta5, theta6, theta7): ZYZ of frame 7 in frame 4.
SPHERICAL_NAMES: tuple[str, ...] = ("theta5", "theta6", "theta7")

Length = str | float


@dataclass(frozen=True)
class DHRow:
    """One row of a DH table: the transform from frame ``parent`` to frame ``child``.

    Attributes:
        parent: name of the frame the row starts from (``"B"`` for the body, else ``"0"``…).
        child: name of the frame it reaches.
        theta: the joint angle about the parent's z axis, by name (``"theta0"`` … ``"theta7"``) [rad].
        d: offset along the parent's z axis: a length parameter's name or a number [m].
        a: offset along the new x axis: a length parameter's name or a number [m].
        alpha_pi: rotation about the new x axis, as a multiple of pi.
        description: what the child frame's origin is.
    """

    parent: str
    child: str
    theta: str
    d: Length
    a: Length
    alpha_pi: Fraction
    description: str

    @property
    def label(self) -> str:
        """``"B -> 0"`` style label."""
        return f"{self.parent} -> {self.child}"

    @property
    def alpha(self) -> float:
        """``alpha`` [rad]."""
        return math.pi * float(self.alpha_pi)

    def length(self, which: str, lengths: Mapping[str, float]) -> float:
        """``d`` or ``a`` [m] with the length parameters of ``lengths`` (name -> metres) put in."""
        value = getattr(self, which)
        return float(lengths[value]) if isinstance(value, str) else float(value)

    def fixed_part(self, lengths: Mapping[str, float]) -> tuple[tuple[float, ...], ...]:
        """``Tz(d) Tx(a) Rx(alpha)``, the part of the row after its joint's rotation, as a 4x4 (row-major
        tuples) with the model's lengths put in."""
        d, a = self.length("d", lengths), self.length("a", lengths)
        c, s = math.cos(self.alpha), math.sin(self.alpha)
        if self.alpha_pi.denominator in (1, 2):  # exact zeros for multiples of pi/2
            c, s = round(c), round(s)
        return ((1.0, 0.0, 0.0, a), (0.0, c, -s, 0.0), (0.0, s, c, d), (0.0, 0.0, 0.0, 1.0))


_HALF = Fraction(1, 2)
_ZERO = Fraction(0)

#: Paper Table II: body to the foot tip (frame 4), free flight. All d_i = 0.
FREE_FLIGHT_TABLE: tuple[DHRow, ...] = (
    DHRow("B", "0", "theta0", 0.0, "len_hip", _ZERO, "hip, on the body rim"),
    DHRow("0", "1", "theta1", 0.0, 0.0, _HALF, "hip (same point): yaw joint done"),
    DHRow("1", "2", "theta2", 0.0, "len_f", _ZERO, "knee, end of the femur"),
    DHRow("2", "3", "theta3", 0.0, "len_t", _ZERO, "end of the tibia (the paper's P4)"),
    DHRow("3", "4", "theta4", 0.0, "len_m", _ZERO, "foot tip, end of the (meta)tarsus"),
)

#: Paper Table III: the virtual spherical joint at the foot, in contact. All d = a = 0.
CONTACT_TABLE: tuple[DHRow, ...] = (
    DHRow("4", "5", "theta5", 0.0, 0.0, -_HALF, "foot tip (spherical joint, 1st axis)"),
    DHRow("5", "6", "theta6", 0.0, 0.0, _HALF, "foot tip (spherical joint, 2nd axis)"),
    DHRow("6", "7", "theta7", 0.0, 0.0, _ZERO, "contact frame, z along the substrate normal"),
)

"""The Denavit–Hartenberg tables of one leg, defined once (paper Tables II and III).

Standard (distal) DH: ``A_i = Rz(theta_i) · Tz(d_i) · Tx(a_i) · Rx(alpha_i)``. Each row is data:
SymPy expressions in the joint symbols ``theta0 … theta7`` and the length symbols
``len_hip, len_f, len_t, len_m``. SymPy, NumPy, CasADi and C all derive from these rows
(:mod:`spidersym.symbolic` multiplies them out; nothing else writes a DH product by hand).
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

__all__ = [
    "DHRow",
    "THETA",
    "LENGTHS",
    "LEG_JOINTS",
    "SPHERICAL_JOINTS",
    "FREE_FLIGHT_TABLE",
    "CONTACT_TABLE",
    "length_values",
]

#: Joint angle symbols theta0 (fixed mount angle) … theta7 (last spherical angle) [rad].
THETA: tuple[sp.Symbol, ...] = sp.symbols("theta0:8", real=True)
#: Link length symbols [m], in the order of :class:`spidersym.SpiderModel`'s fields.
LENGTHS: tuple[sp.Symbol, ...] = sp.symbols("len_hip len_f len_t len_m", positive=True)
#: The leg's four actuated joints q = (theta1, theta2, theta3, theta4).
LEG_JOINTS: tuple[sp.Symbol, ...] = THETA[1:5]
#: The virtual spherical joint at the foot (theta5, theta6, theta7), ZYZ of frame 7 in frame 4.
SPHERICAL_JOINTS: tuple[sp.Symbol, ...] = THETA[5:8]

_len_hip, _len_f, _len_t, _len_m = LENGTHS


@dataclass(frozen=True)
class DHRow:
    """One row of a DH table: the transform from frame ``parent`` to frame ``child``.

    Attributes:
        parent: name of the frame the row starts from (``"B"`` for the body, else ``"0"``…).
        child: name of the frame it reaches.
        theta: rotation about the parent's z axis [rad] (a joint symbol or a constant).
        d: offset along the parent's z axis [m].
        a: offset along the new x axis [m].
        alpha: rotation about the new x axis [rad].
        description: what the child frame's origin is.
    """

    parent: str
    child: str
    theta: sp.Expr
    d: sp.Expr
    a: sp.Expr
    alpha: sp.Expr
    description: str

    @property
    def label(self) -> str:
        """``"B -> 0"`` style label."""
        return f"{self.parent} -> {self.child}"


_zero = sp.Integer(0)

#: Paper Table II: body to the foot tip (frame 4), free flight. All d_i = 0.
FREE_FLIGHT_TABLE: tuple[DHRow, ...] = (
    DHRow("B", "0", THETA[0], _zero, _len_hip, _zero, "hip, on the body rim"),
    DHRow("0", "1", THETA[1], _zero, _zero, sp.pi / 2, "hip (same point): yaw joint done"),
    DHRow("1", "2", THETA[2], _zero, _len_f, _zero, "knee, end of the femur"),
    DHRow("2", "3", THETA[3], _zero, _len_t, _zero, "end of the tibia (the paper's P4)"),
    DHRow("3", "4", THETA[4], _zero, _len_m, _zero, "foot tip, end of the (meta)tarsus"),
)

#: Paper Table III: the virtual spherical joint at the foot, in contact. All d = a = 0.
CONTACT_TABLE: tuple[DHRow, ...] = (
    DHRow("4", "5", THETA[5], _zero, _zero, -sp.pi / 2, "foot tip (spherical joint, 1st axis)"),
    DHRow("5", "6", THETA[6], _zero, _zero, sp.pi / 2, "foot tip (spherical joint, 2nd axis)"),
    DHRow("6", "7", THETA[7], _zero, _zero, _zero, "contact frame, z along the substrate normal"),
)


def length_values(len_hip: float, len_f: float, len_t: float, len_m: float) -> dict[sp.Symbol, float]:
    """Substitution map from the length symbols to numbers [m]."""
    return dict(zip(LENGTHS, (len_hip, len_f, len_t, len_m)))

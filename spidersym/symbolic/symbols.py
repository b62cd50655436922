"""The SymPy symbols of the derivation, and the DH rows of :mod:`spidersym.dh` in them."""

from __future__ import annotations

import sympy as sp

from ..dh import JOINT_NAMES, LENGTH_NAMES, SPHERICAL_NAMES, DHRow

__all__ = ["THETA", "LENGTHS", "LEG_JOINTS", "SPHERICAL_JOINTS", "row_symbols", "length_values"]

#: Joint angle symbols theta0 (fixed mount angle) … theta7 (last spherical angle) [rad].
THETA: tuple[sp.Symbol, ...] = sp.symbols("theta0:8", real=True)
#: Link length symbols [m], in the order of :data:`spidersym.dh.LENGTH_NAMES`.
LENGTHS: tuple[sp.Symbol, ...] = sp.symbols(" ".join(LENGTH_NAMES), positive=True)
_BY_NAME = {s.name: s for s in THETA + LENGTHS}
#: The leg's four actuated joints q = (theta1, theta2, theta3, theta4).
LEG_JOINTS: tuple[sp.Symbol, ...] = tuple(_BY_NAME[n] for n in JOINT_NAMES)
#: The virtual spherical joint at the foot (theta5, theta6, theta7), ZYZ of frame 7 in frame 4.
SPHERICAL_JOINTS: tuple[sp.Symbol, ...] = tuple(_BY_NAME[n] for n in SPHERICAL_NAMES)


def _length(value: str | float) -> sp.Expr:
    return _BY_NAME[value] if isinstance(value, str) else sp.nsimplify(value)


def row_symbols(row: DHRow) -> tuple[sp.Expr, sp.Expr, sp.Expr, sp.Expr]:
    """``(theta, d, a, alpha)`` of a DH row as SymPy expressions (alpha an exact multiple of pi)."""
    alpha = sp.pi * sp.Rational(row.alpha_pi.numerator, row.alpha_pi.denominator)
    return _BY_NAME[row.theta], _length(row.d), _length(row.a), alpha


def length_values(len_hip: float, len_f: float, len_t: float, len_m: float) -> dict[sp.Symbol, float]:
    """Substitution map from the length symbols to numbers [m]."""
    return dict(zip(LENGTHS, (len_hip, len_f, len_t, len_m)))

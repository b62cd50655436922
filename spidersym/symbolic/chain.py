"""Symbolic DH chains of one leg: per-row transforms, products, foot position, approach vector,
Jacobians, and their LaTeX.

Every matrix here is a SymPy expression in the symbols of :mod:`spidersym.dh`. Products are
simplified after each factor with the angle-sum identities (``fu.TR10i``), which gives the
compact closed form (``cos(theta0 + theta1)``…) in a fraction of a second, where a generic
``simplify`` takes seconds. Results are cached: each expression is derived once per process.
"""

from __future__ import annotations

from collections.abc import Sequence
from functools import cache

import sympy as sp
from sympy.simplify.fu import TR10i

from ..dh import CONTACT_TABLE, FREE_FLIGHT_TABLE, LEG_JOINTS, LENGTHS, THETA, DHRow
from .program import Program, ProgramBuilder

__all__ = [
    "dh_matrix",
    "chain",
    "leg_frames",
    "leg_transform",
    "spherical_transform",
    "foot_position",
    "approach_vector",
    "position_jacobian",
    "approach_jacobian",
    "latex",
    "leg_fk_program",
    "leg_jacobian_program",
    "leg_points_program",
    "stance_tangent_program",
]


def dh_matrix(row: DHRow) -> sp.Matrix:
    """The 4x4 transform of one standard DH row, ``Rz(theta) · Tz(d) · Tx(a) · Rx(alpha)``."""
    ct, st = sp.cos(row.theta), sp.sin(row.theta)
    ca, sa = sp.cos(row.alpha), sp.sin(row.alpha)
    return sp.Matrix(
        [
            [ct, -st * ca, st * sa, row.a * ct],
            [st, ct * ca, -ct * sa, row.a * st],
            [0, sa, ca, row.d],
            [0, 0, 0, 1],
        ]
    )


def _tidy(expr: sp.Expr) -> sp.Expr:
    return TR10i(sp.expand(expr))


def chain(rows: Sequence[DHRow]) -> sp.Matrix:
    """Product of the rows' DH matrices, left to right, simplified after each factor."""
    product = sp.eye(4)
    for row in rows:
        product = (product * dh_matrix(row)).applyfunc(_tidy)
    return product


@cache
def leg_frames() -> tuple[sp.Matrix, ...]:
    """``(T_body_0, T_body_1, T_body_2, T_body_3, T_body_4)``: every leg frame in the body frame."""
    frames = []
    product = sp.eye(4)
    for row in FREE_FLIGHT_TABLE:
        product = (product * dh_matrix(row)).applyfunc(_tidy)
        frames.append(product)
    return tuple(sp.ImmutableMatrix(f) for f in frames)


def leg_transform() -> sp.Matrix:
    """``T_body_foot`` (frame 4 in the body frame, Table II), symbolic in theta0…theta4 and lengths."""
    return leg_frames()[-1]


@cache
def spherical_transform() -> sp.Matrix:
    """``T_4_7``: the virtual spherical joint (Table III); equals ``Rz(theta5) Ry(theta6) Rz(theta7)``."""
    return sp.ImmutableMatrix(chain(CONTACT_TABLE))


def foot_position() -> sp.Matrix:
    """Foot tip position in the body frame [m], a 3x1 matrix."""
    return leg_transform()[:3, 3]


def approach_vector() -> sp.Matrix:
    """Approach vector ``a`` (x axis of frame 4, along the metatarsus) in the body frame, 3x1."""
    return leg_transform()[:3, 0]


@cache
def position_jacobian() -> sp.Matrix:
    """d(foot position)/dq in the body frame, 3x4 [m/rad], q = (theta1, theta2, theta3, theta4)."""
    return sp.ImmutableMatrix(foot_position().jacobian(LEG_JOINTS).applyfunc(_tidy))


@cache
def approach_jacobian() -> sp.Matrix:
    """d(approach vector)/dq in the body frame, 3x4 [1/rad]."""
    return sp.ImmutableMatrix(approach_vector().jacobian(LEG_JOINTS).applyfunc(_tidy))


def latex(expr: sp.Basic) -> str:
    """LaTeX of an expression or matrix, with ``theta_i`` and ``len_x`` typeset as subscripts."""
    return sp.latex(expr, mat_delim="[")


_FK_INPUTS = (("theta0", (THETA[0],)), ("q", LEG_JOINTS), ("lengths", LENGTHS))


@cache
def leg_fk_program() -> Program:
    """Inputs ``theta0`` [rad], ``q`` (4) [rad], ``lengths`` (4) [m]; output ``T`` (4x4, ``T_body_foot``)."""
    return Program.from_matrices("leg_fk", _FK_INPUTS, {"T": leg_transform()})


@cache
def leg_jacobian_program() -> Program:
    """Same inputs as :func:`leg_fk_program`; outputs ``J`` (3x4 position Jacobian [m/rad]) and
    ``Ja`` (3x4 approach-vector Jacobian [1/rad]), body frame."""
    return Program.from_matrices("leg_jacobian", _FK_INPUTS, {"J": position_jacobian(), "Ja": approach_jacobian()})


@cache
def leg_points_program() -> Program:
    """Same inputs as :func:`leg_fk_program`; output ``points`` (4x3: hip, knee, P4, foot, body frame)."""
    frames = leg_frames()
    points = sp.Matrix.vstack(*(frames[i][:3, 3].T for i in (0, 2, 3, 4)))
    return Program.from_matrices("leg_points", _FK_INPUTS, {"points": points})


#: The normal of the substrate in the body frame (an input of :func:`stance_tangent_program`).
NORMAL_BODY = sp.symbols("n_x n_y n_z", real=True)


@cache
def stance_tangent_program() -> Program:
    """The self-motion of a stance leg, foot and body fixed, parametrised by its approach angle.

    Inputs as :func:`leg_fk_program` plus ``normal`` (3), the substrate's outward unit normal in the
    body frame. With the foot on its point, ``J dq = 0`` (J the 3x4 position Jacobian) leaves one
    direction: the null vector ``v`` of signed 3x3 minors of J (Laplace: ``J v = 0``). The approach
    angle ``beta = asin(-n . a)`` changes along it at ``d beta = grad_q beta . v``, with
    ``d a / d theta1 = z_B x a`` and ``d a / d theta_j = z4 x a`` (j = 2…4). Outputs:

    - ``tangent`` (4): ``dq / d beta = v / d beta`` [rad/rad];
    - ``sin_beta``: ``-n . a`` (the approach angle's sine);
    - ``conditioning``: ``|d beta| / (|v| |grad_q beta|)``, 0 where the self-motion leaves beta
      unchanged (the tangent is then meaningless).
    """
    b = ProgramBuilder("stance_tangent", _FK_INPUTS + (("normal", NORMAL_BODY),))
    T = leg_transform()
    J = position_jacobian()
    a = b.let_matrix("a", T[:3, 0])
    z4 = b.let_matrix("z", T[:3, 2])
    Js = b.let_matrix("J", J)
    n = sp.Matrix(NORMAL_BODY)
    minors = []
    for i in range(4):
        cols = [j for j in range(4) if j != i]
        minors.append(b.let(f"v{i}", (-1) ** i * Js[:, cols].det(method="bareiss")))
    sin_beta = b.let("sin_beta", -(n.T * a)[0])
    cos_beta = b.let("cos_beta", sp.sqrt(sp.Max(1 - sin_beta**2, sp.Float(1e-300))))
    # d beta / d theta1 = -n . (z_B x a) / cos beta; d beta / d theta_j = -n . (z4 x a) / cos beta
    rate1 = b.let("rate1", (n[0] * a[1] - n[1] * a[0]) / cos_beta)
    rate2 = b.let("rate2", -(n.T * z4.cross(a))[0] / cos_beta)
    dbeta = b.let("dbeta", rate1 * minors[0] + rate2 * (minors[1] + minors[2] + minors[3]))
    norm_v = b.let("norm_v", sp.sqrt(sum(m**2 for m in minors)))
    norm_g = b.let("norm_g", sp.sqrt(rate1**2 + 3 * rate2**2))
    scale = b.let("scale", norm_v * norm_g)
    conditioning = sp.Piecewise((sp.Abs(dbeta) / scale, scale > 0), (sp.Integer(0), True))
    safe = b.let("safe_dbeta", sp.Piecewise((dbeta, sp.Abs(dbeta) > 0), (sp.Integer(1), True)))
    tangent = sp.Matrix([m / safe for m in minors])
    return b.build({"tangent": tangent, "sin_beta": sp.Matrix([sin_beta]), "conditioning": sp.Matrix([conditioning])})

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

from ..dh import CONTACT_TABLE, FREE_FLIGHT_TABLE, DHRow
from .program import Program, ProgramBuilder
from .symbols import LEG_JOINTS, LENGTHS, SPHERICAL_JOINTS, THETA, row_symbols

__all__ = [
    "dh_matrix",
    "dh_product",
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
    "leg_approach_program",
    "leg_gravity_program",
    "spherical_rotation_program",
    "leg_contact_frames_program",
    "NORMAL_BODY",
    "LINK_MASSES",
    "GRAVITY_BODY",
]


def dh_matrix(row: DHRow) -> sp.Matrix:
    """The 4x4 transform of one standard DH row, ``Rz(theta) · Tz(d) · Tx(a) · Rx(alpha)``."""
    theta, d, a, alpha = row_symbols(row)
    ct, st = sp.cos(theta), sp.sin(theta)
    ca, sa = sp.cos(alpha), sp.sin(alpha)
    return sp.Matrix(
        [
            [ct, -st * ca, st * sa, a * ct],
            [st, ct * ca, -ct * sa, a * st],
            [0, sa, ca, d],
            [0, 0, 0, 1],
        ]
    )


def _tidy(expr: sp.Expr) -> sp.Expr:
    return TR10i(sp.expand(expr))


def dh_product(rows: Sequence[DHRow]) -> sp.Matrix:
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
    return sp.ImmutableMatrix(dh_product(CONTACT_TABLE))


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


#: The normal of the substrate in the body frame (an input of the approach and stance programs).
NORMAL_BODY = sp.symbols("n_x n_y n_z", real=True)

#: ``cos(beta)`` is floored at this in ``d beta = d sin(beta) / cos(beta)`` (beta within 1e-9 rad of +-90 deg).
COS_BETA_FLOOR = 1e-9


def _approach(b: ProgramBuilder, n: sp.Matrix) -> tuple[sp.Matrix, sp.Expr, sp.Expr, sp.Expr, list[sp.Expr]]:
    """The approach angle ``beta = asin(-n . a)`` and its gradient in the joints, written once for every
    program: ``(a, sin_beta, beta, cos_beta, grad_q)`` with ``grad_q[j] = -n . (d a / d theta_j) / cos(beta)``
    from the symbolic approach Jacobian (body frame)."""
    a = b.let_matrix("a", approach_vector())
    Ja = b.let_matrix("Ja", approach_jacobian())
    sin_beta = b.let("sin_beta", -(n.T * a)[0])
    clipped = sp.Min(1, sp.Max(-1, sin_beta))
    beta = b.let("beta", sp.asin(clipped))
    cos_beta = b.let("cos_beta", sp.Max(sp.sqrt(1 - clipped**2), COS_BETA_FLOOR))
    grad = [b.let(f"dbeta{j + 1}", -(n.T * Ja[:, j])[0] / cos_beta) for j in range(4)]
    return a, sin_beta, beta, cos_beta, grad


@cache
def leg_approach_program() -> Program:
    """The approach angle of a leg to a substrate and its derivatives.

    Inputs as :func:`leg_fk_program` plus ``normal`` (3), the substrate's outward unit normal in the body
    frame. Outputs: ``beta`` [rad]; ``grad_q`` (4): ``d beta / d q`` [rad/rad]; ``grad_w`` (3):
    ``d beta / d w`` for a rotation ``w`` of the body, body frame (``delta a = w x a``, so
    ``d sin(beta) = -w . (a x n)``) [rad/rad].
    """
    b = ProgramBuilder("leg_approach", _FK_INPUTS + (("normal", NORMAL_BODY),))
    n = sp.Matrix(NORMAL_BODY)
    a, _, beta, cos_beta, grad = _approach(b, n)
    grad_w = -a.cross(n) / cos_beta
    return b.build({"beta": sp.Matrix([beta]), "grad_q": sp.Matrix(grad), "grad_w": grad_w})


#: Link masses of a leg (femur, tibia, metatarsus) [kg] and gravity in the body frame [m/s^2].
LINK_MASSES = sp.symbols("m_f m_t m_m", nonnegative=True)
GRAVITY_BODY = sp.symbols("g_x g_y g_z", real=True)


@cache
def leg_gravity_program() -> Program:
    """Gravity on a leg's links: each a uniform rod with its centre of mass at its midpoint (the coxa massless).

    Inputs as :func:`leg_fk_program` plus ``masses`` (3: femur, tibia, metatarsus) [kg] and ``gravity``
    (3, body frame) [m/s^2]. Outputs: ``tau`` (4): ``sum_k m_k J_k^T g``, gravity's generalised force on
    theta1…theta4 (``J_k`` the Jacobian of link k's centre of mass) [N m]; ``moment`` (3):
    ``sum_k m_k c_k``, the links' mass-weighted centres of mass, body frame [kg m].
    """
    b = ProgramBuilder("leg_gravity", _FK_INPUTS + (("masses", LINK_MASSES), ("gravity", GRAVITY_BODY)))
    frames = leg_frames()
    points = [frames[i][:3, 3] for i in (0, 2, 3, 4)]  # hip, knee, P4, foot
    g = sp.Matrix(GRAVITY_BODY)
    tau = sp.zeros(4, 1)
    moment = sp.zeros(3, 1)
    for k, m in enumerate(LINK_MASSES):
        centre = ((points[k] + points[k + 1]) / 2).applyfunc(_tidy)
        Jc = b.let_matrix(f"Jc{k}", centre.jacobian(LEG_JOINTS).applyfunc(_tidy))
        c = b.let_matrix(f"c{k}", centre)
        tau += m * Jc.T * g
        moment += m * c
    return b.build({"tau": tau, "moment": moment})


@cache
def stance_tangent_program() -> Program:
    """The self-motion of a stance leg, foot and body fixed, parametrised by its approach angle.

    Inputs as :func:`leg_fk_program` plus ``normal`` (3), the substrate's outward unit normal in the
    body frame. With the foot on its point, ``J dq = 0`` (J the 3x4 position Jacobian) leaves one
    direction: the null vector ``v`` of signed 3x3 minors of J (Laplace: ``J v = 0``). The approach
    angle changes along it at ``d beta = grad_q beta . v`` (:func:`leg_approach_program`'s gradient).
    Outputs:

    - ``tangent`` (4): ``dq / d beta = v / d beta`` [rad/rad];
    - ``beta``: the approach angle of ``q`` [rad];
    - ``conditioning``: ``|d beta| / (|v| |grad_q beta|)``, 0 where the self-motion leaves beta
      unchanged (the tangent is then meaningless).
    """
    b = ProgramBuilder("stance_tangent", _FK_INPUTS + (("normal", NORMAL_BODY),))
    Js = b.let_matrix("J", position_jacobian())
    n = sp.Matrix(NORMAL_BODY)
    minors = []
    for i in range(4):
        cols = [j for j in range(4) if j != i]
        minors.append(b.let(f"v{i}", (-1) ** i * Js[:, cols].det(method="bareiss")))
    _, _, beta, _, grad = _approach(b, n)
    dbeta = b.let("dbeta", sum(g * v for g, v in zip(grad, minors)))
    norm_v = b.let("norm_v", sp.sqrt(sum(m**2 for m in minors)))
    norm_g = b.let("norm_g", sp.sqrt(sum(g**2 for g in grad)))
    scale = b.let("scale", norm_v * norm_g)
    conditioning = sp.Piecewise((sp.Abs(dbeta) / scale, scale > 0), (sp.Integer(0), True))
    safe = b.let("safe_dbeta", sp.Piecewise((dbeta, sp.Abs(dbeta) > 0), (sp.Integer(1), True)))
    tangent = sp.Matrix([m / safe for m in minors])
    return b.build({"tangent": tangent, "beta": sp.Matrix([beta]), "conditioning": sp.Matrix([conditioning])})


@cache
def spherical_rotation_program() -> Program:
    """``angles`` (theta5, theta6, theta7) [rad] -> ``R`` (3x3): ``R_4_7``, the rotation of the virtual spherical joint."""
    return Program.from_matrices("spherical", [("angles", SPHERICAL_JOINTS)], {"R": spherical_transform()[:3, :3]})


@cache
def leg_contact_frames_program() -> Program:
    """Frames 0…6 of a stance leg in the body frame (frame 4 the foot, 5 and 6 the spherical joint's first two
    axes), for the mobility check's closed-chain Jacobian. Inputs ``theta0``, ``q`` (4), ``spherical`` (3),
    ``lengths``; outputs ``F0`` … ``F6`` (4x4 each)."""
    frames = list(leg_frames())
    T4 = frames[-1]
    frames.append(sp.ImmutableMatrix((T4 * dh_product(CONTACT_TABLE[:1])).applyfunc(sp.expand)))
    frames.append(sp.ImmutableMatrix((T4 * dh_product(CONTACT_TABLE[:2])).applyfunc(sp.expand)))
    inputs = [("theta0", (THETA[0],)), ("q", LEG_JOINTS), ("spherical", SPHERICAL_JOINTS), ("lengths", LENGTHS)]
    return Program.from_matrices("leg_contact_frames", inputs, {f"F{i}": f for i, f in enumerate(frames)})

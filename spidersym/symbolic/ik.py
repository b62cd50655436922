"""Closed-form inverse kinematics as SymPy expressions (paper IV-A-2 and IV-B-2).

These expressions are the single source of the IK: NumPy evaluates them through
:mod:`spidersym.numeric`, CasADi (and so the generated C) through :mod:`spidersym.casadi_bridge`.
Every square root, division and ``acos`` is guarded, so that no input gives NaN or inf: an
unreachable target yields the nearest stretched (or folded) configuration and ``valid = 0``.

Frames and angles follow the project's conventions (``docs/conventions.md``): the target
``p`` is in the body frame, ``phi`` is the metatarsus pitch measured in the leg plane that faces
the target (theta1 = atan2(p_y, p_x) in frame 0), and the four branches come in the order

0. facing, knee up (the nominal posture's branch), 1. facing, knee down,
2. folded back (theta1 + pi, pitch pi - phi), knee up, 3. folded back, knee down.

"Knee up" is the knee above the hip–ankle line: in a branch's own leg-plane coordinates
``(x along x1, y along z_body)`` with ankle ``P4``, ``s3 = -sign(P4_x) |s3|`` where
``sign(0) = +1``.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import sympy as sp

from ..dh import LENGTHS, THETA
from .chain import leg_frames

__all__ = [
    "C3_TOL",
    "YAW_AXIS_TOL",
    "BETA_TOL",
    "IKSymbols",
    "SYMBOLS",
    "wrap_angle",
    "LegIKExpressions",
    "leg_ik_expressions",
    "pitch_from_approach",
    "plane_frame",
    "zyz_from_rotation",
    "ContactIKExpressions",
    "contact_ik_expressions",
]

#: |cos(theta3)| may exceed 1 by this much (rounding) and still count as reachable.
C3_TOL = 1e-9
#: A target closer than this to the yaw axis [m] gets theta1 = 0 (facing) / pi (folded).
YAW_AXIS_TOL = 1e-12
#: Slack on |sin(beta)| <= R when an approach angle is turned into a pitch.
BETA_TOL = 1e-12
#: Below this sin(theta6) the ZYZ angles are gimbal-locked: theta7 is set to 0.
ZYZ_TOL = 1e-12


@dataclass(frozen=True)
class IKSymbols:
    """Input symbols of the IK expressions."""

    p: tuple[sp.Symbol, sp.Symbol, sp.Symbol]
    phi: sp.Symbol
    beta: sp.Symbol
    normal: tuple[sp.Symbol, sp.Symbol, sp.Symbol]
    T_world_body: sp.Matrix
    p_world: tuple[sp.Symbol, sp.Symbol, sp.Symbol]


SYMBOLS = IKSymbols(
    p=sp.symbols("p_x p_y p_z", real=True),
    phi=sp.Symbol("phi", real=True),
    beta=sp.Symbol("beta", real=True),
    normal=sp.symbols("n_x n_y n_z", real=True),
    T_world_body=sp.Matrix(4, 4, lambda i, j: sp.Symbol(f"T_{i}{j}", real=True)),
    p_world=sp.symbols("w_x w_y w_z", real=True),
)


def wrap_angle(x: sp.Expr) -> sp.Expr:
    """``x`` wrapped to (-pi, pi]."""
    return x - 2 * sp.pi * sp.ceiling((x - sp.pi) / (2 * sp.pi))


def _sign0(x: sp.Expr) -> sp.Expr:
    """Sign with sign(0) = +1."""
    return sp.Piecewise((-1, x < 0), (1, True))


def _clip(x: sp.Expr, lo: float, hi: float) -> sp.Expr:
    return sp.Min(hi, sp.Max(lo, x))


@dataclass(frozen=True)
class LegIKExpressions:
    """Closed-form free-flight IK of one leg.

    Attributes:
        q: 4x4 matrix, column j = branch j's joints (theta1…theta4) [rad], wrapped to (-pi, pi].
        valid: 4-vector, 1 where branch j reaches the target (geometry only), else 0.
        c3: the unclipped cos(theta3) (the same for every branch).
        ankle_radius: distance from the hip to the ankle P4 [m].
        theta1: facing yaw angle [rad] (the leg plane in which ``phi`` is measured).
    """

    q: sp.Matrix
    valid: sp.Matrix
    c3: sp.Expr
    ankle_radius: sp.Expr
    theta1: sp.Expr


def _planar(x: sp.Expr, y: sp.Expr, phi: sp.Expr, knee_up: bool) -> tuple[sp.Expr, sp.Expr, sp.Expr, sp.Expr]:
    """R-R-R dyad in a leg plane: theta2, theta3, theta4 and the unclipped c3."""
    _, len_f, len_t, len_m = LENGTHS
    ax = x - len_m * sp.cos(phi)
    ay = y - len_m * sp.sin(phi)
    c3_raw = (ax**2 + ay**2 - len_f**2 - len_t**2) / (2 * len_f * len_t)
    c3 = _clip(c3_raw, -1, 1)
    s3_abs = sp.sqrt(1 - c3**2)
    s3 = (-1 if knee_up else 1) * _sign0(ax) * s3_abs
    theta3 = sp.atan2(s3, c3)
    theta2 = sp.atan2(ay, ax) - sp.atan2(len_t * s3, len_f + len_t * c3)
    theta4 = phi - theta2 - theta3
    return theta2, theta3, theta4, c3_raw


def _leg_ik(theta0: sp.Expr, p: sp.Matrix, phi: sp.Expr) -> LegIKExpressions:
    len_hip, len_f, len_t, len_m = LENGTHS
    c0, s0 = sp.cos(theta0), sp.sin(theta0)
    # Target in frame 0 (hip frame): p0 = Rz(-theta0) p - (len_hip, 0, 0).
    p0x = c0 * p[0] + s0 * p[1] - len_hip
    p0y = -s0 * p[0] + c0 * p[1]
    p0z = p[2]
    r2 = p0x**2 + p0y**2
    on_axis = r2 < YAW_AXIS_TOL**2
    theta1 = sp.Piecewise((0, on_axis), (sp.atan2(p0y, p0x), True))
    r = sp.sqrt(r2)
    columns = []
    c3_raw = None
    for folded in (False, True):
        x = -r if folded else r
        pitch = sp.pi - phi if folded else phi
        yaw = theta1 + sp.pi if folded else theta1
        for knee_up in (True, False):
            t2, t3, t4, c3_raw = _planar(x, p0z, pitch, knee_up)
            columns.append([wrap_angle(yaw), wrap_angle(t2), wrap_angle(t3), wrap_angle(t4)])
    q = sp.Matrix(columns).T
    ok = sp.Piecewise((1, sp.And(c3_raw <= 1 + C3_TOL, c3_raw >= -1 - C3_TOL)), (0, True))
    ax = r - len_m * sp.cos(phi)
    ay = p0z - len_m * sp.sin(phi)
    return LegIKExpressions(
        q=q,
        valid=sp.Matrix([ok] * 4),
        c3=c3_raw,
        ankle_radius=sp.sqrt(ax**2 + ay**2),
        theta1=theta1,
    )


@cache
def leg_ik_expressions() -> LegIKExpressions:
    """IK of one leg in inputs ``theta0, p = (p_x, p_y, p_z)`` (body frame) and ``phi``."""
    return _leg_ik(THETA[0], sp.Matrix(SYMBOLS.p), SYMBOLS.phi)


def pitch_from_approach(
    theta0: sp.Expr, p: sp.Matrix, beta: sp.Expr, normal: sp.Matrix
) -> tuple[sp.Expr, sp.Expr]:
    """Metatarsus pitch ``phi`` that gives approach angle ``beta`` to a substrate of unit normal
    ``normal`` (both ``p`` and ``normal`` in the body frame), in the facing leg plane of ``p``.

    With ``x1`` the leg plane's radial axis, the approach vector is ``a = cos(phi) x1 + sin(phi) z``
    and ``beta = asin(-a·n)``; of the two pitches that solve it, the one whose metatarsus points
    further out along ``x1`` is taken (on a level floor, ``phi = -beta``).

    Returns:
        ``(phi, valid)``; ``valid`` is 0 where no pitch in this plane gives ``beta``.
    """
    len_hip = LENGTHS[0]
    c0, s0 = sp.cos(theta0), sp.sin(theta0)
    p0x = c0 * p[0] + s0 * p[1] - len_hip
    p0y = -s0 * p[0] + c0 * p[1]
    theta1 = sp.Piecewise((0, p0x**2 + p0y**2 < YAW_AXIS_TOL**2), (sp.atan2(p0y, p0x), True))
    yaw = theta0 + theta1
    A = sp.cos(yaw) * normal[0] + sp.sin(yaw) * normal[1]
    B = normal[2]
    R = sp.sqrt(A**2 + B**2)
    delta = sp.atan2(B, A)
    k = -sp.sin(beta) / sp.Max(R, 1e-300)
    gamma = sp.acos(_clip(k, -1, 1))
    phi = sp.Piecewise((delta - gamma, B > 0), (delta + gamma, True))
    valid = sp.Piecewise((1, sp.Abs(sp.sin(beta)) <= R + BETA_TOL), (0, True))
    return wrap_angle(phi), valid


def plane_frame(normal: sp.Matrix) -> sp.Matrix:
    """Rotation ``R_world_contact`` of a substrate frame with z along the unit ``normal``.

    x is the substrate's "uphill" reference, ``normalize(y_W × n)``, which for the incline of
    slope sigma is ``(cos sigma, 0, sin sigma)``, so the frame is ``Ry(-sigma)``; where ``n`` is
    parallel to ``y_W`` (``|y_W × n| < 1e-9``), x is ``normalize(n × x_W)`` instead. y = z × x.
    """
    nx, ny, nz = normal[0], normal[1], normal[2]
    # y_W × n = (nz, 0, -nx);  n × x_W = (0, nz, -ny)
    m1 = sp.sqrt(nz**2 + nx**2)
    m2 = sp.sqrt(nz**2 + ny**2)
    use_first = m1 > 1e-9
    safe1 = sp.Max(m1, 1e-300)
    safe2 = sp.Max(m2, 1e-300)
    x = sp.Matrix(
        [
            sp.Piecewise((nz / safe1, use_first), (0, True)),
            sp.Piecewise((0, use_first), (nz / safe2, True)),
            sp.Piecewise((-nx / safe1, use_first), (-ny / safe2, True)),
        ]
    )
    z = sp.Matrix([nx, ny, nz])
    y = z.cross(x)
    return sp.Matrix.hstack(x, y, z)


def zyz_from_rotation(R: sp.Matrix) -> sp.Matrix:
    """ZYZ Euler angles ``(a, b, c)`` with ``R = Rz(a) Ry(b) Rz(c)``, ``b`` in [0, pi].

    At the gimbal lock (sin b < 1e-12) ``c = 0`` and ``a`` takes the whole rotation about z.
    """
    sb = sp.sqrt(R[0, 2] ** 2 + R[1, 2] ** 2)
    b = sp.atan2(sb, R[2, 2])
    lock = sb < ZYZ_TOL
    a = sp.Piecewise(
        (sp.Piecewise((sp.atan2(R[1, 0], R[0, 0]), R[2, 2] > 0), (sp.atan2(-R[0, 1], R[1, 1]), True)), lock),
        (sp.atan2(R[1, 2], R[0, 2]), True),
    )
    c = sp.Piecewise((0, lock), (sp.atan2(R[2, 1], -R[2, 0]), True))
    return sp.Matrix([a, b, c])


@dataclass(frozen=True)
class ContactIKExpressions:
    """Contact IK of one stance leg (facing, knee-up branch).

    Attributes:
        q: 4-vector of leg joints [rad].
        spherical: (theta5, theta6, theta7), ZYZ of the contact frame 7 in frame 4 [rad].
        valid: 1 when the foot reaches ``p_world`` with the asked approach angle, else 0.
        phi: the metatarsus pitch used [rad].
    """

    q: sp.Matrix
    spherical: sp.Matrix
    valid: sp.Expr
    phi: sp.Expr


@cache
def contact_ik_expressions() -> ContactIKExpressions:
    """Contact IK in inputs ``T_world_body`` (4x4), ``theta0``, ``p_world``, ``beta``, ``normal``
    (world frame, unit), all symbols of :data:`SYMBOLS`.
    """
    T = SYMBOLS.T_world_body
    R = T[:3, :3]
    t = T[:3, 3]
    p_body = R.T * (sp.Matrix(SYMBOLS.p_world) - t)
    n_world = sp.Matrix(SYMBOLS.normal)
    n_body = R.T * n_world
    phi, beta_ok = pitch_from_approach(THETA[0], p_body, SYMBOLS.beta, n_body)
    ik = _leg_ik(THETA[0], p_body, phi)
    q = ik.q[:, 0]
    subs = dict(zip(THETA[1:5], q))
    R_body_4 = leg_frames()[-1][:3, :3]
    R_4_7 = R_body_4.T.xreplace(subs) * R.T * plane_frame(n_world)
    spherical = zyz_from_rotation(R_4_7)
    valid = ik.valid[0] * beta_ok
    return ContactIKExpressions(q=q, spherical=spherical, valid=valid, phi=phi)

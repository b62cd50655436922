"""Closed-form inverse kinematics as symbolic programs (paper IV-A-2 and IV-B-2).

These programs are the single source of the IK: they are printed as the NumPy kernels
(:mod:`spidersym.codegen.numpy_kernels`) and as CasADi functions, so C (:mod:`spidersym.codegen.casadi_bridge`).
Every square root, division and ``acos`` is guarded so that no input gives NaN or inf: an
unreachable target yields the nearest stretched (or folded) configuration and ``valid = 0``.

Frames and angles follow ``docs/conventions.md``: the target ``p`` is in the body frame, ``phi``
is the metatarsus pitch measured in the leg plane that faces the target (theta1 = atan2(p_y, p_x)
in frame 0), and the four branches come in the order

0. facing, knee up (the nominal posture's branch), 1. facing, knee down,
2. folded back (theta1 + pi, pitch pi - phi), knee up, 3. folded back, knee down.

"Knee up" is the knee above the hip–ankle line: in a branch's own leg-plane coordinates
``(x along x1, y along z_body)`` with ankle ``P4``, ``s3 = -sign(P4_x) |s3|`` where ``sign(0) = +1``.
"""

from __future__ import annotations

from functools import cache

import sympy as sp

from ..defaults import C3_SNAP
from .chain import leg_frames
from .program import Program, ProgramBuilder
from .symbols import LENGTHS, THETA

__all__ = [
    "C3_TOL",
    "YAW_AXIS_TOL",
    "BETA_TOL",
    "ZYZ_TOL",
    "SYMBOLS",
    "wrap_angle",
    "leg_ik_program",
    "pitch_program",
    "plane_frame",
    "plane_frame_program",
    "zyz_from_rotation",
    "zyz_program",
    "contact_ik_program",
    "contact_ik_all_program",
    "N_CANDIDATES",
]

#: |cos(theta3)| may exceed 1 by this much (rounding) and still count as reachable.
C3_TOL = 1e-9
#: A target closer than this to the yaw axis [m] gets theta1 = 0 (facing) / pi (folded).
YAW_AXIS_TOL = 1e-12
#: Slack on |sin(beta)| <= R when an approach angle is turned into a pitch.
BETA_TOL = 1e-12
#: Below this sin(theta6) the ZYZ angles are gimbal-locked: theta7 is set to 0.
ZYZ_TOL = 1e-12


class _Symbols:
    """Input symbols of the IK programs."""

    p = sp.symbols("p_x p_y p_z", real=True)
    phi = sp.Symbol("phi", real=True)
    beta = sp.Symbol("beta", real=True)
    normal = sp.symbols("n_x n_y n_z", real=True)
    T_world_body = tuple(sp.Symbol(f"T_{i}{j}", real=True) for j in range(4) for i in range(4))  # column-major
    p_world = sp.symbols("w_x w_y w_z", real=True)
    R = tuple(sp.Symbol(f"R_{i}{j}", real=True) for j in range(3) for i in range(3))  # column-major


SYMBOLS = _Symbols()


def _col_major(symbols: tuple[sp.Symbol, ...], n: int) -> sp.Matrix:
    return sp.Matrix(n, n, lambda i, j: symbols[j * n + i])


def wrap_angle(x: sp.Expr) -> sp.Expr:
    """``x`` wrapped to (-pi, pi]."""
    return x - 2 * sp.pi * sp.ceiling((x - sp.pi) / (2 * sp.pi))


def wrap_near(x: sp.Expr) -> sp.Expr:
    """``x`` wrapped to (-pi, pi] for ``x`` in (-3 pi, 3 pi]: one comparison instead of ``ceil``."""
    return sp.Piecewise((x - 2 * sp.pi, x > sp.pi), (x + 2 * sp.pi, x <= -sp.pi), (x, True))


def _wrap_low(x: sp.Expr) -> sp.Expr:
    """``x`` in [-pi, pi] to (-pi, pi]: only -pi moves."""
    return sp.Piecewise((x + 2 * sp.pi, x <= -sp.pi), (x, True))


def _sign0(x: sp.Expr) -> sp.Expr:
    """sign with sign(0) = +1."""
    return sp.Piecewise((-1, x < 0), (1, True))


def _clip(x: sp.Expr, lo: float, hi: float) -> sp.Expr:
    return sp.Min(hi, sp.Max(lo, x))


def _hip_frame(b: ProgramBuilder, theta0: sp.Expr, p: sp.Matrix) -> tuple[sp.Expr, sp.Expr, sp.Expr, sp.Expr]:
    """Target in frame 0 (``p0 = Rz(-theta0) p - (len_hip, 0, 0)``):
    ``(p0x, p0y, r, theta1, cos(theta0 + theta1), sin(theta0 + theta1))``, theta1 the facing yaw."""
    len_hip = LENGTHS[0]
    c0 = b.let("c0", sp.cos(theta0))
    s0 = b.let("s0", sp.sin(theta0))
    p0x = b.let("p0x", c0 * p[0] + s0 * p[1] - len_hip)
    p0y = b.let("p0y", -s0 * p[0] + c0 * p[1])
    r2 = b.let("r2", p0x**2 + p0y**2)
    on_axis = r2 < YAW_AXIS_TOL**2
    theta1 = b.let("theta1f", sp.Piecewise((0, on_axis), (sp.atan2(p0y, p0x), True)))
    r = b.let("r", sp.sqrt(r2))
    # cos and sin of the facing yaw theta0 + theta1, without trigonometry
    inv_r = b.let("invr", 1 / sp.Max(r, YAW_AXIS_TOL))
    cy = b.let("cyaw", sp.Piecewise((c0, on_axis), ((c0 * p0x - s0 * p0y) * inv_r, True)))
    sy = b.let("syaw", sp.Piecewise((s0, on_axis), ((s0 * p0x + c0 * p0y) * inv_r, True)))
    return p0x, p0y, r, theta1, cy, sy


def _leg_ik(b: ProgramBuilder, hip: tuple, p_z: sp.Expr, phi: sp.Expr) -> dict[str, sp.Matrix]:
    """The four branches for a pitch ``phi`` already in (-pi, pi]. The folded plane mirrors the facing one (ankle ``(-P4_x, P4_y)``), so the
    knee angle is computed once; knee up and down differ only in the sign of theta3 and of the
    femur's offset from the hip–ankle direction."""
    _, len_f, len_t, len_m = LENGTHS
    _, _, r, theta1, _, _ = hip
    ax = b.let("ax", r - len_m * sp.cos(phi))
    ay = b.let("ay", p_z - len_m * sp.sin(phi))
    c3_raw = b.let("c3raw", (ax**2 + ay**2 - len_f**2 - len_t**2) / (2 * len_f * len_t))
    c3 = b.let("c3", sp.Piecewise((1, c3_raw >= 1 - C3_SNAP), (-1, c3_raw <= -1 + C3_SNAP), (c3_raw, True)))
    s3_abs = b.let("s3abs", sp.sqrt(1 - c3**2))
    t3_abs = b.let("t3abs", sp.acos(c3))  # = atan2(s3abs, c3), in [0, pi]
    offset = b.let("offset", sp.atan2(len_t * s3_abs, len_f + len_t * c3))
    columns = []
    for tag, mirror in (("f", 1), ("b", -1)):
        # ranges, for the cheap wrap: phi, theta1 in [-pi, pi]; base in [-pi, pi]; offset in [0, pi]
        axp = mirror * ax
        pitch = b.let(f"pitch{tag}", phi if mirror > 0 else wrap_near(sp.pi - phi))
        yaw = b.let(f"yaw{tag}", _wrap_low(theta1) if mirror > 0 else wrap_near(theta1 + sp.pi))
        # atan2(ay, -ax) = pi - atan2(ay, ax) (mod 2 pi)
        base = b.let(f"base{tag}", sp.atan2(ay, ax) if mirror > 0 else wrap_near(sp.pi - columns[0][1]))
        up = b.let(f"upsign{tag}", -_sign0(axp))  # sign of sin(theta3) for the knee above the line
        for knee, sign in (("up", up), ("dn", -up)):
            # wrap theta2 and theta3 before theta4, so that equal (wrapped) angles give equal theta4
            t3 = b.let(f"t3{tag}{knee}", _wrap_low(sign * t3_abs))
            t2 = b.let(f"t2{tag}{knee}", wrap_near(base - sign * offset))
            t4 = b.let(f"t4{tag}{knee}", wrap_near(pitch - t2 - t3))
            columns.append(([yaw, t2, t3, t4], base))
    q = b.let_matrix("q", sp.Matrix([c[0] for c in columns]).T)
    ok = b.let("ikvalid", sp.Piecewise((1, sp.And(c3_raw <= 1 + C3_TOL, c3_raw >= -1 - C3_TOL)), (0, True)))
    ankle = b.let("ankle", sp.sqrt(ax**2 + ay**2))
    return {
        "q": q,
        "valid": sp.Matrix([ok] * 4),
        "c3": sp.Matrix([c3_raw]),
        "ankle_radius": sp.Matrix([ankle]),
        "theta1": sp.Matrix([theta1]),
    }


@cache
def leg_ik_program() -> Program:
    """Free-flight IK of one leg.

    Inputs: ``theta0`` [rad], ``p`` (3, body frame) [m], ``phi`` [rad], ``lengths`` (4) [m].
    Outputs: ``q`` (4x4, column j = branch j's theta1…theta4, wrapped to (-pi, pi]), ``valid``
    (4, 1 where the branch reaches the target), ``c3`` (unclipped cos theta3), ``ankle_radius``
    (hip to P4 [m]), ``theta1`` (the facing yaw [rad]).
    """
    b = ProgramBuilder("leg_ik", [("theta0", (THETA[0],)), ("p", SYMBOLS.p), ("phi", (SYMBOLS.phi,)), ("lengths", LENGTHS)])
    hip = _hip_frame(b, THETA[0], sp.Matrix(SYMBOLS.p))
    phi = b.let("phiw", wrap_angle(SYMBOLS.phi))
    return b.build(_leg_ik(b, hip, SYMBOLS.p[2], phi))


def _pitch(b: ProgramBuilder, hip: tuple, beta: sp.Expr, normal: sp.Matrix) -> tuple[sp.Expr, sp.Expr, sp.Expr]:
    """The two pitches in the facing leg plane that give approach angle ``beta``: ``(phi_out, phi_in, valid)``.

    With ``a = cos(phi) x1 + sin(phi) z`` and ``A = x1 . n``, ``B = n_z``: ``-a . n = sin(beta)`` is
    ``R cos(phi - delta) = -sin(beta)``, ``R = |(A, B)|``, ``delta = atan2(B, A)``, so
    ``phi = delta +- gamma`` with ``gamma = acos(-sin(beta) / R)``. ``phi_out`` is the one whose
    metatarsus points further out along x1 (larger ``cos(phi)``: ``cos(delta - gamma) - cos(delta + gamma)
    = 2 sin(delta) sin(gamma)`` has the sign of B), ``phi_in`` the other; they coincide at ``gamma = 0, pi``.
    """
    A = b.let("nA", hip[4] * normal[0] + hip[5] * normal[1])
    B = b.let("nB", normal[2])
    R = b.let("nR", sp.sqrt(A**2 + B**2))
    delta = b.let("delta", sp.atan2(B, A))
    k = b.let("kbeta", _clip(-sp.sin(beta) / sp.Max(R, 1e-300), -1, 1))
    gamma = b.let("gamma", sp.acos(k))
    lower = b.let("phi_lo", wrap_near(delta - gamma))
    upper = b.let("phi_hi", wrap_near(delta + gamma))
    phi_out = b.let("phi_out", sp.Piecewise((lower, B > 0), (upper, True)))
    phi_in = b.let("phi_in", sp.Piecewise((upper, B > 0), (lower, True)))
    valid = b.let("betavalid", sp.Piecewise((1, sp.Abs(sp.sin(beta)) <= R + BETA_TOL), (0, True)))
    return phi_out, phi_in, valid


@cache
def pitch_program() -> Program:
    """Metatarsus pitches for an approach angle.

    With ``x1`` the facing leg plane's radial axis the approach vector is
    ``a = cos(phi) x1 + sin(phi) z`` and ``beta = asin(-a·n)``; two pitches solve it (see
    :func:`_pitch`): ``phi_out``, whose metatarsus points further out along ``x1`` (level floor:
    ``phi = -beta``), and ``phi_in``.

    Inputs: ``theta0``, ``p`` (3, body frame), ``beta`` [rad], ``normal`` (3, unit, body frame),
    ``lengths``. Outputs: ``phi`` (2: out, in) [rad], ``valid`` (0 where no pitch in this plane gives ``beta``).
    """
    b = ProgramBuilder(
        "pitch",
        [("theta0", (THETA[0],)), ("p", SYMBOLS.p), ("beta", (SYMBOLS.beta,)), ("normal", SYMBOLS.normal), ("lengths", LENGTHS)],
    )
    hip = _hip_frame(b, THETA[0], sp.Matrix(SYMBOLS.p))
    phi_out, phi_in, valid = _pitch(b, hip, SYMBOLS.beta, sp.Matrix(SYMBOLS.normal))
    return b.build({"phi": sp.Matrix([phi_out, phi_in]), "valid": sp.Matrix([valid])})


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
    inv1 = 1 / sp.Max(m1, 1e-300)  # one division each, then products
    inv2 = 1 / sp.Max(m2, 1e-300)
    x = sp.Matrix(
        [
            sp.Piecewise((nz * inv1, use_first), (0, True)),
            sp.Piecewise((0, use_first), (nz * inv2, True)),
            sp.Piecewise((-nx * inv1, use_first), (-ny * inv2, True)),
        ]
    )
    z = sp.Matrix([nx, ny, nz])
    return sp.Matrix.hstack(x, z.cross(x), z)


@cache
def plane_frame_program() -> Program:
    """``normal`` (3) -> ``R`` (3x3), see :func:`plane_frame`."""
    return Program.from_matrices("plane_frame", [("normal", SYMBOLS.normal)], {"R": plane_frame(sp.Matrix(SYMBOLS.normal))})


def zyz_from_rotation(R: sp.Matrix) -> sp.Matrix:
    """ZYZ Euler angles ``(a, b, c)`` with ``R = Rz(a) Ry(b) Rz(c)``, ``b`` in [0, pi].

    At the gimbal lock (sin b < 1e-12) ``c = 0`` and ``a`` takes the whole rotation about z.
    """
    sb = sp.sqrt(R[0, 2] ** 2 + R[1, 2] ** 2)
    b = sp.atan2(sb, R[2, 2])
    lock = sb < ZYZ_TOL
    # at b = 0, R = Rz(a + c); at b = pi, R01 = -sin(a - c), R11 = cos(a - c): with c = 0 both give
    # a = atan2(-R01, R11). One atan2 serves both cases: at the lock R02, R12 are below 1e-12 and only
    # perturb it by as much; away from it the lock terms are switched off exactly.
    on = sp.Piecewise((1, lock), (0, True))
    a = sp.atan2(R[1, 2] - on * R[0, 1], R[0, 2] + on * R[1, 1])
    c = sp.Piecewise((0, lock), (sp.atan2(R[2, 1], -R[2, 0]), True))
    return sp.Matrix([a, b, c])


@cache
def zyz_program() -> Program:
    """``R`` (9, column-major) -> ``angles`` (3), see :func:`zyz_from_rotation`."""
    R = _col_major(SYMBOLS.R, 3)
    return Program.from_matrices("zyz", [("R", SYMBOLS.R)], {"angles": zyz_from_rotation(R)})


#: Contact-IK candidates of one stance leg: 2 pitches (out, in) x 4 branches, index ``4 * pitch + branch``.
N_CANDIDATES = 8

_CONTACT_INPUTS = (
    ("T_world_body", SYMBOLS.T_world_body),
    ("theta0", (THETA[0],)),
    ("p_world", SYMBOLS.p_world),
    ("beta", (SYMBOLS.beta,)),
    ("normal", SYMBOLS.normal),
    ("lengths", LENGTHS),
)


def _contact_setup(b: ProgramBuilder):
    """The target in the body frame, the facing hip frame, both pitches and ``R_body_7``."""
    T = _col_major(SYMBOLS.T_world_body, 4)
    R = T[:3, :3]
    p_body = b.let_matrix("pb", R.T * (sp.Matrix(SYMBOLS.p_world) - T[:3, 3]))
    n_world = sp.Matrix(SYMBOLS.normal)
    n_body = b.let_matrix("nb", R.T * n_world)
    hip = _hip_frame(b, THETA[0], p_body)
    phi_out, phi_in, beta_ok = _pitch(b, hip, SYMBOLS.beta, n_body)
    R_world_7 = b.let_matrix("Rw7", plane_frame(n_world))
    R_body_7 = b.let_matrix("Rb7", R.T * R_world_7)
    return p_body, hip, (phi_out, phi_in), beta_ok, R_body_7


def _spherical(b: ProgramBuilder, hip: tuple, phi: sp.Expr, branch: int, R_body_7: sp.Matrix, tag: str) -> sp.Matrix:
    """ZYZ angles of frame 7 in frame 4 for a branch. ``R_body_4`` depends on cos/sin of theta0 + theta1 and
    of theta2 + theta3 + theta4 only: the branch's yaw (folded: the facing one + pi) and its pitch (folded:
    pi - phi)."""
    sign = -1 if branch >= 2 else 1
    yaw_sum, pitch_sum = THETA[0] + THETA[1], THETA[2] + THETA[3] + THETA[4]
    cphi = b.let(f"cphi{tag}", sp.cos(phi))
    sphi = b.let(f"sphi{tag}", sp.sin(phi))
    R_body_4 = leg_frames()[-1][:3, :3].xreplace(
        {sp.cos(yaw_sum): sign * hip[4], sp.sin(yaw_sum): sign * hip[5], sp.cos(pitch_sum): sign * cphi, sp.sin(pitch_sum): sphi}
    )
    if R_body_4.free_symbols & set(THETA[1:5]):  # pragma: no cover - a change in the chain's form
        raise RuntimeError("R_body_4 is not a function of the yaw and the pitch alone")
    R_4_7 = b.let_matrix(f"R47{tag}b{branch}", b.let_matrix(f"Rb4{tag}b{branch}", R_body_4).T * R_body_7)
    return zyz_from_rotation(R_4_7)


@cache
def contact_ik_program(candidate: int = 0) -> Program:
    """Contact IK of one stance leg for one candidate ``4 * pitch + branch`` (pitch 0 out, 1 in; branch 0…3).

    Inputs: ``T_world_body`` (16, column-major), ``theta0``, ``p_world`` (3) [m], ``beta`` [rad],
    ``normal`` (3, unit, world frame), ``lengths``. Outputs: ``q`` (4) [rad], ``spherical``
    (theta5, theta6, theta7: ZYZ of the contact frame 7 in frame 4) [rad], ``valid`` (1 when the foot
    reaches ``p_world`` with approach angle ``beta``; joint limits not checked), ``phi`` (the pitch used,
    facing plane) [rad].
    """
    if not 0 <= candidate < N_CANDIDATES:
        raise ValueError(f"candidate must be in 0..{N_CANDIDATES - 1}, got {candidate}")
    side, branch = divmod(candidate, 4)
    b = ProgramBuilder(f"contact_ik_{candidate}", _CONTACT_INPUTS)
    p_body, hip, pitches, beta_ok, R_body_7 = _contact_setup(b)
    phi = pitches[side]
    ik = _leg_ik(b, hip, p_body[2], phi)
    spherical = _spherical(b, hip, phi, branch, R_body_7, "")
    valid = b.let("valid", ik["valid"][branch] * beta_ok)
    return b.build({"q": sp.Matrix(ik["q"][:, branch]), "spherical": spherical, "valid": sp.Matrix([valid]), "phi": sp.Matrix([phi])})


@cache
def contact_ik_all_program() -> Program:
    """Every contact-IK candidate of one stance leg at once (inputs as :func:`contact_ik_program`).

    Outputs: ``q`` (4x8, column c = candidate c), ``spherical`` (3x8), ``valid`` (8), ``phi`` (2: out, in),
    ``c3`` (2: the unclipped cos theta3 of each pitch), ``ankle_radius`` (2, hip to P4 [m]), ``beta_valid``
    (1 where some pitch of the facing plane gives ``beta``).
    """
    b = ProgramBuilder("contact_ik_all", _CONTACT_INPUTS)
    p_body, hip, pitches, beta_ok, R_body_7 = _contact_setup(b)
    qs, sph, valid, c3, ankle = [], [], [], [], []
    for side, phi in enumerate(pitches):
        ik = _leg_ik(b, hip, p_body[2], phi)
        for branch in range(4):
            qs.append(ik["q"][:, branch])
            sph.append(_spherical(b, hip, phi, branch, R_body_7, f"s{side}"))
            valid.append(ik["valid"][branch] * beta_ok)
        c3.append(ik["c3"][0])
        ankle.append(ik["ankle_radius"][0])
    return b.build(
        {
            "q": sp.Matrix.hstack(*qs),
            "spherical": sp.Matrix.hstack(*sph),
            "valid": sp.Matrix(valid),
            "phi": sp.Matrix(list(pitches)),
            "c3": sp.Matrix(c3),
            "ankle_radius": sp.Matrix(ankle),
            "beta_valid": sp.Matrix([beta_ok]),
        }
    )

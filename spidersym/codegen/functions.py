"""The CasADi functions that ``spidersym codegen`` emits, built from the symbolic programs.

Names, inputs and outputs (CasADi is column-major):

- ``leg_fk(theta0[1], q[4]) -> T[4x4]``: frame 4 in the body frame.
- ``leg_jacobian(theta0[1], q[4]) -> J[3x4]``: foot-position Jacobian, body frame [m/rad].
- ``leg_ik(theta0[1], p[3], phi[1]) -> q[4x4], valid[4]``: column j = IK branch j (0: facing, knee up;
  1: facing, knee down; 2: folded, knee up; 3: folded, knee down), ``valid[j]`` = 1 where branch j
  reaches the target (joint limits not checked).
- ``contact_ik(T_world_body[4x4], theta0[1], p_world[3], beta[1], normal[3]) -> q[4], spherical[3], valid[1]``:
  IK branch 0.
- ``robot_fk(Q[4x8]) -> feet[3x8]``: column k = leg k, body frame.
- ``stance_tangent(theta0[1], q[4], normal[3]) -> tangent[4], sin_beta[1], conditioning[1]``: the
  self-motion of a stance leg (foot and body fixed) per unit change of its approach angle, for the
  substrate normal in the body frame (see :func:`spidersym.symbolic.stance_tangent_program`).
- ``pitch(theta0[1], p[3], beta[1], normal[3]) -> phi[1], valid[1]``: the metatarsus pitch giving
  approach angle ``beta`` at foot target ``p``, normal in the body frame (:func:`spidersym.symbolic.pitch_program`).

The model's lengths (and, for ``robot_fk``, the mount angles) are constants of the functions.
"""

from __future__ import annotations

import casadi as ca

from .. import symbolic
from ..casadi_bridge import InputSpec, OutputSpec, program_to_function
from ..model import SpiderModel

__all__ = ["FUNCTION_NAMES", "build_functions"]

#: The emitted functions, in file order.
FUNCTION_NAMES = ("leg_fk", "leg_jacobian", "leg_ik", "contact_ik", "robot_fk", "stance_tangent", "pitch")


def build_functions(model: SpiderModel, prefix: str = "") -> dict[str, ca.Function]:
    """The CasADi functions for ``model``, keyed by their base name (CasADi names carry ``prefix``)."""
    lengths = {"lengths": model.lengths}
    theta0 = InputSpec("theta0", 1, 1, "theta0")
    q = InputSpec("q", 4, 1, "q")
    fk = program_to_function(symbolic.leg_fk_program(), prefix + "leg_fk", [theta0, q], [OutputSpec("T", "T")], lengths)
    jac = program_to_function(
        symbolic.leg_jacobian_program(), prefix + "leg_jacobian", [theta0, q], [OutputSpec("J", "J")], lengths
    )
    ik = program_to_function(
        symbolic.leg_ik_program(),
        prefix + "leg_ik",
        [theta0, InputSpec("p", 3, 1, "p"), InputSpec("phi", 1, 1, "phi")],
        [OutputSpec("q", "q"), OutputSpec("valid", "valid")],
        lengths,
    )
    contact = program_to_function(
        symbolic.contact_ik_program(0),
        prefix + "contact_ik",
        [
            InputSpec("T_world_body", 4, 4, "T_world_body"),
            theta0,
            InputSpec("p_world", 3, 1, "p_world"),
            InputSpec("beta", 1, 1, "beta"),
            InputSpec("normal", 3, 1, "normal"),
        ],
        [OutputSpec("q", "q"), OutputSpec("spherical", "spherical"), OutputSpec("valid", "valid")],
        lengths,
    )
    Q = ca.SX.sym("Q", 4, 8)
    feet = ca.horzcat(*(fk(model.mount_angles[k], Q[:, k])[:3, 3] for k in range(8)))
    # calling leg_fk on SX arguments inlines it: robot_fk is one self-contained SX function
    robot = ca.Function(prefix + "robot_fk", [Q], [feet], ["Q"], ["feet"])
    tangent = program_to_function(
        symbolic.stance_tangent_program(),
        prefix + "stance_tangent",
        [theta0, q, InputSpec("normal", 3, 1, "normal")],
        [OutputSpec("tangent", "tangent"), OutputSpec("sin_beta", "sin_beta"), OutputSpec("conditioning", "conditioning")],
        lengths,
    )
    pitch = program_to_function(
        symbolic.pitch_program(),
        prefix + "pitch",
        [theta0, InputSpec("p", 3, 1, "p"), InputSpec("beta", 1, 1, "beta"), InputSpec("normal", 3, 1, "normal")],
        [OutputSpec("phi", "phi"), OutputSpec("valid", "valid")],
        lengths,
    )
    return {
        "leg_fk": fk, "leg_jacobian": jac, "leg_ik": ik, "contact_ik": contact, "robot_fk": robot,
        "stance_tangent": tangent, "pitch": pitch,
    }

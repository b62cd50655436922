"""``spidersym solve``: one body pose by sequential QP, stance feet fixed, limits and adhesion window held."""

from __future__ import annotations

import json

HELP = "solve one body pose: stance feet fixed, joint limits and the approach window held exactly"
DESCRIPTION = (
    HELP + ".\n\nExit codes: 0 optimal, 3 target_unreachable (the nearest feasible pose is printed), 4 infeasible (no pose "
    "holds the contacts, or the body or a leg would go through the substrate), 2 bad input."
)


#: What ``--pose`` means, in every subcommand that takes one (``solve``, ``statics``).
POSE_HELP = ("body pose: position [m] and ZYZ angles [rad], in the substrate frame by default (the incline's, "
             "origin at the world origin, x uphill, z along the surface normal: 0 0 h 0 0 0 is the body parallel to the "
             "incline at height h over it; see --frame)")
FRAME_HELP = "the frame of --pose: the incline's (see --pose), or the world's (z up)"
SLOPE_HELP = "the incline under the feet: 0 floor, 90 wall, 180 ceiling"
#: The incline when none is given [deg], in every subcommand.
SLOPE_DEG = 30.0


def add_pose(p, *, required: bool, help: str = POSE_HELP) -> None:
    """``--pose``, ``--frame`` and ``--slope-deg``: one meaning in every subcommand."""
    p.add_argument("--pose", type=float, nargs=6, required=required, metavar=("X", "Y", "Z", "PHI", "THETA", "PSI"), help=help)
    p.add_argument("--frame", choices=["substrate", "world"], default="substrate", help=FRAME_HELP)
    p.add_argument("--slope-deg", type=float, default=SLOPE_DEG, help=SLOPE_HELP)


def pose_target(args, plane):
    """``--pose`` as ``T_world_body`` (4x4) on ``plane`` (the incline of ``--slope-deg``)."""
    from ..pose import pose_to_transform

    target = pose_to_transform(args.pose)
    return plane.frame() @ target if args.frame == "substrate" else target


def add(sub, formatter) -> None:
    """The subcommand's arguments."""
    p = sub.add_parser("solve", help=HELP, description=DESCRIPTION, formatter_class=formatter)
    add_pose(p, required=True, help="the target " + POSE_HELP)
    p.add_argument("--contacts", metavar="FILE.json", help="stance legs: {\"L1\": [x, y, z], ...} world points [m]; "
                   "default every foot of the nominal stance")
    from .common import add_model

    add_model(p)
    p.add_argument("--format", choices=["table", "json"], default="table", help="a table of the pose and joints, or JSON")
    p.set_defaults(run=run)


def run(args) -> int:
    """Run the subcommand."""
    import sys

    from ..kinematics import nominal_stance
    from ..optimize import Status, solve_body_pose
    from ..surfaces import Plane
    from .common import contacts_file, load_model, slope
    from .main import EXIT

    model = load_model(args.model)
    plane = Plane.incline(slope(args.slope_deg))
    T_nominal, feet_array = nominal_stance(model, plane)
    feet = contacts_file(args.contacts) if args.contacts else dict(zip(model.leg_names, feet_array))
    target = pose_target(args, plane)
    result = solve_body_pose(model, target, feet, substrate=plane, q0=model.nominal_robot_q(), T0=T_nominal)
    code = {Status.OPTIMAL: EXIT["ok"], Status.TARGET_UNREACHABLE: EXIT["unreachable"], Status.INFEASIBLE: EXIT["infeasible"]}[result.status]
    infeasible = result.status is Status.INFEASIBLE
    if args.format == "json":
        data = result.to_dict()
        if infeasible:  # the last iterate is no solution: no pose or joints to act on
            data.update(pose=None, T_world_body=None, q=None, approach=None)
        sys.stdout.write(json.dumps(data, indent=2) + "\n")
    else:
        head = f"status: {result.status.value}   iterations: {result.iterations}   time: {result.solve_time * 1e3:.1f} ms"
        sys.stdout.write(head + "\n" if infeasible else _table(model, result, head))
    sys.stdout.flush()
    if infeasible:
        print(f"spidersym: error: infeasible: no pose holds: {result.reason} (exit code {code})", file=sys.stderr)
    elif result.status is Status.TARGET_UNREACHABLE:
        why = f" ({result.reason})" if result.reason else ""
        print(f"spidersym: error: target_unreachable: the target is out of reach{why}; the nearest pose that holds every "
              f"constraint is printed (exit code {code})", file=sys.stderr)
    return code


def _table(model, result, head: str) -> str:
    import numpy as np

    deg = np.degrees
    out = [
        head,
        "pose (x, y, z [m]; phi_B, theta_B, psi_B [deg]): " + " ".join(f"{v:.6f}" for v in result.pose[:3]) + "  "
        + " ".join(f"{v:.4f}" for v in deg(result.pose[3:])),
        "",
        f"{'leg':4s} {'stance':6s} {'theta1':>9s} {'theta2':>9s} {'theta3':>9s} {'theta4':>9s} {'beta':>8s}   [deg]",
    ]
    for k, name in enumerate(model.leg_names):
        beta = "" if np.isnan(result.approach[k]) else f"{deg(result.approach[k]):8.3f}"
        out.append(f"{name:4s} {'yes' if name in result.stance else 'no':6s} " + " ".join(f"{v:9.3f}" for v in deg(result.q[k])) + f" {beta}")
    out.append("")
    out.append("residuals: " + ", ".join(f"{k} {v:.2e}" for k, v in result.residuals.items()))
    out.append("active: " + (", ".join(result.active) if result.active else "none"))
    if result.status.value == "target_unreachable":
        out.append("the target is out of reach: this is the nearest pose that holds every constraint")
        if result.reason:
            out.append(f"why: {result.reason}")
    return "\n".join(out) + "\n"

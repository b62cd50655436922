"""``spidersym statics``: contact forces, pad utilisations, joint torques and the load factor of one stance."""

from __future__ import annotations

import json

HELP = "the statics of a stance: contact forces, pad utilisations, motor torques and the load factor"


def add(sub, formatter) -> None:
    """The subcommand's arguments."""
    from .common import add_model, add_pad
    from .solve import POSE_HELP, add_pose

    p = sub.add_parser("statics", help=HELP, description=HELP + ". The stance is the nominal one on the incline (all feet, or "
                       "--legs), the body optionally moved to --pose first (as spidersym solve).", formatter_class=formatter)
    add_pose(p, required=False, help="move the body to this pose first (as spidersym solve): " + POSE_HELP)
    p.add_argument("--legs", metavar="L1,L2,...", help="the stance legs (default every leg); e.g. R1,R3,L2,L4 for a tetrapod")
    p.add_argument("--contacts", metavar="FILE.json", help="stance feet {\"L1\": [x, y, z], ...} world points [m] (instead of --legs)")
    add_pad(p)
    add_model(p)
    p.add_argument("--distribution", choices=["minimax", "passive"], default="minimax",
                   help="minimax (the best split a force-controlled robot can set) or passive (the split stiff "
                        "position-controlled joints give)")
    p.add_argument("--solver", default="exact", help="exact (the dual active-set solver) or a qpsolvers backend (osqp, daqp, ...)")
    p.add_argument("--format", choices=["table", "json"], default="table", help="a table of forces and torques, or JSON")
    p.set_defaults(run=run)


def _stance(args, model, feet):
    from ..errors import ValidationError
    from .common import contacts_file

    if args.contacts and args.legs is not None:
        raise ValidationError("give --legs or --contacts, not both")
    if args.contacts:
        return contacts_file(args.contacts)
    names = model.leg_names if args.legs is None else [s.strip() for s in args.legs.split(",")]
    if not any(names):
        raise ValidationError(f"--legs names no legs ({args.legs!r}); give leg names separated by commas, e.g. R1,R3,L2,L4")
    if not all(names):
        raise ValidationError(f"--legs has an empty leg name in {args.legs!r}")
    if len({n.upper() for n in names}) != len(names):
        raise ValidationError(f"--legs names a leg twice in {args.legs!r}")
    return {name: feet[model.leg_index(name)] for name in names}


def _table(model, r) -> str:
    lines = [f"{'leg':4s} {'N [N]':>8s} {'shear [N]':>9s} {'util':>6s}  {'tau1':>7s} {'tau2':>7s} {'tau3':>7s} {'tau4':>7s}  [N m]"]
    for k, name in enumerate(model.leg_names):
        stance = name in r.stance
        left = f"{r.normal[k]:8.3f} {r.shear[k]:9.3f} {r.utilisation[k]:6.3f}" if stance else f"{'-':>8s} {'-':>9s} {'-':>6s}"
        lines.append(f"{name:4s} {left}  " + " ".join(f"{v:7.4f}" for v in r.torques[k]))
    lf = "unlimited" if r.load_factor == float("inf") else f"{r.load_factor:.4g}"
    bind = "" if r.binding is None else f", binding {r.binding[0]} ({r.binding[1].replace('_', '-')})"
    lines += ["", f"load factor {lf} ({'holds' if r.holds else 'does NOT hold'}{bind}; limits {' and '.join(r.limits)}, "
              f"{r.distribution} split); mass {r.mass:g} kg, peak torque {r.peak_torque:.4f} N m "
              f"({r.torque_utilisation.max() * 100:.0f}% of its limit)"]
    return "\n".join(lines) + "\n"


def run(args) -> int:
    """Run the subcommand."""
    import sys

    from ..kinematics import nominal_stance
    from ..optimize import Status, solve_body_pose
    from ..statics import solve_contact_forces
    from ..surfaces import Plane
    from .common import load_model, pad_from, slope, statics_from
    from .main import EXIT
    from .solve import pose_target

    model = load_model(args.model)
    plane = Plane.incline(slope(args.slope_deg))
    T, feet = nominal_stance(model, plane)
    contacts = _stance(args, model, feet)
    Q = model.nominal_robot_q()
    if args.pose is not None or args.contacts:
        target = T if args.pose is None else pose_target(args, plane)
        res = solve_body_pose(model, target, contacts, substrate=plane, q0=Q, T0=T)
        if res.status is Status.INFEASIBLE:
            print(f"spidersym: error: no pose holds this stance: {res.reason}", file=sys.stderr)
            return EXIT["infeasible"]
        if res.status is Status.TARGET_UNREACHABLE:
            print(f"spidersym: error: the pose asked for is out of reach of this stance (the nearest one is off by "
                  f"{res.residuals['target_position']:.3g} m, {res.residuals['target_orientation']:.3g} rad); give a pose "
                  f"nearer the nominal one", file=sys.stderr)
            return EXIT["unreachable"]
        T, Q = res.T_world_body, res.q
    opts = statics_from(args, args.distribution)
    r = solve_contact_forces(model, T, Q, contacts, substrate=plane, pad=pad_from(args), solver=args.solver,
                             limits=opts.limits, cone=opts.cone, distribution=opts.distribution)
    if args.format == "json":
        sys.stdout.write(json.dumps(r.to_dict(model.leg_names), indent=2) + "\n")
    else:
        sys.stdout.write(_table(model, r))
    return 0

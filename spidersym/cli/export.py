"""``spidersym export``: the model as URDF or MJCF (frames are the DH frames)."""

from __future__ import annotations

HELP = "the model as URDF or MJCF (frames = the DH frames: joints <leg>_theta1.., frames <leg>_foot)"


def add(sub, formatter) -> None:
    """The subcommand's arguments."""
    from .common import add_model

    p = sub.add_parser("export", help=HELP, description=HELP + ".", formatter_class=formatter)
    p.add_argument("format", choices=["urdf", "mjcf"], help="URDF (ROS, Pinocchio) or MJCF (MuJoCo)")
    p.add_argument("--out", required=True, metavar="FILE", help="the file to write (replaced atomically)")
    p.add_argument("--name", default="spider", help="robot/model name in the file (XML-escaped)")
    add_model(p)
    p.add_argument("--slope-deg", type=float, help="MJCF only: add an incline of this slope under the robot")
    p.set_defaults(run=run)


def run(args) -> int:
    """Run the subcommand."""
    from ..errors import ValidationError
    from ..export import to_mjcf, to_urdf
    from ..output_folder import check_output_file, write_file
    from ..surfaces import Plane
    from .common import load_model, slope

    if args.format == "urdf" and args.slope_deg is not None:
        raise ValidationError("--slope-deg adds an incline to an MJCF scene; a URDF describes the robot alone (use mjcf)")
    check_output_file(args.out)  # (before the model: a bad name fails at once)
    model = load_model(args.model)
    if args.format == "urdf":
        text = to_urdf(model, args.name)
    else:
        plane = None if args.slope_deg is None else Plane.incline(slope(args.slope_deg))
        text = to_mjcf(model, args.name, substrate=plane)
    write_file(args.out, text)
    print(f"wrote {args.out} ({args.format.upper()}, {len(text)} bytes)")
    return 0

"""The ``spidersym`` command line: thin subcommands over the library."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from . import __version__
from .errors import SpiderSymError

__all__ = ["main", "build_parser"]


def _int_range(text: str) -> range:
    """``"3..17"`` or ``"5"`` to a range (inclusive)."""
    try:
        if ".." in text:
            lo, hi = (int(t) for t in text.split("..", 1))
        else:
            lo = hi = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer or a range LO..HI, got {text!r}") from None
    if hi < lo:
        raise argparse.ArgumentTypeError(f"range {text!r} is empty (LO > HI)")
    return range(lo, hi + 1)


def _cmd_mobility(args: argparse.Namespace) -> int:
    from . import mobility
    from .report import TableFormat, format_table

    fmt = TableFormat(args.format)
    if args.leg:
        joints = [mobility.parse_joint(name) for name in args.leg.split(",") if name.strip()]
        dof = mobility.chain_dof(joints, contact=args.contact)
        condition = "contact" if args.contact else "free flight"
        rows = [[j.value, j.dof] for j in joints]
        if args.contact:
            rows.append(["(contact) spherical", mobility.JointType.SPHERICAL.dof])
        payload = {"joints": [r[0] for r in rows], "condition": condition, "dof": dof}
        text = format_table(["joint", "dof"], rows, fmt, json_payload=payload)
        if fmt is TableFormat.TEXT:
            text += f"leg DOF ({condition}, Kutzbach): {dof}\n"
        sys.stdout.write(text)
        return 0
    if args.model_check:
        from .mobility_check import model_check

        report = model_check(_load_model(args.model), seed=args.seed)
        header = ["g", "kutzbach", "rank_mobility", "agree"]
        rows = [[r.g, r.kutzbach, r.numeric, "yes" if r.agree else "NO"] for r in report.generic]
        payload = report.to_dict()
        sys.stdout.write(format_table(header, rows, fmt, title="Generic poses", json_payload=payload))
        if fmt is TableFormat.TEXT:
            sys.stdout.write("\nCandidate singular configurations:\n")
            for s in report.singular:
                verdict = "agrees" if s.agree else f"DIFFERS by {s.numeric - s.kutzbach:+d}"
                sys.stdout.write(
                    f"  {s.description} (legs {','.join(s.legs)}): Kutzbach {s.kutzbach}, rank gives {s.numeric}: {verdict}\n"
                )
        return 0
    table = mobility.mobility_table(args.d, args.g)
    header = ["d", *map(str, table.g_values)]
    payload = {"d": list(table.d_values), "g": list(table.g_values), "mobility": table.values.tolist()}
    title = "System mobility M(d, g) = 6 + g (d - 6): rows d (DOF per leg), columns g (legs in contact)"
    sys.stdout.write(format_table(header, table.rows(), fmt, title=title, json_payload=payload))
    return 0


def _cmd_codegen(args: argparse.Namespace) -> int:
    import time

    from .codegen import check_sources, generate_sources, write_sources

    model = _load_model(args.model)
    start = time.perf_counter()
    files = generate_sources(model, args.prefix)
    if args.check:
        diff = check_sources(args.out, files)
        if diff:
            sys.stdout.write(diff)
            print(f"spidersym: {args.out} is stale; run `spidersym codegen --out {args.out}` to update it", file=sys.stderr)
            return 1
        print(f"{args.out}: up to date ({len(files)} files)")
        return 0
    out = write_sources(args.out, files)
    print(f"wrote {len(files)} files to {out} in {time.perf_counter() - start:.2f} s: {', '.join(files)}")
    return 0


def _cmd_solve(args: argparse.Namespace) -> int:
    import json
    import math

    import numpy as np

    from .errors import ValidationError
    from .kinematics import nominal_stance
    from .optimize import solve_body_pose
    from .plane import Plane
    from .pose import make_transform, pose_to_transform

    model = _load_model(args.model)
    if not 0.0 <= args.slope_deg <= 180.0:
        raise ValidationError(f"--slope-deg must be in 0..180, got {args.slope_deg}")
    plane = Plane.incline(math.radians(args.slope_deg))
    T_nominal, feet_array = nominal_stance(model, plane)
    feet = dict(zip(model.leg_names, feet_array))
    if args.contacts:
        try:
            with open(args.contacts, encoding="utf-8") as fh:
                feet = json.load(fh)
        except (OSError, json.JSONDecodeError) as exc:
            raise ValidationError(f"cannot read contacts file {args.contacts!r}: {exc}") from exc
        if not isinstance(feet, dict):
            raise ValidationError("the contacts file must be a JSON object: leg name -> [x, y, z] in metres")
    target = pose_to_transform(args.pose)
    if args.frame == "substrate":
        target = make_transform(plane.rotation, plane.point) @ target
    result = solve_body_pose(model, target, feet, substrate=plane, q0=model.nominal_robot_q(), T0=T_nominal)
    if args.format == "json":
        sys.stdout.write(json.dumps(result.to_dict(), indent=2) + "\n")
        return 0
    deg = np.degrees
    out = [
        f"status: {result.status.value}   iterations: {result.iterations}   time: {result.solve_time * 1e3:.1f} ms",
        "pose (x, y, z [m]; phi_B, theta_B, psi_B [deg]): "
        + " ".join(f"{v:.6f}" for v in result.pose[:3])
        + "  "
        + " ".join(f"{v:.4f}" for v in deg(result.pose[3:])),
        "",
        f"{'leg':4s} {'stance':6s} {'theta1':>9s} {'theta2':>9s} {'theta3':>9s} {'theta4':>9s} {'beta':>8s}   [deg]",
    ]
    for k, name in enumerate(model.leg_names):
        q = deg(result.q[k])
        beta = "" if np.isnan(result.approach[k]) else f"{deg(result.approach[k]):8.3f}"
        out.append(f"{name:4s} {'yes' if name in result.stance else 'no':6s} " + " ".join(f"{v:9.3f}" for v in q) + f" {beta}")
    out.append("")
    out.append("residuals: " + ", ".join(f"{k} {v:.2e}" for k, v in result.residuals.items()))
    out.append("active: " + (", ".join(result.active) if result.active else "none"))
    sys.stdout.write("\n".join(out) + "\n")
    return 0


def _cmd_simulate(args: argparse.Namespace) -> int:
    import json
    import math
    from pathlib import Path

    from .errors import ValidationError
    from .gait import GaitParams, simulate, summary, text_progress, write_outputs

    if not 0.0 <= args.slope_deg <= 180.0:
        raise ValidationError(f"--slope-deg must be in 0..180, got {args.slope_deg}")
    if args.cycles < 1:
        raise ValidationError(f"--cycles must be >= 1, got {args.cycles}")
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise ValidationError(f"--out {args.out!r} is a file, not a folder")
    model = _load_model(args.model)
    params = GaitParams(stride=args.stride, height=args.height, step_time=args.step_time)
    traj = simulate(
        model,
        slope=math.radians(args.slope_deg),
        direction=math.radians(args.direction_deg),
        cycles=args.cycles,
        dt=args.dt,
        params=params,
        target=None if args.target is None else tuple(args.target),
        safety_factor=args.safety_factor,
        progress=None if args.quiet else text_progress(),
    )
    write_outputs(traj, out, animation=args.animate)
    s = summary(traj)
    margin = "inf (level floor)" if s["min_adhesion_margin"] is None else f"{s['min_adhesion_margin']:.3g}"
    print(
        f"wrote {out}: {s['ticks']} ticks over {s['duration_s']:.2f} s, advanced {s['advance_along_direction_m']:.4f} m "
        f"({s['mean_speed_m_s'] * 100:.2f} cm/s), support approach {s['support_approach_deg'][0]:.2f}..{s['support_approach_deg'][1]:.2f} deg, "
        f"min adhesion margin {margin}, slip events {len(s['slip_events'])}"
    )
    if s["slip_events"]:
        print(json.dumps(s["slip_events"], indent=2))
    return 0


def _cmd_export(args: argparse.Namespace) -> int:
    import math
    from pathlib import Path

    from .errors import ValidationError
    from .export import to_mjcf, to_urdf
    from .plane import Plane

    model = _load_model(args.model)
    out = Path(args.out)
    if out.is_dir():
        raise ValidationError(f"--out {args.out!r} is a folder; give a file name")
    if args.format == "urdf":
        text = to_urdf(model, args.name)
    else:
        plane = None if args.slope_deg is None else Plane.incline(math.radians(args.slope_deg))
        text = to_mjcf(model, args.name, substrate=plane)
    try:
        out.write_text(text, encoding="utf-8")
    except OSError as exc:
        raise ValidationError(f"cannot write {args.out!r}: {exc.strerror}") from exc
    print(f"wrote {out} ({args.format.upper()}, {len(text)} bytes)")
    return 0


def _cmd_view(args: argparse.Namespace) -> int:
    import math

    from .errors import ValidationError
    from .viewer import view

    if not 0.0 <= args.slope_deg <= 180.0:
        raise ValidationError(f"--slope-deg must be in 0..180, got {args.slope_deg}")
    done = view(_load_model(args.model), slope=math.radians(args.slope_deg), png=args.png)
    if done != "viewer":
        print(f"rendered {args.png or 'spider_view.png'} with {done}")
    return 0


def _load_model(path: str | None):
    from .model import SpiderModel

    return SpiderModel.default() if path is None else SpiderModel.from_json(path)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``spidersym``."""
    parser = argparse.ArgumentParser(
        prog="spidersym", description="Kinematics of an eight-legged spider-inspired climbing robot."
    )
    parser.add_argument("--version", action="version", version=f"spidersym {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")

    mob = sub.add_parser("mobility", help="Kutzbach mobility: Table I, one leg's DOF, or the model check")
    mob.add_argument("--format", choices=[f for f in ("text", "csv", "markdown", "latex", "json")], default="text")
    mob.add_argument("--d", type=_int_range, default=range(3, 18), metavar="LO..HI", help="DOF per leg (rows), default 3..17")
    mob.add_argument("--g", type=_int_range, default=range(1, 9), metavar="LO..HI", help="legs in contact (columns), default 1..8")
    mob.add_argument("--leg", metavar="J1,J2,...", help="joint types of one leg, e.g. spherical,saddle,universal,hinge")
    mob.add_argument("--contact", action="store_true", help="with --leg: add the foot's virtual spherical joint")
    mob.add_argument("--model-check", action="store_true", help="compare Kutzbach with the rank of the model's closed-chain Jacobian")
    mob.add_argument("--model", metavar="FILE", help="model JSON (default: SpiderModel.default())")
    mob.add_argument("--seed", type=int, default=0, help="seed of the random generic poses")
    mob.set_defaults(func=_cmd_mobility)

    cg = sub.add_parser("codegen", help="emit C for FK, Jacobian, IK and contact IK (CasADi) into a folder")
    cg.add_argument("--out", required=True, metavar="DIR", help="output folder (created; files replaced atomically)")
    cg.add_argument("--model", metavar="FILE", help="model JSON (default: SpiderModel.default())")
    cg.add_argument("--prefix", default="", help="prefix of every exported C symbol and file name")
    cg.add_argument("--check", action="store_true", help="write nothing; exit 1 with a diff when DIR is stale")
    cg.set_defaults(func=_cmd_codegen)

    so = sub.add_parser("solve", help="body pose by sequential QP, stance feet fixed, limits and adhesion window held")
    so.add_argument("--pose", type=float, nargs=6, required=True, metavar=("X", "Y", "Z", "PHI", "THETA", "PSI"),
                    help="target body pose: position [m] and ZYZ angles [rad]")
    so.add_argument("--frame", choices=["world", "substrate"], default="world",
                    help="the pose is in the world frame, or in the substrate's (x uphill, z normal)")
    so.add_argument("--contacts", metavar="FILE.json", help="stance legs: {\"L1\": [x, y, z], ...} world points [m]; "
                    "default all eight feet of the nominal stance")
    so.add_argument("--slope-deg", type=float, default=0.0, help="substrate slope, 0 floor .. 90 wall .. 180 ceiling")
    so.add_argument("--model", metavar="FILE", help="model JSON (default: SpiderModel.default())")
    so.add_argument("--format", choices=["table", "json"], default="table")
    so.set_defaults(func=_cmd_solve)

    si = sub.add_parser("simulate", help="alternate-tetrapod gait on an incline: trajectory, summary and figures")
    si.add_argument("--out", required=True, metavar="DIR", help="output folder (trajectory.npz, summary.json, *.png)")
    si.add_argument("--slope-deg", type=float, default=30.0, help="substrate slope: 0 floor, 90 wall, 180 ceiling")
    si.add_argument("--direction-deg", type=float, default=0.0, help="direction of motion in the substrate plane, from uphill")
    si.add_argument("--cycles", type=int, default=3, help="fundamental steps (two half-steps each)")
    si.add_argument("--target", type=float, nargs=2, metavar=("X", "Y"),
                    help="walk to this point of the substrate plane (x uphill, y = y_W) [m] by the shortest path")
    si.add_argument("--dt", type=float, default=0.01, help="tick [s] (default 0.01: 100 Hz)")
    si.add_argument("--stride", type=float, default=0.03, help="body advance per fundamental step [m]")
    si.add_argument("--step-time", type=float, default=2.0, help="duration of a fundamental step [s]")
    si.add_argument("--height", type=float, help="body height over the substrate [m] (default: nominal posture's)")
    si.add_argument("--safety-factor", type=float, default=160.0, help="adhesion safety factor SF (E. arcuata: 160)")
    si.add_argument("--model", metavar="FILE", help="model JSON (default: SpiderModel.default())")
    si.add_argument("--animate", action="store_true", help="also write animation.gif")
    si.add_argument("--quiet", action="store_true", help="no progress bar")
    si.set_defaults(func=_cmd_simulate)

    ex = sub.add_parser("export", help="URDF or MJCF of the model (frames as the DH frames)")
    ex.add_argument("format", choices=["urdf", "mjcf"])
    ex.add_argument("--out", required=True, metavar="FILE")
    ex.add_argument("--name", default="spider", help="robot/model name in the file")
    ex.add_argument("--model", metavar="FILE", help="model JSON (default: SpiderModel.default())")
    ex.add_argument("--slope-deg", type=float, help="MJCF only: add an incline of this slope under the robot")
    ex.set_defaults(func=_cmd_export)

    vw = sub.add_parser("view", help="the robot in MuJoCo's viewer; headless (or with --png) a PNG")
    vw.add_argument("--slope-deg", type=float, default=30.0)
    vw.add_argument("--png", metavar="FILE", help="write a PNG instead of opening the viewer")
    vw.add_argument("--model", metavar="FILE", help="model JSON (default: SpiderModel.default())")
    vw.set_defaults(func=_cmd_view)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``spidersym`` console script; returns the exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        return int(args.func(args))
    except SpiderSymError as exc:
        print(f"spidersym: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())

"""``spidersym mobility``: Kutzbach's mobility, the paper's Table I, one leg's DOF, or the model check."""

from __future__ import annotations

import argparse

HELP = "Kutzbach mobility: Table I, one leg's DOF (--leg), or the model's check against the closed-chain rank (--model-check)"
FORMATS = ("text", "csv", "markdown", "latex", "json")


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


def add(sub, formatter) -> None:
    """The subcommand's arguments."""
    p = sub.add_parser("mobility", help=HELP, description=HELP + ".", formatter_class=formatter)
    p.add_argument("--format", choices=FORMATS, default="text", help="the table's format")
    p.add_argument("--d", type=_int_range, default="3..17", metavar="LO..HI", help="DOF per leg (rows), >= 0; a range that starts with '-' is written --d=LO..HI")
    p.add_argument("--g", type=_int_range, default="1..8", metavar="LO..HI", help="legs in contact (columns), 0..32")
    p.add_argument("--leg", metavar="J1,J2,...", help="joint types of one leg, e.g. spherical,saddle,universal,hinge: its DOF")
    p.add_argument("--contact", action="store_true", help="with --leg: add the foot's virtual spherical joint")
    p.add_argument("--model-check", action="store_true", help="compare Kutzbach with the rank of the model's closed-chain Jacobian")
    from .common import MODEL_HELP

    p.add_argument("--model", metavar="FILE", help="with --model-check: " + MODEL_HELP)
    p.add_argument("--seed", type=int, default=0, help="with --model-check: seed (>= 0) of the random generic poses")
    p.set_defaults(run=run)


def _leg(args, fmt) -> str:
    from .. import mobility
    from ..errors import ValidationError
    from .tables import format_table

    names = [n.strip() for n in args.leg.split(",")]
    if not any(names):
        raise ValidationError(f"--leg names no joints ({args.leg!r}); give joint types separated by commas, e.g. universal,hinge,hinge")
    if not all(names):
        raise ValidationError(f"--leg has an empty joint type in {args.leg!r}")
    joints = [mobility.parse_joint(name) for name in names]
    dof = mobility.chain_dof(joints, contact=args.contact)
    condition = "contact" if args.contact else "free flight"
    rows = [[j.value, j.dof] for j in joints] + ([["(contact) spherical", mobility.JointType.SPHERICAL.dof]] if args.contact else [])
    text = format_table(["joint", "dof"], rows, fmt, json_payload={"joints": [r[0] for r in rows], "condition": condition, "dof": dof})
    return text + (f"leg DOF ({condition}, Kutzbach): {dof}\n" if fmt.value == "text" else "")


def _check(args, fmt) -> str:
    from ..errors import ValidationError
    from ..mobility_check import model_check
    from .common import load_model
    from .tables import format_table

    if args.seed < 0:
        raise ValidationError(f"--seed must be >= 0, got {args.seed}")
    report = model_check(load_model(args.model), seed=args.seed)
    rows = [[r.g, r.kutzbach, r.numeric, "yes" if r.agree else "NO"] for r in report.generic]
    text = format_table(["g", "kutzbach", "rank_mobility", "agree"], rows, fmt, title="Generic poses", json_payload=report.to_dict())
    if fmt.value == "text":
        text += "\nCandidate singular configurations:\n"
        for s in report.singular:
            verdict = "agrees" if s.agree else f"DIFFERS by {s.numeric - s.kutzbach:+d}"
            text += f"  {s.description} (legs {','.join(s.legs)}): Kutzbach {s.kutzbach}, rank gives {s.numeric}: {verdict}\n"
    return text


def run(args) -> int:
    """Run the subcommand."""
    import sys

    from ..errors import ValidationError
    from .tables import TableFormat, format_table

    fmt = TableFormat(args.format)
    if args.leg is not None and args.model_check:
        raise ValidationError("--leg and --model-check answer different questions: give one of them")
    if args.contact and args.leg is None:
        raise ValidationError("--contact goes with --leg (the leg whose foot is in contact)")
    if (args.model is not None or args.seed != 0) and not args.model_check:
        raise ValidationError("--model and --seed go with --model-check")
    if args.leg is not None:
        sys.stdout.write(_leg(args, fmt))
        return 0
    if args.model_check:
        sys.stdout.write(_check(args, fmt))
        return 0
    from .. import mobility

    table = mobility.mobility_table(args.d, args.g)  # (ranges: argparse converts the string defaults too)
    payload = {"d": list(table.d_values), "g": list(table.g_values), "mobility": table.values.tolist()}
    title = "System mobility M(d, g) = 6 + g (d - 6): rows d (DOF per leg), columns g (legs in contact)"
    sys.stdout.write(format_table(["d", *map(str, table.g_values)], table.rows(), fmt, title=title, json_payload=payload))
    return 0

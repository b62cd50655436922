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

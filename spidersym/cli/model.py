"""``spidersym model``: write a model file (the default model, or one of its variants) to start from."""

from __future__ import annotations

HELP = "write the default model (or a variant with other legs) as a JSON file to edit and pass with --model"


def add(sub, formatter) -> None:
    """The subcommand's arguments."""
    p = sub.add_parser("model", help=HELP, description=HELP + ". Every field is SI (metres, radians, kilograms, newton-metres); "
                       "a file may leave fields out, which then take their defaults.", formatter_class=formatter)
    p.add_argument("--out", required=True, metavar="FILE", help="the JSON file to write (not an existing one), or - for the "
                   "standard output; read it back with --model FILE")
    p.add_argument("--legs", type=int, default=8, help="number of legs (even, 4..32), mounted evenly")
    p.set_defaults(run=run)


def run(args) -> int:
    """Run the subcommand."""
    import sys

    from ..model import SpiderModel
    from ..output_folder import write_file

    model = SpiderModel(n_legs=args.legs)
    if args.out == "-":  # (the JSON alone on stdout, to pipe or redirect)
        sys.stdout.write(model.to_json() + "\n")
        return 0
    write_file(args.out, model.to_json() + "\n", exclusive=True)
    print(f"wrote {args.out}: the default model with {model.n_legs} legs ({', '.join(model.leg_names)})")
    return 0

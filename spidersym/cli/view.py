"""``spidersym view``: the robot in MuJoCo's viewer; headless, or with --png, a PNG."""

from __future__ import annotations

HELP = "the robot in MuJoCo's viewer; headless (or with --png) a PNG"


def add(sub, formatter) -> None:
    """The subcommand's arguments."""
    from .common import add_model

    p = sub.add_parser("view", help=HELP, description=HELP + " (MuJoCo offscreen, else Matplotlib).", formatter_class=formatter)
    p.add_argument("--slope-deg", type=float, default=30.0, help="the incline under the robot")
    p.add_argument("--png", metavar="FILE.png", help="write a PNG instead of opening the viewer (default spider_view.png when headless)")
    add_model(p)
    p.set_defaults(run=run)


def run(args) -> int:
    """Run the subcommand."""
    from ..viewer import check_png_path, view
    from .common import load_model, slope

    sigma = slope(args.slope_deg)
    if args.png is not None:
        check_png_path(args.png, "--png")  # (before the model and the renderer: a bad name fails at once)
    done = view(load_model(args.model), slope=sigma, png=args.png)
    if done != "viewer":
        print(f"rendered {args.png or 'spider_view.png'} with {done}")
    return 0

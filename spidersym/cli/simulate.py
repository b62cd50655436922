"""``spidersym simulate``: walk a gait on an incline; write the trajectory, its statics, a summary and figures."""

from __future__ import annotations

import json
import math

from ..defaults import CORNER_DISTANCE, LIFTOFF_BETA_DEG, SUPPORT_BETA_DEG, TIE, WINDOW_DEG
from .common import add_model, add_pad, load_model, logged_as_warnings, pad_from, progress_or_none, slope, statics_from

HELP = "walk a gait on an incline, a corner or a pole: trajectory, statics (forces, load factor, torques), summary and figures"

TERRAIN_HELP = ("the surface instead of the incline: 'corner' (the floor, then a face --corner-distance ahead; the run ends "
                "when every foot is on the face), 'cylinder' (a pole of --radius, its axis at --axis-slope-deg), or a JSON "
                "terrain file (docs/terrain.md: {\"type\": \"corner\", \"distance\": 0.3, \"angle_deg\": 90}, a profile, ...)")


def add(sub, formatter) -> None:
    """The subcommand's arguments."""
    p = sub.add_parser("simulate", help=HELP, description=HELP + ".", formatter_class=formatter)
    p.add_argument("--out", required=True, metavar="DIR", help="output folder: trajectory.npz, summary.json, gait.png, angles.png, "
                   "forces.png, torques.png, rates.png, with --animate animation.gif (new, empty, or a previous run's: replaced whole)")
    p.add_argument("--slope-deg", type=float, help="the incline: 0 floor, 90 wall, 180 ceiling; default 30 (not with --terrain)")
    p.add_argument("--terrain", metavar="corner|cylinder|FILE", help=TERRAIN_HELP)
    p.add_argument("--corner-distance", type=float, metavar="M", help=f"with --terrain corner: the face's distance ahead of "
                   f"the body centre [m]; default {CORNER_DISTANCE:g}")
    p.add_argument("--corner-angle-deg", type=float, metavar="DEG", help="with --terrain corner: the face's angle from the "
                   "floor [deg]; default 90, a wall; where the gait cannot go on, a planned free gait takes over (the default "
                   "model crosses 30, 45 and 60 deg so, not yet 90: docs/terrain.md)")
    p.add_argument("--radius", type=float, metavar="M", help="with --terrain cylinder: the pole's radius [m]")
    p.add_argument("--axis-slope-deg", type=float, metavar="DEG", help="with --terrain cylinder: the axis' slope [deg]; "
                   "default 90 (vertical)")
    p.add_argument("--gait", help="tetrapod (8 legs), tripod (6), alternating, wave, ripple; default the model's alternating gait "
                   "(wave for 4 legs: three feet down)")
    p.add_argument("--cycles", type=int, help="cycles of the gait (a tetrapod's fundamental steps); default 3, on a corner as many as "
                   "bring every foot onto the wall (not with --target or --waypoints)")
    p.add_argument("--direction-deg", type=float, help="direction of motion in the incline's plane, from uphill towards y_W; default 0 "
                   "(not with --target or --waypoints)")
    p.add_argument("--target", type=float, nargs=2, metavar=("X", "Y"), help="walk to this point of the incline's plane (x uphill, "
                   "y = y_W) [m] by the shortest path: sets the direction and the number of cycles")
    p.add_argument("--waypoints", metavar="FILE", help="walk through the points of a JSON list [[x, y], ...] of the incline's plane [m]")
    p.add_argument("--turn-deg", type=float, default=0.0, help="turn about the surface's normal over the run [deg] (with --stride 0: in place)")
    p.add_argument("--dt", type=float, default=0.01, help="tick [s] (1e-4 .. 0.1)")
    p.add_argument("--stride", type=float, default=0.03, help="body advance per cycle [m]")
    p.add_argument("--slot-time", type=float, default=1.0, help="duration of one group's detach, return and attach [s]")
    p.add_argument("--height", type=float, help="body height over the surface [m]; default the nominal posture's")
    p.add_argument("--stance-radius", type=float, metavar="M", help="the footholds' distance from the body centre in the "
                   "surface's plane [m]; default 0.923 of the way from the hip to the nominal foot")
    p.add_argument("--posture", choices=("nominal", "hold"), default="nominal", help="the body's posture: nominal (its "
                   "height and no offset), or hold: the height, offset and (on a plane) pitch and roll that maximise the worst "
                   "tick's load factor, searched by up to 60 probe walks first (several seconds)")
    p.add_argument("--window-deg", type=float, nargs=2, metavar=("LO", "HI"), help="the support window of the stance "
                   f"feet's approach angles [deg], 0 < LO < HI < 90; default {WINDOW_DEG[0]:g} {WINDOW_DEG[1]:g} (the paper's); "
                   f"a foot touches down at {SUPPORT_BETA_DEG:g} deg, or the window's middle where that is outside it")
    p.add_argument("--liftoff-deg", type=float, metavar="DEG", help="a foot lifts off only past this approach angle [deg], "
                   f"above the window's HI and below 90; default {LIFTOFF_BETA_DEG:g} (the metatarsus turns 2 deg past it)")
    p.add_argument("--preload-time", type=float, default=0.05, help="attachment (the paper's section V): how long a foot "
                   "presses along the normal at touch-down [s]")
    p.add_argument("--drag", type=float, default=0.005, metavar="M", help="attachment: how far it then slides towards the "
                   "body before it supports [m] (0: none)")
    p.add_argument("--drag-time", type=float, default=0.05, help="attachment: how long that slide takes [s] (0 with --drag 0)")
    add_pad(p)
    add_model(p)
    p.add_argument("--animate", action="store_true", help="also write animation.gif")
    p.add_argument("--no-figures", action="store_true", help="write no PNG figures (trajectory.npz and summary.json "
                   "only: most of a short run's work is drawing them)")
    p.add_argument("--plan-only", action="store_true", help="with --terrain over an edge: plan the contact sequence (a "
                   "free gait: transfers, footholds, body poses) and write only plan.json, without walking")
    p.add_argument("--quiet", action="store_true", help="no progress display")
    p.set_defaults(run=run)


def _waypoints(path: str):
    from ..errors import ValidationError

    try:
        with open(path, encoding="utf-8") as fh:
            data = json.load(fh)
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ValidationError(f"cannot read the waypoints file {path!r}: {exc}") from exc
    return data


def _terrain(args):
    """The ``--terrain`` surface, or ``None`` for the incline."""
    from ..errors import ValidationError

    corner_set = args.corner_distance is not None or args.corner_angle_deg is not None
    pole_set = args.radius is not None or args.axis_slope_deg is not None
    kind = args.terrain
    if kind is None:
        if corner_set or pole_set:
            raise ValidationError("--corner-* and --radius/--axis-slope-deg apply with --terrain corner / --terrain cylinder")
        return None
    if args.slope_deg is not None:
        raise ValidationError("give --slope-deg or --terrain, not both (a terrain sets its own faces)")
    from ..surfaces import Cylinder, Terrain, load_surface

    if kind == "corner":
        if pole_set:
            raise ValidationError("--radius and --axis-slope-deg apply with --terrain cylinder, not corner")
        return Terrain.corner(CORNER_DISTANCE if args.corner_distance is None else args.corner_distance,
                              math.radians(90.0 if args.corner_angle_deg is None else args.corner_angle_deg))
    if kind == "cylinder":
        if corner_set:
            raise ValidationError("--corner-distance and --corner-angle-deg apply with --terrain corner, not cylinder")
        if args.radius is None:
            raise ValidationError("--terrain cylinder needs --radius [m] (e.g. 0.15)")
        return Cylinder.pole(args.radius, math.radians(90.0 if args.axis_slope_deg is None else args.axis_slope_deg))
    if corner_set or pole_set:
        raise ValidationError("a terrain file sets its own geometry: no --corner-* or --radius options with it")
    return load_surface(kind)


def _window(args) -> dict:
    """The ``--window-deg`` and ``--liftoff-deg`` gait parameters [rad], checked (before the model loads)."""
    from ..errors import ValidationError

    window = WINDOW_DEG if args.window_deg is None else tuple(args.window_deg)
    lift = LIFTOFF_BETA_DEG if args.liftoff_deg is None else args.liftoff_deg
    lo, hi = window
    if not (math.isfinite(lo) and math.isfinite(hi) and 0.0 < lo < hi < 90.0):
        raise ValidationError(f"--window-deg LO HI must satisfy 0 < LO < HI < 90, got {lo:g} {hi:g}")
    if not (math.isfinite(lift) and hi < lift < 90.0):
        raise ValidationError(f"--liftoff-deg must be above the window's HI ({hi:g}) and below 90, got {lift:g}")
    out = {}
    if args.window_deg is not None:
        out["window"] = (math.radians(lo), math.radians(hi))
    if args.liftoff_deg is not None:
        out["liftoff_beta"] = math.radians(lift)
    return out


def _cycles(args, terrain) -> int | None:
    from ..surfaces import Terrain

    if args.cycles is not None:
        return args.cycles
    return None if isinstance(terrain, Terrain) else 3


def _params(args):
    from ..gait import GaitParams

    return GaitParams(stride=args.stride, slot_time=args.slot_time, height=args.height, stance_radius=args.stance_radius,
                      preload_time=args.preload_time, drag=args.drag, drag_time=args.drag_time, **_window(args))


def _plan_only(args, model, terrain) -> int:
    """``--plan-only``: the contact plan of a terrain over an edge, written as plan.json (whole or not at all)."""
    import contextlib

    from ..errors import ValidationError
    from ..output_folder import output_folder
    from ..surfaces import Terrain

    if not isinstance(terrain, Terrain) or terrain.n_faces < 2:
        raise ValidationError("--plan-only plans a contact sequence over an edge: give --terrain corner or a terrain file "
                              "with an edge")
    progress = progress_or_none(args.quiet, "planning contacts")
    with logged_as_warnings(), progress if progress is not None else contextlib.nullcontext():
        from ..gait.contact_plan import plan_contacts

        plan = plan_contacts(model, terrain, _params(args), pad=pad_from(args), statics=statics_from(args), progress=progress)
        with output_folder(args.out) as stage:
            (stage / "plan.json").write_text(json.dumps(plan.to_dict(), indent=2) + "\n")
    print(f"wrote {args.out}: plan.json, {plan.describe()}")
    return 0


def run(args) -> int:
    """Run the subcommand."""
    import contextlib

    from ..errors import ValidationError
    from ..output_folder import check_output_folder

    path_given = args.target is not None or args.waypoints is not None
    if path_given and (args.cycles is not None or args.direction_deg is not None):
        raise ValidationError("--target and --waypoints set the direction and the cycles: give them without --cycles and --direction-deg")
    if args.target is not None and args.waypoints is not None:
        raise ValidationError("give --target or --waypoints, not both")
    terrain = _terrain(args)
    _window(args)  # (before the run: a bad window fails at once)
    sigma = slope(30.0 if args.slope_deg is None else args.slope_deg) if terrain is None else 0.0
    check_output_folder(args.out)  # (before the run: a bad folder fails at once)
    model = load_model(args.model)
    if args.plan_only:
        return _plan_only(args, model, terrain)
    waypoints = None if args.waypoints is None else _waypoints(args.waypoints)
    after = ["statics", "files", *(() if args.no_figures else ("figures",)), *(("animation",) if args.animate else ())]
    then = f"{', '.join(after[:-1])} and {after[-1]}"
    progress = progress_or_none(args.quiet, "simulating", then=then)  # (its end line: the walk's time, then this)
    with contextlib.ExitStack() as stack:
        stack.enter_context(logged_as_warnings())
        if progress is not None:
            stack.enter_context(progress)
        from ..gait import simulate  # (imported under the display: it shows at once that work began)
        from ..gait.outputs import summary, write_outputs
        from ..gait.outputs.drawing import FigureDrawer

        params = _params(args)
        pad, statics = pad_from(args), statics_from(args)
        # (the inputs checked: a worker process draws the figures, Matplotlib loading in it while the robot walks)
        drawer = stack.enter_context(FigureDrawer(workers=None if not args.no_figures else 0))
        search = progress_or_none(args.quiet or args.posture != "hold", "searching the posture")
        planning = progress_or_none(args.quiet, "planning contacts (where the gait cannot go on)")
        with search if search is not None else contextlib.nullcontext(), \
                planning if planning is not None else contextlib.nullcontext():
            traj = simulate(
                model, slope=sigma, direction=math.radians(args.direction_deg or 0.0), cycles=_cycles(args, terrain),
                dt=args.dt, params=params, target=args.target, waypoints=waypoints, turn=math.radians(args.turn_deg),
                gait=args.gait, pad=pad, statics=statics, terrain=terrain, posture=args.posture,
                progress=progress, search_progress=search, plan_progress=planning,
            )
        s = summary(traj)
        frames = progress_or_none(args.quiet or not args.animate, "animating")
        with frames if frames is not None else contextlib.nullcontext():
            write_outputs(traj, args.out, animation=args.animate, figures=not args.no_figures, run_summary=s,
                          animation_progress=frames, drawer=drawer)
    st = s.statics
    lf = "unlimited (level floor)" if st.min_load_factor_unlimited else f"{st.min_load_factor:#.3g} at t = {st.min_load_factor_t_s:.2f} s"
    bind = "" if st.binding is None else f"{st.binding.leg} {st.binding.limit.replace('_', '-')}; "
    largest = max(abs(v.torque_nm) for v in st.peak_torque.values())  # (the first joint within TIE of it: the minimax
    peak = next(v for v in st.peak_torque.values() if abs(v.torque_nm) >= largest * (1.0 - TIE))  # ties motors)
    limits = " and ".join(st.limits)
    other = "unlimited" if st.other_min_load_factor is None else f"{st.other_min_load_factor:#.3g}"
    lo, hi = s.support_approach_deg
    cone = f", {st.cone} cone" if "pads" in st.limits else ""  # (a cone only where the pads count)
    print(
        f"wrote {args.out}: {s.gait}, {s.ticks} ticks over {s.duration_s:.2f} s, travelled {s.distance_travelled_m:.4f} m "
        f"({s.mean_speed_m_s * 100:.2f} cm/s); support approach {lo:.2f}..{hi:.2f} deg; "
        f"min load factor {lf} ({bind}{limits}{cone}); {st.other_distribution} split {other}; peak torque {abs(peak.torque_nm):.3f} N m ({peak.leg}); slip events {len(st.slip_events)}"
        f"{_rates_line(s.rates)}"
    )
    return 0


def _rates_line(r) -> str:
    """The summary line's part on the joints' rates: the largest share of a limit, the stretch, the static load factor."""
    if r is None:
        return ""
    st = r.stretch
    stretched = [f"{name} x{v:.2f}" for name, v in (("detach", st["transition"]), ("swing", st["swing"])) if v > 1.0]
    how = f"slots stretched for them ({', '.join(stretched)})" if stretched else "no stretch needed"
    static = "" if r.static_min_load_factor is None else f"; static min load factor {r.static_min_load_factor:#.3g}"
    steps = f", angle steps at {r.angle_steps} tick(s)" if r.angle_steps else ""
    return f"; joint rates {'within' if r.within_limits else 'OVER'} their limits (peak {100 * r.max_share:.0f}%, {how}{steps}){static}"

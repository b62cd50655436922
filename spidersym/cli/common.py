"""What several subcommands share: the model option, the slope, the pad options, the progress display."""

from __future__ import annotations

import contextlib
import json
import math
import sys
import time
import warnings
from collections.abc import Iterator

__all__ = ["add_model", "load_model", "add_pad", "pad_from", "statics_from", "slope", "Progress", "say", "logged_as_warnings"]

MODEL_HELP = ("a model as JSON (SI units, radians; the fields of SpiderModel.to_dict, any left out take their "
              "defaults; `spidersym model --out FILE` writes the default one); default: SpiderModel.default()")


def add_model(p) -> None:
    """``--model FILE``."""
    p.add_argument("--model", metavar="FILE", help=MODEL_HELP)


def load_model(path: str | None):
    """The model of ``--model`` (the default model without it)."""
    from ..model import SpiderModel

    return SpiderModel.default() if path is None else SpiderModel.from_json(path)


def add_pad(p) -> None:
    """The pad options (the default pad's figures for any left out) and the statics' limits and cone."""
    p.add_argument("--pad", choices=["isotropic", "directional"], default="isotropic",
                   help="the pads' kind: isotropic (pull-off, shear, friction alike in every direction) or directional "
                        "(frictional adhesion: pull-off only while loaded in shear along the leg's distal direction)")
    p.add_argument("--pad-pull-off", type=float, metavar="N", help="each isotropic pad's pull-off capacity [N] (default pad: 2)")
    p.add_argument("--pad-shear", type=float, metavar="N",
                   help="each pad's shear capacity [N] (default pad: 10; a directional pad's distal shear f_max)")
    p.add_argument("--pad-friction", type=float, metavar="MU", help="each pad's friction coefficient (default pad: 0.3)")
    p.add_argument("--pad-alpha-deg", type=float, metavar="DEG",
                   help="a directional pad's critical angle alpha* [deg] (default atan 0.2 = 11.3: the default pad's "
                        "pull-off per newton of shear)")
    p.add_argument("--limits", choices=["both", "pads", "motors"], default="both",
                   help="the limits that count in the load factor and the distribution: the pads and the motors (both), "
                        "or one of them")
    p.add_argument("--cone", choices=["exact", "pyramid"], default="exact",
                   help="an isotropic pad's friction cone: exact, or the inscribed 8-facet pyramid")


def pad_from(args):
    """The pad of the pad options."""
    import math

    from ..errors import ValidationError
    from ..statics import DirectionalPad, Pad

    if args.pad == "directional":
        if args.pad_pull_off is not None:
            raise ValidationError("--pad-pull-off is an isotropic pad's; a directional pad's pull-off follows from its "
                                  "shear and --pad-alpha-deg")
        d = DirectionalPad.default()
        if args.pad_alpha_deg is not None and not 0.0 <= args.pad_alpha_deg < 90.0:
            raise ValidationError(f"--pad-alpha-deg must be in [0, 90) deg (the critical angle), got {args.pad_alpha_deg:g}")
        alpha = d.alpha if args.pad_alpha_deg is None else math.radians(args.pad_alpha_deg)
        mu = d.friction if args.pad_friction is None else args.pad_friction
        return DirectionalPad(d.f_max if args.pad_shear is None else args.pad_shear, alpha, mu, mu)
    if args.pad_alpha_deg is not None:
        raise ValidationError("--pad-alpha-deg is a directional pad's; add --pad directional")
    d = Pad.default()
    return Pad(
        d.pull_off if args.pad_pull_off is None else args.pad_pull_off,
        d.shear if args.pad_shear is None else args.pad_shear,
        d.friction if args.pad_friction is None else args.pad_friction,
    )


def statics_from(args, distribution: str = "minimax"):
    """The statics' settings of the options."""
    from ..statics import StaticsOptions

    limits = ("pads", "motors") if args.limits == "both" else (args.limits,)
    return StaticsOptions(limits=limits, cone=args.cone, distribution=distribution)


def slope(degrees: float, name: str = "--slope-deg") -> float:
    """A slope in degrees, checked, in radians."""
    from ..errors import ValidationError

    if not (math.isfinite(degrees) and 0.0 <= degrees <= 180.0):
        raise ValidationError(f"{name} must be in 0..180 (0 floor, 90 wall, 180 ceiling), got {degrees}")
    return math.radians(degrees)


class Progress:
    """A progress display: on a terminal a bar with rate and ETA (:mod:`tqdm`); elsewhere (a log, a pipe) a start and
    an end line, and no bar.

    Called as ``progress(step, steps)``. With ``then`` (what follows the last step, e.g. "statics and files"),
    the display stays open after the last step and :meth:`close` ends it (its end line gives the steps' time and
    then that of ``then``); without, the last step ends it. Use it as a context manager: on success it is closed, on
    an error a terminal's bar stays as far as it got, its line ended (so that the error starts a line of its own),
    and no end line is written. Messages printed meanwhile go through :func:`say`, which keeps the bar below them.
    """

    def __init__(self, what: str, stream=None, *, every: float = 0.2, then: str | None = None):
        self.what = what
        self.stream = stream or sys.stderr
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.every = every
        self.then = then
        self.start = time.perf_counter()
        self.bar = None  # the terminal's tqdm bar, while it is shown
        self.counting = False  # (the first step reported: the bar counts from there)
        self.n = 0
        self.steps_done: float | None = None  # (time of the last step: the end line splits the steps from ``then``)
        self.closed = False

    def _bar(self, total: int | None = None, initial: int = 0, postfix: str | None = None):
        from tqdm import tqdm

        return tqdm(desc=self.what, total=total, initial=initial, file=self.stream, mininterval=self.every, miniters=1,
                    unit="step", leave=False, dynamic_ncols=True, disable=False, postfix=postfix)

    def begin(self) -> None:
        """Show at once that the work has begun (a terminal only; a log's start line names the steps)."""
        if self.tty and self.bar is None and not self.counting:
            self.bar = self._bar(postfix="preparing")

    def __call__(self, i: int, n: int) -> None:
        """Step ``i`` of ``n`` is done."""
        now = time.perf_counter()
        self.n = n
        if i == n:
            self.steps_done = now
        if not self.counting:  # (the rate counts from the first step reported)
            self.counting = True
            if self.tty:
                self._drop_bar()
                self.bar = self._bar(total=n, initial=max(i - 1, 0))
            else:
                self.stream.write(f"{self.what}: {n:,} steps\n")
                self.stream.flush()
        if self.bar is not None:
            self.bar.update(i - self.bar.n)
            if i == n and self.then:
                self.bar.set_postfix_str(f"{self.then} ...")
        if i == n and not self.then:
            self._end(now)

    def _drop_bar(self, keep: bool = False) -> None:
        """Close the terminal's bar: cleared, or with ``keep`` left as it is, its line ended."""
        bar, self.bar = self.bar, None
        if bar is not None:
            bar.leave = keep
            bar.close()

    def _end(self, now: float) -> None:
        split = bool(self.then) and self.steps_done is not None  # (the steps' time, then that of what followed)
        steps = self.steps_done if split else now
        text = f"{self.what}: done, {self.n:,} steps in {steps - self.start:.2f} s"
        if split:
            text += f", {self.then} {now - steps:.2f} s"
        self._drop_bar()
        self.stream.write(text + "\n")
        self.stream.flush()
        self.closed = True

    def close(self) -> None:
        """The end line (once; nothing when no step was reported)."""
        if not self.closed and self.counting:
            self._end(time.perf_counter())
        self._drop_bar()
        self.closed = True

    def abort(self) -> None:
        """End a terminal's bar without an end line: a bar stays (how far it got), "preparing" goes."""
        self._drop_bar(keep=self.counting)
        self.closed = True

    def __enter__(self) -> Progress:
        self.begin()
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is None:
            self.close()
        else:
            self.abort()


@contextlib.contextmanager
def logged_as_warnings() -> Iterator[None]:
    """What a library logs at WARNING or above in the block (Matplotlib's notes on its configuration folder, say)
    said as a warning, which the command line shows as one line ``spidersym: warning: ...``."""
    import logging

    class AsWarning(logging.Handler):
        def emit(self, record: logging.LogRecord) -> None:
            warnings.warn(record.getMessage(), SpiderSymWarning, stacklevel=2)

    from ..errors import SpiderSymWarning

    handler = AsWarning(logging.WARNING)
    root = logging.getLogger()
    root.addHandler(handler)
    try:
        yield
    finally:
        root.removeHandler(handler)


def say(line: str) -> None:
    """``line`` on stderr, above a progress bar that is shown (tqdm ends the bar's line first and draws it again
    below)."""
    from tqdm import tqdm

    tqdm.write(line, file=sys.stderr)


def progress_or_none(quiet: bool, what: str, then: str | None = None) -> Progress | None:
    """A :class:`Progress`, or ``None`` with ``--quiet``."""
    return None if quiet else Progress(what, then=then)


def contacts_file(path: str) -> dict:
    """The contact points of a ``--contacts`` JSON file: leg -> [x, y, z] [m]."""
    from ..errors import ValidationError

    try:
        with open(path, encoding="utf-8") as fh:
            feet = json.load(fh)
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ValidationError(f"cannot read the contacts file {path!r}: {exc}") from exc
    if not isinstance(feet, dict):
        raise ValidationError("the contacts file must be a JSON object: leg name -> [x, y, z] in metres")
    return feet

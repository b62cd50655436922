"""``spidersym sweep``: walk many designs under many conditions on Dask, one row each into a Parquet file; or
draw a results file's Pareto front and table its best designs (``--plot``)."""

from __future__ import annotations

import sys
import time

HELP = "design-space sweep on Dask: every design x condition of a TOML spec walked, one row each into Parquet"

DESCRIPTION = HELP + """.

  spidersym sweep SPEC.toml --out results.parquet [--workers N | --scheduler tcp://HOST:PORT] [--resume]
  spidersym sweep --plot results.parquet [--out DIR]

The spec's [model] names SpiderModel fields, each a list of values or {min, max, n}; [conditions] the slopes,
directions, gaits, cycles, dt, strides and slot times to walk each design under; [sampling] method = "grid",
"random" or "lhs" (with n and seed). A failing design is recorded in its row and the sweep goes on. The file
is valid even when the run is stopped: --resume computes only the rows it lacks. See docs/sweeps.md."""


def add(sub, formatter) -> None:
    """The subcommand's arguments."""
    p = sub.add_parser("sweep", help=HELP, description=DESCRIPTION, formatter_class=formatter)
    p.add_argument("spec", nargs="?", metavar="SPEC.toml", help="the sweep's spec (TOML); not with --plot")
    p.add_argument("--out", metavar="FILE|DIR", help="the results file to write (FILE.parquet; an existing one only with --resume); "
                   "with --plot the folder for pareto.png and best_designs.md (default RESULTS_plots beside the results)")
    p.add_argument("--workers", type=int, metavar="N", help="worker processes of the local Dask cluster; default one per core "
                   "(never more than the cores, the free memory or the sweep's tasks allow: a larger N is cut, with a warning)")
    p.add_argument("--scheduler", metavar="ADDRESS", help="run on an existing Dask cluster: its scheduler's tcp://HOST:PORT "
                   "(start one with `dask scheduler`, workers with `dask worker tcp://HOST:PORT`)")
    p.add_argument("--resume", action="store_true", help="continue --out: compute only the rows it lacks (same spec and version)")
    p.add_argument("--batch", type=int, metavar="ROWS", help="rows per Dask task; default about 16 tasks per worker, at most 8 rows")
    p.add_argument("--plot", metavar="RESULTS", help="draw the Pareto front of a results file and table its best designs")
    p.add_argument("--x", default="speed_mps", metavar="COLUMN", help="with --plot: the front's first figure (maximised)")
    p.add_argument("--y", default="min_load_factor", metavar="COLUMN", help="with --plot: the front's second figure (maximised)")
    p.add_argument("--color", metavar="COLUMN", help="with --plot: colour points by this column; default the first swept model field")
    p.add_argument("--by", metavar="COLUMN", help="with --plot: one panel and one front per value of this column; "
                   "default slope_deg when it varies")
    p.add_argument("--top", type=int, default=10, metavar="N", help="with --plot: rows of the best-designs table (per panel)")
    p.add_argument("--quiet", action="store_true", help="no progress display")
    p.set_defaults(run=run)


def _check(args) -> None:
    from ..errors import ValidationError

    if (args.spec is None) == (args.plot is None):
        raise ValidationError("give a spec to sweep (spidersym sweep SPEC.toml --out FILE) or --plot RESULTS, one of the two")
    sweep_only = {"--workers": args.workers, "--scheduler": args.scheduler, "--resume": args.resume or None,
                  "--batch": args.batch}
    if args.plot is not None:
        bad = [k for k, v in sweep_only.items() if v is not None]
        if bad:
            raise ValidationError(f"{', '.join(bad)} {'is' if len(bad) == 1 else 'are'} for a sweep, not with --plot")
        return
    plot_only = {"--x": args.x != "speed_mps" or None, "--y": args.y != "min_load_factor" or None, "--color": args.color,
                 "--by": args.by, "--top": args.top != 10 or None}
    bad = [k for k, v in plot_only.items() if v is not None]
    if bad:
        raise ValidationError(f"{', '.join(bad)} {'is' if len(bad) == 1 else 'are'} for --plot, not for a sweep")
    if args.out is None:
        raise ValidationError("a sweep needs --out FILE, the Parquet file of its rows")
    if args.workers is not None and args.scheduler is not None:
        raise ValidationError("--workers sizes the local cluster; a --scheduler's cluster has its own workers: give one of the two")
    for name, value in (("--workers", args.workers), ("--batch", args.batch)):
        if value is not None and value < 1:
            raise ValidationError(f"{name} must be >= 1, got {value}")


def run(args) -> int:
    """Run the subcommand."""
    _check(args)
    return _plot(args) if args.plot is not None else _sweep(args)


def _plot(args) -> int:
    from ..sweep.plot import write_plots

    result = write_plots(args.plot, args.out, x=args.x, y=args.y, color=args.color, by=args.by, top=args.top)
    sys.stdout.write(result["table"])
    print(f"wrote {result['folder']}: {', '.join(p.name for p in result['files'])}")
    return 0


def _sweep(args) -> int:
    from ..signals import Terminated
    from ..sweep import load_spec
    from ..sweep import run as run_sweep
    from .main import EXIT

    spec = load_spec(args.spec)
    start = time.perf_counter()
    try:
        with _bar(args.quiet) as bar:
            df = run_sweep(spec, out=args.out, resume=args.resume, workers=args.workers, scheduler=args.scheduler,
                           batch=args.batch, progress=bar)
    except (KeyboardInterrupt, Terminated) as exc:
        print(f"spidersym: error: interrupted ({exc if isinstance(exc, Terminated) else 'Ctrl-C'}); {_held(args.out, spec)}",
              file=sys.stderr)
        return EXIT["interrupted"]
    wall = time.perf_counter() - start
    counts = df["status"].value_counts()
    failed = ", ".join(f"{k} {v}" for k, v in counts.items() if k != "ok")
    new = df.attrs.get("computed", len(df))
    print(f"wrote {args.out}: {len(df):,} rows ({counts.get('ok', 0):,} ok{'; ' + failed if failed else ''}), "
          f"{new:,} computed in {wall:.1f} s ({new / max(wall, 1e-9):.2f} rows/s)"
          + (f", {len(df) - new:,} kept from the previous run" if len(df) > new else ""))
    return 0


class _bar:
    """The rows done as a tqdm bar on a terminal, after the first second (nothing in a log or with --quiet);
    called as ``bar(rows_done, rows_to_do)``."""

    def __init__(self, quiet: bool):
        from tqdm import tqdm

        self.tqdm = tqdm(desc="sweep", unit="row", delay=1.0, disable=True if quiet else None, file=sys.stderr,
                         dynamic_ncols=True)

    def __call__(self, done: int, todo: int) -> None:
        if self.tqdm.total != todo:
            self.tqdm.reset(total=todo)
        self.tqdm.update(done - self.tqdm.n)

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.tqdm.close()


def _held(out: str, spec) -> str:
    """What the interrupted run left in ``out``."""
    import os

    from ..sweep import SweepError, read_metadata

    if not os.path.exists(out):
        return "no row was finished, nothing was written"
    try:
        rows = read_metadata(out)["rows"]
    except SweepError as exc:  # should not happen: the file is renamed into place only when valid
        return str(exc)
    return f"{out} holds {rows:,} of {spec.n_rows:,} rows: the same command with --resume computes the others"

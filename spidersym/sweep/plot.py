"""Reading a sweep: the Pareto front of two figures (speed against the minimum load factor, say), coloured by a
design parameter, and a table of the best designs.

Both figures are maximised. A row is on the front when no other row of its group (the same slope, say) is at
least as good in both and better in one; its ``rank`` is 1, the front of the rows left is rank 2, and so on.
Figures equal to :data:`SIGNIFICANT` digits tie. Only rows whose status is ``ok`` and whose two figures are finite are ranked (a level floor's load factor is
unlimited, ``inf``: those rows are counted, not drawn). Figures use :class:`matplotlib.figure.Figure` directly
(no pyplot state).
"""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..errors import ValidationError
from .columns import METRICS
from .spec import MODEL_FIELDS

if TYPE_CHECKING:
    import pandas as pd
    from matplotlib.figure import Figure

__all__ = ["pareto_mask", "pareto_ranks", "ranked", "best_designs", "markdown_table", "plot_pareto", "write_plots",
           "default_color", "default_by"]

#: At most this many groups (panels) in one figure.
MAX_PANELS = 12
#: Figures are ranked to this many significant digits: closer values tie.
SIGNIFICANT = 6


def pareto_mask(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Which points ``(x[i], y[i])`` no other point dominates (both maximised; finite input)."""
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    order = np.lexsort((-y, -x))  # x descending, then y descending
    mask = np.zeros(len(x), dtype=bool)
    best = -math.inf  # the best y among points of strictly larger x
    i = 0
    while i < len(order):
        j = i
        while j < len(order) and x[order[j]] == x[order[i]]:
            j += 1
        top = y[order[i]]  # the group of equal x: only its largest y can be undominated
        if top > best:
            group = order[i:j]
            mask[group[y[group] == top]] = True
            best = top
        i = j
    return mask


def pareto_ranks(x: np.ndarray, y: np.ndarray, limit: int | None = None) -> np.ndarray:
    """Each point's Pareto rank (1: the front; 0: past ``limit`` ranks, not ranked)."""
    ranks = np.zeros(len(x), dtype=np.int64)
    left = np.arange(len(x))
    rank = 1
    while left.size and (limit is None or rank <= limit):
        on = pareto_mask(np.asarray(x)[left], np.asarray(y)[left])
        ranks[left[on]] = rank
        left = left[~on]
        rank += 1
    return ranks


def _check_column(df, name: str, what: str, numeric: bool = False) -> None:
    if name not in df.columns:
        raise ValidationError(f"{what} {name!r} is not a column of the results; columns are {', '.join(df.columns)}")
    if numeric and not np.issubdtype(df[name].dtype, np.number):
        raise ValidationError(f"{what} {name!r} is not a number column; number columns are "
                              f"{', '.join(c for c in df.columns if np.issubdtype(df[c].dtype, np.number))}")


def default_by(df: pd.DataFrame) -> str | None:
    """``slope_deg`` when the results hold more than one slope, else ``None`` (one group)."""
    return "slope_deg" if "slope_deg" in df.columns and df["slope_deg"].nunique() > 1 else None


def default_color(df: pd.DataFrame) -> str | None:
    """The first swept number field of the model with more than one value."""
    for name in MODEL_FIELDS:
        if name in df.columns and MODEL_FIELDS[name].kind != "vector" and df[name].nunique() > 1:
            return name
    return None


def ranked(df: pd.DataFrame, x: str = "speed_mps", y: str = "min_load_factor", by: str | None = None,
           limit: int | None = None) -> pd.DataFrame:
    """The rows that can be ranked (status ok, finite ``x`` and ``y``) with their Pareto ``rank`` within each
    group of ``by``."""
    for name, what in ((x, "x"), (y, "y")):
        _check_column(df, name, what, numeric=True)
    if by:
        _check_column(df, by, "by")
    ok = df[(df["status"] == "ok") & np.isfinite(df[x].astype(float)) & np.isfinite(df[y].astype(float))].copy()
    ok["rank"] = 0
    for _, idx in (ok.groupby(by, sort=True).groups.items() if by else [(None, ok.index)]):
        part = ok.loc[idx]
        ok.loc[idx, "rank"] = pareto_ranks(_significant(part[x]), _significant(part[y]), limit)
    return ok


def _significant(values, digits: int = SIGNIFICANT) -> np.ndarray:
    """``values`` rounded to ``digits`` significant digits (the ranking's ties: 14.740474541 and 14.740474542)."""
    return np.array([float(f"{v:.{digits}g}") for v in np.asarray(values, dtype=float)])


def best_designs(df: pd.DataFrame, x: str = "speed_mps", y: str = "min_load_factor", by: str | None = None,
                 top: int = 10) -> pd.DataFrame:
    """The ``top`` best rows of each group: by Pareto rank, then ``y``, then ``x`` (both descending), then by
    design and condition number."""
    if isinstance(top, bool) or not isinstance(top, int) or top < 1:
        raise ValidationError(f"top must be an integer >= 1, got {top!r}")
    rows = ranked(df, x, y, by, limit=top)
    keys = ([by] if by else []) + ["rank", y, x, "design", "condition"]
    order = ([True] if by else []) + [True, False, False, True, True]
    rows = rows[rows["rank"] > 0].sort_values(keys, ascending=order, kind="stable")
    return rows.groupby(by, sort=False).head(top) if by else rows.head(top)


def _varying(df, names) -> list[str]:
    return [n for n in names if n in df.columns and df[n].astype(str).nunique() > 1]


def _fmt(value: Any) -> str:
    if isinstance(value, (float, np.floating)):
        return f"{value:.4g}"
    if isinstance(value, np.ndarray):
        return "[" + ", ".join(_fmt(v) for v in value) + "]"
    return str(value)


def markdown_table(df: pd.DataFrame, best: pd.DataFrame, x: str, y: str) -> str:
    """A Markdown table of ``best`` (from :func:`best_designs`): rank, design, the parameters that vary in ``df``,
    ``x``, ``y`` and the other figures."""
    from .spec import CONDITIONS

    params = _varying(df, MODEL_FIELDS) + _varying(df, CONDITIONS)
    figures = [x, y] + [m for m in ("peak_torque_nm", "max_torque_utilisation", "min_leg_clearance_m", "min_joint_margin_deg")
                        if m not in (x, y)]
    cols = ["rank", "design"] + params + figures
    lines = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    for _, row in best.iterrows():
        lines.append("| " + " | ".join(_fmt(row[c]) for c in cols) + " |")
    return "\n".join(lines) + "\n"


def _status_line(df) -> str:
    counts = df["status"].value_counts()
    parts = [f"{counts.get('ok', 0)} ok"] + [f"{k} {v}" for k, v in counts.items() if k != "ok"]
    return f"{len(df)} rows: " + ", ".join(parts)


def plot_pareto(df: pd.DataFrame, x: str = "speed_mps", y: str = "min_load_factor", color: str | None = None,
                by: str | None = None) -> Figure:
    """A figure: the ranked rows of each group of ``by`` as points coloured by ``color``, the Pareto front
    (rank 1) joined and ringed. Returns a :class:`matplotlib.figure.Figure`."""
    from matplotlib.figure import Figure

    if color is not None:
        _check_column(df, color, "color", numeric=True)
    rows = ranked(df, x, y, by, limit=1)
    groups = [(k, rows.loc[idx]) for k, idx in rows.groupby(by, sort=True).groups.items()] if by else [(None, rows)]
    if len(groups) > MAX_PANELS:
        raise ValidationError(f"{len(groups)} groups of {by!r} would make {len(groups)} panels (at most {MAX_PANELS}); "
                              "group by a column of fewer values")
    groups = groups or [(None, rows)]
    ncol = min(3, len(groups))
    nrow = math.ceil(len(groups) / ncol)
    fig = Figure(figsize=(4.6 * ncol + 1.0, 3.8 * nrow), layout="constrained")
    axes = fig.subplots(nrow, ncol, squeeze=False)
    lo, hi = (float(df[color].min()), float(df[color].max())) if color else (0.0, 1.0)
    sc = None
    for ax, (key, part) in zip(axes.flat, groups):
        c = part[color].to_numpy(float) if color else None
        sc = ax.scatter(part[x], part[y], c=c, cmap="viridis", vmin=lo, vmax=hi, s=22, alpha=0.85, linewidths=0)
        front = part[part["rank"] == 1].sort_values(x)
        ax.step(front[x], front[y], where="pre", color="k", lw=1.0, alpha=0.7)  # the edge of what the front dominates
        ax.scatter(front[x], front[y], facecolors="none", edgecolors="k", s=60, linewidths=1.0, label="Pareto front")
        ax.set_xlabel(_label(x))
        ax.set_ylabel(_label(y))
        ax.set_title((f"{by} = {_fmt(key)}: " if by else "") + f"{len(part)} ranked, {len(front)} on the front", fontsize=9)
        ax.grid(alpha=0.3)
        ax.ticklabel_format(axis="both", style="plain", useOffset=False)
        _pad_flat(ax, part[y])
    for ax in list(axes.flat)[len(groups):]:
        ax.set_axis_off()
    axes.flat[0].legend(fontsize=8, loc="best")
    if color and sc is not None:
        fig.colorbar(sc, ax=axes, label=color)
    unranked = len(df) - len(rows)
    fig.suptitle(f"{_status_line(df)}\n{unranked} not ranked (failed, or {x} or {y} not finite)", fontsize=9)
    return fig


def _pad_flat(ax, values) -> None:
    """Limits of at least 10 % of the values' size around values that hardly vary (no axis of 1e-11 steps)."""
    if len(values):
        lo, hi = float(values.min()), float(values.max())
        if hi - lo < 1e-3 * max(abs(hi), 1e-12):
            mid = 0.5 * (lo + hi)
            half = 0.1 * max(abs(mid), 1e-12)
            ax.set_ylim(mid - half, mid + half)


def _label(name: str) -> str:
    text = METRICS.get(name)
    unit = text[text.rfind("[") :] if text and text.endswith("]") else ""
    return f"{name} {unit}".strip()


def write_plots(results: str | os.PathLike[str], out: str | os.PathLike[str] | None = None, *, x: str = "speed_mps",
                y: str = "min_load_factor", color: str | None = None, by: str | None = None, top: int = 10) -> dict[str, Any]:
    """``pareto.png`` and ``best_designs.md`` of a results file into the folder ``out`` (default
    ``<results>_plots`` beside it; written whole, see :mod:`spidersym.output_folder`). ``color`` and ``by``
    default to :func:`default_color` and :func:`default_by`. Returns ``{"folder", "files", "table"}``."""
    from ..output_folder import output_folder
    from .parquet import read_results

    df = read_results(results)
    color = default_color(df) if color is None else color
    by = default_by(df) if by is None else by
    best = best_designs(df, x, y, by, top)
    table = markdown_table(df, best, x, y)
    fig = plot_pareto(df, x, y, color, by)
    folder = Path(out) if out is not None else Path(results).with_name(Path(results).stem + "_plots")
    head = (f"# Best designs of {Path(results).name}\n\n{_status_line(df)}. Ranked by Pareto rank of {x} and {y} "
            f"(both maximised){f' within each {by}' if by else ''}, then {y}; spidersym {df.attrs['version']}.\n\n")
    with output_folder(folder) as stage:
        fig.savefig(stage / "pareto.png", dpi=120)
        (stage / "best_designs.md").write_text(head + table, encoding="utf-8")
    return {"folder": folder, "files": [folder / "pareto.png", folder / "best_designs.md"], "table": table}

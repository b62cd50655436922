"""The figures of a walk: the gait diagram, approach angles and joints, contact forces and load factor, torques.

Drawn on Matplotlib's object API (a ``Figure`` of its own, never pyplot's state or backend); legends stand
outside the data, every time axis covers the run.
"""

from __future__ import annotations

import os

import numpy as np

from ...defaults import LIFTOFF_BETA_DEG, WINDOW_DEG
from ...plotting import leg_color
from ..schedule import Phase
from ..swing import true_runs
from ..trajectory import Trajectory

__all__ = ["plot_gait", "plot_angles", "plot_forces", "plot_torques"]

_DPI = 90

#: PNG compression: zlib's fastest level (the same pixels; the files 10-32 % larger, encoded some 30 % quicker).
_PNG = {"compress_level": 1}


def _figure(width: float, height: float):
    from matplotlib.figure import Figure  # (Matplotlib is imported where a figure is drawn)

    return Figure(figsize=(width, height))


def _save(fig, path: str | os.PathLike[str]) -> None:
    """One PNG, drawn once (a fixed layout: no tight bounding box, which would draw it twice)."""
    fig.savefig(path, dpi=_DPI, pil_kwargs=_PNG)


def _order(traj: Trajectory) -> list[int]:
    """Left legs front to back, then right legs front to back."""
    n = traj.model.n_legs
    half = n // 2
    return list(range(half)) + list(range(n - 1, half - 1, -1))


def _time_axis(ax, traj: Trajectory) -> None:
    ax.set_xlim(float(traj.t[0]), float(traj.t[-1]))


def plot_gait(traj: Trajectory, path: str | os.PathLike[str]) -> None:
    """The gait diagram: a bar per leg where it supports, detaches, preloads or drags."""
    from matplotlib.collections import PolyCollection

    names = traj.model.leg_names
    order = _order(traj)
    fig = _figure(9.5, 0.45 * len(order) + 1.4)
    ax = fig.add_axes((0.08, 0.2, 0.72, 0.68))
    colours = {Phase.SUPPORT: "#2b6cb0", Phase.DETACH: "#90cdf4", Phase.PRELOAD: "#f6ad55", Phase.DRAG: "#c05621"}
    step = float(traj.t[1] - traj.t[0]) if len(traj.t) > 1 else 0.0
    for phase, colour in colours.items():  # one bar per run of ticks in the phase, each tick covering its step
        bars = [[(traj.t[i], y0), (traj.t[i], y0 + 0.7), (traj.t[j] + step, y0 + 0.7), (traj.t[j] + step, y0)]
                for row, k in enumerate(order) for y0 in [row - 0.35] for i, j in true_runs(traj.phase[:, k] == phase.code)]
        if bars:  # (one collection per phase, drawn at once)
            ax.add_collection(PolyCollection(np.array(bars, dtype=float), color=colour, label=phase.name.lower()))
    ax.set_yticks(range(len(order)), [names[k] for k in order])
    ax.set_ylim(len(order) - 0.5, -0.5)  # (the first leg on top; set here: add_collection autoscales only since 3.11)
    _time_axis(ax, traj)
    ax.set_xlabel("time [s]")
    ax.set_title(f"{traj.plan.schedule.name.capitalize()} gait: feet on their surface")
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, frameon=False)
    _save(fig, path)


def plot_angles(traj: Trajectory, path: str | os.PathLike[str]) -> None:
    """Approach angles in contact with the support window and the 70° line; each leg's smallest joint-limit margin."""
    model = traj.model
    fig = _figure(10, 6)
    axes = fig.subplots(2, 1, sharex=True)
    fig.subplots_adjust(left=0.09, right=0.80, top=0.93, bottom=0.09, hspace=0.12)
    ax = axes[0]
    lo, hi = WINDOW_DEG
    ax.axhspan(lo, hi, color="g", alpha=0.12, label=f"support window {lo:g}–{hi:g}°")
    ax.axhline(LIFTOFF_BETA_DEG, color="r", lw=1, ls="--", label=f"lift-off above {LIFTOFF_BETA_DEG:g}°")
    margin = np.degrees(model.limit_margin(traj.q).min(axis=-1))  # (T, n): the joint nearest its limit
    for k in range(model.n_legs):
        ax.plot(traj.t, np.where(traj.contact[:, k], np.degrees(traj.approach[:, k]), np.nan), color=leg_color(k), lw=1.2,
                label=model.leg_names[k])
        axes[1].plot(traj.t, margin[:, k], color=leg_color(k), lw=1)
    ax.set_ylabel("approach angle\nin contact [deg]")
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=7, frameon=False)
    axes[1].axhline(0.0, color="r", lw=1, ls="--", label="at a joint limit")
    axes[1].set_ylabel("smallest joint-limit\nmargin [deg]")
    axes[1].legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=7, frameon=False)
    _time_axis(axes[-1], traj)
    axes[-1].set_xlabel("time [s]")
    fig.suptitle("Approach angles, and how near each leg's joints come to their limits")
    _save(fig, path)


def _pad_limits(traj: Trajectory) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    rows = [traj.pad_of(k) for k in range(traj.model.n_legs)]
    return np.array([p.pull_off for p in rows]), np.array([p.shear for p in rows]), np.array([p.friction for p in rows])


def plot_forces(traj: Trajectory, path: str | os.PathLike[str]) -> None:
    """Each stance foot's normal force (pull-off negative) against its pad's pull-off limit, its shear against the
    pad's shear capacity plus friction, and the load factor."""
    model = traj.model
    pull, shear_cap, friction = _pad_limits(traj)
    fig = _figure(10, 8)
    axes = fig.subplots(3, 1, sharex=True)
    fig.subplots_adjust(left=0.09, right=0.80, top=0.94, bottom=0.07, hspace=0.15)
    c = traj.contact
    N = traj.force_normal
    for k in range(model.n_legs):
        axes[0].plot(traj.t, np.where(c[:, k], N[:, k], np.nan), color=leg_color(k), lw=1.1, label=model.leg_names[k])
        axes[1].plot(traj.t, np.where(c[:, k], traj.force_shear[:, k], np.nan), color=leg_color(k), lw=1.1)
        # each foot against its own pad: its pull-off limit, and its shear capacity plus friction of its own press
        cap = np.where(c[:, k], shear_cap[k] + friction[k] * np.maximum(N[:, k], 0.0), np.nan)
        axes[1].plot(traj.t, cap, color=leg_color(k), ls=":", lw=0.9,
                     label="each foot's limit:\nshear + friction" if k == 0 else None)
        if len(set(pull.tolist())) > 1:
            axes[0].plot(traj.t, np.where(c[:, k], -pull[k], np.nan), color=leg_color(k), ls="--", lw=0.9)
    if len(set(pull.tolist())) == 1:
        axes[0].axhline(-pull[0], color="r", ls="--", lw=1, label="pull-off limit")
    axes[0].set_ylabel("normal force [N]\n(negative: pulling off)")
    axes[1].set_ylabel("shear force [N]")
    lf = np.where(np.isinf(traj.load_factor), np.nan, traj.load_factor)
    if np.isfinite(lf).any():
        from matplotlib.ticker import LogFormatter

        axes[2].semilogy(traj.t, lf, color="k", lw=1.3, label="load factor")
        # plain numbers ("10", "20"), not the default's 10^x in mathtext, whose parser costs a tenth of a second
        axes[2].yaxis.set_major_formatter(LogFormatter())
        axes[2].yaxis.set_minor_formatter(LogFormatter(labelOnlyBase=False, minor_thresholds=(2, 0.4)))
    else:
        axes[2].text(0.5, 0.5, "nothing limits the load factor (level floor, friction only)", ha="center", va="center",
                     transform=axes[2].transAxes)
    axes[2].axhline(1.0, color="r", ls="--", lw=1, label="holds above 1")
    for ev in traj.slip_events():
        axes[2].axvspan(ev["t_start"], ev["t_end"], color="r", alpha=0.2)
    axes[2].set_ylabel("load factor")
    for ax in axes:
        ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=7, frameon=False)
    _time_axis(axes[-1], traj)
    axes[-1].set_xlabel("time [s]")
    fig.suptitle("Contact forces (surface on foot, newtons) and the load factor")
    _save(fig, path)


def plot_torques(traj: Trajectory, path: str | os.PathLike[str]) -> None:
    """Each leg's largest motor torque against its limit (``max_j |tau_j| / limit_j``), and which joint it is."""
    model = traj.model
    fig = _figure(10, 4)
    ax = fig.add_axes((0.09, 0.14, 0.72, 0.74))
    util = np.abs(traj.torque) / np.asarray(model.torque_limits)  # (T, n, 4)
    for k in range(model.n_legs):
        ax.plot(traj.t, util[:, k].max(axis=-1), color=leg_color(k), lw=1.1, label=model.leg_names[k])
    ax.axhline(1.0, color="r", ls="--", lw=1, label="at its torque limit")
    peak = np.unravel_index(int(np.argmax(util)), util.shape)
    ax.plot([traj.t[peak[0]]], [util[peak]], "kx", ms=7,
            label=f"peak: {model.leg_names[peak[1]]} theta{peak[2] + 1}\n{traj.torque[peak]:+.3f} N m at {traj.t[peak[0]]:.2f} s")
    ax.set_ylabel("largest |torque| / limit")
    ax.set_ylim(0.0, max(1.05, float(util.max()) * 1.15))
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=7, frameon=False)
    _time_axis(ax, traj)
    ax.set_xlabel("time [s]")
    limits = ", ".join(f"{v:g}" for v in model.torque_limits)
    ax.set_title(f"Motor torques against their limits ({limits} N m; positive about each joint's own z axis)", fontsize=9)
    _save(fig, path)

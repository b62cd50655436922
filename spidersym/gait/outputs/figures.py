"""The figures of a walk, from its trajectory: :func:`figure_data` takes what they show, and the ``plot_*`` functions
draw one PNG each through :mod:`spidersym.walk_figures` (which draws from plain arrays, for the figure processes)."""

from __future__ import annotations

import os

import numpy as np

from ... import walk_figures
from ...defaults import LIFTOFF_BETA_DEG, WINDOW_DEG
from ...plotting import leg_color
from ...walk_figures import PHASE_COLOURS, WalkFigureData
from ..schedule import Phase
from ..swing import true_runs
from ..trajectory import Trajectory

__all__ = ["figure_data", "plot_gait", "plot_angles", "plot_forces", "plot_torques"]


def _order(n: int) -> tuple[int, ...]:
    """Left legs front to back, then right legs front to back."""
    half = n // 2
    return (*range(half), *range(n - 1, half - 1, -1))


def figure_data(traj: Trajectory) -> WalkFigureData:
    """What the figures of ``traj`` show, as plain arrays (see :class:`~spidersym.walk_figures.WalkFigureData`)."""
    model = traj.model
    n = model.n_legs
    pads = [traj.pad_of(k) for k in range(n)]
    runs = {name: tuple((k, i, j) for k in range(n) for i, j in true_runs(traj.phase[:, k] == Phase[name.upper()].code))
            for name in PHASE_COLOURS}
    return WalkFigureData(
        t=traj.t, gait=traj.plan.schedule.name, leg_names=tuple(model.leg_names),
        leg_colours=tuple(leg_color(k) for k in range(n)), order=_order(n), phase_runs=runs, contact=traj.contact,
        approach_deg=np.degrees(traj.approach), margin_deg=np.degrees(model.limit_margin(traj.q).min(axis=-1)),
        window_deg=tuple(WINDOW_DEG), liftoff_deg=float(LIFTOFF_BETA_DEG),
        force_normal=traj.force_normal, force_shear=traj.force_shear,
        pull_off=np.array([p.pull_off for p in pads]), shear_capacity=np.array([p.shear for p in pads]),
        friction=np.array([p.friction for p in pads]), load_factor=traj.load_factor,
        slip_spans=tuple((float(ev["t_start"]), float(ev["t_end"])) for ev in traj.slip_events()),
        torque=traj.torque, torque_limits=tuple(float(v) for v in model.torque_limits),
    )


def plot_gait(traj: Trajectory, path: str | os.PathLike[str]) -> None:
    """The gait diagram: a bar per leg where it supports, detaches, preloads or drags."""
    walk_figures.draw_gait(figure_data(traj), path)


def plot_angles(traj: Trajectory, path: str | os.PathLike[str]) -> None:
    """Approach angles in contact with the support window and the 70° line; each leg's smallest joint-limit margin."""
    walk_figures.draw_angles(figure_data(traj), path)


def plot_forces(traj: Trajectory, path: str | os.PathLike[str]) -> None:
    """Each stance foot's normal force (pull-off negative) against its pad's pull-off limit, its shear against the
    pad's shear capacity plus friction, and the load factor."""
    walk_figures.draw_forces(figure_data(traj), path)


def plot_torques(traj: Trajectory, path: str | os.PathLike[str]) -> None:
    """Each leg's largest motor torque against its limit (``max_j |tau_j| / limit_j``), and which joint it is."""
    walk_figures.draw_torques(figure_data(traj), path)

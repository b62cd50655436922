"""The files of a walk: ``trajectory.npz``, ``summary.json``, the figures and, on request, ``animation.gif``."""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np

from ...output_folder import output_folder
from ..trajectory import Trajectory
from .animation import animate
from .figures import plot_angles, plot_forces, plot_gait, plot_torques
from .summary import summary

__all__ = ["write_outputs", "OUTPUTS"]

#: The files a run writes (``animation.gif`` on request).
OUTPUTS = ("trajectory.npz", "summary.json", "gait.png", "angles.png", "forces.png", "torques.png", "animation.gif")


def save_trajectory(traj: Trajectory, path: str | os.PathLike[str]) -> None:
    """``trajectory.npz``: every tick's arrays (see :class:`~spidersym.gait.Trajectory`) and the model as JSON."""
    np.savez_compressed(
        path,
        t=traj.t, T_world_body=traj.T_world_body, pose=traj.pose, q=traj.q, contact=traj.contact, foot=traj.foot,
        approach=traj.approach, phase=traj.phase, normal=traj.normal, surface=traj.surface_id, force=traj.force,
        torque=traj.torque, utilisation=traj.utilisation, load_factor=traj.load_factor, com=traj.com,
        model=np.array(json.dumps(traj.model.to_dict())),
    )


def write_outputs(traj: Trajectory, out_dir: str | os.PathLike[str], *, animation: bool = False, figures: bool = True,
                  what: str = "--out") -> Path:
    """Write the run's files into ``out_dir``, whole or not at all (:func:`spidersym.output_folder.output_folder`):
    the trajectory and summary, the four figures unless ``figures`` is false, the animation where asked; returns
    the folder."""
    with output_folder(out_dir, what) as stage:
        save_trajectory(traj, stage / "trajectory.npz")
        (stage / "summary.json").write_text(json.dumps(summary(traj), indent=2) + "\n")
        if figures:
            plot_gait(traj, stage / "gait.png")
            plot_angles(traj, stage / "angles.png")
            plot_forces(traj, stage / "forces.png")
            plot_torques(traj, stage / "torques.png")
        if animation:
            animate(traj, stage / "animation.gif")
    return Path(out_dir)

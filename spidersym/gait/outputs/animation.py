"""A GIF of a walk: the robot on its surface, with axes, units and leg labels."""

from __future__ import annotations

import os

import numpy as np

from ...plotting import draw_robot
from ..trajectory import Trajectory

__all__ = ["animate"]


def animate(traj: Trajectory, path: str | os.PathLike[str], *, fps: int = 20) -> None:
    """Write a GIF of the walk (``fps`` frames per second of simulated time), stance feet ringed, legs named."""
    from matplotlib.animation import FuncAnimation, PillowWriter  # (Matplotlib is imported where a figure is drawn)
    from matplotlib.figure import Figure

    every = max(1, int(round(1.0 / (fps * (traj.t[1] - traj.t[0])))))
    frames = list(range(0, len(traj.t), every))
    fig = Figure(figsize=(5.5, 5.5))
    ax = fig.add_subplot(projection="3d")
    centre = traj.T_world_body[:, :3, 3].mean(axis=0)
    span = 0.25 + 0.5 * float(np.ptp(traj.T_world_body[:, :3, 3], axis=0).max())

    def draw(i):
        ax.clear()
        draw_robot(ax, traj.model, traj.T_world_body[i], traj.q[i], contact=traj.contact[i], surface=traj.surface, labels=True)
        ax.set_xlim(centre[0] - span, centre[0] + span)
        ax.set_ylim(centre[1] - span, centre[1] + span)
        ax.set_zlim(centre[2] - span, centre[2] + span)
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        ax.set_zlabel("z [m]")
        ax.set_title(f"t = {traj.t[i]:.2f} s of {traj.t[-1]:.2f} s")
        return []

    FuncAnimation(fig, draw, frames=frames).save(str(path), writer=PillowWriter(fps=fps))

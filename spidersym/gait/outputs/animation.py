"""A GIF of a walk: the robot on its surface, with axes, units and leg labels.

The surface is drawn once, around the whole walk, and every other artist (the body's rim and forward axis, each leg,
the rings of the stance feet, the legs' names) is made once and moved frame after frame; the view never moves, so the
scene without the robot is rendered once and each frame draws only the robot over it (Matplotlib's Agg canvas:
``copy_from_bbox``, ``restore_region``, ``draw_artist``), and the frames share one palette in the GIF (Pillow).
"""

from __future__ import annotations

import os
from collections.abc import Callable

import numpy as np

from ...plotting import draw_surface, leg_color
from ..trajectory import Trajectory

__all__ = ["animate"]


def animate(traj: Trajectory, path: str | os.PathLike[str], *, fps: int = 20,
            progress: Callable[[int, int], None] | None = None) -> None:
    """Write a GIF of the walk (``fps`` frames per second of simulated time), stance feet ringed, legs named;
    ``progress(frame, frames)`` is called as each frame is drawn."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg  # (Matplotlib is imported where a figure is drawn)
    from matplotlib.figure import Figure
    from matplotlib.ticker import MaxNLocator
    from PIL import Image

    model = traj.model
    every = max(1, int(round(1.0 / (fps * (traj.t[1] - traj.t[0])))))
    frames = list(range(0, len(traj.t), every))
    fig = Figure(figsize=(5.5, 5.5))
    ax = fig.add_subplot(projection="3d")
    centre = traj.T_world_body[:, :3, 3].mean(axis=0)
    span = 0.25 + 0.5 * float(np.ptp(traj.T_world_body[:, :3, 3], axis=0).max())
    draw_surface(ax, traj.surface, centre, size=2.0 * span)
    t = np.linspace(0.0, 2.0 * np.pi, 73)
    rim_body = np.stack([model.len_hip * np.cos(t), model.len_hip * np.sin(t), 0.0 * t], axis=1)
    fwd_body = np.array([[0.0, 0.0, 0.0], [model.len_hip, 0.0, 0.0]])
    rim, = ax.plot([], [], [], color="k", lw=1.5)
    fwd, = ax.plot([], [], [], color="k", lw=1, ls="--")
    legs = [ax.plot([], [], [], color=leg_color(k), lw=2.0, marker="o", ms=3)[0] for k in range(model.n_legs)]
    rings, = ax.plot([], [], [], ls="none", marker="o", ms=8, mfc="none", mec="k")
    names = [ax.text(0.0, 0.0, 0.0, f" {model.leg_names[k]}", fontsize=7, color=leg_color(k)) for k in range(model.n_legs)]
    ax.set_xlim(centre[0] - span, centre[0] + span)
    ax.set_ylim(centre[1] - span, centre[1] + span)
    ax.set_zlim(centre[2] - span, centre[2] + span)
    ax.set_box_aspect((1, 1, 1))
    for axis in (ax.xaxis, ax.yaxis, ax.zaxis):  # (a frame's cost is mostly its text: three ticks an axis)
        axis.set_major_locator(MaxNLocator(3))
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")

    def world(T: np.ndarray, pts: np.ndarray) -> np.ndarray:
        return pts @ T[:3, :3].T + T[:3, 3]

    def pose(i: int) -> None:
        T = traj.T_world_body[i]
        for line, pts in ((rim, world(T, rim_body)), (fwd, world(T, fwd_body))):
            line.set_data_3d(pts[:, 0], pts[:, 1], pts[:, 2])
        feet = np.empty((model.n_legs, 3))
        for k in range(model.n_legs):
            pts = world(T, model.leg_points(k, traj.q[i, k]))
            legs[k].set_data_3d(pts[:, 0], pts[:, 1], pts[:, 2])
            feet[k] = pts[-1]
            names[k].set_position_3d(pts[-1])
        down = np.where(traj.contact[i][:, None], feet, np.nan)
        rings.set_data_3d(down[:, 0], down[:, 1], down[:, 2])
        ax.set_title(f"t = {traj.t[i]:.2f} s of {traj.t[-1]:.2f} s")

    # the scene without the robot rendered once (the view never moves), then each frame the robot over it
    moving = [rim, fwd, *legs, rings, *names, ax.title]
    canvas = FigureCanvasAgg(fig)
    for artist in moving:
        artist.set_animated(True)
    canvas.draw()
    background = canvas.copy_from_bbox(fig.bbox)
    images = []
    for done, i in enumerate(frames, 1):
        pose(i)
        if progress is not None:
            progress(done, len(frames))
        canvas.restore_region(background)
        for artist in moving:
            ax.draw_artist(artist) if artist is not ax.title else fig.draw_artist(artist)
        images.append(Image.fromarray(np.asarray(canvas.buffer_rgba())[..., :3].copy()))
    palette = images[len(images) // 2].quantize(colors=255)  # (one palette for every frame: the scene is one)
    frames_p = [im.quantize(palette=palette, dither=Image.Dither.NONE) for im in images]
    frames_p[0].save(str(path), save_all=True, append_images=frames_p[1:], duration=round(1000 / fps), loop=0)

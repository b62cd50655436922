"""A look at the robot in MuJoCo: the exported MJCF in its viewer, or a PNG when there is no display.

The robot stands in its nominal posture, body parallel to an incline at the nominal height. Headless,
MuJoCo renders offscreen (``MUJOCO_GL=egl`` is chosen when no display is set); where no OpenGL is to be
had, the same scene is drawn with Matplotlib instead, and the PNG says so in its title.
"""

from __future__ import annotations

import math
import os
from os import PathLike
from pathlib import Path

import numpy as np

from .errors import SpiderSymError
from .kinematics import nominal_stance
from .model import SpiderModel
from .plane import Plane

__all__ = ["view", "render_png"]


def _stance(model: SpiderModel, slope: float) -> tuple[np.ndarray, Plane]:
    """``T_world_body`` of the nominal stance on the incline of slope ``slope`` [rad], and the plane."""
    plane = Plane.incline(slope)
    return nominal_stance(model, plane)[0], plane


def _mujoco_scene(model: SpiderModel, slope: float):
    import mujoco

    from .export import to_mjcf

    T, plane = _stance(model, slope)
    mj = mujoco.MjModel.from_xml_string(to_mjcf(model, substrate=plane, body_pose=T))
    data = mujoco.MjData(mj)
    for leg in model.leg_names:
        for j in range(4):
            jid = mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_JOINT, f"{leg}_theta{j + 1}")
            data.qpos[mj.jnt_qposadr[jid]] = model.nominal[j]
    mujoco.mj_forward(mj, data)
    return mj, data, T


def render_png(model: SpiderModel, path: str | PathLike[str], *, slope: float = math.radians(30), width: int = 640, height: int = 480) -> str:
    """Render the nominal stance on an incline to a PNG; returns the renderer used (``mujoco`` or ``matplotlib``)."""
    out = Path(path)
    if out.is_dir():
        raise SpiderSymError(f"{str(out)!r} is a folder; give a .png file name")
    if "DISPLAY" not in os.environ:
        os.environ.setdefault("MUJOCO_GL", "egl")
    try:
        import mujoco
        from PIL import Image

        mj, data, T = _mujoco_scene(model, slope)
        cam = mujoco.MjvCamera()
        cam.lookat[:] = T[:3, 3]
        cam.distance = 0.55
        cam.azimuth = 135.0
        cam.elevation = -25.0
        with mujoco.Renderer(mj, height, width) as renderer:
            renderer.update_scene(data, camera=cam)
            Image.fromarray(renderer.render()).save(out)
        return "mujoco"
    except Exception:  # no OpenGL here: draw the same scene with Matplotlib
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        from .plotting import draw_robot

        T, plane = _stance(model, slope)
        fig = plt.figure(figsize=(width / 100, height / 100))
        ax = fig.add_subplot(projection="3d")
        draw_robot(ax, model, T, model.nominal_robot_q(), contact=[True] * 8, plane=plane)
        ax.set_title(f"nominal stance on a {math.degrees(slope):.0f} deg incline (Matplotlib: no OpenGL for MuJoCo)")
        fig.savefig(out, dpi=100)
        plt.close(fig)
        return "matplotlib"


def view(model: SpiderModel, *, slope: float = math.radians(30), png: str | PathLike[str] | None = None) -> str:
    """Open MuJoCo's viewer where a display exists (blocks until it is closed); headless, or with
    ``png``, write a PNG instead. Returns what was done (``"viewer"``, or the PNG's renderer)."""
    if png is None and "DISPLAY" in os.environ:
        import mujoco.viewer

        mj, data, _ = _mujoco_scene(model, slope)
        mujoco.viewer.launch(mj, data)
        return "viewer"
    return render_png(model, png or "spider_view.png", slope=slope)

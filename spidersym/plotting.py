"""Matplotlib drawings of legs, the robot, substrates and workspaces.

Every function draws into an axes it is given (3D axes for the 3D ones) and returns it, so they
compose; none calls ``plt.show``.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

if TYPE_CHECKING:
    from matplotlib.axes import Axes

    from .model import Leg, SpiderModel
    from .reach import WorkspaceSlice

from .surfaces import Cylinder, Plane, Surface, Terrain

__all__ = ["draw_leg", "draw_body", "draw_robot", "draw_plane", "draw_surface", "draw_workspace", "set_equal_3d", "LEG_COLORS", "leg_color"]

#: Leg colours, index order (cycled for more legs).
LEG_COLORS = ("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#17becf", "#bcbd22", "#7f7f7f")


def leg_color(k: int) -> str:
    """The colour of leg ``k``."""
    return LEG_COLORS[k % len(LEG_COLORS)]


def _world(T: np.ndarray, pts: np.ndarray) -> np.ndarray:
    return pts @ T[:3, :3].T + T[:3, 3]


def draw_leg(
    ax: Axes, model: SpiderModel, leg: Leg, q: ArrayLike, T_world_body: ArrayLike | None = None, **style: Any
) -> Axes:
    """Draw one leg (hip, knee, P4, foot) as a polyline; the foot tip as a dot."""
    T = np.eye(4) if T_world_body is None else np.asarray(T_world_body, dtype=float)
    pts = _world(T, model.leg_points(leg, q))
    style = {"color": leg_color(model.leg_index(leg)), "lw": 2.0} | style
    ax.plot(pts[:, 0], pts[:, 1], pts[:, 2], marker="o", ms=3, **style)
    return ax


def draw_body(ax: Axes, model: SpiderModel, T_world_body: ArrayLike | None = None, **style: Any) -> Axes:
    """Draw the round body plate (radius ``len_hip``) and its forward axis x_B."""
    T = np.eye(4) if T_world_body is None else np.asarray(T_world_body, dtype=float)
    t = np.linspace(0, 2 * np.pi, 73)
    rim = _world(T, np.stack([model.len_hip * np.cos(t), model.len_hip * np.sin(t), 0 * t], axis=1))
    ax.plot(rim[:, 0], rim[:, 1], rim[:, 2], **({"color": "k", "lw": 1.5} | style))
    fwd = _world(T, np.array([[0, 0, 0], [model.len_hip, 0, 0]]))
    ax.plot(fwd[:, 0], fwd[:, 1], fwd[:, 2], color="k", lw=1, ls="--")
    return ax


def draw_plane(ax: Axes, plane: Plane, center: ArrayLike, size: float = 0.3, **style: Any) -> Axes:
    """Draw a square patch of a substrate plane around the projection of ``center``."""
    c = plane.project(np.asarray(center, dtype=float))
    R = plane.rotation
    s = np.linspace(-size / 2, size / 2, 2)
    u, v = np.meshgrid(s, s)
    pts = c + u[..., None] * R[:, 0] + v[..., None] * R[:, 1]
    ax.plot_surface(pts[..., 0], pts[..., 1], pts[..., 2], **({"color": "0.8", "alpha": 0.4} | style))
    return ax


def draw_surface(ax: Axes, surface: Surface, center: ArrayLike, size: float = 0.3, **style: Any) -> Axes:
    """Draw the surface around ``center`` [m]: a square patch of a plane, a strip of a cylinder's climbing side,
    the faces of a terrain profile near it."""
    if isinstance(surface, Plane):
        return draw_plane(ax, surface, center, size, **style)
    look = {"color": "0.8", "alpha": 0.4} | style
    c = np.asarray(center, dtype=float)
    if isinstance(surface, Cylinder):
        a, side = surface.a, surface.side
        foot = np.array(surface.point) + ((c - np.array(surface.point)) @ a) * a
        t = np.linspace(-size / 2, size / 2, 2)
        phi = np.linspace(-np.pi / 2, np.pi / 2, 13)
        other = np.cross(a, side)
        T, P = np.meshgrid(t, phi)
        pts = foot + T[..., None] * a + surface.radius * (np.cos(P)[..., None] * side + np.sin(P)[..., None] * other)
        ax.plot_surface(pts[..., 0], pts[..., 1], pts[..., 2], **look)
        return ax
    if isinstance(surface, Terrain):
        prof = surface.points2
        y = np.array([c[1] - size / 2, c[1] + size / 2])
        for i in range(surface.n_faces):
            a, b = prof[i], prof[i + 1]
            d = b - a
            s0, s1 = np.clip(((c[[0, 2]] - a) @ d / (d @ d)) + np.array([-1, 1]) * size / np.linalg.norm(d), 0.0, 1.0)
            if s1 - s0 < 1e-9:
                continue
            ends = a + np.outer([s0, s1], d)
            X, Y = np.meshgrid(ends[:, 0], y, indexing="ij")
            Z = np.repeat(ends[:, 1:2], 2, axis=1)
            ax.plot_surface(X, Y, Z, **look)
        return ax
    raise TypeError(f"cannot draw a {type(surface).__name__}")


def draw_robot(
    ax: Axes,
    model: SpiderModel,
    T_world_body: ArrayLike,
    Q: ArrayLike,
    *,
    contact: Sequence[bool] | None = None,
    surface: Surface | None = None,
    labels: bool = False,
) -> Axes:
    """Draw the body, every leg (stance feet marked with a black ring, with their names where ``labels``) and the
    surface (:func:`draw_surface`)."""
    T = np.asarray(T_world_body, dtype=float)
    Q = np.asarray(Q, dtype=float)
    if surface is not None:
        draw_surface(ax, surface, T[:3, 3], size=0.45)
    draw_body(ax, model, T)
    for k in range(model.n_legs):
        draw_leg(ax, model, k, Q[k], T)
        foot = _world(T, model.leg_points(k, Q[k])[-1:])[0]
        if contact is not None and contact[k]:
            ax.scatter(*foot, s=60, facecolors="none", edgecolors="k")
        if labels:
            ax.text(*foot, f" {model.leg_names[k]}", fontsize=7, color=leg_color(k))
    return set_equal_3d(ax)


def draw_workspace(ax: Axes, ws: WorkspaceSlice, **style: Any) -> Axes:
    """Draw a workspace slice: reachable (light) and within the limits (dark)."""
    img = ws.reachable.astype(float) + ws.within_limits.astype(float)
    extent = (ws.radial[0], ws.radial[-1], ws.height[0], ws.height[-1])
    ax.imshow(img, origin="lower", extent=extent, cmap="Blues", vmin=0, vmax=2.2, **style)
    ax.set_xlabel("radial distance from the body centre [m]")
    ax.set_ylabel("height along z_B [m]")
    ax.set_aspect("equal")
    return ax


def set_equal_3d(ax: Axes) -> Axes:
    """Equal scale on the three axes of a 3D plot."""
    limits = np.array([ax.get_xlim3d(), ax.get_ylim3d(), ax.get_zlim3d()])
    centre = limits.mean(axis=1)
    radius = 0.5 * np.max(limits[:, 1] - limits[:, 0])
    ax.set_xlim3d(centre[0] - radius, centre[0] + radius)
    ax.set_ylim3d(centre[1] - radius, centre[1] + radius)
    ax.set_zlim3d(centre[2] - radius, centre[2] + radius)
    ax.set_box_aspect((1, 1, 1))
    return ax

"""How close neighbouring legs come to each other."""

from __future__ import annotations

import numpy as np

from ..trajectory import Trajectory

__all__ = ["segment_distance", "leg_clearance"]


def segment_distance(p1, q1, p2, q2):
    """Distance between segments p1-q1 and p2-q2, batched over leading axes."""
    d1, d2, r = q1 - p1, q2 - p2, p1 - p2
    a = np.einsum("...i,...i", d1, d1)
    e = np.einsum("...i,...i", d2, d2)
    f = np.einsum("...i,...i", d2, r)
    c = np.einsum("...i,...i", d1, r)
    b = np.einsum("...i,...i", d1, d2)
    denom = a * e - b * b
    s = np.where(denom > 1e-18, np.clip((b * f - c * e) / np.where(denom > 1e-18, denom, 1.0), 0.0, 1.0), 0.0)
    t = (b * s + f) / np.where(e > 1e-18, e, 1.0)
    t_c = np.clip(t, 0.0, 1.0)
    s = np.where((t < 0) | (t > 1), np.clip((b * t_c - c) / np.where(a > 1e-18, a, 1.0), 0.0, 1.0), s)
    return np.linalg.norm(p1 + d1 * s[..., None] - (p2 + d2 * t_c[..., None]), axis=-1)


def leg_clearance(traj: Trajectory) -> np.ndarray:
    """(T,) smallest distance between the segments of neighbouring legs [m] (leg k and k + 1 around the body),
    femur against femur left out (their hips are a fixed ``2 len_hip sin(pi / n)`` apart on the rim)."""
    n = traj.model.n_legs
    pts = traj.plan.backend.robot_points(traj.q)  # (T, n, 4, 3), body frame
    best = np.full(len(traj.t), np.inf)
    for a in range(n):
        b = (a + 1) % n
        for i in range(3):
            for j in range(3):
                if i == 0 and j == 0:
                    continue
                best = np.minimum(best, segment_distance(pts[:, a, i], pts[:, a, i + 1], pts[:, b, j], pts[:, b, j + 1]))
    return best

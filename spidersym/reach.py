"""A leg's reach: which foot positions it reaches in its mount plane, and inside its joint limits."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ._validate import scalar
from .errors import ValidationError
from .kinematics.ik import leg_ik_branches
from .model import Leg, SpiderModel

__all__ = ["WorkspaceSlice", "workspace_slice"]


@dataclass(frozen=True)
class WorkspaceSlice:
    """Reachability on a grid of the leg plane ``theta1 = 0`` (the mount direction).

    Attributes:
        radial: grid coordinates along the mount direction from the body centre [m], shape (nx,).
        height: grid coordinates along z_B [m], shape (nz,).
        reachable: (nz, nx) bool, some IK branch reaches the point with pitch ``phi``.
        within_limits: (nz, nx) bool, some reaching branch is also inside the joint limits.
        phi: the metatarsus pitch of the slice [rad].
    """

    radial: NDArray[np.float64]
    height: NDArray[np.float64]
    reachable: NDArray[np.bool_]
    within_limits: NDArray[np.bool_]
    phi: float


def workspace_slice(model: SpiderModel, leg: Leg, phi: float, *, resolution: int = 200) -> WorkspaceSlice:
    """Foot positions reachable with metatarsus pitch ``phi`` [rad] in the leg's mount plane.

    Args:
        model: the robot model.
        leg: index or name.
        phi: metatarsus pitch [rad].
        resolution: grid points per axis (>= 2).
    """
    ph = scalar(phi, "phi")
    if isinstance(resolution, bool) or not isinstance(resolution, int) or resolution < 2:
        raise ValidationError(f"resolution must be an integer >= 2, got {resolution!r}")
    k = model.leg_index(leg)
    reach = model.len_f + model.len_t + model.len_m
    radial = np.linspace(model.len_hip - reach, model.len_hip + reach, resolution)
    height = np.linspace(-reach, reach, resolution)
    rr, hh = np.meshgrid(radial, height)
    t0 = model.mount_angles[k]
    p = np.stack([rr * np.cos(t0), rr * np.sin(t0), hh], axis=-1)
    # the facing plane of points inside the hip is the folded one: measure phi in the mount plane
    behind = rr < model.len_hip
    phi_facing = np.where(behind, np.pi - ph, ph)
    q, valid = leg_ik_branches(model, k, p, phi_facing)
    ok_limits = valid & model.within_limits(q)
    return WorkspaceSlice(radial, height, valid.any(axis=-1), ok_limits.any(axis=-1), ph)

"""The legs' layout: names, mount angles and alternating groups of a robot of n radial legs."""

from __future__ import annotations

import math

__all__ = ["default_leg_names", "default_mount_angles", "alternating_groups"]

_DEG = math.pi / 180.0


def default_leg_names(n_legs: int) -> tuple[str, ...]:
    """Names by index: ``L1 … L(n/2)`` counter-clockwise from the front left, then ``R(n/2) … R1``."""
    half = n_legs // 2
    return tuple(f"L{i + 1}" for i in range(half)) + tuple(f"R{half - i}" for i in range(half))


def default_mount_angles(n_legs: int) -> tuple[float, ...]:
    """Evenly spaced mount angles ``180°/n + 360°·k/n`` [rad] (22.5° + 45°·k for eight legs)."""
    return tuple((180.0 / n_legs + 360.0 * k / n_legs) * _DEG for k in range(n_legs))


def alternating_groups(n_legs: int) -> tuple[tuple[int, ...], tuple[int, ...]]:
    """The two alternating groups by index, every other leg: A the odd indices (for eight legs R1, R3, L2, L4;
    for six the tripod L2, R3, R1), B the even ones."""
    return tuple(range(1, n_legs, 2)), tuple(range(0, n_legs, 2))

"""Surfaces from JSON: the ``--terrain FILE`` format.

A terrain file holds one JSON object with a ``"type"`` and its parameters (SI units, angles in degrees)::

    {"type": "plane", "slope_deg": 30}                      # Plane.incline
    {"type": "cylinder", "radius": 0.12, "axis_slope_deg": 90}   # Cylinder.pole (90: a vertical pole)
    {"type": "corner", "distance": 0.3, "angle_deg": 90}    # Terrain.corner: floor, then a wall 0.3 m ahead
    {"type": "ledge", "distance": 0.3, "wall": 0.25}        # Terrain.ledge: floor, wall, its flat top
    {"type": "terrain", "profile": [[-2, 0], [0.3, 0], [0.3, 0.25], [2, 0.25]]}   # any profile (x, z) [m]

A profile's faces are planes joined along edges parallel to y_W (:class:`~spidersym.surfaces.Terrain`).
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from pathlib import Path

from ..errors import ValidationError
from .base import Surface
from .cylinder import Cylinder
from .plane import Plane
from .terrain import Terrain

__all__ = ["surface_from_json", "load_surface", "TYPES"]

#: Each type's parameters: required, then optional with their defaults.
TYPES: dict[str, tuple[tuple[str, ...], dict]] = {
    "plane": ((), {"slope_deg": 0.0}),
    "cylinder": (("radius",), {"axis_slope_deg": 90.0}),
    "corner": (("distance",), {"angle_deg": 90.0}),
    "ledge": (("distance", "wall"), {}),
    "terrain": (("profile",), {}),
}


def surface_from_json(data: Mapping) -> Surface:
    """The surface of a parsed terrain object (see the module docstring)."""
    if not isinstance(data, Mapping) or "type" not in data:
        raise ValidationError(f'a terrain is a JSON object with a "type" (one of {", ".join(TYPES)}), got {data!r:.80}')
    kind = str(data["type"]).lower()
    if kind not in TYPES:
        raise ValidationError(f'unknown terrain type {data["type"]!r}; valid: {", ".join(TYPES)}')
    required, optional = TYPES[kind]
    extra = set(data) - {"type", *required, *optional}
    if extra:
        raise ValidationError(f"unknown key(s) {sorted(extra)} for a {kind} terrain; valid: {[*required, *optional]}")
    missing = [k for k in required if k not in data]
    if missing:
        raise ValidationError(f"a {kind} terrain needs {missing}")
    v = {**optional, **{k: data[k] for k in data if k != "type"}}
    for k, value in v.items():
        if k != "profile" and (isinstance(value, bool) or not isinstance(value, (int, float))):
            raise ValidationError(f"terrain {k} must be a number, got {value!r}")
    if kind == "plane":
        return Plane.incline(math.radians(v["slope_deg"]))
    if kind == "cylinder":
        return Cylinder.pole(v["radius"], math.radians(v["axis_slope_deg"]))
    if kind == "corner":
        return Terrain.corner(v["distance"], math.radians(v["angle_deg"]))
    if kind == "ledge":
        return Terrain.ledge(v["distance"], v["wall"])
    return Terrain(tuple(map(tuple, v["profile"])) if isinstance(v["profile"], list) else v["profile"])


def load_surface(path: str | Path) -> Surface:
    """The surface of a terrain file (see the module docstring)."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ValidationError(f"terrain file {str(p)!r} does not exist") from None
    except IsADirectoryError:
        raise ValidationError(f"terrain file {str(p)!r} is a directory") from None
    except UnicodeDecodeError:
        raise ValidationError(f"terrain file {str(p)!r} is not UTF-8 text") from None
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise ValidationError(f"terrain file {str(p)!r} is not valid JSON: {exc}") from None
    return surface_from_json(data)

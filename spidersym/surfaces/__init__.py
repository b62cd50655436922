"""Surfaces the feet stand on: the nearest point, the outward normal and the contact frame of each."""

from .base import Surface, contact_rotation
from .cylinder import Cylinder
from .io import load_surface, surface_from_json
from .plane import Plane, plane_rotation
from .terrain import Terrain

__all__ = ["Cylinder", "Plane", "Surface", "Terrain", "contact_rotation", "load_surface", "plane_rotation",
           "surface_from_json"]

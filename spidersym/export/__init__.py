"""URDF and MJCF export, with frames that agree with the DH frames (see :mod:`spidersym.export.common`)."""

from .mjcf import to_mjcf, write_mjcf
from .urdf import model_from_urdf, to_urdf, write_urdf

__all__ = ["model_from_urdf", "to_mjcf", "to_urdf", "write_mjcf", "write_urdf"]

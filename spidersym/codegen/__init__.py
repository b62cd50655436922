"""Code generation: the NumPy kernels and the C bundles from the symbolic programs (a tool: it imports SymPy and
CasADi; nothing at run time imports it)."""

from .c_sources import c_sources, kernel_functions, model_digest, mount_direction_program
from .generate import check_package, check_sources, package_files, update_package, write_sources
from .kernels import C_KERNELS, KERNELS
from .numpy_kernels import numpy_kernels_source

__all__ = [
    "C_KERNELS",
    "KERNELS",
    "c_sources",
    "check_package",
    "check_sources",
    "kernel_functions",
    "model_digest",
    "mount_direction_program",
    "numpy_kernels_source",
    "package_files",
    "update_package",
    "write_sources",
]

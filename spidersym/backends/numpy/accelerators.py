"""The references of the accelerated algorithms, in NumPy (what the NumPy backend, or any backend without a compiled
library, takes): the NumPy twin of the exact dual active-set QP (:mod:`.qp_identity`), the cone-refined QP batch by
:func:`~spidersym.backends.cone.cone_refined` over it, and no compiled held solve. Reached through
:func:`spidersym.backends.accelerators.accelerators`."""

from __future__ import annotations

import numpy as np

from ..base import Array, active_guess
from ..cone import ConeBatch, cone_refined
from . import qp_identity as _twin

__all__ = ["qp_identity", "qp_identity_warm", "qp_cone_batch", "held_kernel"]


def qp_identity(C: Array, b: Array, d: Array, meq: int) -> Array | None:
    """See :attr:`~spidersym.backends.accelerators.Accelerators.qp_identity`."""
    return _twin.qp_identity(np.asarray(C, dtype=np.float64), np.asarray(b, dtype=np.float64),
                             np.asarray(d, dtype=np.float64), meq)


def qp_identity_warm(C: Array, b: Array, d: Array, meq: int, guess) -> tuple[Array | None, list[int], bool]:
    """See :attr:`~spidersym.backends.accelerators.Accelerators.qp_identity_warm`.

    Raises:
        ValidationError: a guess of more than ``nv`` rows.
    """
    C = np.asarray(C, dtype=np.float64)
    return _twin.qp_identity_warm(C, np.asarray(b, dtype=np.float64), np.asarray(d, dtype=np.float64), meq,
                                  active_guess(guess, C.shape[1]))


def qp_cone_batch(C: Array, b: Array, d: Array, meq: int, cones: Array, tol: float, warm: list,
                  dirs: Array) -> ConeBatch:
    """See :attr:`~spidersym.backends.accelerators.Accelerators.qp_cone_batch`:
    :func:`~spidersym.backends.cone.cone_refined` over :func:`qp_identity_warm`."""
    return cone_refined(lambda C_, b_, d_, meq_, g: qp_identity_warm(C_, b_, d_, meq_, g)[:2],
                        np.asarray(C, dtype=np.float64), np.asarray(b, dtype=np.float64),
                        np.asarray(d, dtype=np.float64), meq, np.asarray(cones, dtype=np.float64), tol, warm, dirs)


def held_kernel(legs, points, normals, Q_rest, held, *, max_jump: float, singular: float, halvings: int,
                converged_step: float) -> None:
    """None: no compiled held solve; the caller runs the Python one (:func:`~spidersym.optimize.start.at_target`,
    :func:`~spidersym.optimize.held.solve_held`)."""
    return None

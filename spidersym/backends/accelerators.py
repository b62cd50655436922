"""The one seam of the accelerated algorithms: what a backend's compiled library runs beside its kinematics.

A kinematics backend (:class:`~spidersym.backends.Backend`) offers only the kinematics kernels and their batches. The
algorithms that a compiled library also speeds up are found here, one :class:`Accelerators` per backend, each
returning domain objects (arrays, active sets, :class:`~spidersym.backends.cone.ConeBatch`, a held solve), each with
its reference beside it:

====================  ==============================================  =================================================
accelerator           C backend (compiled)                            reference (NumPy backend, any other)
====================  ==============================================  =================================================
``qp_identity``       ``spidersym_qp_identity`` (spidersym_qp.c)      its NumPy twin, ``backends/numpy/qp_identity.py``
``qp_identity_warm``  ``spidersym_qp_identity_warm`` (the same)       its NumPy twin, ``backends/numpy/qp_identity.py``
``qp_cone_batch``     ``spidersym_qp_cone_batch`` (spidersym_cone.c)  ``backends/cone.py::cone_refined``
``held_kernel``       ``spidersym_held_solve`` (``c/held.py``)        ``None``: the Python one, ``optimize/held.py``
====================  ==============================================  =================================================

No caller reaches an accelerated algorithm but through this module.
"""

from __future__ import annotations

import threading
import weakref
from collections.abc import Callable
from dataclasses import dataclass
from functools import partial

from .base import Array, Backend, HeldSolve
from .c import accelerators as _c
from .c.backend import CBackend
from .cone import ConeBatch
from .numpy import accelerators as _numpy

__all__ = ["Accelerators", "accelerators"]


@dataclass(frozen=True)
class Accelerators:
    """A backend's accelerated algorithms (see the module docstring for each one's reference)."""

    #: ``(C (nc, nv), b (nc,), d (nv,), meq) -> x (nv,) or None``: the exact solution of ``min 1/2 |x|^2 - d^T x``
    #: s.t. ``C[j] . x = b[j]`` (``j < meq <= 6``) and ``>= b[j]`` (the rest), rows of unit length; ``None`` where no
    #: ``x`` meets the constraints (Goldfarb and Idnani's dual active-set method).
    qp_identity: Callable[[Array, Array, Array, int], Array | None]
    #: ``(C, b, d, meq, guess) -> (x or None, active set, whether the guess was it)``: ``qp_identity`` warm-started from
    #: a guess of the optimum's active set (row indices, at most ``nv``; a ValidationError beyond), the same ``x`` to
    #: rounding.
    qp_identity_warm: Callable[[Array, Array, Array, int, list[int]], tuple[Array | None, list[int], bool]]
    #: ``(C (m, nc, nv), b (m, nc), d, meq, cones (m, k, 3, nv), tol, warm, dirs (k, 2)) -> ConeBatch``: QPs of
    #: ``qp_identity``'s form with two-dimensional second-order cones, refined by cuts, each warm-started from the one
    #: before (``warm``, the last active set, and ``dirs``, each cone's last cut, carried in and out).
    qp_cone_batch: Callable[[Array, Array, Array, int, Array, float, list, Array], ConeBatch]
    #: ``(legs (g,), points (g, 3), normals (g, 3), Q_rest (n, 4), held (7,), *, max_jump, singular, halvings,
    #: converged_step) -> HeldSolve or None``: a tracker's held solve of one stance (world frame) compiled in one call,
    #: or ``None``: the caller runs it in Python.
    held_kernel: Callable[..., HeldSolve | None]


_REFERENCES = Accelerators(_numpy.qp_identity, _numpy.qp_identity_warm, _numpy.qp_cone_batch, _numpy.held_kernel)
_cache: weakref.WeakKeyDictionary[Backend, Accelerators] = weakref.WeakKeyDictionary()
_lock = threading.Lock()


def _compiled(backend: CBackend) -> Accelerators:
    binding = backend.binding
    return Accelerators(partial(_c.qp_identity, binding), partial(_c.qp_identity_warm, binding),
                        partial(_c.qp_cone_batch, binding),
                        partial(_c.held_kernel, binding, backend.P, backend.model.n_legs))


def accelerators(backend: Backend) -> Accelerators:
    """``backend``'s accelerators: the compiled ones for a C backend, the references for any other (made once per
    backend)."""
    if not isinstance(backend, CBackend):
        return _REFERENCES
    with _lock:
        found = _cache.get(backend)
        if found is None:
            found = _cache[backend] = _compiled(backend)
        return found

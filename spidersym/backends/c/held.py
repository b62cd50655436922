"""The held solve of the C backend, fused: a tracker tick's stance legs put at the target and the separable held QP's
iterations in one C call (``spidersym_held_solve``; see :mod:`spidersym.optimize.terms.separable`)."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from .binding import Binding, check, contiguous

__all__ = ["HeldKernel"]

Array = NDArray[np.float64]
_F64, _INTC = np.dtype(np.float64), np.dtype(np.intc)


def _doubles(a, shape: tuple[int, ...]) -> Array:
    return contiguous(a, _F64, shape)


class HeldKernel:
    """One stance's held solve: its legs ``(g,)``, points [m] and outward unit surface normals ``(g, 3)`` (world), the
    swing legs' posture ``Q_rest (n, 4)`` [rad], the separable terms ``held`` (7 numbers,
    :meth:`~spidersym.optimize.terms.separable.Separable.packed`) and the solver's constants bound once; the model is
    ``binding``'s parameter block ``P`` of ``n_legs`` legs. Each call allocates its outputs: two threads may call one
    kernel at once."""

    def __init__(self, binding: Binding, P, n_legs: int, legs, points, normals, Q_rest, held, *, max_jump: float,
                 singular: float, halvings: int, converged_step: float):
        d = binding.ffi.from_buffer
        self.legs = np.ascontiguousarray(legs, dtype=np.intc)
        g, n = len(self.legs), n_legs
        self.points, self.normals = _doubles(points, (g, 3)), _doubles(normals, (g, 3))
        self.Q_rest, self.held = _doubles(Q_rest, (n, 4)), _doubles(held, (7,))
        self._P, self._fn, self._d, self._null = P, binding.lib.spidersym_held_solve, d, binding.ffi.NULL
        self._g, self._n = g, n
        self._head = (g, d("int[]", self.legs))
        self._tail = (d("double[]", self.points), d("double[]", self.normals))
        self._rest = (d("double[]", self.Q_rest),)
        self._consts = (d("double[]", self.held), float(max_jump), float(singular), int(halvings))
        self._converged = float(converged_step)

    def __call__(self, T_world_body: Array, Q_last: Array, beta: Array, beta_before: Array | None,
                 candidates: NDArray[np.intc], max_iter: int) -> tuple[Array, Array, int] | None:
        """``(Q (n, 4), approach (n,), iterations)`` of the held solve at ``T_world_body`` from the last joints
        ``Q_last`` and stance approach angles ``beta (g,)`` (and those before, to extrapolate): the joints [rad], every
        leg's approach angle [rad] (NaN for a swing leg) and the QP count; or ``None`` where it leaves the case to
        :func:`~spidersym.optimize.start.at_target` and :func:`~spidersym.optimize.held.solve_held`."""
        g, d = self._g, self._d
        cand = contiguous(candidates, _INTC, (g,), "candidates")
        before = self._null if beta_before is None else d("double[]", _doubles(beta_before, (g,)))
        Q, approach = np.empty((self._n, 4)), np.empty(self._n)
        rc = self._fn(self._P, *self._head, d("int[]", cand), d("double[]", _doubles(T_world_body, (4, 4))),
                      *self._tail, d("double[]", _doubles(Q_last, (self._n, 4))), *self._rest,
                      d("double[]", _doubles(beta, (g,))), before, *self._consts, int(max_iter), self._converged,
                      d("double[]", Q), d("double[]", approach))
        if rc > 0:
            return Q, approach, rc
        if rc < 0:
            check(rc, "held_solve")
        return None

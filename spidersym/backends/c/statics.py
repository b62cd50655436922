"""The statics of the C backend, fused: one C call per tick (``spidersym_statics``) or per run of ticks of one set of
stance legs (``spidersym_statics_batch``): kinematics, gravity, the contact-force QP built and solved warm-started,
each foot's gauge, the torques.

Each tick's figures come back in one row of ``6 + 14 n`` doubles (``n`` legs; :func:`unpack`): load factor, binding
stance index (-1: none), the rounding tolerance [N], the centre of mass (3, world) [m], then forces ``(n, 3)`` (world)
[N], normal, shear, utilisation ``(n,)`` each, contact torques ``J^T f`` and motor torques ``(n, 4)`` each [N m].
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from .binding import Binding, check, contiguous, warm_buffer
from .signatures import CODES

__all__ = ["StaticsKernel", "statics_batch", "unpack", "out_size", "warm_state"]

Array = NDArray[np.float64]
_EINFEASIBLE = CODES["EINFEASIBLE"]


def out_size(n_legs: int) -> int:
    """Doubles of one tick's figures."""
    return 6 + 14 * n_legs


def warm_state(g: int) -> NDArray[np.intc]:
    """A cold warm-start state for ``g`` stance feet: ``3 g + 3`` ints (count, whether the last guess held, indices)."""
    return np.zeros(3 * g + 3, dtype=np.intc)


def unpack(out: Array, n: int) -> dict[str, Array]:
    """Views of the figures of ``out (..., 6 + 14 n)``: ``load_factor``, ``binding``, ``tol``, ``com``, ``forces``,
    ``normal``, ``shear``, ``utilisation``, ``contact_torques``, ``torques`` (see the module docstring)."""
    lead = out.shape[:-1]
    at = [6, 6 + 3 * n, 6 + 4 * n, 6 + 5 * n, 6 + 6 * n, 6 + 10 * n, 6 + 14 * n]
    return {
        "load_factor": out[..., 0], "binding": out[..., 1], "tol": out[..., 2], "com": out[..., 3:6],
        "forces": out[..., at[0]:at[1]].reshape(lead + (n, 3)), "normal": out[..., at[1]:at[2]],
        "shear": out[..., at[2]:at[3]], "utilisation": out[..., at[3]:at[4]],
        "contact_torques": out[..., at[4]:at[5]].reshape(lead + (n, 4)), "torques": out[..., at[5]:at[6]].reshape(lead + (n, 4)),
    }


_F64, _INTC = np.dtype(np.float64), np.dtype(np.intc)


def _doubles(a, shape: tuple[int, ...], name: str) -> Array:
    return contiguous(a, _F64, shape, name)


class StaticsKernel:
    """One stance's fused statics: its legs ``(g,)``, points ``(g, 3)`` (world) [m], contact frames ``(g, 3, 3)``
    (``R_world_contact``), pads ``caps (g, 3)`` (pull-off, shear [N], friction), gravity (world) [m/s^2], mass [kg],
    facets and regulariser bound once, with their C pointers and the work memory. ``active`` is the warm-start state
    (:func:`warm_state`; read and written by every call, so kernels of one set of legs may share it). ``caps`` may be
    rewritten in place between calls (an approach-angle factor). The model is ``binding``'s parameter block ``P`` of
    ``n_legs`` legs. Not for two threads at once."""

    def __init__(self, binding: Binding, P, n_legs: int, legs, points, frames, caps, gravity, mass: float, facets: int,
                 eps: float, active: NDArray[np.intc]):
        ffi, lib = binding.ffi, binding.lib
        d = ffi.from_buffer
        self.legs = np.ascontiguousarray(legs, dtype=np.intc).reshape(-1)
        g = len(self.legs)
        self.points, self.frames = _doubles(points, (g, 3), "points"), _doubles(frames, (g, 3, 3), "frames")
        self.caps, self.gravity = _doubles(caps, (g, 3), "caps"), _doubles(gravity, (3,), "gravity")
        self.active = warm_buffer(active, 3 * g + 3)
        size = lib.spidersym_statics_work(g, int(facets))
        self.work = np.empty(size)
        self._P, self._fn, self._size, self._n = P, lib.spidersym_statics, out_size(n_legs), n_legs
        self._args = (g, d("int[]", self.legs), d("double[]", self.points), d("double[]", self.frames),
                      d("double[]", self.caps), d("double[]", self.gravity), float(mass), int(facets), float(eps),
                      d("double[]", self.work), size, d("int[]", self.active))
        self._d = d

    def __call__(self, T_world_body: Array, Q: Array) -> tuple[bool, Array]:
        """Whether the forces balance gravity, and the tick's figures (``6 + 14 n`` doubles, :func:`unpack`) for body
        pose ``T_world_body (4, 4)`` and joints ``Q (n, 4)``."""
        out, d = np.empty(self._size), self._d
        T, Q = _doubles(T_world_body, (4, 4), "T_world_body"), _doubles(Q, (self._n, 4), "Q")
        rc = self._fn(self._P, d("double[]", T), d("double[]", Q), *self._args, d("double[]", out))
        if rc and rc != _EINFEASIBLE:
            check(rc, "statics")
        return rc == 0, out


def statics_batch(binding: Binding, P, n_legs: int, T: Array, Q: Array, legs, points: Array, frames: Array, caps: Array,
                  gravity: Array, mass: float, facets: int, eps: float,
                  active: NDArray[np.intc] | None) -> tuple[Array, NDArray[np.bool_]]:
    """The fused statics of ``m`` ticks of one set of stance legs, each warm-started from the one before: body poses
    ``T (m, 4, 4)``, joints ``Q (m, n, 4)``, ``points (m, g, 3)``, ``frames (m, g, 3, 3)``, ``caps (m, g, 3)``
    (as :class:`StaticsKernel`): the figures ``(m, 6 + 14 n)`` and which ticks balance ``(m,)``."""
    ffi, lib = binding.ffi, binding.lib
    d = ffi.from_buffer
    legs = np.ascontiguousarray(legs, dtype=np.intc).reshape(-1)
    m, g = len(T), len(legs)
    T, Q = _doubles(T, (m, 4, 4), "T"), _doubles(Q, (m, n_legs, 4), "Q")
    points, frames = _doubles(points, (m, g, 3), "points"), _doubles(frames, (m, g, 3, 3), "frames")
    caps, gravity = _doubles(caps, (m, g, 3), "caps"), _doubles(gravity, (3,), "gravity")
    size = lib.spidersym_statics_work(g, int(facets))
    work, out, status = np.empty(size), np.empty((m, out_size(n_legs))), np.empty(m, dtype=np.intc)
    act = ffi.NULL if active is None else d("int[]", warm_buffer(active, 3 * g + 3))
    rc = lib.spidersym_statics_batch(
        P, m, d("double[]", T), d("double[]", Q), g, d("int[]", legs), d("double[]", points), d("double[]", frames),
        d("double[]", caps), d("double[]", gravity), float(mass), int(facets), float(eps), d("double[]", work), size, act,
        d("double[]", out), d("int[]", status))
    check(int(rc), "statics_batch")
    return out, status == 0

"""The contact-force distribution as one QP, written once.

Forces in units of the robot's weight ``W = M |g|`` (``phi_i = f_i / W``, world frame), moment arms in units of
``L`` (the farthest foot from the centre of mass ``c``), and ``s`` the largest utilisation:

    minimise    s + (eps / 2) (|phi|^2 + s^2)
    subject to  sum_i phi_i = -g / |g|                           (the forces balance gravity ...)
                sum_i ((p_i - c) / L) x phi_i = 0                (... and its moment about the centre of mass)
                N_i + s P_i >= 0                                  (pull-off: N_i = n_i . phi_i, P_i = pull_off_i / W)
                cos(pi/K) (mu_i N_i + s S_i) - u_k . T_i >= 0     (shear and friction: K facets, u_k = (cos, sin)(2 pi k / K)
                                                                   in the contact frame's tangents, S_i = shear_i / W)
                s >= 0                                            (a utilisation is never negative: without it, where
                                                                   nothing limits the load, s falls without bound by
                                                                   squeezing feet on facing surfaces against each other)

The pyramid's facets lie at ``cos(pi/K)`` of the cone's radius, so it is inscribed: it never allows a force the
pad's cone forbids. The load factor is ``1 / s``: the largest multiple of gravity some distribution inside the
pads balances. ``eps`` makes the solution unique (the least-norm one among the linear program's optima, for eps
small enough); it raises ``s`` by at most ``eps / 2 |phi*|^2``. The QP goes to the backend's exact solver
(:meth:`~spidersym.backends.Backend.qp_identity`, the objective times ``1/eps``: ``1/2 |x|^2 + s / eps``) or, as a
``qpsolvers.Problem``, to any qpsolvers backend.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cache
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:
    import qpsolvers

__all__ = ["ContactQP", "contact_qp", "contact_qps", "pyramid_gauge", "EPS", "FACETS"]

#: The regulariser of the distribution.
EPS = 1e-6
#: Facets of the inscribed pyramid by default.
FACETS = 8

Array = NDArray[np.float64]


@cache
def _facets(K: int) -> tuple[Array, float]:
    a = 2.0 * np.pi * np.arange(K) / K
    out = np.stack([np.cos(a), np.sin(a)], axis=1)
    out.setflags(write=False)
    return out, math.cos(math.pi / K)


@dataclass(frozen=True)
class ContactQP:
    """The QP of one stance (see the module docstring): rows ``C (nc, nv)`` of unit length, ``b (nc,)``, the first
    six equalities; ``W`` [N] and ``L`` [m] its units."""

    C: Array
    b: Array
    W: float
    L: float
    n_feet: int
    facets: int

    @property
    def n_vars(self) -> int:
        """``3 g + 1``."""
        return self.C.shape[1]

    def d(self, eps: float = EPS) -> Array:
        """The unconstrained minimum of ``1/2 |x|^2 + s / eps``: ``-e_s / eps``."""
        d = np.zeros(self.n_vars)
        d[-1] = -1.0 / eps
        return d

    def problem(self, eps: float = EPS) -> qpsolvers.Problem:
        """The QP as a ``qpsolvers.Problem`` in ``x = (phi, s)``: ``min s + eps/2 |x|^2``."""
        import qpsolvers
        from scipy import sparse

        n = self.n_vars
        q = np.zeros(n)
        q[-1] = 1.0
        return qpsolvers.Problem(
            sparse.csc_matrix(eps * np.eye(n)), q, sparse.csc_matrix(-self.C[6:]), -self.b[6:], sparse.csc_matrix(self.C[:6]), self.b[:6]
        )

    def forces(self, x: Array) -> Array:
        """The forces ``(g, 3)`` [N] of a solution ``x``."""
        return self.W * x[:-1].reshape(self.n_feet, 3)


def contact_qp(points: Array, frames: Array, pull_off: Array, shear: Array, friction: Array, com: Array,
               weight: Array, facets: int = FACETS) -> ContactQP:
    """The QP of ``g`` stance feet at ``points (g, 3)`` [m] with contact frames ``frames (g, 3, 3)`` (``R_world_contact``),
    pad capacities ``pull_off``, ``shear`` [N] and ``friction`` ``(g,)``, for a weight ``weight = M g (3,)`` [N]
    acting at ``com (3,)`` [m] (world frame)."""
    C, b, W, L = contact_qps(points[None], frames[None], np.asarray(pull_off)[None], np.asarray(shear)[None],
                             np.asarray(friction)[None], np.asarray(com)[None], weight, facets)
    return ContactQP(C[0], b[0], W, float(L[0]), len(points), int(facets))


@cache
def _layout(g: int, K: int) -> tuple[Array, Array, Array, Array]:
    """Flat indices into one QP's ``C (nc, nv)`` of ``g`` feet and ``K`` facets: the feet's (K + 1, 3) row blocks,
    their pull-off and shear entries in the column of ``s``, and the force-balance rows' ones."""
    nv = 3 * g + 1
    rows = 6 + np.arange(g) * (K + 1)
    sub = rows[:, None] + np.arange(K + 1)  # (g, K + 1)
    cols = 3 * np.arange(g)
    blocks = (sub[:, :, None] * nv + cols[:, None, None] + np.arange(3)).ravel()
    pull = rows * nv + nv - 1
    shear = (sub[:, 1:] * nv + nv - 1).ravel()
    balance = (np.arange(3)[:, None] * nv + cols[None, :] + np.arange(3)[:, None]).ravel()
    for a in (blocks, pull, shear, balance):
        a.setflags(write=False)
    return blocks, pull, shear, balance


def contact_qps(points: Array, frames: Array, pull_off: Array, shear: Array, friction: Array, com: Array,
                weight: Array, facets: int = FACETS) -> tuple[Array, Array, float, Array]:
    """The QPs of ``m`` stances of ``g`` feet at once (every argument of :func:`contact_qp` with a leading axis of
    ``m``, ``weight`` shared): rows ``C (m, nc, nv)``, ``b (m, nc)``, the weight ``W`` [N] and each stance's
    ``L (m,)`` [m]."""
    m, g = points.shape[:2]
    K = int(facets)
    W = float(np.linalg.norm(weight))
    r = points - com[:, None, :]
    L = np.maximum(np.sqrt(np.einsum("mij,mij->mi", r, r).max(axis=1)), 1e-12)
    r = r / L[:, None, None]
    nv, nc = 3 * g + 1, 6 + g * (K + 1) + 1  # (the last row: s >= 0)
    at_blocks, at_pull, at_shear, at_balance = _layout(g, K)
    C = np.zeros((m, nc * nv))
    b = np.zeros((m, nc))
    C[:, at_balance] = 1.0
    b[:, :3] = -np.asarray(weight) / W
    cols = 3 * np.arange(g)
    Cm = C.reshape(m, nc, nv)
    Cm[:, 3, cols + 1], Cm[:, 3, cols + 2] = -r[..., 2], r[..., 1]  # (r x phi)_x = r_y phi_z - r_z phi_y
    Cm[:, 4, cols], Cm[:, 4, cols + 2] = r[..., 2], -r[..., 0]
    Cm[:, 5, cols], Cm[:, 5, cols + 1] = -r[..., 1], r[..., 0]
    u, cK = _facets(K)
    t1, t2, n = frames[..., 0], frames[..., 1], frames[..., 2]
    blocks = np.empty((m, g, K + 1, 3))
    blocks[:, :, 0] = n
    blocks[:, :, 1:] = (cK * friction[..., None, None] * n[:, :, None, :] - u[None, None, :, :1] * t1[:, :, None, :]
                        - u[None, None, :, 1:] * t2[:, :, None, :])
    C[:, at_blocks] = blocks.reshape(m, -1)
    C[:, at_pull] = pull_off / W
    C[:, at_shear] = np.repeat(cK * shear / W, K, axis=1)
    C[:, -1] = 1.0  # s >= 0
    norms = np.sqrt(np.einsum("mij,mij->mi", Cm, Cm))
    norms[norms == 0] = 1.0
    return Cm / norms[..., None], b / norms, W, L


def pyramid_gauge(forces: Array, frames: Array, pull_off: Array, shear: Array, friction: Array, facets: int = FACETS,
                  tol: float = 0.0) -> Array:
    """The gauge of each foot's pyramid set (the solver's inscribed pyramid of ``facets`` facets) for its force
    ``(g, 3)`` [N, world]: ``max(0, -N / P, max_k (u_k . T - cos(pi/K) mu N) / (cos(pi/K) S))``; a zero capacity
    exceeded by no more than ``tol`` [N] (a solver's rounding) counts as met, more than it as infinite. Leading axes
    broadcast (``forces (..., 3)``, ``frames (..., 3, 3)``, capacities ``(...)``, ``tol`` a scalar or ``(...)``)."""
    u, cK = _facets(int(facets))
    N = np.einsum("...j,...j->...", forces, frames[..., 2])
    T = np.stack([np.einsum("...j,...j->...", forces, frames[..., 0]), np.einsum("...j,...j->...", forces, frames[..., 1])], axis=-1)
    excess = (T @ u.T).max(axis=-1) - cK * np.asarray(friction) * N
    with np.errstate(divide="ignore", invalid="ignore"):
        a = np.where(N < 0, np.where(pull_off > 0, -N / pull_off, np.where(N < -tol, np.inf, 0.0)), 0.0)
        c = np.where(excess > 0, np.where(shear > 0, excess / (cK * shear), np.where(excess > tol, np.inf, 0.0)), 0.0)
    return np.maximum(a, c)

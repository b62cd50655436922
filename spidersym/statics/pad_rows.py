"""The stance feet's pads over ``m`` poses, as rows of the statics program, as gauges, and as cuts of an exact cone.

One place writes each pad kind's set (:mod:`.pad`) three ways: its rows in the program (:mod:`.program`, ``x = (phi,
s)``, forces in units of the weight ``W``), the exact gauge of a force (the utilisation reported), and, for an
isotropic pad's cone ``|T| <= S + mu N``, the cone as the rows a cone-refined QP takes
(:mod:`spidersym.backends.cone`). Frames are contact frames ``R_world_contact`` (columns ``t1, t2, n``, world).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..defaults import TIE
from ..errors import ValidationError
from .pad import DirectionalPad, Pad, approach_factor
from .program import FACETS, OUTER_FACETS, facet_directions

__all__ = ["PadRows", "CONES", "CUT_TOL"]

#: The ways an isotropic pad's cone is written: exactly (outer facets refined by cuts) or as a fixed inscribed pyramid.
CONES = ("exact", "pyramid")
#: A foot exceeds its exact cone where ``|T| - (S s + mu N)`` is above this, relative to ``max(|T|, W)`` (forces in
#: units of the weight W): the load factor is then exact to about this, relative.
CUT_TOL = 1e-10

Array = NDArray[np.float64]


@dataclass(frozen=True)
class PadRows:
    """The pads of ``g`` stance feet over ``m`` poses (build with :meth:`of`).

    Attributes:
        iso: (g,) whether each foot's pad is isotropic (else directional).
        frames: (m, g, 3, 3) contact frames; caps: (m, g, 4) per foot ``(pull_off, shear, friction, -)`` [N] of an
            isotropic pad or ``(f_max, tan alpha, friction, lateral_friction)`` of a directional one.
        distal: (m, g, 3) each directional foot's distal direction (world, in the surface; zero rows elsewhere).
        cone: ``"exact"`` or ``"pyramid"``; facets: the pyramid's facets.
    """

    iso: NDArray[np.bool_]
    frames: Array
    caps: Array
    distal: Array
    cone: str
    facets: int

    @classmethod
    def of(cls, pads: list, frames: Array, beta: Array | None, distal: Array | None, cone: str = "exact",
           facets: int = FACETS) -> PadRows:
        """The rows of ``pads`` (one per stance foot) in ``frames (m, g, 3, 3)``, at approach angles ``beta (m, g)``
        [rad] (only where a pad scales with it), with ``distal (m, g, 3)`` the legs' own distal directions (world;
        used by directional pads without a fixed direction)."""
        m, g = frames.shape[:2]
        iso = np.array([isinstance(p, Pad) for p in pads], dtype=bool)
        caps = np.zeros((m, g, 4))
        dist = np.zeros((m, g, 3))
        n = frames[..., 2]
        for i, p in enumerate(pads):
            if isinstance(p, Pad):
                k = approach_factor(beta[:, i]) if p.approach_factor and beta is not None else 1.0
                caps[:, i, 0], caps[:, i, 1], caps[:, i, 2] = p.pull_off * k, p.shear * k, p.friction
                continue
            assert isinstance(p, DirectionalPad)
            caps[:, i] = (p.f_max, math.tan(p.alpha), p.friction, p.lateral_friction)
            d = distal[:, i] if p.direction is None else np.broadcast_to(np.asarray(p.direction), (m, 3))
            d = d - np.einsum("mj,mj->m", d, n[:, i])[:, None] * n[:, i]
            norm = np.linalg.norm(d, axis=1)
            if (norm <= 1e-9).any():
                what = f"its direction {p.direction}" if p.direction is not None else "its leg's hip-to-foot direction"
                raise ValidationError(f"stance foot {i}'s directional pad has no distal direction on its surface: {what} "
                                      "is along the surface's normal; give DirectionalPad(direction=...) a direction "
                                      "across the normal")
            dist[:, i] = d / norm[:, None]
        return cls(iso, frames, caps, dist, cone, int(facets))

    @property
    def n_feet(self) -> int:
        """g."""
        return len(self.iso)

    def rows(self, W: float) -> tuple[Array, Array]:
        """The pads' rows ``C (m, r, 3 g + 1)`` and ``b (m, r)`` (unnormalised; for ``cone="exact"`` an isotropic
        foot's facets are the outer polygon that cuts refine); computed once per weight (a stance prepared once is
        solved pose after pose)."""
        cache = self.__dict__.setdefault("_cache", {})
        if ("rows", W) not in cache:
            cache["rows", W] = self._rows(W)
        return cache["rows", W]

    def _rows(self, W: float) -> tuple[Array, Array]:
        m, g = self.frames.shape[:2]
        nv = 3 * g + 1
        K = self.facets if self.cone == "pyramid" else OUTER_FACETS
        scale = math.cos(math.pi / K) if self.cone == "pyramid" else 1.0
        u = facet_directions(K)
        blocks = []
        for i in range(g):
            t1, t2, n = self.frames[:, i, :, 0], self.frames[:, i, :, 1], self.frames[:, i, :, 2]
            if self.iso[i]:
                P, S, mu = self.caps[:, i, 0], self.caps[:, i, 1], self.caps[:, i, 2]
                C = np.zeros((m, K + 1, nv))
                C[:, 0, 3 * i:3 * i + 3], C[:, 0, -1] = n, P / W  # N + s P >= 0
                C[:, 1:, 3 * i:3 * i + 3] = (scale * mu[:, None, None] * n[:, None, :] - u[None, :, :1] * t1[:, None, :]
                                             - u[None, :, 1:] * t2[:, None, :])
                C[:, 1:, -1] = (scale * S / W)[:, None]  # scale (mu N + s S) - u . T >= 0
            else:
                F, ta, mu, mue = (self.caps[:, i, c] for c in range(4))
                d = self.distal[:, i]
                e = np.cross(n, d)
                adh = n + ta[:, None] * d  # N + tan(alpha) T_d
                C = np.zeros((m, 5, nv))
                C[:, 0, 3 * i:3 * i + 3] = adh
                C[:, 1, 3 * i:3 * i + 3], C[:, 1, -1] = -d, F / W  # T_d <= s f_max
                C[:, 2, 3 * i:3 * i + 3] = d + mu[:, None] * n  # -T_d <= mu N
                C[:, 3, 3 * i:3 * i + 3] = mue[:, None] * adh - e  # |T_e| <= mu_e (N + tan(alpha) T_d)
                C[:, 4, 3 * i:3 * i + 3] = mue[:, None] * adh + e
            blocks.append(C)
        C = np.concatenate(blocks, axis=1)
        return C, np.zeros((m, C.shape[1]))

    def gauges(self, f: Array, tol: Array) -> Array:
        """The utilisation ``(m, g)`` of each foot's force ``f (m, g, 3)`` [N, world] in its pad's set (the exact set;
        the inscribed pyramid for ``cone="pyramid"``); a cone or zero capacity exceeded by no more than ``tol (m,)``
        [N] (a solver's rounding) counts as met, more than it as infinite."""
        n, t1, t2 = self.frames[..., 2], self.frames[..., 0], self.frames[..., 1]
        N = np.einsum("mij,mij->mi", f, n)
        c = self.caps
        tol = tol[:, None]
        with np.errstate(divide="ignore", invalid="ignore"):
            a = np.where(N < 0, np.where(c[..., 0] > 0, -N / c[..., 0], np.where(N < -tol, np.inf, 0.0)), 0.0)
            T1, T2 = np.einsum("mij,mij->mi", f, t1), np.einsum("mij,mij->mi", f, t2)
            if self.cone == "pyramid":
                u = facet_directions(self.facets)
                cK = math.cos(math.pi / self.facets)
                excess = (T1[..., None] * u[:, 0] + T2[..., None] * u[:, 1]).max(axis=-1) - cK * c[..., 2] * N
                S = cK * c[..., 1]
            else:
                excess, S = np.hypot(T1, T2) - c[..., 2] * N, c[..., 1]
            iso = np.maximum(a, np.where(excess > 0, np.where(S > 0, excess / S, np.where(excess > tol, np.inf, 0.0)), 0.0))
            if self.iso.all():
                return iso
            d = self.distal
            Td = np.einsum("mij,mij->mi", f, d)
            Te = np.einsum("mij,mij->mi", f, np.cross(n, d))
            adh = N + c[..., 1] * Td
            cones = np.minimum(np.minimum(adh, Td + c[..., 2] * N), c[..., 3] * adh - np.abs(Te))
            shear = np.where(Td > 0, np.where(c[..., 0] > 0, Td / c[..., 0], np.where(Td > tol, np.inf, 0.0)), 0.0)
            directional = np.where(cones < -tol, np.inf, shear)
        return np.where(self.iso, iso, directional)

    def limit_name(self, j: int, i: int, f: Array, s: float, tol: float) -> str:
        """Which limit binds foot ``i`` of pose ``j`` at utilisation ``s`` (force ``f (3,)`` [N]): ``"pull_off"`` where
        ``-N / pull_off`` attains it (within :data:`~spidersym.defaults.TIE`), else ``"shear"`` (the pad's shear
        capacity carries most of the tangential force; a directional pad's only capacity) or ``"friction"``."""
        if not self.iso[i]:
            return self._directional_limit(j, i, f, tol)
        P, S, mu = self.caps[j, i, :3]
        N = float(f @ self.frames[j, i, :, 2])
        pull = -N / P if P > 0 and N < 0 else (math.inf if N < -tol else 0.0)
        if pull >= s * (1.0 - TIE):
            return "pull_off"
        if not math.isfinite(s):  # (beyond a zero shear capacity: what holds it there is friction alone)
            return "friction"
        return "shear" if s * S >= mu * max(N, 0.0) else "friction"

    def _directional_limit(self, j: int, i: int, f: Array, tol: float) -> str:
        """A directional pad's binding limit: its distal shear (``"shear"``, its one capacity) or, where the force is
        outside its cone at any scale, the row it breaks most: ``"adhesion"`` (``N + tan(alpha) T_d >= 0``),
        ``"friction"`` (against the grain) or ``"lateral_friction"``."""
        fr, (_, ta, mu, mue) = self.frames[j, i], self.caps[j, i]
        d = self.distal[j, i]
        N, Td, Te = float(f @ fr[:, 2]), float(f @ d), float(f @ np.cross(fr[:, 2], d))
        rows = {"adhesion": N + ta * Td, "friction": Td + mu * N, "lateral_friction": mue * (N + ta * Td) - abs(Te)}
        worst = min(rows, key=rows.get)
        return worst if rows[worst] < -tol else "shear"

    def cones(self, W: float) -> Array:
        """Each isotropic foot's exact cone ``|T| <= S s + mu N`` as rows ``(a1, a2, c)`` of the program (``x = (phi,
        s)``: ``|(a1 . x, a2 . x)| <= c . x``), ``(m, g_iso, 3, 3 g + 1)``; none for ``cone="pyramid"`` (once per
        weight)."""
        cache = self.__dict__.setdefault("_cache", {})
        if ("cones", W) in cache:
            return cache["cones", W]
        m, g = self.frames.shape[:2]
        feet = np.flatnonzero(self.iso) if self.cone == "exact" else np.zeros(0, dtype=np.intp)
        out = np.zeros((m, len(feet), 3, 3 * g + 1))
        for c, i in enumerate(feet.tolist()):
            out[:, c, 0, 3 * i:3 * i + 3] = self.frames[:, i, :, 0]
            out[:, c, 1, 3 * i:3 * i + 3] = self.frames[:, i, :, 1]
            out[:, c, 2, 3 * i:3 * i + 3] = self.caps[:, i, 2, None] * self.frames[:, i, :, 2]
            out[:, c, 2, -1] = self.caps[:, i, 1] / W
        cache["cones", W] = out
        return out

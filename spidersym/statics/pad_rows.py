"""The stance feet's pads over ``m`` poses, as rows of the statics program, as gauges, and as cuts of an exact cone.

One place writes each pad kind's set (:mod:`.pad`) three ways: its rows in the program (:mod:`.program`, ``x = (phi,
s)``, forces in units of the weight ``W``), the exact gauge of a force (the utilisation reported), and, for an
isotropic pad's cone ``|T| <= S + mu N``, the cone as the rows a cone-refined QP takes
(:mod:`spidersym.backends.cone`). Frames are contact frames ``R_world_contact`` (columns ``t1, t2, n``, world).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cache

import numpy as np
from numpy.typing import NDArray

from ..defaults import TIE
from ..errors import ValidationError
from .pad import DirectionalPad, Pad, approach_factor
from .program import FACETS, OUTER_FACETS, facet_directions

__all__ = ["PadRows", "CONES", "CUT_TOL", "LIMIT_NAMES"]

#: The ways an isotropic pad's cone is written: exactly (outer facets refined by cuts) or as a fixed inscribed pyramid.
CONES = ("exact", "pyramid")
#: A foot exceeds its exact cone where ``|T| - (S s + mu N)`` is above this, relative to ``max(|T|, W)`` (forces in
#: units of the weight W): the load factor is then exact to about this, relative.
CUT_TOL = 1e-10

#: The pads' limits a binding names (:meth:`PadRows.limit_codes` indexes them).
LIMIT_NAMES = ("pull_off", "shear", "friction", "adhesion", "lateral_friction")
_PULL_OFF, _SHEAR, _FRICTION, _ADHESION, _LATERAL = range(5)

Array = NDArray[np.float64]


@dataclass(frozen=True)
class _PadLayout:
    """Where the pads' rows of ``g`` feet sit in the flat ``(rows, 3 g + 1)`` block: the isotropic feet's ``(K + 1,
    3)`` force entries and ``K + 1`` capacity entries each, the directional feet's ``(5, 3)`` and their one capacity."""

    n_rows: int
    iso: NDArray[np.intp]
    iso_force: NDArray[np.intp]
    iso_s: NDArray[np.intp]
    directional: NDArray[np.intp]
    dir_force: NDArray[np.intp]
    dir_s: NDArray[np.intp]


@cache
def _pad_layout(iso: tuple[bool, ...], K: int) -> _PadLayout:
    g, nv = len(iso), 3 * len(iso) + 1
    mask = np.array(iso, dtype=bool)
    sizes = np.where(mask, K + 1, 5)
    start = np.concatenate([[0], np.cumsum(sizes)[:-1]])
    cols = 3 * np.arange(g)[:, None] + np.arange(3)
    feet_i, feet_d = np.flatnonzero(mask), np.flatnonzero(~mask)
    rows_i, rows_d = start[feet_i, None] + np.arange(K + 1), start[feet_d, None] + np.arange(5)
    return _PadLayout(int(sizes.sum()), feet_i, (rows_i[..., None] * nv + cols[feet_i, None, :]).reshape(-1),
                      (rows_i * nv + nv - 1).reshape(-1), feet_d,
                      (rows_d[..., None] * nv + cols[feet_d, None, :]).reshape(-1), rows_d[:, 1] * nv + nv - 1)


def _ratio(v: Array, cap: Array, tol: Array) -> Array:
    """``v / cap`` of ``v >= 0`` where the capacity ``cap`` is positive; where it is zero, ``inf`` where ``v`` exceeds
    the rounding ``tol``, else 0."""
    return np.divide(v, cap, out=np.where(v > tol, np.inf, 0.0), where=cap > 0)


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
        caps = np.empty((m, g, 4))
        caps[:] = [(p.pull_off, p.shear, p.friction, 0.0) if isinstance(p, Pad) else
                   (p.f_max, math.tan(p.alpha), p.friction, p.lateral_friction) for p in pads]
        dist = np.zeros((m, g, 3))
        n = frames[..., 2]
        for i, p in enumerate(pads):
            if isinstance(p, Pad):
                if p.approach_factor and beta is not None:
                    caps[:, i, :2] *= approach_factor(beta[:, i])[:, None]
                continue
            assert isinstance(p, DirectionalPad)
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

    @property
    def n_rows(self) -> int:
        """The program rows of these pads: an isotropic pad's facets and its pull-off row, a directional pad's five."""
        return _pad_layout(tuple(self.iso.tolist()), self.facets if self.cone == "pyramid" else OUTER_FACETS).n_rows

    def rows(self, W: float) -> tuple[Array, Array]:
        """The pads' rows ``C (m, r, 3 g + 1)`` and ``b (m, r)`` (unnormalised; for ``cone="exact"`` an isotropic
        foot's facets are the outer polygon that cuts refine); computed once per weight (a stance prepared once is
        solved pose after pose)."""
        cache = self.__dict__.setdefault("_cache", {})
        if ("rows", W) not in cache:
            cache["rows", W] = self._rows(W)
        return cache["rows", W]

    @property
    def uniform(self) -> bool:
        """Whether every pose has the same pads (frames, capacities, distal directions): a support phase on a plane."""
        cache = self.__dict__.setdefault("_cache", {})
        if "uniform" not in cache:
            cache["uniform"] = all(bool((a == a[:1]).all()) for a in (self.frames, self.caps, self.distal))
        return cache["uniform"]

    def first_rows(self, W: float) -> tuple[Array, Array]:
        """The first pose's rows ``(1, r, 3 g + 1)``, ``(1, r)``, each divided by its length (a zero row kept): the
        rows of every pose where they are :attr:`uniform`."""
        cache = self.__dict__.setdefault("_cache", {})
        if ("first", W) not in cache:
            one = PadRows(self.iso, self.frames[:1], self.caps[:1], self.distal[:1], self.cone, self.facets)
            C, b = (x.copy() for x in one._rows(W))
            norms = np.sqrt(np.einsum("mij,mij->mi", C, C))
            norms[norms == 0] = 1.0
            cache["first", W] = C / norms[..., None], b / norms
        return cache["first", W]

    def _rows(self, W: float) -> tuple[Array, Array]:
        m, g = self.frames.shape[:2]
        K = self.facets if self.cone == "pyramid" else OUTER_FACETS
        scale = math.cos(math.pi / K) if self.cone == "pyramid" else 1.0
        lay = _pad_layout(tuple(self.iso.tolist()), K)
        C = np.zeros((m, lay.n_rows * (3 * g + 1)))
        iso = lay.iso
        if len(iso):  # N + s P >= 0; scale (mu N + s S) - u . T >= 0 along K directions u
            fr = self.frames[:, iso]
            t1, t2, n = fr[..., 0], fr[..., 1], fr[..., 2]
            P, S, mu = (self.caps[:, iso, c] for c in range(3))
            u = facet_directions(K)
            block = np.empty((m, len(iso), K + 1, 3))
            block[:, :, 0] = n
            block[:, :, 1:] = (scale * mu[..., None, None] * n[:, :, None, :] - u[:, :1] * t1[:, :, None, :]
                               - u[:, 1:] * t2[:, :, None, :])
            C[:, lay.iso_force] = block.reshape(m, -1)
            s_col = np.empty((m, len(iso), K + 1))
            s_col[:, :, 0] = P / W
            s_col[:, :, 1:] = (scale * S / W)[..., None]
            C[:, lay.iso_s] = s_col.reshape(m, -1)
        D = lay.directional
        if len(D):  # N + tan(alpha) T_d >= 0; T_d <= s f_max; -T_d <= mu N; |T_e| <= mu_e (N + tan(alpha) T_d)
            n, d = self.frames[:, D][..., 2], self.distal[:, D]
            F, ta, mu, mue = (self.caps[:, D, c, None] for c in range(4))
            e = np.cross(n, d)
            adh = n + ta * d
            block = np.stack([adh, -d, d + mu * n, mue * adh - e, mue * adh + e], axis=2)  # (m, g_dir, 5, 3)
            C[:, lay.dir_force] = block.reshape(m, -1)
            C[:, lay.dir_s] = F[..., 0] / W
        return C.reshape(m, lay.n_rows, 3 * g + 1), np.zeros((m, lay.n_rows))

    def gauges(self, f: Array, tol: Array) -> Array:
        """The utilisation ``(m, g)`` of each foot's force ``f (m, g, 3)`` [N, world] in its pad's set (the exact set;
        the inscribed pyramid for ``cone="pyramid"``); a cone or zero capacity exceeded by no more than ``tol (m,)``
        [N] (a solver's rounding) counts as met, more than it as infinite."""
        T1, T2, N = np.einsum("mgi,mgij->jmg", f, self.frames)  # (each foot's force in its contact frame)
        c = self.caps
        tol = tol[:, None]
        a = _ratio(np.maximum(-N, 0.0), c[..., 0], tol)
        if self.cone == "pyramid":
            u = facet_directions(self.facets)
            cK = math.cos(math.pi / self.facets)
            excess = (T1[..., None] * u[:, 0] + T2[..., None] * u[:, 1]).max(axis=-1) - cK * c[..., 2] * N
            S = cK * c[..., 1]
        else:
            excess, S = np.hypot(T1, T2) - c[..., 2] * N, c[..., 1]
        iso = np.maximum(a, _ratio(np.maximum(excess, 0.0), S, tol))
        if self.all_iso:
            return iso
        with np.errstate(invalid="ignore"):
            d = self.distal
            Td = np.einsum("mij,mij->mi", f, d)
            Te = np.einsum("mij,mij->mi", f, np.cross(self.frames[..., 2], d))
            adh = N + c[..., 1] * Td
            cones = np.minimum(np.minimum(adh, Td + c[..., 2] * N), c[..., 3] * adh - np.abs(Te))
            directional = np.where(cones < -tol, np.inf, _ratio(np.maximum(Td, 0.0), c[..., 0], tol))
        return np.where(self.iso, iso, directional)

    @property
    def all_iso(self) -> bool:
        """Whether every foot's pad is isotropic."""
        return bool(self.iso.all())

    def limit_codes(self, j: NDArray[np.intp], i: NDArray[np.intp], f: Array, s: Array, tol: Array) -> NDArray[np.intp]:
        """Which limit binds foot ``i[k]`` of pose ``j[k]`` at utilisation ``s[k]`` (force ``f (k, 3)`` [N], rounding
        ``tol (k,)`` [N]), as indices into :data:`LIMIT_NAMES`: ``"pull_off"`` where ``-N / pull_off`` attains it
        (within :data:`~spidersym.defaults.TIE`), else ``"shear"`` (the pad's shear capacity carries most of the
        tangential force) or ``"friction"`` (friction carries most; beyond a zero shear capacity, friction alone). A
        directional pad: ``"shear"`` (its one capacity) or, where the force is outside its cone at any scale, the row
        it breaks most: ``"adhesion"`` (``N + tan(alpha) T_d >= 0``), ``"friction"`` (against the grain) or
        ``"lateral_friction"``."""
        fr, caps = self.frames[j, i], self.caps[j, i]
        N = np.einsum("ki,ki->k", f, fr[..., 2])
        P, S, mu = caps[:, 0], caps[:, 1], caps[:, 2]
        pull = _ratio(np.maximum(-N, 0.0), P, tol)
        finite = np.isfinite(s)  # (beyond a zero shear capacity: what holds it there is friction alone)
        side = np.where(finite & (np.where(finite, s, 0.0) * S >= mu * np.maximum(N, 0.0)), _SHEAR, _FRICTION)
        code = np.where(pull >= s * (1.0 - TIE), _PULL_OFF, side)
        if self.all_iso:
            return code
        d = self.distal[j, i]
        Td, Te = np.einsum("ki,ki->k", f, d), np.einsum("ki,ki->k", f, np.cross(fr[..., 2], d))
        rows = np.stack([N + caps[:, 1] * Td, Td + mu * N, caps[:, 3] * (N + caps[:, 1] * Td) - np.abs(Te)])
        worst = np.argmin(rows, axis=0)  # (the first of equal minima: adhesion, friction, lateral friction)
        broken = np.take_along_axis(rows, worst[None], axis=0)[0] < -tol
        directional = np.where(broken, np.array([_ADHESION, _FRICTION, _LATERAL])[worst], _SHEAR)
        return np.where(self.iso[i], code, directional)

    def cones(self, W: float) -> Array:
        """Each isotropic foot's exact cone ``|T| <= S s + mu N`` as rows ``(a1, a2, c)`` of the program (``x = (phi,
        s)``: ``|(a1 . x, a2 . x)| <= c . x``), ``(m, g_iso, 3, 3 g + 1)``; none for ``cone="pyramid"`` (once per
        weight)."""
        cache = self.__dict__.setdefault("_cache", {})
        if ("cones", W) in cache:
            return cache["cones", W]
        m, g = self.frames.shape[:2]
        feet = np.flatnonzero(self.iso) if self.cone == "exact" else np.zeros(0, dtype=np.intp)
        nv = 3 * g + 1
        out = np.zeros((m, len(feet), 3, nv))
        if len(feet):
            fr = self.frames[:, feet]  # (m, k, 3, 3): columns t1, t2, n
            cols = 3 * feet[:, None] + np.arange(3)  # (k, 3)
            vals = np.empty((m, len(feet), 3, 3))  # (cone row a1, a2, c; column)
            vals[:, :, 0], vals[:, :, 1] = fr[..., 0], fr[..., 1]
            vals[:, :, 2] = self.caps[:, feet, 2, None] * fr[..., 2]
            at = (np.arange(len(feet))[:, None, None] * 3 + np.arange(3)[:, None]) * nv + cols[:, None, :]
            flat = out.reshape(m, -1)
            flat[:, at.reshape(-1)] = vals.reshape(m, -1)
            out[:, :, 2, -1] = self.caps[:, feet, 1] / W
        cache["cones", W] = out
        return out

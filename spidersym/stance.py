"""The contact situation as one value: which feet are down, where, on what surface, on which IK candidate.

A :class:`Stance` holds, per stance foot, its contact point and outward normal (world frame), the surface id
it stands on and the contact-IK candidate its leg keeps (``4 * pitch + branch``, see
:mod:`spidersym.kinematics.contact`). It knows legs by index or name and is bound to a model
(:meth:`Stance.bind`) by the solvers, which resolve the names once. ``Stance.on(surface, feet)`` builds the
usual case; stances on different surfaces combine with ``+``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._validate import finite, vector
from .backends.base import ModelLike
from .errors import ContactError, ValidationError
from .kinematics.ik import Branch, Pitch
from .surfaces import Surface, contact_rotation

__all__ = ["Stance", "BoundStance", "CONTACT_TOL", "as_stance"]

#: Largest distance of a contact point from its surface [m].
CONTACT_TOL = 1e-6


def _frozen(a: NDArray) -> NDArray:
    a.setflags(write=False)
    return a


@dataclass(frozen=True)
class Stance:
    """Stance feet: ``legs`` (index or name), ``points (g, 3)`` [m] and ``normals (g, 3)`` in the world frame,
    ``candidates (g,)`` contact-IK candidates, ``surfaces (g,)`` surface ids (for outputs; 0 by default), and
    ``substrates`` the surfaces themselves where known (:meth:`on` records its surface: the solvers then keep the
    body and the legs on their free side).

    Build it with :meth:`on` (feet on one surface) or :meth:`of` (explicit normals); combine stances on several
    surfaces with ``+``.
    """

    legs: tuple[int | str, ...]
    points: NDArray[np.float64]
    normals: NDArray[np.float64]
    candidates: tuple[int, ...] = ()
    surfaces: tuple[int, ...] = ()
    substrates: tuple[Surface, ...] = ()
    _validated: bool = field(default=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if self._validated:
            return
        g = len(self.legs)
        legs = tuple(leg.upper() if isinstance(leg, str) else _leg_int(leg) for leg in self.legs)
        points = finite(_shaped(self.points, "points", g), "stance points")
        normals = finite(_shaped(self.normals, "normals", g), "stance normals")
        norms = np.linalg.norm(normals, axis=1)
        bad = np.flatnonzero(np.abs(norms - 1.0) > 1e-6)
        if len(bad):
            raise ValidationError(f"the normal of stance leg {legs[bad[0]]} must be a unit vector, got norm {norms[bad[0]]:.6g}")
        cands = tuple(int(c) for c in (self.candidates or (0,) * g))
        if len(cands) != g or any(not 0 <= c < 8 for c in cands):
            raise ValidationError(f"candidates must be {g} integers in 0..7 (4 * pitch + branch), got {self.candidates!r}")
        surf = tuple(int(s) for s in (self.surfaces or (0,) * g))
        if len(surf) != g:
            raise ValidationError(f"surfaces must be {g} surface ids, got {self.surfaces!r}")
        object.__setattr__(self, "legs", legs)
        object.__setattr__(self, "points", _frozen(points.copy()))
        object.__setattr__(self, "normals", _frozen(normals / norms[:, None]))
        object.__setattr__(self, "candidates", cands)
        object.__setattr__(self, "surfaces", surf)
        subs = tuple(self.substrates)
        if not all(isinstance(x, Surface) for x in subs):
            raise ValidationError("substrates must be spidersym surfaces (Plane, Cylinder, Terrain)")
        object.__setattr__(self, "substrates", tuple(dict.fromkeys(subs)))

    @classmethod
    def on(cls, surface: Surface, feet: Mapping, *, surface_id: int = 0, tol: float = CONTACT_TOL,
           candidates: Mapping | None = None) -> Stance:
        """Feet ``leg -> point`` [m] on one surface: each point must lie on it (within ``tol``) and takes the
        surface's normal there.

        Raises:
            ContactError: a point off the surface.
        """
        if not isinstance(surface, Surface):
            raise ValidationError(f"surface must be a spidersym surface (Plane, ...), got {type(surface).__name__}")
        legs, points = _feet(feet)
        off = np.atleast_1d(surface.signed_distance(points)) if len(legs) else np.zeros(0)
        for leg, p, d in zip(legs, points, off):
            if abs(d) > tol:
                raise ContactError(f"contact point of {leg} {np.round(p, 9).tolist()} is {d:.3g} m off its surface (tolerance {tol:g} m)")
        normals = surface.normal_at(points) if len(legs) else np.zeros((0, 3))
        cands = _candidates(legs, candidates)
        return cls(legs, points, normals, cands, (surface_id,) * len(legs), (surface,))

    @classmethod
    def of(cls, feet: Mapping, normals: Mapping | ArrayLike, *, candidates: Mapping | None = None) -> Stance:
        """Feet ``leg -> point`` [m] with their outward unit normals (``leg -> normal``, or one for all)."""
        legs, points = _feet(feet)
        if isinstance(normals, Mapping):
            by = {(k.upper() if isinstance(k, str) else k): v for k, v in normals.items()}
            missing = [leg for leg in legs if leg not in by]
            if missing:
                raise ValidationError(f"normals name no normal for stance leg(s) {missing}: give one per foot, or one for all")
            n = np.array([vector(by[leg], f"normals[{leg}]", 3) for leg in legs]).reshape(len(legs), 3)
        else:
            n = np.broadcast_to(vector(normals, "normals", 3), (len(legs), 3))
        return cls(legs, points, n, _candidates(legs, candidates))

    def __add__(self, other: Stance) -> Stance:
        if not isinstance(other, Stance):
            return NotImplemented
        return Stance(
            self.legs + other.legs, np.vstack([self.points, other.points]), np.vstack([self.normals, other.normals]),
            self.candidates + other.candidates, self.surfaces + other.surfaces, self.substrates + other.substrates,
        )

    def __len__(self) -> int:
        return len(self.legs)

    def with_candidates(self, candidates: Sequence[int]) -> Stance:
        """The same feet on other contact-IK candidates."""
        return Stance(self.legs, self.points, self.normals, tuple(candidates), self.surfaces, self.substrates)

    @cached_property
    def frames(self) -> NDArray[np.float64]:
        """``R_world_contact (g, 3, 3)``: each foot's contact frame (z the normal, x uphill)."""
        return _frozen(contact_rotation(self.normals)) if len(self.legs) else np.zeros((0, 3, 3))

    def bind(self, model: ModelLike) -> BoundStance:
        """This stance with its legs resolved for ``model`` (sorted by index; a leg named twice is an error)."""
        idx = [model.leg_index(leg) for leg in self.legs]
        if len(set(idx)) != len(idx):
            raise ValidationError(f"the stance names a leg twice (by index and by name): {list(self.legs)}")
        order = np.argsort(idx, kind="stable")
        legs = np.array(idx, dtype=np.intc)[order]
        return BoundStance(
            self, _frozen(legs), _frozen(self.points[order].copy()), _frozen(self.normals[order].copy()),
            _frozen(np.array(self.candidates, dtype=np.intc)[order]), tuple(np.array(self.surfaces, dtype=int)[order].tolist()),
        )


@dataclass(frozen=True)
class BoundStance:
    """A :class:`Stance` for one model: ``legs (g,)`` indices sorted, with their ``points``, ``normals``,
    ``candidates`` and ``surfaces`` in that order (read-only arrays)."""

    stance: Stance
    legs: NDArray[np.intc]
    points: NDArray[np.float64]
    normals: NDArray[np.float64]
    candidates: NDArray[np.intc]
    surfaces: tuple[int, ...]

    def __len__(self) -> int:
        return len(self.legs)

    @cached_property
    def index(self) -> tuple[int, ...]:
        """The legs as a tuple of ints."""
        return tuple(self.legs.tolist())

    @cached_property
    def rows(self) -> NDArray[np.intp]:
        """The legs as NumPy's index type (rows of an ``(n_legs, ...)`` array; ``legs`` is the C's ``int``)."""
        return _frozen(self.legs.astype(np.intp))

    def with_candidates(self, candidates: ArrayLike) -> BoundStance:
        """The same feet on other candidates (in ``legs`` order)."""
        cands = _frozen(np.array(candidates, dtype=np.intc).reshape(len(self.legs)))
        return BoundStance(self.stance, self.legs, self.points, self.normals, cands, self.surfaces)

    def candidate(self, i: int) -> tuple[Pitch, Branch]:
        """The pitch and branch of stance leg ``i`` (in ``legs`` order)."""
        c = int(self.candidates[i])
        return Pitch(c // 4), Branch(c % 4)


def _leg_int(leg) -> int:
    if isinstance(leg, bool) or not isinstance(leg, (int, np.integer)):
        raise ValidationError(f"a stance leg is an index or a name, got {leg!r}")
    return int(leg)


def _shaped(value: ArrayLike, name: str, g: int) -> NDArray[np.float64]:
    arr = np.asarray(value, dtype=np.float64)
    if arr.shape != (g, 3) and not (g == 0 and arr.size == 0):
        raise ValidationError(f"stance {name} must have shape ({g}, 3), got {arr.shape}")
    return arr.reshape(g, 3)


def _feet(feet: Mapping) -> tuple[tuple, NDArray[np.float64]]:
    if not isinstance(feet, Mapping):
        raise ValidationError(f"feet must map stance legs (index or name) to world points [m], got {type(feet).__name__}")
    legs = tuple(k.upper() if isinstance(k, str) else _leg_int(k) for k in feet)
    points = [vector(p, f"contact point of {k}", 3) for k, p in zip(legs, feet.values())]
    return legs, np.array(points, dtype=np.float64).reshape(len(legs), 3)


def _candidates(legs: tuple, candidates: Mapping | None) -> tuple[int, ...]:
    if candidates is None:
        return (0,) * len(legs)
    by = {(k.upper() if isinstance(k, str) else k): v for k, v in candidates.items()}
    out = []
    for leg in legs:
        c = by.get(leg, 0)
        if isinstance(c, bool) or not isinstance(c, (int, np.integer)):
            raise ValidationError(f"the candidate of {leg} must be an integer in 0..7 (4 * pitch + branch), got {c!r}")
        out.append(int(c))
    return tuple(out)


def as_stance(stance: Stance | Mapping, substrate: Surface | None) -> Stance:
    """A :class:`Stance`, or the older call form: a mapping leg -> contact point with ``substrate=``."""
    if isinstance(stance, Stance):
        if substrate is not None:
            raise ValidationError("give substrate= only with a mapping of contact points, not with a Stance")
        return stance
    if isinstance(stance, Mapping):
        if substrate is None:
            raise ValidationError("contact points given as a mapping need substrate= (the surface they are on)")
        return Stance.on(substrate, stance)
    raise ValidationError(f"stance must be a spidersym.stance.Stance or a mapping leg -> point, got {type(stance).__name__}")

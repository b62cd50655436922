"""What a run asks of the statics, as one value: the limits that count, the cone, the distribution."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

from ..errors import ValidationError
from .forces import DISTRIBUTIONS, LIMITS, ContactForceSolver
from .pad import AnyPad
from .pad_rows import CONES
from .program import FACETS

__all__ = ["StaticsOptions"]


@dataclass(frozen=True)
class StaticsOptions:
    """The statics' settings of a run (:class:`~spidersym.statics.ContactForceSolver`'s, but for the pads).

    Attributes:
        limits: the limits that count: ``("pads", "motors")`` (the default), ``("pads",)`` or ``("motors",)``.
        cone: ``"exact"`` (the default) or ``"pyramid"`` (inscribed, ``facets`` facets).
        distribution: the distribution a run reports first, ``"minimax"`` (force control, the default) or
            ``"passive"`` (stiff position-controlled joints); a gait reports the other's load factor beside it.
        facets: the pyramid's facets.
        other: whether a gait also reports the figures beside its first distribution's dynamic ones: the other
            distribution's load factor and the static one of gravity alone (a probe walk skips both).
    """

    limits: tuple[str, ...] = LIMITS
    cone: str = "exact"
    distribution: str = "minimax"
    facets: int = FACETS
    other: bool = True

    def __post_init__(self) -> None:
        lim = (self.limits,) if isinstance(self.limits, str) else tuple(self.limits)
        if not lim or any(v not in LIMITS for v in lim) or len(set(lim)) != len(lim):
            raise ValidationError(f"limits must name some of {', '.join(map(repr, LIMITS))} once each, got {self.limits!r}")
        object.__setattr__(self, "limits", tuple(v for v in LIMITS if v in lim))
        if self.cone not in CONES:
            raise ValidationError(f"cone must be one of {', '.join(map(repr, CONES))}, got {self.cone!r}")
        if self.distribution not in DISTRIBUTIONS:
            raise ValidationError(f"distribution must be one of {', '.join(map(repr, DISTRIBUTIONS))}, got {self.distribution!r}")

    def solver(self, model, pad: AnyPad | Mapping | None, backend=None, distribution: str | None = None) -> ContactForceSolver:
        """A solver of these settings (``distribution`` overriding this value's) for ``model`` and ``pad``."""
        return ContactForceSolver(model, pad=pad, limits=self.limits, cone=self.cone, facets=self.facets,
                                  distribution=distribution or self.distribution, backend=backend)

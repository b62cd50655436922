"""Adhesion of the feet (paper section II; Kesel, Martin & Seidl 2003; Gao et al. 2005).

One foot's largest adhesive force is ``SF · m · g / 8`` (SF = 160: E. arcuata holds 160 times its
weight), scaled by the approach angle: peak at 30° (Gao's peel angle), falling off outside the 25–35°
window and near zero past 70°. The margin compares what the feet in contact can hold with what
gravity demands on the slope.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._validate import scalar
from ..errors import ValidationError

__all__ = ["GRAVITY", "SAFETY_FACTOR", "AdhesionModel", "E_ARCUATA"]

#: Gravity in the world frame [m/s^2].
GRAVITY = np.array([0.0, 0.0, -9.81])
#: E. arcuata's adhesion over its weight.
SAFETY_FACTOR = 160.0


@dataclass(frozen=True)
class _Arcuata:
    force_per_setule: float = 38.12e-9  # N
    setules: int = 624_000
    total_force: float = 2.38e-2  # N
    body_mass: float = 15.1e-6  # kg

    @property
    def safety_factor(self) -> float:
        """Adhesion over weight from the measured figures (~160)."""
        return self.total_force / (self.body_mass * 9.81)


#: The measured figures of E. arcuata (Kesel, Martin & Seidl 2003).
E_ARCUATA = _Arcuata()


@dataclass(frozen=True)
class AdhesionModel:
    """Adhesion of one foot as a function of its approach angle.

    ``F(beta) = SF · m · g / 8 · exp(-((beta - beta_peak) / width)^2)``: 1 at 30°, 0.895 at the window's
    edges (25°, 35°), 8e-4 at 70°.

    Attributes:
        mass: the robot's mass [kg].
        safety_factor: SF, adhesion of all eight feet at the peak over the weight.
        beta_peak: the approach angle of the largest adhesion [rad].
        width: the fall-off width [rad].
    """

    mass: float
    safety_factor: float = SAFETY_FACTOR
    beta_peak: float = float(np.radians(30.0))
    width: float = float(np.radians(15.0))

    def __post_init__(self) -> None:
        for name in ("mass", "safety_factor", "width"):
            value = scalar(getattr(self, name), name)
            if value <= 0:
                raise ValidationError(f"{name} must be > 0, got {value}")

    @property
    def foot_peak(self) -> float:
        """One foot's largest adhesion ``SF · m · g / 8`` [N]."""
        return self.safety_factor * self.mass * 9.81 / 8.0

    def foot_force(self, beta: ArrayLike) -> NDArray[np.float64]:
        """Adhesion of a foot at approach angle(s) ``beta`` [rad] -> [N]."""
        b = np.asarray(beta, dtype=np.float64)
        return self.foot_peak * np.exp(-(((b - self.beta_peak) / self.width) ** 2))

    def demand(self, normal: ArrayLike) -> tuple[float, float]:
        """Gravity's pull-off (along the outward normal, >= 0) and shear [N] on a substrate."""
        n = np.asarray(normal, dtype=np.float64)
        weight = self.mass * GRAVITY
        along = float(weight @ n)
        shear = float(np.linalg.norm(weight - along * n))
        return max(along, 0.0), shear

    def margin(self, beta_in_contact: ArrayLike, normal: ArrayLike) -> float:
        """What the feet in contact hold over what gravity demands: ``sum F(beta) / |demand|``.

        The demand is the magnitude of the pull-off and shear together; on a level floor it is 0 and the
        margin is ``inf``.
        """
        pull, shear = self.demand(normal)
        need = float(np.hypot(pull, shear))
        hold = float(np.sum(self.foot_force(beta_in_contact)))
        return float("inf") if need == 0.0 else hold / need

    def margins(self, beta: ArrayLike, in_contact: ArrayLike, normal: ArrayLike) -> NDArray[np.float64]:
        """:meth:`margin` at every tick: approach angles ``beta (T, 8)`` [rad] of the feet, of which those
        where ``in_contact (T, 8)`` hold -> ``(T,)``."""
        pull, shear = self.demand(normal)
        need = float(np.hypot(pull, shear))
        b = np.asarray(beta, dtype=np.float64)
        mask = np.asarray(in_contact, dtype=bool)
        hold = np.where(mask, self.foot_force(np.where(mask, b, self.beta_peak)), 0.0).sum(axis=-1)
        return np.full(hold.shape, np.inf) if need == 0.0 else hold / need

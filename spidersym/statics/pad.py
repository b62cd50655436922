"""A foot's adhesive pad: what force the surface may exert on the foot before the pad lets go.

In the foot's contact frame, with ``N`` the normal component of the surface's force on the foot (positive:
pressing the foot into the surface) and ``T`` its tangential part, the pad holds while

    N >= -pull_off   and   |T| <= shear + friction * N

(an adhesion-shifted Coulomb cone cut at the pull-off limit). Capacities are the pad's, in newtons, independent
of the robot's mass. The *utilisation* of a force is the gauge of this set: the smallest ``s >= 0`` with the
force in ``s x set`` (1: at the limit).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._validate import scalar
from ..defaults import LIFTOFF_BETA, SUPPORT_BETA
from ..errors import ValidationError

__all__ = ["Pad", "approach_factor", "pads_for", "capacities_of", "OPTIMUM_BETA", "DETACH_BETA"]

#: The approach angle of the largest adhesion (Gao's 30°) and the one where it vanishes (detachment, 70°) [rad].
OPTIMUM_BETA = SUPPORT_BETA
DETACH_BETA = LIFTOFF_BETA


def approach_factor(beta: ArrayLike) -> NDArray[np.float64]:
    """The optional capacity factor of an approach angle ``beta`` [rad]: ``cos^2(pi/2 (beta - 30°) / 40°)`` within 40° of
    30° (1 at 30°, 0 at the 70° detachment and at -10°), 0 beyond: after the paper's account of Gao's result (the
    seta slides off below 30°, detaches above it, adhesion peaks at 30°)."""
    x = (np.asarray(beta, dtype=np.float64) - OPTIMUM_BETA) / (DETACH_BETA - OPTIMUM_BETA)
    return np.where(np.abs(x) < 1.0, np.cos(0.5 * np.pi * x) ** 2, 0.0)


@dataclass(frozen=True)
class Pad:
    """A pad's capacities (see the module docstring).

    Attributes:
        pull_off: the largest pull normal to the surface [N], >= 0.
        shear: the tangential force held with no normal load [N], >= 0.
        friction: the Coulomb coefficient adding to ``shear`` per newton pressed in, >= 0.
        approach_factor: scale ``pull_off`` and ``shear`` by :func:`approach_factor` of the foot's approach angle
            (off by default).
    """

    pull_off: float
    shear: float
    friction: float
    approach_factor: bool = False

    def __post_init__(self) -> None:
        for name in ("pull_off", "shear", "friction"):
            value = scalar(getattr(self, name), f"Pad.{name}")
            if value < 0:
                unit = "" if name == "friction" else " N"
                raise ValidationError(f"Pad.{name} must be >= 0{unit} (a capacity of the pad), got {value!r}")
            object.__setattr__(self, name, value)
        if not isinstance(self.approach_factor, bool):
            raise ValidationError(f"Pad.approach_factor must be True or False, got {self.approach_factor!r}")

    @classmethod
    def default(cls) -> Pad:
        """The pad of the default 0.5 kg model: a directional dry adhesive with pull-off 0.2 x its shear, 2 N and
        10 N, and friction 0.3 (the reasoning for these numbers: ``docs/statics.md``)."""
        return cls(pull_off=2.0, shear=10.0, friction=0.3)

    def scaled(self, factor: float) -> Pad:
        """The pad with its capacities (not its friction) times ``factor``."""
        f = scalar(factor, "factor")
        if f < 0:
            raise ValidationError(f"a pad's scale must be >= 0, got {f!r}")
        return Pad(self.pull_off * f, self.shear * f, self.friction, self.approach_factor)

    def capacities(self, beta: ArrayLike | None = None) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """``(pull_off, shear)`` [N] at approach angles ``beta`` [rad] (the factor only where it is on)."""
        k = approach_factor(beta) if self.approach_factor and beta is not None else np.ones(np.shape(beta) if beta is not None else ())
        return self.pull_off * k, self.shear * k

    def utilisation(self, N: ArrayLike, T: ArrayLike, beta: ArrayLike | None = None) -> NDArray[np.float64]:
        """The gauge of the exact pad set for normal forces ``N`` and tangential magnitudes ``|T|`` [N]:
        ``max(0, -N / pull_off, (|T| - friction N) / shear)`` (infinite where a zero capacity is exceeded)."""
        pull, shear = self.capacities(beta)
        N, T = np.asarray(N, dtype=np.float64), np.asarray(T, dtype=np.float64)
        with np.errstate(divide="ignore", invalid="ignore"):
            a = np.where(N < 0, np.where(pull > 0, -N / pull, np.inf), 0.0)
            excess = T - self.friction * N
            b = np.where(excess > 0, np.where(shear > 0, excess / shear, np.inf), 0.0)
        return np.maximum(a, b)


def pads_for(model, legs, pad: Pad | Mapping | None) -> list[Pad]:
    """The pad of each leg of ``legs`` (indices) of ``model``: one pad for all, a mapping leg -> pad, or the default."""
    if pad is None:
        return [Pad.default()] * len(legs)
    if isinstance(pad, Pad):
        return [pad] * len(legs)
    if isinstance(pad, Mapping):
        by = {model.leg_index(k): v for k, v in pad.items()}
        out = [by.get(int(k), Pad.default()) for k in legs]
        for p in out:
            if not isinstance(p, Pad):
                raise ValidationError(f"pads must be spidersym.statics.Pad values, got {type(p).__name__}")
        return out
    raise ValidationError(f"pad must be a Pad, a mapping leg -> Pad, or None, got {type(pad).__name__}")


def capacities_of(pads: list[Pad], beta: ArrayLike | None = None) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Pull-off and shear capacities [N] and friction coefficients of the pads ``(g,)`` at approach angles
    ``beta (..., g)`` [rad] (``None``: no angle, the factor off), each ``(..., g)`` (:meth:`Pad.capacities`)."""
    b = None if beta is None else np.asarray(beta, dtype=np.float64)
    shape = (() if b is None else b.shape[:-1]) + (len(pads),)
    pull, shear = np.empty(shape), np.empty(shape)
    for i, pad in enumerate(pads):
        pull[..., i], shear[..., i] = pad.capacities(None if b is None else b[..., i])
    return pull, shear, np.broadcast_to(np.array([p.friction for p in pads], dtype=np.float64), shape).copy()

"""The body-pose problem: what :func:`~spidersym.optimize.solve_body_pose` is asked, validated once."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from functools import cached_property

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._validate import vector
from ..backends import Backend, backend_for
from ..errors import ValidationError
from ..model import SpiderModel
from ..pose import as_transform
from ..stance import BoundStance, Stance, as_stance
from ..surfaces import Surface
from .terms import (
    COMPONENTS,
    ApproachAngle,
    ApproachWindow,
    HardTarget,
    JointLimits,
    Limit,
    Separable,
    SurfaceClearance,
    Term,
    default_limits,
    default_terms,
)
from .terms.separable import combine

__all__ = ["BodyPoseProblem"]


@dataclass(frozen=True)
class BodyPoseProblem:
    """Everything a body-pose solve is asked, validated.

    Attributes:
        model: the robot model.
        backend: its kinematics backend.
        T_target: the target body pose (4x4).
        stance: the stance, bound to the model.
        terms: the objective terms.
        limits: the limit terms.
        swing_targets: leg index -> world point [m] for swing feet to follow (soft).
        swing_posture: (n_legs, 4) posture of the swing legs [rad].
        q0: (n_legs, 4) initial joints [rad] (candidate continuity, and the swing posture by default), or None.
    """

    model: SpiderModel
    backend: Backend
    T_target: NDArray[np.float64]
    stance: BoundStance
    terms: tuple[Term, ...]
    limits: tuple[Limit, ...]
    swing_targets: dict[int, NDArray[np.float64]] = field(default_factory=dict)
    swing_posture: NDArray[np.float64] | None = None
    q0: NDArray[np.float64] | None = None

    def __post_init__(self) -> None:
        for name in ("swing", "swing_rest", "hard", "window", "joint_margin", "checked_limits", "target_first", "held_form",
                     "stance_names", "separable", "shaping_limits"):
            getattr(self, name)  # (computed once: a retargeted problem in a per-tick loop copies them)

    # ------------------------------------------------------------------ derived
    @cached_property
    def swing(self) -> tuple[int, ...]:
        """Legs not in stance."""
        st = set(self.stance.index)
        return tuple(k for k in range(self.model.n_legs) if k not in st)

    @cached_property
    def stance_names(self) -> tuple[str, ...]:
        """The stance legs' names, in the stance's (sorted) order."""
        return tuple(self.model.leg_names[k] for k in self.stance.index)

    @cached_property
    def swing_rest(self) -> NDArray[np.float64]:
        """(n_legs, 4) the swing posture clipped into the joint limits: where the swing legs go without swing
        targets (read-only)."""
        out = np.clip(self.swing_posture, self.model.lower, self.model.upper)
        out.setflags(write=False)
        return out

    @cached_property
    def hard(self) -> NDArray[np.bool_]:
        """Mask over :data:`~spidersym.optimize.terms.COMPONENTS` of the target components held exactly."""
        mask = np.zeros(6, dtype=bool)
        for limit in self.limits:
            if isinstance(limit, HardTarget):
                mask |= limit.mask
        return mask

    @cached_property
    def window(self) -> tuple[float, float]:
        """The approach window [rad]: the intersection of the :class:`ApproachWindow` limits (none: +-90 deg)."""
        lo, hi = -np.pi / 2, np.pi / 2
        for limit in self.limits:
            if isinstance(limit, ApproachWindow):
                lo, hi = max(lo, limit.low), min(hi, limit.high)
        return lo, hi

    @cached_property
    def joint_margin(self) -> float:
        """The joint limits' margin of the :class:`JointLimits` limit [rad] (the held QP's room uses it)."""
        return max((lim.margin for lim in self.limits if isinstance(lim, JointLimits)), default=0.0)

    @cached_property
    def held_pieces(self) -> tuple[tuple[Term, ...], tuple[Limit, ...]]:
        """The terms and the limits with a piece of the held QP (:meth:`~spidersym.optimize.terms.Term.held_objective`,
        :meth:`~spidersym.optimize.terms.Limit.held_box` overridden): the ones :func:`~spidersym.optimize.qp.build_held_qp`
        asks."""
        return (tuple(t for t in self.terms if type(t).held_objective is not Term.held_objective or t.held_separable()),
                tuple(lim for lim in self.limits if type(lim).held_box is not Limit.held_box or lim.held_separable()))

    @cached_property
    def separable(self) -> Separable | None:
        """The held pieces combined in the separable vocabulary (:mod:`~spidersym.optimize.terms.separable`), or
        ``None`` where one of them, or a limit that shapes approach angles, is not of that kind (its own
        :meth:`~spidersym.optimize.terms.Term.held_objective`, :meth:`~spidersym.optimize.terms.Limit.held_box` or
        :meth:`~spidersym.optimize.terms.Limit.admissible_beta`)."""
        terms, limits = self.held_pieces
        pieces = [_checked_separable(p) for p in terms + limits]
        own = [type(t).held_objective is not Term.held_objective for t in terms]
        own += [type(lim).held_box is not Limit.held_box for lim in limits]
        own += [type(lim).admissible_beta is not Limit.admissible_beta for lim in self.limits]
        if any(own) or not all(pieces):
            return None
        return combine(pieces)

    @cached_property
    def checked_limits(self) -> tuple[Limit, ...]:
        """The limits that check results (:meth:`~spidersym.optimize.terms.Limit.violation` overridden)."""
        return tuple(lim for lim in self.limits if type(lim).violation is not Limit.violation)

    @cached_property
    def target_first(self) -> bool:
        """Whether the target has priority over every other term (none competes with it)."""
        return all(t.secondary or t.target for t in self.terms)

    @cached_property
    def held_form(self) -> bool:
        """Whether the held QP applies at the target: every term and limit has a held form, no swing foot has a
        target, and the target has priority."""
        return (not self.swing_targets and self.target_first and all(t.held for t in self.terms)
                and all(lim.held for lim in self.limits))

    @cached_property
    def shaping_limits(self) -> tuple[Limit, ...]:
        """The limits that restrict approach angles (:meth:`~spidersym.optimize.terms.Limit.admissible_beta`
        overridden, or a window in :meth:`~spidersym.optimize.terms.Limit.held_separable`)."""
        return tuple(lim for lim in self.limits if type(lim).admissible_beta is not Limit.admissible_beta
                     or _windowed(lim.held_separable()))

    def admissible_beta(self, beta: NDArray[np.float64]) -> NDArray[np.float64]:
        """Stance approach angles made admissible by every limit (clipped into the window)."""
        for limit in self.shaping_limits:
            beta = limit.admissible_beta(beta)
        return beta

    # ------------------------------------------------------------------ variants
    def retarget(self, T_target: NDArray[np.float64]) -> BodyPoseProblem:
        """The same problem for another target, a 4x4 transform already validated (no checks: for per-tick loops)."""
        new = object.__new__(BodyPoseProblem)
        new.__dict__.update(self.__dict__)
        new.__dict__["T_target"] = T_target
        return new

    def held(self) -> BodyPoseProblem:
        """The problem with every target component held exactly."""
        limits = tuple(lim for lim in self.limits if not isinstance(lim, HardTarget)) + (HardTarget(),)
        return replace(self, limits=limits)

    def with_priority(self, factor: float) -> BodyPoseProblem:
        """The problem with the secondary terms scaled by ``factor`` (the target first)."""
        return replace(self, terms=tuple(t.scaled(factor) if t.secondary else t for t in self.terms))

    # ------------------------------------------------------------------ construction
    @classmethod
    def create(
        cls,
        model: SpiderModel,
        target: ArrayLike,
        stance: Stance | Mapping,
        *,
        substrate: Surface | None = None,
        q0: ArrayLike | None = None,
        terms: Sequence[Term] | None = None,
        limits: Sequence[Limit] | None = None,
        hard: Sequence[str] = (),
        swing_targets: Mapping | None = None,
        swing_posture: ArrayLike | None = None,
        backend: Backend | None = None,
    ) -> BodyPoseProblem:
        """Validate the inputs (see :func:`spidersym.optimize.solve_body_pose`)."""
        if not isinstance(model, SpiderModel):
            raise ValidationError(f"model must be a SpiderModel, got {type(model).__name__}")
        backend = backend_for(model, backend)
        T = as_transform(target, "target")
        bound = as_stance(stance, substrate).bind(model)
        terms = _terms(terms, Term, "terms", default_terms)
        default = limits is None
        limits = _terms(limits, Limit, "limits", default_limits)
        if default:  # (the default limits keep the body and the legs on the free side of every known surface)
            limits = limits + tuple(SurfaceClearance(s) for s in bound.stance.substrates)
        if hard:
            limits = limits + (HardTarget(tuple([hard] if isinstance(hard, str) else hard)),)
        n = model.n_legs
        q0_arr = None if q0 is None else model.robot_joints(q0, "q0")
        posture = q0_arr if swing_posture is None else np.asarray(swing_posture, dtype=np.float64)
        if posture is None:
            posture = model.nominal_robot_q()
        elif posture.shape == (4,):
            posture = np.tile(vector(posture, "swing_posture", 4), (n, 1))
        else:
            posture = model.robot_joints(posture, "swing_posture")
        targets = _swing_targets(model, bound, swing_targets)
        problem = cls(model, backend, T, bound, terms, limits, targets, posture, q0_arr)
        problem._check()
        return problem

    def _check(self) -> None:
        g = len(self.stance)
        if g < 3 and not self.hard.all():
            raise ValidationError(f"{g} stance leg(s): at least 3 are needed unless every pose component is hard "
                                  f"(hard={list(COMPONENTS)})")
        lo, hi = self.window
        if not lo < hi:
            raise ValidationError(f"the approach windows do not overlap: their intersection [{lo}, {hi}] rad is empty")
        for t in self.terms:
            if isinstance(t, ApproachAngle) and not lo <= t.beta_opt <= hi:
                raise ValidationError(f"ApproachAngle.beta_opt = {t.beta_opt} rad must lie in the approach window [{lo}, {hi}] rad")


def _checked_separable(piece: Term | Limit) -> Separable | None:
    """``piece.held_separable()``, checked: a term's states only objective numbers, a limit's only bounds (each form
    uses only those)."""
    sep = piece.held_separable()
    if sep is None:
        return None
    if not isinstance(sep, Separable):
        raise ValidationError(f"{type(piece).__name__}.held_separable() must return a Separable or None, got {type(sep).__name__}")
    bounds = sep.joint_step < np.inf or sep.joint_margin is not None or _windowed(sep)
    objective = sep.beta_weight != 0 or sep.joint_weight != 0
    if isinstance(piece, Term) and bounds:
        raise ValidationError(f"{type(piece).__name__}.held_separable() states bounds (joint_step, joint_margin, a window): "
                              "a term's held piece is an objective; bounds belong to a Limit")
    if isinstance(piece, Limit) and objective:
        raise ValidationError(f"{type(piece).__name__}.held_separable() states weights (beta_weight, joint_weight): a "
                              "limit's held piece is bounds; an objective belongs to a Term")
    return sep


def _windowed(sep: Separable | None) -> bool:
    return sep is not None and (sep.window_low > -np.inf or sep.window_high < np.inf)


def _terms(values, kind: type, name: str, default) -> tuple:
    if values is None:
        return default()
    values = tuple(values)
    for v in values:
        if not isinstance(v, kind):
            raise ValidationError(f"{name} must be spidersym.optimize.terms.{kind.__name__} objects, got {type(v).__name__}")
    return values


def _swing_targets(model: SpiderModel, stance: BoundStance, swing_targets: Mapping | None) -> dict[int, NDArray[np.float64]]:
    out = {}
    if swing_targets is not None and not isinstance(swing_targets, Mapping):
        raise ValidationError("swing_targets must map swing legs to world points [m]")
    for leg, p in (swing_targets or {}).items():
        k = model.leg_index(leg)
        if k in stance.index:
            raise ValidationError(f"leg {model.leg_names[k]} is in stance and cannot have a swing target")
        out[k] = vector(p, f"swing_targets[{model.leg_names[k]}]", 3)
    return out

"""Kutzbach mobility analysis (paper section III and Table I).

``d = 6 (n - 1) - sum_i (6 - f_i)`` for ``n`` links (the base counted) and joints of ``f_i``
DOF each. :func:`system_mobility` is the closed form ``M(d, g) = 6 + g (d - 6)`` of a body
held by ``g`` legs of ``d`` DOF each, derived with SymPy from Kutzbach's equation by
:func:`derive_system_mobility` (and checked against it in the tests).
"""

from __future__ import annotations

import itertools
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from enum import Enum
from functools import cache
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from .errors import ValidationError

if TYPE_CHECKING:
    import sympy as sp

__all__ = [
    "JointType",
    "parse_joint",
    "kutzbach",
    "chain_dof",
    "SpiderJoint",
    "SPIDER_LEG",
    "PAPER_SPIDER_LEG_MODEL",
    "spider_leg_models",
    "spider_leg_dof",
    "ROBOT_LEG",
    "robot_leg_dof",
    "derive_system_mobility",
    "system_mobility",
    "mobility_table",
    "MobilityTable",
    "MAX_TABLE",
]

#: Spatial mechanisms: a free rigid body has 6 DOF.
SPACE_DOF = 6


class JointType(Enum):
    """Joint types of the mobility analysis; ``.dof`` gives their degrees of freedom."""

    REVOLUTE = "revolute"
    HINGE = "hinge"
    UNIVERSAL = "universal"
    SADDLE = "saddle"
    SPHERICAL = "spherical"
    BALL_AND_SOCKET = "ball-and-socket"

    @property
    def dof(self) -> int:
        """Degrees of freedom of the joint."""
        return _DOF[self]

    @property
    def canonical(self) -> JointType:
        """The same joint under one name: hinge -> revolute, ball-and-socket -> spherical."""
        return {JointType.HINGE: JointType.REVOLUTE, JointType.BALL_AND_SOCKET: JointType.SPHERICAL}.get(self, self)


_DOF = {
    JointType.REVOLUTE: 1,
    JointType.HINGE: 1,
    JointType.UNIVERSAL: 2,
    JointType.SADDLE: 2,
    JointType.SPHERICAL: 3,
    JointType.BALL_AND_SOCKET: 3,
}


def parse_joint(name: str | JointType) -> JointType:
    """A :class:`JointType` from its name (``"ball-and-socket"``, ``"ball_and_socket"``, …)."""
    if isinstance(name, JointType):
        return name
    key = str(name).strip().lower().replace("_", "-").replace(" ", "-")
    try:
        return JointType(key)
    except ValueError:
        valid = ", ".join(t.value for t in JointType)
        raise ValidationError(f"unknown joint type {name!r}; valid types are {valid}") from None


def _check_int(value: object, name: str, lo: int, hi: int | None = None) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise ValidationError(f"{name} must be an integer, got {value!r}")
    if value < lo or (hi is not None and value > hi):
        rng = f"in {lo}..{hi}" if hi is not None else f">= {lo}"
        raise ValidationError(f"{name} must be {rng}, got {value}")
    return int(value)


def kutzbach(n_links: int, joint_dofs: Iterable[int | JointType]) -> int:
    """Kutzbach's mobility ``6 (n - 1) - sum (6 - f_i)``.

    Args:
        n_links: number of links, the base (ground or body) counted, >= 1.
        joint_dofs: each joint's DOF (0…6) or its :class:`JointType`.
    """
    n = _check_int(n_links, "n_links", 1)
    total = 0
    for i, f in enumerate(joint_dofs):
        dof = f.dof if isinstance(f, JointType) else _check_int(f, f"joint_dofs[{i}]", 0, SPACE_DOF)
        total += SPACE_DOF - dof
    return SPACE_DOF * (n - 1) - total


def chain_dof(joints: Sequence[int | JointType], *, contact: bool = False) -> int:
    """DOF of an open serial chain of ``joints`` by Kutzbach (n = joints + 1 links).

    With ``contact`` the foot adds the virtual spherical joint of the contact condition.
    """
    js = list(joints) + ([JointType.SPHERICAL] if contact else [])
    return kutzbach(len(js) + 1, js)


@dataclass(frozen=True)
class SpiderJoint:
    """A joint of the real spider leg with the models the paper allows for it (section III)."""

    name: str
    models: tuple[JointType, ...]


#: The seven joints of a real spider leg, body to tarsus, with the paper's alternative models.
SPIDER_LEG: tuple[SpiderJoint, ...] = (
    SpiderJoint("body-coxa", (JointType.BALL_AND_SOCKET,)),
    SpiderJoint("coxa-trochanter", (JointType.BALL_AND_SOCKET, JointType.SADDLE)),
    SpiderJoint("trochanter-femur", (JointType.UNIVERSAL,)),
    SpiderJoint("femur-patella", (JointType.HINGE,)),
    SpiderJoint("patella-tibia", (JointType.HINGE, JointType.UNIVERSAL)),
    SpiderJoint("tibia-metatarsus", (JointType.HINGE, JointType.UNIVERSAL)),
    SpiderJoint("metatarsus-tarsus", (JointType.UNIVERSAL,)),
)

#: The combination of SPIDER_LEG's models used for the paper's d = 14 / 17: the saddle view of
#: the coxa–trochanter joint, and universal patella–tibia and tibia–metatarsus joints (the
#: paper does not say which; three of the eight combinations give 14, see docs/errata.md).
PAPER_SPIDER_LEG_MODEL: tuple[JointType, ...] = (
    JointType.BALL_AND_SOCKET,
    JointType.SADDLE,
    JointType.UNIVERSAL,
    JointType.HINGE,
    JointType.UNIVERSAL,
    JointType.UNIVERSAL,
    JointType.UNIVERSAL,
)

#: The robot's leg (paper section IV): a universal hip and two revolute joints.
ROBOT_LEG: tuple[JointType, ...] = (JointType.UNIVERSAL, JointType.REVOLUTE, JointType.REVOLUTE)


def spider_leg_models() -> list[tuple[tuple[JointType, ...], int]]:
    """Every combination of the spider leg's alternative joint models, with its free-flight DOF."""
    combos = itertools.product(*(j.models for j in SPIDER_LEG))
    return [(tuple(c), chain_dof(c)) for c in combos]


def spider_leg_dof(*, contact: bool = False, model: Sequence[JointType] = PAPER_SPIDER_LEG_MODEL) -> int:
    """DOF of the real spider leg (14 in free flight, 17 in contact with the paper's model)."""
    if len(model) != len(SPIDER_LEG):
        raise ValidationError(f"a spider leg model has {len(SPIDER_LEG)} joints, got {len(model)}")
    for joint, choice in zip(SPIDER_LEG, model):
        if choice.canonical not in {m.canonical for m in joint.models}:
            allowed = ", ".join(m.value for m in joint.models)
            raise ValidationError(f"the {joint.name} joint is modelled as {allowed}, not {choice.value}")
    return chain_dof(model, contact=contact)


def robot_leg_dof(*, contact: bool = False) -> int:
    """DOF of the robot's leg: 4 in free flight, 7 in contact."""
    return chain_dof(ROBOT_LEG, contact=contact)


@cache
def derive_system_mobility() -> sp.Expr:
    """``M(d, g)`` derived with SymPy from Kutzbach's equation.

    The body (6 DOF free) is held by ``g`` legs, each a chain of ``d`` one-DOF joints from the
    body to the ground, so ``d - 1`` intermediate links per leg:
    ``n = 2 + g (d - 1)`` links (ground and body counted), ``j = g d`` joints of ``f = 1``.
    """
    import sympy as sp  # (here: the CLI's other paths need no SymPy)

    d, g = sp.symbols("d g", integer=True, nonnegative=True)
    n = 2 + g * (d - 1)
    j = g * d
    return sp.expand(SPACE_DOF * (n - 1) - j * (SPACE_DOF - 1))


def system_mobility(d: int, g: int, *, n_legs: int = 8) -> int:
    """Mobility of the whole system with ``g`` legs in contact of ``d`` DOF each: ``6 + g (d - 6)``.

    Args:
        d: DOF per contact leg, >= 0.
        g: legs in contact, 0…n_legs.
        n_legs: the number of legs the system has.
    """
    d = _check_int(d, "d (DOF per leg)", 0)
    g = _check_int(g, "g (legs in contact)", 0, _check_int(n_legs, "n_legs", 1))
    return SPACE_DOF + g * (d - SPACE_DOF)


@dataclass(frozen=True)
class MobilityTable:
    """``values[i, j] = M(d_values[i], g_values[j])``."""

    d_values: tuple[int, ...]
    g_values: tuple[int, ...]
    values: NDArray[np.int64]

    def rows(self) -> list[list[int]]:
        """Rows ``[d, M(d, g_1), …]``."""
        return [[d, *map(int, row)] for d, row in zip(self.d_values, self.values)]


#: The largest table :func:`mobility_table` makes (rows x columns).
MAX_TABLE = 1_000_000


def mobility_table(d_values: Iterable[int] = range(3, 18), g_values: Iterable[int] = range(1, 9)) -> MobilityTable:
    """Table I: system mobility for each ``d`` (rows, >= 0) and ``g`` (columns, 0..32; 0 is the free body), evaluated from
    :func:`derive_system_mobility`'s expression (vectorised: any size up to :data:`MAX_TABLE` cells is quick).

    Raises:
        ValidationError: no row or column, a value out of range, a table over :data:`MAX_TABLE` cells.
    """
    ds, gs = tuple(d_values), tuple(g_values)
    if not ds or not gs:
        raise ValidationError("a mobility table needs at least one d and one g value")
    if len(ds) * len(gs) > MAX_TABLE:
        raise ValidationError(f"a mobility table of {len(ds):,} x {len(gs):,} cells is over the cap of {MAX_TABLE:,}")
    for d in ds:
        _check_int(d, "d (DOF per leg)", 0)
    for g in gs:
        _check_int(g, "g (legs in contact)", 0, 32)
    D, G = np.array(ds, dtype=np.int64)[:, None], np.array(gs, dtype=np.int64)[None, :]
    values = np.zeros((len(ds), len(gs)), dtype=np.int64)
    for (i, j), c in _mobility_terms():  # the polynomial's terms c d^i g^j, summed over the whole grid at once
        values += c * D**i * G**j
    return MobilityTable(ds, gs, values)


@cache
def _mobility_terms() -> tuple[tuple[tuple[int, int], int], ...]:
    """The terms ``((i, j), c)`` of :func:`derive_system_mobility`'s polynomial ``sum c d^i g^j`` (integers)."""
    import sympy as sp

    expr = derive_system_mobility()
    d_sym, g_sym = sorted(expr.free_symbols, key=lambda s: s.name)
    terms = sp.Poly(expr, d_sym, g_sym).terms()
    if not all(c.is_integer for _, c in terms):  # pragma: no cover - Kutzbach's count is integral
        raise ValueError(f"M(d, g) = {expr} has a non-integer coefficient")
    return tuple(((int(i), int(j)), int(c)) for (i, j), c in terms)

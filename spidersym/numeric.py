"""The one explicit step from the SymPy derivation to NumPy: ``lambdify`` with broadcasting.

Each function here is built once per process from :mod:`spidersym.symbolic` and evaluates on
arrays of any leading shape. Lengths are arguments (not baked in), so one compiled function
serves every :class:`~spidersym.SpiderModel`.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from functools import cache

import numpy as np
import sympy as sp
from numpy.typing import NDArray

from . import symbolic
from .dh import LEG_JOINTS, LENGTHS, SPHERICAL_JOINTS, THETA
from .symbolic.ik import SYMBOLS

__all__ = [
    "ArrayFunction",
    "lambdify_array",
    "leg_frames_fn",
    "leg_fk_fn",
    "leg_jacobian_fn",
    "approach_jacobian_fn",
    "spherical_fn",
    "leg_ik_fn",
    "pitch_fn",
    "plane_frame_fn",
    "zyz_fn",
]


class ArrayFunction:
    """A lambdified SymPy matrix that broadcasts its scalar arguments.

    Calling it with arrays of shapes that broadcast to ``S`` returns an array of shape
    ``S + shape`` (float64).
    """

    def __init__(self, args: Sequence[sp.Symbol], exprs: sp.Matrix | Sequence[sp.Expr], shape: tuple[int, ...]):
        flat = list(sp.Matrix(exprs))  # row-major
        if len(flat) != int(np.prod(shape)):
            raise ValueError(f"{len(flat)} expressions do not fill shape {shape}")
        self.args = tuple(args)
        self.shape = shape
        self._fn: Callable[..., list] = sp.lambdify(self.args, flat, modules="numpy", cse=True)

    def __call__(self, *values: NDArray[np.float64] | float) -> NDArray[np.float64]:
        arrays = [np.asarray(v, dtype=np.float64) for v in values]
        lead = np.broadcast_shapes(*(a.shape for a in arrays))
        with np.errstate(invalid="ignore", divide="ignore"):
            outs = self._fn(*arrays)
        stacked = np.empty(lead + (len(outs),), dtype=np.float64)
        for i, out in enumerate(outs):
            stacked[..., i] = out
        return stacked.reshape(lead + self.shape)


def lambdify_array(args: Sequence[sp.Symbol], exprs: sp.Matrix | Sequence[sp.Expr], shape: tuple[int, ...]) -> ArrayFunction:
    """Lambdify ``exprs`` (filling ``shape`` row-major) into a broadcasting NumPy function."""
    return ArrayFunction(args, exprs, shape)


_FK_ARGS = (THETA[0], *LEG_JOINTS, *LENGTHS)


@cache
def leg_fk_fn() -> ArrayFunction:
    """``(theta0, q1, q2, q3, q4, len_hip, len_f, len_t, len_m) -> T_body_foot (..., 4, 4)``."""
    return lambdify_array(_FK_ARGS, symbolic.leg_transform(), (4, 4))


@cache
def leg_frames_fn() -> ArrayFunction:
    """Same arguments as :func:`leg_fk_fn`; returns the origins of frames 0, 2, 3, 4 (hip, knee,
    tibia end, foot) in the body frame, shape ``(..., 4, 3)``.
    """
    frames = symbolic.leg_frames()
    points = [frames[i][:3, 3].T for i in (0, 2, 3, 4)]
    return lambdify_array(_FK_ARGS, sp.Matrix.vstack(*points), (4, 3))


@cache
def leg_jacobian_fn() -> ArrayFunction:
    """Same arguments as :func:`leg_fk_fn`; the 3x4 position Jacobian in the body frame [m/rad]."""
    return lambdify_array(_FK_ARGS, symbolic.position_jacobian(), (3, 4))


@cache
def approach_jacobian_fn() -> ArrayFunction:
    """Same arguments as :func:`leg_fk_fn`; the 3x4 Jacobian of the approach vector [1/rad]."""
    return lambdify_array(_FK_ARGS, symbolic.approach_jacobian(), (3, 4))


@cache
def spherical_fn() -> ArrayFunction:
    """``(theta5, theta6, theta7) -> R_4_7 (..., 3, 3)``."""
    return lambdify_array(SPHERICAL_JOINTS, symbolic.spherical_transform()[:3, :3], (3, 3))


@cache
def leg_ik_fn() -> ArrayFunction:
    """``(theta0, p_x, p_y, p_z, phi, lengths…) -> (..., 4 + 4 + 2 + 1)``: the four branches'
    joints (row j = branch j), valid flags, then ``c3`` (unclipped), the ankle radius and the
    facing theta1. Unpack with :func:`spidersym.kinematics.ik` helpers.
    """
    ik = symbolic.leg_ik_expressions()
    exprs = list(ik.q.T) + list(ik.valid) + [ik.c3, ik.ankle_radius, ik.theta1]
    return lambdify_array((THETA[0], *SYMBOLS.p, SYMBOLS.phi, *LENGTHS), exprs, (len(exprs),))


@cache
def pitch_fn() -> ArrayFunction:
    """``(theta0, p_x, p_y, p_z, beta, n_x, n_y, n_z, lengths…) -> (phi, valid)`` (body frame)."""
    phi, valid = symbolic.pitch_from_approach(THETA[0], sp.Matrix(SYMBOLS.p), SYMBOLS.beta, sp.Matrix(SYMBOLS.normal))
    return lambdify_array((THETA[0], *SYMBOLS.p, SYMBOLS.beta, *SYMBOLS.normal, *LENGTHS), [phi, valid], (2,))


@cache
def plane_frame_fn() -> ArrayFunction:
    """``(n_x, n_y, n_z) -> R_world_contact (..., 3, 3)`` for a unit normal."""
    return lambdify_array(SYMBOLS.normal, symbolic.plane_frame(sp.Matrix(SYMBOLS.normal)), (3, 3))


_R = sp.Matrix(3, 3, lambda i, j: sp.Symbol(f"R_{i}{j}", real=True))


@cache
def zyz_fn() -> ArrayFunction:
    """``(R_00, R_01, …, R_22) -> (a, b, c)`` with ``R = Rz(a) Ry(b) Rz(c)``."""
    return lambdify_array(tuple(_R), symbolic.zyz_from_rotation(_R), (3,))

"""The one explicit step from the SymPy derivation to NumPy.

:func:`compile_program` turns a :class:`~spidersym.symbolic.Program` into a NumPy function: each
step becomes one line of NumPy code (printed by SymPy's ``NumPyPrinter``, as ``lambdify`` does),
evaluated on arrays of any leading shape. Lengths are inputs, not constants, so one compiled
function serves every :class:`~spidersym.SpiderModel`. Each program is compiled once per process.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from functools import cache

import numpy as np
from numpy.typing import ArrayLike, NDArray
from sympy.printing.numpy import NumPyPrinter

from . import symbolic
from .symbolic.program import Program

__all__ = [
    "ProgramFunction",
    "compile_program",
    "leg_fk_fn",
    "leg_jacobian_fn",
    "leg_points_fn",
    "leg_ik_fn",
    "pitch_fn",
    "plane_frame_fn",
    "zyz_fn",
    "contact_ik_fn",
    "spherical_fn",
]


class ProgramFunction:
    """A compiled :class:`Program`.

    Call it with one array per input group, of shape ``(..., k)`` for a group of ``k`` symbols
    (a group of one symbol also takes shape ``(...)``); the leading shapes broadcast to ``S``.
    It returns a dict: output name -> float64 array of shape ``S + output shape`` (a 1-column
    output ``(n, 1)`` comes back as ``S + (n,)``).
    """

    def __init__(self, program: Program):
        self.program = program
        self.groups = tuple((name, len(group)) for name, group in program.inputs)
        printer = NumPyPrinter({"fully_qualified_modules": True, "allow_unknown_functions": False})
        args = ", ".join(s.name for s in program.input_symbols)
        lines = [f"def _program({args}):"]
        for sym, expr in program.steps:
            lines.append(f"    {sym.name} = {printer.doprint(expr)}")
        self._shapes = []
        outs = []
        for name, matrix in program.outputs:
            shape = (matrix.rows,) if matrix.cols == 1 else (matrix.rows, matrix.cols)
            self._shapes.append((name, shape))
            outs.extend(printer.doprint(e) for e in matrix)  # row-major
        lines.append(f"    return ({', '.join(outs)},)")
        self.source = "\n".join(lines)
        namespace: dict = {"numpy": np, "functools": functools}
        exec(compile(self.source, f"<spidersym program {program.name}>", "exec"), namespace)  # noqa: S102
        self._fn: Callable[..., tuple] = namespace["_program"]

    def __call__(self, *groups: ArrayLike) -> dict[str, NDArray[np.float64]]:
        """Evaluate on one array per input group (see the class docstring)."""
        if len(groups) != len(self.groups):
            raise TypeError(f"{self.program.name} takes {len(self.groups)} input groups, got {len(groups)}")
        scalars = []
        leads = []
        for (name, k), value in zip(self.groups, groups):
            arr = np.asarray(value, dtype=np.float64)
            if k == 1 and (arr.ndim == 0 or arr.shape[-1] != 1):
                arr = arr[..., None]
            if arr.shape[-1:] != (k,):
                raise ValueError(f"input {name} of {self.program.name} must have shape (..., {k}), got {arr.shape}")
            leads.append(arr.shape[:-1])
            scalars.extend(arr[..., i] for i in range(k))
        lead = np.broadcast_shapes(*leads)
        if lead:  # one shape for every input, so that SymPy's select/reduce calls see equal shapes
            scalars = [np.broadcast_to(a, lead) for a in scalars]
        with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
            flat = self._fn(*scalars)
        result = {}
        i = 0
        for name, shape in self._shapes:
            size = int(np.prod(shape))
            block = np.empty(lead + (size,), dtype=np.float64)
            for j in range(size):
                block[..., j] = flat[i + j]
            result[name] = block.reshape(lead + shape)
            i += size
        return result


@cache
def compile_program(program: Program) -> ProgramFunction:
    """Compile (once) a symbolic program to NumPy."""
    return ProgramFunction(program)


def leg_fk_fn() -> ProgramFunction:
    """``(theta0, q (4), lengths (4))`` -> ``T`` (4x4) ``T_body_foot``."""
    return compile_program(symbolic.leg_fk_program())


def leg_jacobian_fn() -> ProgramFunction:
    """``(theta0, q (4), lengths (4))`` -> ``J`` (3x4), ``Ja`` (3x4), body frame."""
    return compile_program(symbolic.leg_jacobian_program())


def leg_points_fn() -> ProgramFunction:
    """``(theta0, q (4), lengths (4))`` -> ``points`` (4x3): hip, knee, P4, foot, body frame."""
    return compile_program(symbolic.leg_points_program())


def stance_tangent_fn() -> ProgramFunction:
    """``(theta0, q (4), lengths (4), normal (3), body frame)`` -> ``tangent`` (4) ``dq/dbeta``,
    ``sin_beta``, ``conditioning`` (see :func:`spidersym.symbolic.stance_tangent_program`)."""
    return compile_program(symbolic.stance_tangent_program())


def leg_ik_fn() -> ProgramFunction:
    """``(theta0, p (3), phi, lengths)`` -> ``q`` (4x4, column j = branch j), ``valid`` (4), ``c3``,
    ``ankle_radius``, ``theta1``."""
    return compile_program(symbolic.leg_ik_program())


def pitch_fn() -> ProgramFunction:
    """``(theta0, p (3), beta, normal (3), lengths)`` -> ``phi``, ``valid`` (body frame)."""
    return compile_program(symbolic.pitch_program())


def plane_frame_fn() -> ProgramFunction:
    """``normal (3)`` -> ``R`` (3x3) ``R_world_contact``."""
    return compile_program(symbolic.plane_frame_program())


def zyz_fn() -> ProgramFunction:
    """``R`` (9, column-major) -> ``angles`` (3) with ``R = Rz(a) Ry(b) Rz(c)``."""
    return compile_program(symbolic.zyz_program())


def contact_ik_fn(branch: int = 0) -> ProgramFunction:
    """``(T_world_body (16, column-major), theta0, p_world (3), beta, normal (3), lengths)`` ->
    ``q`` (4), ``spherical`` (3), ``valid``, ``phi``: contact IK of IK branch ``branch``."""
    return compile_program(symbolic.contact_ik_program(branch))


@cache
def spherical_fn() -> ProgramFunction:
    """``(theta5, theta6, theta7)`` -> ``R`` (3x3) ``R_4_7``."""
    from .dh import SPHERICAL_JOINTS

    prog = Program.from_matrices("spherical", [("angles", SPHERICAL_JOINTS)], {"R": symbolic.spherical_transform()[:3, :3]})
    return compile_program(prog)

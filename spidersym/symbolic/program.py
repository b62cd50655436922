"""Straight-line symbolic programs: named intermediate steps, then named matrix outputs.

The closed-form IK is too large to write as one expression tree (substituting the joint solution
into the spherical-joint rotation multiplies its size many times over). A :class:`Program` keeps
it as a sequence of assignments ``t_k = expr(inputs, t_0 … t_{k-1})``, which the generators print in
order, sharing every intermediate: as NumPy code (:mod:`spidersym.codegen.numpy_kernels`) and as CasADi
functions, so C (:mod:`spidersym.codegen.casadi_bridge`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import sympy as sp

__all__ = ["Program", "ProgramBuilder"]


@dataclass(frozen=True)
class Program:
    """Inputs, ordered steps and named outputs.

    Attributes:
        name: the program's name.
        inputs: named input groups, each a tuple of scalar symbols (e.g. ``"q": (theta1 … theta4)``).
        steps: ``(symbol, expression)`` pairs, each expression in the inputs and earlier steps.
        outputs: named output matrices, in the inputs and steps.
    """

    name: str
    inputs: tuple[tuple[str, tuple[sp.Symbol, ...]], ...]
    steps: tuple[tuple[sp.Symbol, sp.Expr], ...]
    outputs: tuple[tuple[str, sp.ImmutableMatrix], ...]

    @property
    def input_symbols(self) -> tuple[sp.Symbol, ...]:
        """Every input symbol, in order."""
        return tuple(s for _, group in self.inputs for s in group)

    def output(self, name: str) -> sp.ImmutableMatrix:
        """The output matrix called ``name``."""
        return dict(self.outputs)[name]

    def inline(self, name: str) -> sp.Matrix:
        """Output ``name`` with every step substituted (for inspection and small programs)."""
        expr = sp.Matrix(self.output(name))
        for sym, value in reversed(self.steps):
            expr = expr.xreplace({sym: value})
        return expr

    @classmethod
    def from_matrices(
        cls,
        name: str,
        inputs: Sequence[tuple[str, Sequence[sp.Symbol]]],
        outputs: Mapping[str, sp.MatrixBase],
    ) -> Program:
        """A program with no intermediate steps."""
        return cls(
            name,
            tuple((n, tuple(g)) for n, g in inputs),
            (),
            tuple((n, sp.ImmutableMatrix(m)) for n, m in outputs.items()),
        )


class ProgramBuilder:
    """Collects the steps of a :class:`Program`."""

    def __init__(self, name: str, inputs: Sequence[tuple[str, Sequence[sp.Symbol]]]):
        self.name = name
        self.inputs = tuple((n, tuple(g)) for n, g in inputs)
        self._steps: list[tuple[sp.Symbol, sp.Expr]] = []
        self._names: set[str] = {s.name for _, g in self.inputs for s in g}

    def let(self, hint: str, expr: sp.Expr) -> sp.Expr:
        """Record ``expr`` as a step and return its symbol (atoms are returned unchanged)."""
        expr = sp.sympify(expr)
        if expr.is_Atom:
            return expr
        name = hint
        k = 1
        while name in self._names:
            k += 1
            name = f"{hint}_{k}"
        self._names.add(name)
        sym = sp.Symbol(name, real=True)
        self._steps.append((sym, expr))
        return sym

    def let_matrix(self, hint: str, matrix: sp.MatrixBase) -> sp.Matrix:
        """:meth:`let` for every entry of a matrix."""
        return sp.Matrix(matrix.rows, matrix.cols, lambda i, j: self.let(f"{hint}{i}{j}", matrix[i, j]))

    def build(self, outputs: Mapping[str, sp.MatrixBase]) -> Program:
        """The program with these named outputs."""
        return Program(
            self.name,
            self.inputs,
            tuple(self._steps),
            tuple((n, sp.ImmutableMatrix(m)) for n, m in outputs.items()),
        )

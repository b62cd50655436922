"""The one explicit step from the SymPy derivation to CasADi.

:func:`sympy_to_casadi` converts an expression node by node (memoised, so shared subtrees stay
shared); :func:`program_to_function` evaluates a :class:`~spidersym.symbolic.Program` step by step
into a ``casadi.Function`` with named inputs and outputs, optionally with some input groups
(the model's lengths) baked in as constants. ``Piecewise`` becomes ``if_else``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import casadi as ca
import sympy as sp

from ..errors import CodegenError
from ..symbolic.program import Program

__all__ = ["sympy_to_casadi", "InputSpec", "OutputSpec", "program_to_function"]

_UNARY = {
    sp.sin: ca.sin,
    sp.cos: ca.cos,
    sp.tan: ca.tan,
    sp.asin: ca.asin,
    sp.acos: ca.acos,
    sp.atan: ca.atan,
    sp.exp: ca.exp,
    sp.log: ca.log,
    sp.Abs: ca.fabs,
    sp.ceiling: ca.ceil,
    sp.floor: ca.floor,
    sp.sign: ca.sign,
}

_FOLDS = {sp.Min: ca.fmin, sp.Max: ca.fmax, sp.And: ca.logic_and, sp.Or: ca.logic_or}


def sympy_to_casadi(expr: sp.Basic, symbols: Mapping[sp.Symbol, ca.SX], memo: dict | None = None) -> ca.SX:
    """Convert a SymPy expression to a CasADi SX, mapping free symbols through ``symbols``.

    Raises:
        CodegenError: a symbol without a mapping or an unsupported function.
    """
    memo = {} if memo is None else memo

    def conv(e: sp.Basic):
        if e in memo:
            return memo[e]
        out = _convert(e, conv, symbols)
        memo[e] = out
        return out

    return conv(sp.sympify(expr))


def _convert(e: sp.Basic, conv, symbols: Mapping[sp.Symbol, ca.SX]):
    if e.is_Symbol:
        if e not in symbols:
            raise CodegenError(f"symbol {e} has no CasADi value")
        return symbols[e]
    if e is sp.true or e == sp.true:
        return ca.SX(1)
    if e is sp.false or e == sp.false:
        return ca.SX(0)
    if e.is_Number or e is sp.pi or e.is_NumberSymbol:
        return ca.SX(float(e))
    if e.is_Add:
        terms = [conv(a) for a in e.args]
        total = terms[0]
        for t in terms[1:]:
            total = total + t
        return total
    if e.is_Mul:
        factors = [conv(a) for a in e.args]
        prod = factors[0]
        for f in factors[1:]:
            prod = prod * f
        return prod
    if e.is_Pow:
        base, exp = e.args
        b = conv(base)
        if exp == sp.Rational(1, 2):
            return ca.sqrt(b)
        if exp == -1:
            return 1 / b
        if exp == 2:
            return ca.constpow(b, 2)
        if exp.is_Integer:
            return ca.constpow(b, int(exp))
        return ca.power(b, conv(exp))
    if isinstance(e, sp.atan2):
        return ca.atan2(conv(e.args[0]), conv(e.args[1]))
    fold = _FOLDS.get(type(e))
    if fold is not None:  # n-ary: folded from the left over the arguments in a fixed order
        args = sorted(e.args, key=sp.default_sort_key)
        acc = conv(args[0])
        for a in args[1:]:
            acc = fold(acc, conv(a))
        return acc
    if isinstance(e, sp.Piecewise):
        # the last branch is the default: fold from the back
        result = None
        for value, cond in reversed(e.args):
            v = conv(value)
            if result is None:
                if cond != sp.true:
                    raise CodegenError(f"Piecewise without a default branch: {e}")
                result = v
            else:
                result = ca.if_else(conv(cond), v, result)
        return result
    if isinstance(e, sp.StrictLessThan):
        return conv(e.lhs) < conv(e.rhs)
    if isinstance(e, sp.LessThan):
        return conv(e.lhs) <= conv(e.rhs)
    if isinstance(e, sp.StrictGreaterThan):
        return conv(e.lhs) > conv(e.rhs)
    if isinstance(e, sp.GreaterThan):
        return conv(e.lhs) >= conv(e.rhs)
    if isinstance(e, sp.ITE):
        c, a, b = e.args
        return ca.if_else(conv(c), conv(a), conv(b))
    if isinstance(e, sp.Not):
        return ca.logic_not(conv(e.args[0]))
    fn = _UNARY.get(type(e))
    if fn is not None:
        return fn(conv(e.args[0]))
    raise CodegenError(f"cannot convert {type(e).__name__} ({e}) to CasADi")


@dataclass(frozen=True)
class InputSpec:
    """A CasADi input: ``name``, a ``rows x cols`` matrix filling program input group ``group`` column-major
    (CasADi's order); ``row_major``: stored row-major instead (a ``cols x rows`` CasADi matrix, transposed)."""

    name: str
    rows: int
    cols: int
    group: str
    row_major: bool = False


@dataclass(frozen=True)
class OutputSpec:
    """A CasADi output: ``name`` taken from program output ``source`` (a matrix of that shape), stored
    column-major, or row-major with ``row_major`` (transposed)."""

    name: str
    source: str
    row_major: bool = False


def program_to_function(
    program: Program,
    name: str,
    inputs: Sequence[InputSpec],
    outputs: Sequence[OutputSpec],
    constants: Mapping[str, Sequence[float]] | None = None,
) -> ca.Function:
    """Build a ``casadi.Function`` from a program.

    Args:
        program: the symbolic program.
        name: the function's name.
        inputs: CasADi inputs and the program input groups they fill.
        outputs: CasADi outputs and the program outputs they come from.
        constants: program input groups replaced by numbers (e.g. ``{"lengths": model.lengths}``).
    """
    constants = dict(constants or {})
    groups = dict(program.inputs)
    mapping: dict[sp.Symbol, ca.SX] = {}
    sx_inputs = []
    for spec in inputs:
        group = groups.get(spec.group)
        if group is None or len(group) != spec.rows * spec.cols:
            raise CodegenError(f"input {spec.name} does not fit program group {spec.group} of {program.name}")
        # element k of the group is the matrix's (k % rows, k // rows), as CasADi stores it, or transposed
        if spec.row_major:
            sym = ca.SX.sym(spec.name, spec.cols, spec.rows)
            for k, s in enumerate(group):
                mapping[s] = sym[k // spec.rows, k % spec.rows]
        else:
            sym = ca.SX.sym(spec.name, spec.rows, spec.cols)
            for k, s in enumerate(group):
                mapping[s] = sym[k % spec.rows, k // spec.rows]
        sx_inputs.append(sym)
    for group_name, values in constants.items():
        group = groups[group_name]
        if len(values) != len(group):
            raise CodegenError(f"constants for {group_name} need {len(group)} values, got {len(values)}")
        for s, v in zip(group, values):
            mapping[s] = ca.SX(float(v))
    missing = [s for s in program.input_symbols if s not in mapping]
    if missing:
        raise CodegenError(f"program {program.name}: inputs {missing} are neither inputs nor constants")
    memo: dict = {}
    for sym, expr in program.steps:
        mapping[sym] = sympy_to_casadi(expr, mapping, memo)
    sx_outputs = []
    for spec in outputs:
        matrix = program.output(spec.source)
        out = ca.SX(matrix.rows, matrix.cols)
        for i in range(matrix.rows):
            for j in range(matrix.cols):
                out[i, j] = sympy_to_casadi(matrix[i, j], mapping, memo)
        sx_outputs.append(out.T if spec.row_major else out)
    return ca.Function(name, sx_inputs, sx_outputs, [s.name for s in inputs], [s.name for s in outputs])

"""SymPy to CasADi SX, one explicit rule per node type.

Anything without a rule raises :class:`ConversionError` naming the node, so an
unsupported construct never turns into Python control flow on a symbol (the
failure mode of ``lambdify`` into CasADi).
"""

from __future__ import annotations

from typing import Callable, Mapping

import casadi as ca
import sympy as sp
from sympy.core.function import AppliedUndef
from sympy.logic.boolalg import BooleanFalse, BooleanTrue

from ..process.errors import ConversionError
from ..symbolic.functions import Backlash, BacklashEnergy, Contact, Stop, StopEnergy


def backlash(u, w):
    """Branch-free dead zone: u - clip(u, -w, w); its CasADi derivative is piecewise constant."""
    return u - ca.fmax(-w, ca.fmin(w, u))


def backlash_energy(u, w):
    """Potential of the backlash spring in CasADi: ``max(|u| - w, 0)**2 / 2``."""
    excess = ca.fmax(ca.fabs(u) - w, 0)
    return 0.5 * excess * excess


def contact(u, w):
    """1 where the teeth touch (``|u| > w``), else 0, in CasADi."""
    return ca.if_else(ca.fabs(u) > w, 1, 0)


def stop(u, w):
    """One-sided stop max(u - w, 0): branch-free, its derivative piecewise constant."""
    return ca.fmax(u - w, 0)


def stop_energy(u, w):
    """Potential of a one-sided stop in CasADi: ``max(u - w, 0)**2 / 2``."""
    engaged = ca.fmax(u - w, 0)
    return 0.5 * engaged * engaged


def _heaviside(x, h0=0.5):
    return ca.if_else(x > 0, 1, ca.if_else(x == 0, h0, 0))


def _fold(op):
    def apply(*args):
        result = args[0]
        for arg in args[1:]:
            result = op(result, arg)
        return result

    return apply


def _power(base, exponent: sp.Expr, convert):
    if exponent == sp.Rational(1, 2):
        return ca.sqrt(base)
    if exponent == -sp.Rational(1, 2):
        return 1 / ca.sqrt(base)
    if exponent.is_Integer:
        n = int(exponent)
        if n == -1:
            return 1 / base
        if 0 < n <= 4:
            result = base
            for _ in range(n - 1):
                result = result * base
            return result
        return ca.constpow(base, n)
    return ca.power(base, convert(exponent))


FUNCTIONS: dict[type, Callable] = {
    sp.sin: ca.sin, sp.cos: ca.cos, sp.tan: ca.tan,
    sp.asin: ca.asin, sp.acos: ca.acos, sp.atan: ca.atan,
    sp.sinh: ca.sinh, sp.cosh: ca.cosh, sp.tanh: ca.tanh,
    sp.exp: ca.exp, sp.log: ca.log, sp.Abs: ca.fabs, sp.sign: ca.sign,
    sp.atan2: ca.atan2, sp.floor: ca.floor, sp.ceiling: ca.ceil,
    sp.Min: _fold(ca.fmin), sp.Max: _fold(ca.fmax),
    sp.Heaviside: _heaviside,
    Backlash: backlash, BacklashEnergy: backlash_energy, Contact: contact,
    Stop: stop, StopEnergy: stop_energy,
}

RELATIONS: dict[type, Callable] = {
    sp.StrictGreaterThan: lambda a, b: a > b,
    sp.GreaterThan: lambda a, b: a >= b,
    sp.StrictLessThan: lambda a, b: a < b,
    sp.LessThan: lambda a, b: a <= b,
    sp.Equality: lambda a, b: a == b,
    sp.Unequality: lambda a, b: a != b,
}


class SympyToCasadi:
    """Memoised converter from SymPy expressions to CasADi SX.

    ``symbols`` maps SymPy symbols to SX; ``definitions`` maps named
    coefficients (symbols or applied undefined functions such as ``k_u1(t)``)
    to the SymPy expressions they stand for. Factors and terms that depend on
    ``parameters`` only are grouped into one subtree of each product and sum,
    so ``casadi.extract_parametric`` can hoist them out of time-stepping loops.
    """

    def __init__(self, symbols: Mapping[sp.Basic, ca.SX], definitions: Mapping[sp.Basic, sp.Expr] | None = None,
                 parameters=()):
        self._symbols = dict(symbols)
        self._definitions = dict(definitions or {})
        self._parameters = frozenset(parameters)
        self._memo: dict[sp.Basic, ca.SX] = {}

    def __call__(self, expr) -> ca.SX:
        expr = sp.sympify(expr)
        cached = self._memo.get(expr)
        if cached is None:
            cached = self._convert(expr)
            self._memo[expr] = cached
        return cached

    def vector(self, exprs) -> ca.SX:
        """A column of the converted expressions (an empty 0 x 1 SX for none)."""
        return ca.vertcat(*[self(e) for e in exprs]) if len(exprs) else ca.SX(0, 1)

    def _convert(self, expr: sp.Basic) -> ca.SX:
        if expr in self._symbols:
            return self._symbols[expr]
        if expr in self._definitions:
            return self(self._definitions[expr])
        if isinstance(expr, sp.Symbol):
            raise ConversionError(f"undeclared symbol '{expr}' in the model equations")
        if isinstance(expr, AppliedUndef):
            raise ConversionError(f"undefined function '{expr}' in the model equations")
        if expr.is_Number or expr in (sp.pi, sp.E):
            if not expr.is_real or not expr.is_finite:
                raise ConversionError(f"non-real or infinite constant '{expr}'")
            return ca.SX(float(expr))
        if isinstance(expr, sp.Add):
            return self._grouped(expr.args, lambda a, b: a + b)
        if isinstance(expr, sp.Mul):
            return self._grouped(expr.args, lambda a, b: a * b)
        if isinstance(expr, sp.Pow):
            return _power(self(expr.base), expr.exp, self)
        if isinstance(expr, sp.Piecewise):
            return self._piecewise(expr)
        if isinstance(expr, (BooleanTrue, BooleanFalse)):
            return ca.SX(1.0 if expr else 0.0)
        if isinstance(expr, sp.And):
            return _fold(ca.logic_and)(*[self(a) for a in expr.args])
        if isinstance(expr, sp.Or):
            return _fold(ca.logic_or)(*[self(a) for a in expr.args])
        if isinstance(expr, sp.Not):
            return ca.logic_not(self(expr.args[0]))
        relation = RELATIONS.get(type(expr))
        if relation is not None:
            return relation(self(expr.lhs), self(expr.rhs))
        function = FUNCTIONS.get(type(expr))
        if function is not None:
            return function(*[self(a) for a in expr.args])
        raise ConversionError(f"no CasADi rule for SymPy node '{type(expr).__name__}' in '{expr}'")

    def _is_parametric(self, expr: sp.Basic) -> bool:
        if expr in self._definitions:
            return False
        symbols = expr.free_symbols
        return bool(self._parameters) and symbols <= self._parameters and not expr.atoms(AppliedUndef)

    def _grouped(self, args, op) -> ca.SX:
        parametric = [a for a in args if self._is_parametric(a)]
        rest = [a for a in args if not self._is_parametric(a)]
        parts = []
        if parametric:
            parts.append(_fold(op)(*[self(a) for a in parametric]))
        parts += [self(a) for a in rest]
        return _fold(op)(*parts)

    def _piecewise(self, expr: sp.Piecewise) -> ca.SX:
        result = ca.SX(float("nan"))
        for value, condition in reversed(expr.args):
            if condition == sp.true:
                result = self(value)
            else:
                result = ca.if_else(self(condition), self(value), result)
        return result

"""Leaf formulas: sympy expressions of a leaf's geometry h(x, xdot) and Finsler energy L(x, xdot).

Formulas are strings in Python/sympy arithmetic syntax over the symbols ``x`` (task variable), ``xdot``
(its velocity) and the parameter names of :mod:`fabgen.params`; ``sgn`` is the signum function. They are
parsed here, checked against the rules of optimization fabrics, and turned into CasADi expressions.

Parsing runs nothing: :func:`ast.parse` only builds a syntax tree of the text, and a whitelist walk
turns that tree into sympy objects. Allowed are numbers, the symbols above, ``+ - * / **``, unary ``-``
and ``+``, parentheses and calls of the functions of ``_FUNCTIONS``; everything else (other names,
attributes, subscripts, keywords, strings, comparisons, ...) is a :class:`FormulaError`. The size of the
text, the nesting depth, integer literals, exponents and every constant part are bounded *before* sympy
evaluates anything, so no formula can trigger a huge exact (bignum) computation.

Rules (Ratliff et al., "Optimization fabrics"), checked numerically at seeded random samples
``x in [0.02, 3]``, ``xdot in [-3, 3]``, ``lambda in [0.2, 5]`` and parameters drawn inside their bounds:

* geometry ``h`` is homogeneous of degree 2 in ``xdot``: ``h(x, lambda xdot) = lambda^2 h(x, xdot)``;
* the Finsler energy ``L`` is non-negative and homogeneous of degree 2 in ``xdot``;
* the leaf metric ``M = d^2 L / d xdot^2`` is positive semi-definite (``>= 0`` for a scalar leaf).

A violation raises :class:`FormulaError` naming the rule, the leaf and a sample that breaks it.
"""

from __future__ import annotations

import ast
import math
import operator
from collections.abc import Callable
from dataclasses import dataclass
from functools import reduce

import casadi as ca
import numpy as np
import sympy as sp

from ..params import PARAMETERS, PARAM_NAMES
from .errors import FormulaError

X = sp.Symbol("x")
XDOT = sp.Symbol("xdot")
_PARAM_SYMBOLS = {name: sp.Symbol(name) for name in PARAM_NAMES}
_SYMBOLS = {"x": X, "xdot": XDOT, **_PARAM_SYMBOLS}

#: longest formula text accepted (characters)
MAX_LENGTH = 2000
#: deepest nesting of the formula's syntax tree (a chain of n binary operators nests n levels)
MAX_DEPTH = 50
#: largest integer literal
MAX_INTEGER = 10**15
#: largest magnitude of a constant exponent
MAX_EXPONENT = 100
#: every constant part c of a formula has c = 0 or 1/MAX_MAGNITUDE <= |c| <= MAX_MAGNITUDE
MAX_MAGNITUDE = 1e300
#: most arguments of one call of Max or Min
MAX_FUNCTION_ARGS = 8
#: most bits of an exact rational's numerator or denominator, in the formula, in a power's base (times
#: the exponent) and in a function's arguments
MAX_BITS = 4096


def _sgn(v: float) -> float:
    """``sign(v)`` as sympy defines it (0 at 0)."""
    return math.copysign(1.0, v) if v else 0.0


@dataclass(frozen=True)
class _Function:
    """A function a formula may call: its sympy form, its float form (for constant arguments), arity."""

    sympy: Callable[..., sp.Expr]
    value: Callable[..., float]
    min_args: int = 1
    #: at most this many arguments
    max_args: int = 1


_FUNCTIONS = {"sgn": _Function(sp.sign, _sgn), "sign": _Function(sp.sign, _sgn),
              "exp": _Function(sp.exp, math.exp), "log": _Function(sp.log, math.log),
              "tanh": _Function(sp.tanh, math.tanh), "sqrt": _Function(sp.sqrt, math.sqrt),
              "Abs": _Function(sp.Abs, abs), "abs": _Function(sp.Abs, abs),
              # unevaluated: sympy would flatten nested Max/Min and compare every pair of arguments (minutes)
              "Max": _Function(lambda *a: sp.Max(*a, evaluate=False), max, 2, MAX_FUNCTION_ARGS),
              "Min": _Function(lambda *a: sp.Min(*a, evaluate=False), min, 2, MAX_FUNCTION_ARGS)}
_SIGN = sp.Function("casadi_sign")
_CASADI = {"casadi_sign": ca.sign, "exp": ca.exp, "log": ca.log, "tanh": ca.tanh, "sqrt": ca.sqrt, "Abs": ca.fabs,
           "Max": lambda *a: reduce(ca.fmax, a), "Min": lambda *a: reduce(ca.fmin, a)}

#: the binary operators a formula may use (applied to sympy objects, and to floats for constant parts)
_SYMPY_OPS = {ast.Add: operator.add, ast.Sub: operator.sub, ast.Mult: operator.mul, ast.Div: operator.truediv,
              ast.Pow: operator.pow}
#: what the syntax nodes a formula may not contain are called in error messages
_FORBIDDEN = {ast.Attribute: "attribute access", ast.Subscript: "subscript", ast.Lambda: "lambda",
              ast.Compare: "comparison", ast.BoolOp: "boolean operator", ast.IfExp: "conditional expression",
              ast.ListComp: "comprehension", ast.SetComp: "comprehension", ast.DictComp: "comprehension",
              ast.GeneratorExp: "comprehension", ast.NamedExpr: "assignment expression (:=)",
              ast.JoinedStr: "f-string", ast.List: "list", ast.Tuple: "tuple", ast.Set: "set", ast.Dict: "dict",
              ast.Await: "await", ast.Yield: "yield", ast.YieldFrom: "yield"}
#: how the operators a formula may not use are written
_OPERATORS = {ast.FloorDiv: "//", ast.Mod: "%", ast.MatMult: "@", ast.BitXor: "^", ast.BitAnd: "&", ast.BitOr: "|",
              ast.LShift: "<<", ast.RShift: ">>", ast.Not: "not", ast.Invert: "~"}


@dataclass(frozen=True)
class LeafTerms:
    """Geometry and Finsler energy of a leaf family, as sympy expressions."""

    family: str
    geometry: sp.Expr
    energy: sp.Expr


def _shorten(text: str, limit: int = 60) -> str:
    """``repr`` of a part of a formula, cut to ``limit`` characters for error messages."""
    return repr(text if len(text) <= limit else text[:limit - 3] + "...")


def _bits(expr: sp.Expr) -> int:
    """Bits of the largest numerator or denominator among the exact rationals of ``expr``."""
    return max((max(abs(r.p).bit_length(), r.q.bit_length()) for r in expr.atoms(sp.Rational)), default=0)


@dataclass(frozen=True)
class _Term:
    """A parsed part of a formula; ``value`` is its float value when the part is a constant."""

    expr: sp.Expr
    value: float | None = None


class _Builder:
    """Whitelist walk from a formula's syntax tree to a sympy expression (see the module docstring)."""

    def __init__(self, text: str, leaf: str, what: str, column_shift: int):
        self.text, self.leaf, self.what, self.shift = text, leaf, what, column_shift

    def fail(self, message: str) -> FormulaError:
        """The error for this formula: leaf family, field, then what is wrong."""
        return FormulaError(f"leaf {self.leaf!r}: {self.what} formula: {message}")

    def part(self, node: ast.AST) -> str:
        """The offending part of the text and where it starts."""
        seg = _shorten(ast.get_source_segment(self.text, node) or type(node).__name__)
        line = f"line {node.lineno}, " if node.lineno > 1 else ""
        col = node.col_offset + 1 + (self.shift if node.lineno == 1 else 0)
        return f"{seg} ({line}column {col})"

    def build(self, node: ast.AST, depth: int = 1) -> _Term:
        """The sympy term of a syntax node at nesting ``depth``, or the error for a node off the whitelist."""
        if depth > MAX_DEPTH:
            raise self.fail(f"nests deeper than {MAX_DEPTH} levels at {self.part(node)}; "
                            f"split it into fewer, simpler terms")
        if isinstance(node, ast.Constant):
            return self.constant(node)
        if isinstance(node, ast.Name):
            return self.name(node)
        if isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.USub, ast.UAdd)):
            a = self.build(node.operand, depth + 1)
            if isinstance(node.op, ast.UAdd):
                return a
            return _Term(-a.expr, None if a.value is None else -a.value)
        if isinstance(node, ast.BinOp) and type(node.op) in _SYMPY_OPS:
            return self.binop(node, self.build(node.left, depth + 1), self.build(node.right, depth + 1))
        if isinstance(node, ast.Call):
            return self.call(node, depth)
        if isinstance(node, (ast.UnaryOp, ast.BinOp)):
            op = _OPERATORS.get(type(node.op), type(node.op).__name__)
            hint = "; write powers as a**b" if op == "^" else ""
            raise self.fail(f"operator {op!r} is not allowed in {self.part(node)}; allowed: + - * / ** "
                            f"and unary - +{hint}")
        kind = _FORBIDDEN.get(type(node), f"syntax {type(node).__name__}")
        raise self.fail(f"{kind} is not allowed: {self.part(node)}; a formula is arithmetic (+ - * / **) "
                        f"of numbers, {self.allowed()}")

    @staticmethod
    def allowed() -> str:
        """The names and functions a formula may use, for error messages."""
        return f"names x, xdot, {', '.join(PARAM_NAMES)} and calls of {', '.join(_FUNCTIONS)}"

    def constant(self, node: ast.Constant) -> _Term:
        """A real number literal (integers up to ``MAX_INTEGER``, finite floats up to ``MAX_MAGNITUDE``)."""
        v = node.value
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            kind = {str: "string", bytes: "bytes", complex: "complex number"}.get(type(v), "constant")
            raise self.fail(f"{kind} {self.part(node)} is not allowed; numbers are real literals like 2 or 0.5")
        if isinstance(v, int):
            if abs(v) > MAX_INTEGER:
                raise self.fail(f"integer literal {self.part(node)} is larger than {MAX_INTEGER:.0e}; "
                                f"write it as a float (e.g. 1e18)")
            return _Term(sp.Integer(v), float(v))
        if not math.isfinite(v) or abs(v) > MAX_MAGNITUDE:
            raise self.fail(f"number {self.part(node)} is larger than {MAX_MAGNITUDE:g}")
        literal = ast.get_source_segment(self.text, node).replace("_", "")
        if 0 < abs(v) < 1 / MAX_MAGNITUDE or (v == 0 and any(c in "123456789" for c in literal.lower().split("e")[0])):
            raise self.fail(f"number {self.part(node)} is smaller than {1 / MAX_MAGNITUDE:g} in magnitude; write 0 "
                            "for zero")
        # from the literal's own digits, as sympy's parser reads a float literal
        return _Term(sp.Float(literal), v)

    def name(self, node: ast.Name) -> _Term:
        """One of the symbols ``x``, ``xdot`` and the parameter names."""
        if node.id in _SYMBOLS:
            return _Term(_SYMBOLS[node.id])
        if node.id in _FUNCTIONS:
            raise self.fail(f"function {node.id!r} must be called, as in {node.id}(x): {self.part(node)}")
        raise self.fail(f"name {node.id!r} is not allowed (unknown symbol) at {self.part(node)}; allowed: x, xdot, "
                        f"{', '.join(PARAM_NAMES)}; functions: {', '.join(_FUNCTIONS)}")

    def check_value(self, node: ast.AST, value: complex | float, zero_ok: bool) -> float:
        """A constant part's float value, or an error if it is not real, too large or too small."""
        if isinstance(value, complex):
            raise self.fail(f"constant part {self.part(node)} is not a real number")
        if not math.isfinite(value) or abs(value) > MAX_MAGNITUDE:
            raise self.fail(f"constant part {self.part(node)} is larger than {MAX_MAGNITUDE:g} in magnitude")
        if (value == 0 and not zero_ok) or 0 < abs(value) < 1 / MAX_MAGNITUDE:
            raise self.fail(f"constant part {self.part(node)} is smaller than {1 / MAX_MAGNITUDE:g} in magnitude")
        return value

    def check_bits(self, node: ast.AST, expr: sp.Expr, factor: float = 1) -> None:
        """Refuse exact rationals whose exact arithmetic would get expensive (see ``MAX_BITS``)."""
        bits = factor * _bits(expr)
        if bits > MAX_BITS:
            raise self.fail(f"{self.part(node)} would build an exact number of about {bits:.0f} bits; the limit "
                            f"is {MAX_BITS} (write such numbers as floats)")

    def sympy(self, node: ast.AST, build: Callable[..., sp.Expr], *args: sp.Expr) -> sp.Expr:
        """Build one sympy node; sympy's own refusals (e.g. Max of a non-real argument) name the part."""
        try:
            return build(*args)
        except (ValueError, TypeError, ArithmeticError) as e:
            raise self.fail(f"{self.part(node)} is not a real expression: {e}") from None

    def binop(self, node: ast.BinOp, a: _Term, b: _Term) -> _Term:
        """``a op b`` for ``+ - * / **``; bounds are checked before sympy evaluates anything."""
        op = type(node.op)
        if op is ast.Pow and b.value is not None:
            if abs(b.value) > MAX_EXPONENT:
                raise self.fail(f"exponent of {self.part(node)} is {b.value:.3g}; the limit is +-{MAX_EXPONENT}")
            self.check_bits(node, a.expr, max(abs(b.value), 1))
        if op is ast.Div and b.value == 0:
            raise self.fail(f"division by zero in {self.part(node)}")
        value = None
        if a.value is not None and b.value is not None:
            try:
                value = _SYMPY_OPS[op](a.value, b.value)
            except ZeroDivisionError:
                raise self.fail(f"division by zero in {self.part(node)}") from None
            except OverflowError:
                raise self.fail(f"constant part {self.part(node)} is larger than {MAX_MAGNITUDE:g} "
                                f"in magnitude") from None
            # a product is zero only with a zero factor, a quotient or power only with a zero first operand;
            # any other zero is an underflow of a nonzero exact number
            exact_zero = op in (ast.Add, ast.Sub) or a.value == 0 or (op is ast.Mult and b.value == 0)
            value = self.check_value(node, value, zero_ok=exact_zero)
        # Python's operators on the sympy objects, as sympy's own parser applies them
        expr = self.sympy(node, _SYMPY_OPS[op], a.expr, b.expr)
        if value is not None:
            self.check_bits(node, expr)
        return _Term(expr, value)

    def call(self, node: ast.Call, depth: int) -> _Term:
        """A call of a function of ``_FUNCTIONS`` with positional arguments only."""
        if not isinstance(node.func, ast.Name) or node.func.id not in _FUNCTIONS:
            what = (f"function {node.func.id!r}" if isinstance(node.func, ast.Name)
                    else f"call of {self.part(node.func)}")
            raise self.fail(f"{what} is not allowed in {self.part(node)}; functions: {', '.join(_FUNCTIONS)}")
        name, fn = node.func.id, _FUNCTIONS[node.func.id]
        if node.keywords:
            raise self.fail(f"keyword arguments are not allowed in {self.part(node)}")
        if any(isinstance(a, ast.Starred) for a in node.args):
            raise self.fail(f"starred arguments are not allowed in {self.part(node)}")
        if not fn.min_args <= len(node.args) <= fn.max_args:
            want = str(fn.min_args) if fn.min_args == fn.max_args else f"{fn.min_args} to {fn.max_args}"
            raise self.fail(f"{name} takes {want} argument(s), got {len(node.args)} in {self.part(node)}")
        args = [self.build(a, depth + 1) for a in node.args]
        for a, arg in zip(node.args, args):
            self.check_bits(a, arg.expr)
        value = None
        if all(a.value is not None for a in args):
            try:
                value = fn.value(*(a.value for a in args))
            except OverflowError:
                raise self.fail(f"constant part {self.part(node)} is larger than {MAX_MAGNITUDE:g} "
                                f"in magnitude") from None
            except ValueError:
                raise self.fail(f"constant part {self.part(node)} is outside the domain of {name} "
                                f"(not a real number)") from None
            value = self.check_value(node, value, zero_ok=True)
        return _Term(self.sympy(node, fn.sympy, *(a.expr for a in args)), value)


def parse(text: str, *, leaf: str, what: str) -> sp.Expr:
    """Parse a formula string into a sympy expression without evaluating any code.

    The text is parsed by :func:`ast.parse` (which builds a syntax tree and runs nothing) and the tree
    is walked against a whitelist (see the module docstring); anything outside it, and any formula over
    the size, depth and magnitude bounds, raises a :class:`FormulaError` naming the leaf family ``leaf``,
    the field ``what`` (geometry or energy) and the offending part."""
    where = f"leaf {leaf!r}: {what} formula"
    if not isinstance(text, str):
        raise FormulaError(f"{where}: expected a string, got {type(text).__name__}")
    if len(text) > MAX_LENGTH:
        raise FormulaError(f"{where}: is {len(text)} characters long; the limit is {MAX_LENGTH}")
    body = text.strip()
    shift = len(text) - len(text.lstrip())
    try:
        tree = ast.parse(body, mode="eval")
    except SyntaxError as e:
        at = ""
        if e.offset:
            at = (f" at line {e.lineno}, column {e.offset}" if e.lineno and e.lineno > 1
                  else f" at column {e.offset + shift}")
        raise FormulaError(f"{where} {_shorten(text)} does not parse: {e.msg}{at}") from None
    except ValueError as e:  # null bytes, on older Python versions
        raise FormulaError(f"{where} {_shorten(text)} does not parse: {e}") from None
    except (RecursionError, MemoryError):
        raise FormulaError(f"{where} does not parse: nested too deeply (the limit is {MAX_DEPTH} levels)") from None
    builder = _Builder(body, leaf, what, shift)
    expr = builder.build(tree.body).expr
    builder.check_bits(tree.body, expr)
    if expr.has(sp.I, sp.zoo, sp.oo, sp.S.NegativeInfinity, sp.nan):
        raise FormulaError(f"{where}: {_shorten(body)} is not a finite real expression: sympy reduces it to "
                           f"{_shorten(str(expr))}")
    return expr


def to_casadi(expr: sp.Expr, x: ca.SX, xdot: ca.SX, params: ca.SX) -> ca.SX:
    """Turn a leaf formula into a CasADi expression of ``x``, ``xdot`` and the parameter vector."""
    args = [X, XDOT, *_PARAM_SYMBOLS.values()]
    # sympy prints sign() as a Python conditional; route it to CasADi's sign (derivative 0) instead
    expr = expr.replace(sp.sign, _SIGN)
    # x^e with a parameter exponent as exp(e log x): x >= X_FLOOR > 0, and one log(x) plus one exp per
    # exponent is shared by the energy, its derivatives and the geometry (pow() would be called for each)
    expr = expr.replace(lambda e: e.is_Pow and e.base == X and not e.exp.is_Number,
                        lambda e: sp.exp(e.exp * sp.log(X)))
    fn = sp.lambdify(args, expr, modules=[_CASADI])
    return fn(x, xdot, *[params[i] for i in range(len(PARAM_NAMES))]) + ca.SX(0)


def euler_lagrange(L: ca.SX, x: ca.SX, xdot: ca.SX) -> tuple[ca.SX, ca.SX]:
    """Equations of motion ``M xddot + f = 0`` of a Lagrangian ``L(x, xdot)``:
    ``M = d^2 L / d xdot^2``,  ``f = (d^2 L / dx dxdot) xdot - dL/dx``.
    (``sign`` has derivative 0 in CasADi: the metric of an s(xdot)-switched energy is exactly piecewise.)"""
    dL_dxdot = ca.jacobian(L, xdot)
    M = ca.jacobian(dL_dxdot, xdot)
    f = ca.jacobian(dL_dxdot, x) @ xdot - ca.jacobian(L, x).T
    return M, f


def _sample_params(rng: np.random.Generator, n: int) -> np.ndarray:
    out = np.empty((n, len(PARAMETERS)))
    for i, p in enumerate(PARAMETERS):
        if p.kind == "int":
            out[:, i] = rng.integers(int(p.low), int(p.high) + 1, n)
        elif p.log:
            out[:, i] = np.exp(rng.uniform(np.log(p.low), np.log(p.high), n))
        else:
            out[:, i] = rng.uniform(p.low, p.high, n)
    return out


def check_rules(terms: LeafTerms, n_samples: int = 200, seed: int = 0) -> None:
    """Check the fabric rules for a leaf family; raise :class:`FormulaError` on a violation."""
    x, xd, lam = ca.SX.sym("x"), ca.SX.sym("xdot"), ca.SX.sym("lam")
    th = ca.SX.sym("params", len(PARAM_NAMES))
    h = to_casadi(terms.geometry, x, xd, th)
    L = to_casadi(terms.energy, x, xd, th)
    M, _ = euler_lagrange(L, x, xd)
    h_s = ca.substitute(h, xd, lam * xd)
    L_s = ca.substitute(L, xd, lam * xd)
    F = ca.Function("rules", [x, xd, lam, th], [h, h_s, L, L_s, M])
    rng = np.random.default_rng(seed)
    xs = rng.uniform(0.02, 3.0, n_samples)
    vs = rng.uniform(-3.0, 3.0, n_samples)
    ls = rng.uniform(0.2, 5.0, n_samples)
    ps = _sample_params(rng, n_samples)
    leaf = terms.family
    for xv, vv, lv, pv in zip(xs, vs, ls, ps):
        hv, hsv, Lv, Lsv, Mv = (float(a) for a in F(xv, vv, lv, pv))
        at = f"at x={xv:.3g}, xdot={vv:.3g}, lambda={lv:.3g}"
        if not all(np.isfinite([hv, hsv, Lv, Lsv, Mv])):
            raise FormulaError(f"leaf {leaf!r}: formulas give a non-finite value {at}")
        if abs(hsv - lv**2 * hv) > 1e-8 * (1 + abs(hsv)):
            raise FormulaError(f"leaf {leaf!r} breaks the rule 'geometry h homogeneous of degree 2 in xdot': "
                               f"h(x, lambda*xdot) = {hsv:.6g} but lambda^2*h(x, xdot) = {lv**2 * hv:.6g} {at}")
        if Lv < -1e-12:
            raise FormulaError(f"leaf {leaf!r} breaks the rule 'Finsler energy non-negative': L = {Lv:.6g} {at}")
        if abs(Lsv - lv**2 * Lv) > 1e-8 * (1 + abs(Lsv)):
            raise FormulaError(f"leaf {leaf!r} breaks the rule 'Finsler energy homogeneous of degree 2 in xdot': "
                               f"L(x, lambda*xdot) = {Lsv:.6g} but lambda^2*L(x, xdot) = {lv**2 * Lv:.6g} {at}")
        if Mv < -1e-12:
            raise FormulaError(f"leaf {leaf!r} breaks the rule 'leaf metric positive semi-definite': "
                               f"M = d2L/dxdot2 = {Mv:.6g} {at}")

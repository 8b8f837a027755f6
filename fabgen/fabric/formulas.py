"""Leaf formulas: sympy expressions of a leaf's geometry h(x, xdot) and Finsler energy L(x, xdot).

Formulas are strings in sympy syntax over the symbols ``x`` (task variable), ``xdot`` (its velocity) and
the parameter names of :mod:`fabgen.params`; ``sgn`` is the signum function. They are parsed here,
checked against the rules of optimization fabrics, and turned into CasADi expressions.

Rules (Ratliff et al., "Optimization fabrics"), checked numerically at seeded random samples
``x in [0.02, 3]``, ``xdot in [-3, 3]``, ``lambda in [0.2, 5]`` and parameters drawn inside their bounds:

* geometry ``h`` is homogeneous of degree 2 in ``xdot``: ``h(x, lambda xdot) = lambda^2 h(x, xdot)``;
* the Finsler energy ``L`` is non-negative and homogeneous of degree 2 in ``xdot``;
* the leaf metric ``M = d^2 L / d xdot^2`` is positive semi-definite (``>= 0`` for a scalar leaf).

A violation raises :class:`FormulaError` naming the rule, the leaf and a sample that breaks it.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np
import sympy as sp

from ..params import PARAMETERS, PARAM_NAMES

X = sp.Symbol("x")
XDOT = sp.Symbol("xdot")
_PARAM_SYMBOLS = {name: sp.Symbol(name) for name in PARAM_NAMES}
_FUNCTIONS = {"sgn": sp.sign, "sign": sp.sign, "exp": sp.exp, "log": sp.log, "tanh": sp.tanh, "sqrt": sp.sqrt,
              "Abs": sp.Abs, "abs": sp.Abs, "Max": sp.Max, "Min": sp.Min}
_SIGN = sp.Function("casadi_sign")
_CASADI = {"casadi_sign": ca.sign, "exp": ca.exp, "log": ca.log, "tanh": ca.tanh, "sqrt": ca.sqrt, "Abs": ca.fabs,
           "Max": ca.fmax, "Min": ca.fmin}


class FormulaError(ValueError):
    """A leaf formula that does not parse or breaks a rule of optimization fabrics."""


@dataclass(frozen=True)
class LeafTerms:
    """Geometry and Finsler energy of a leaf family, as sympy expressions."""

    family: str
    geometry: sp.Expr
    energy: sp.Expr


def parse(text: str, *, leaf: str, what: str) -> sp.Expr:
    """Parse a formula string; unknown symbols get an error listing the allowed ones."""
    local = {"x": X, "xdot": XDOT, **_PARAM_SYMBOLS, **_FUNCTIONS}
    try:
        expr = sp.sympify(text, locals=local, rational=False)
    except (sp.SympifyError, SyntaxError, TypeError) as e:
        raise FormulaError(f"leaf {leaf!r}: {what} formula {text!r} does not parse: {e}") from None
    if not isinstance(expr, sp.Expr):
        raise FormulaError(f"leaf {leaf!r}: {what} formula {text!r} is not an expression")
    allowed = {X, XDOT, *_PARAM_SYMBOLS.values()}
    unknown = sorted(str(s) for s in expr.free_symbols - allowed)
    if unknown:
        raise FormulaError(f"leaf {leaf!r}: {what} formula uses unknown symbol(s) {', '.join(unknown)}; allowed: "
                           f"x, xdot, {', '.join(PARAM_NAMES)}; functions: {', '.join(_FUNCTIONS)}")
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

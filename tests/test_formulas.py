"""Leaf formulas: parsing, fabric-rule checks, custom formulas in a spec."""

import math

import casadi as ca
import pytest
import sympy as sp
import yaml

from fabgen.fabric import build_tree
from fabgen.fabric.formulas import FormulaError, parse, to_casadi
from fabgen.fabric.leaves.family import default_energy, default_geometry
from fabgen.fabric.leaves.obstacles import ObstacleLeaves
from fabgen.params import PARAM_NAMES
from fabgen.spec import SPECS_DIR, LeafFormulas, parse_spec

X, XDOT = sp.Symbol("x"), sp.Symbol("xdot")
P = {n: sp.Symbol(n) for n in PARAM_NAMES}
#: a parameter vector with distinct values, by name
VALUES = {n: 0.05 + 0.01 * i for i, n in enumerate(PARAM_NAMES)} | {"beta_geo_col": 3, "beta_fin_col": 2}


def test_valid_custom_formula_is_accepted_and_used():
    d = yaml.safe_load((SPECS_DIR / "panda.yaml").read_text())
    d["max_obstacles"] = 1
    d["formulas"] = {"obstacles": {"geometry": "-2 * k_geo_col / x**beta_geo_col * xdot**2",
                                   "energy": "k_fin_col * exp(-x) * (-0.5 * (sgn(xdot) - 1)) * xdot**2"}}
    leaf = ObstacleLeaves(LeafFormulas(**d["formulas"]["obstacles"]))
    M, f, f_le, L = (float(v) for v in leaf.scalar_function(0.5, -1.0, [0.2, 0.1] + [0.03] * 5 + [3] * 6
                                                             + [0.5, 0.01, 6.5, 0.05, 15, 1, 5]))
    import math
    assert M == pytest.approx(2 * 0.03 * math.exp(-0.5))
    assert f == pytest.approx(M * -2 * 0.1 / 0.5**3)
    tree = build_tree(parse_spec(d))
    assert tree.function.n_in() == len(tree.layout.inputs) == 9


@pytest.mark.parametrize("geometry,energy,rule", [
    ("-k_geo_col / x**beta_geo_col * xdot**3", None, "geometry h homogeneous of degree 2"),
    ("-k_geo_col / x * xdot", None, "geometry h homogeneous of degree 2"),
    (None, "k_fin_col / x * xdot**4", "Finsler energy homogeneous of degree 2"),
    (None, "-k_fin_col / x * xdot**2", "Finsler energy non-negative"),
    (None, "k_fin_col * (1 + tanh(xdot)) * xdot**2", "homogeneous|positive semi-definite"),
])
def test_rule_violations_are_rejected_with_rule_and_leaf(geometry, energy, rule):
    with pytest.raises(FormulaError, match=rf"leaf 'obstacles'.*{rule}"):
        ObstacleLeaves(LeafFormulas(geometry, energy))


def test_unknown_symbol_and_parse_errors():
    with pytest.raises(FormulaError, match="name 'k_geo_obst' is not allowed.*allowed: x, xdot"):
        ObstacleLeaves(LeafFormulas("-k_geo_obst * xdot**2", None))
    with pytest.raises(FormulaError, match="does not parse"):
        ObstacleLeaves(LeafFormulas("-k_geo_col * (xdot**2", None))


@pytest.mark.parametrize("suffix", ["col", "limit", "self"])
def test_default_formulas_build_the_same_sympy_trees_as_sympy_arithmetic(suffix):
    """The parser applies Python's operators to sympy objects as sympy's own parser did: the default formulas
    give the identical expression trees (so the generated planners are unchanged)."""
    k_geo, b_geo = P[f"k_geo_{suffix}"], P[f"beta_geo_{suffix}"]
    k_fin, b_fin = P[f"k_fin_{suffix}"], P[f"beta_fin_{suffix}"]
    h = -k_geo / X**b_geo * XDOT**2
    L = k_fin / X**b_fin * (-sp.Float("0.5") * (sp.sign(XDOT) - 1)) * XDOT**2
    for text, want in ((default_geometry(suffix), h), (default_energy(suffix), L)):
        got = parse(text, leaf=suffix, what="geometry")
        assert sp.srepr(got) == sp.srepr(want) and sp.simplify(got - want) == 0


def test_custom_formula_with_other_constants_parses_passes_rules_and_equals_hand_built():
    geometry = "-0.7 * k_geo_col / x**(beta_geo_col + 1) * xdot**2"
    energy = "2.5e0 * k_fin_col * exp(-x / 3) * (-0.5 * (sgn(xdot) - 1)) * xdot**2 / (1 + tanh(x))"
    leaf = ObstacleLeaves(LeafFormulas(geometry, energy))   # passes the fabric rules
    h = -0.7 * P["k_geo_col"] / X**(P["beta_geo_col"] + 1) * XDOT**2
    c = 2.5 * P["k_fin_col"] * sp.exp(-X / 3) / (1 + sp.tanh(X))
    assert sp.simplify(leaf.terms.geometry - h) == 0
    assert sp.simplify(leaf.terms.energy - c * (1 - sp.sign(XDOT)) / 2 * XDOT**2) == 0
    # approaching (xdot < 0): L = c(x) xdot^2, so M = 2 c(x) and f = M h
    x, v = 0.5, -1.0
    M, f, _, L = (float(a) for a in leaf.scalar_function(x, v, [VALUES[n] for n in PARAM_NAMES]))
    c_num = 2.5 * VALUES["k_fin_col"] * math.exp(-x / 3) / (1 + math.tanh(x))
    assert L == pytest.approx(c_num * v**2) and M == pytest.approx(2 * c_num)
    assert f == pytest.approx(M * -0.7 * VALUES["k_geo_col"] / x**4 * v**2)


def test_every_function_reaches_casadi_with_its_value():
    text = ("sgn(xdot) + sign(x - 1) + exp(-x) + log(1 + x) + tanh(xdot) + sqrt(x) + abs(xdot) + Abs(x - 2)"
            " + Max(x, xdot, k_geo_col, 0.25) + Min(x, -xdot, 2) + +x - -x")
    sx = [ca.SX.sym(n) for n in ("x", "xdot")]
    th = ca.SX.sym("params", len(PARAM_NAMES))
    F = ca.Function("f", [*sx, th], [to_casadi(parse(text, leaf="obstacles", what="energy"), *sx, th)])
    for x, v in ((0.7, -1.3), (2.5, 0.4)):
        want = (math.copysign(1, v) + math.copysign(1, x - 1) + math.exp(-x) + math.log(1 + x) + math.tanh(v)
                + math.sqrt(x) + abs(v) + abs(x - 2) + max(x, v, VALUES["k_geo_col"], 0.25) + min(x, -v, 2) + 2 * x)
        assert float(F(x, v, [VALUES[n] for n in PARAM_NAMES])) == pytest.approx(want, rel=1e-12)


def test_whitespace_and_literal_forms_are_read_as_numbers():
    base = parse("k_fin_col * xdot**2", leaf="obstacles", what="energy")
    assert parse("  k_fin_col * xdot**2\n", leaf="obstacles", what="energy") == base   # YAML block scalars
    assert parse("1_000 * 1e-3 * k_fin_col * xdot**2", leaf="obstacles", what="energy") == 1.0 * base
    assert parse("(1/4) * 4 * k_fin_col * xdot**2", leaf="obstacles", what="energy") == base

"""Leaf formulas: parsing, fabric-rule checks, custom formulas in a spec."""


import pytest
import yaml

from fabgen.fabric import build_tree
from fabgen.fabric.formulas import FormulaError
from fabgen.fabric.leaves.obstacles import ObstacleLeaves
from fabgen.spec import SPECS_DIR, LeafFormulas, parse_spec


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
    assert build_tree(parse_spec(d)).function.n_in() == 5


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
    with pytest.raises(FormulaError, match="unknown symbol.*k_geo_obst.*allowed: x, xdot"):
        ObstacleLeaves(LeafFormulas("-k_geo_obst * xdot**2", None))
    with pytest.raises(FormulaError, match="does not parse"):
        ObstacleLeaves(LeafFormulas("-k_geo_col * (xdot**2", None))

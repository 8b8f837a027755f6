import numpy as np
import pytest

from fabgen import params


def test_table1_search_space():
    tuned = params.tuned_parameters()
    assert len(tuned) == 18
    by = {p.name: p for p in tuned}
    assert (by["m_base"].low, by["m_base"].high, by["m_base"].manual) == (0, 1, 0.2)
    for fam in ("col", "limit", "self"):
        for kind in ("geo", "fin"):
            k, b = by[f"k_{kind}_{fam}"], by[f"beta_{kind}_{fam}"]
            assert (k.low, k.high, k.kind, k.log) == (0.01, 1, "float", True)
            assert (b.low, b.high, b.kind, b.log) == (1, 5, "int", False)
    assert (by["B_max"].low, by["B_max"].high, by["B_max"].manual) == (5, 20, 6.5)
    assert (by["ex_factor"].low, by["ex_factor"].high) == (1, 30)
    assert (by["r_shift"].low, by["r_shift"].high) == (0.01, 0.1)


def test_vector_from_dict_and_errors():
    v = params.vector_from({"B_max": 10.0})
    assert v[params.index("B_max")] == 10.0
    assert v[params.index("m_base")] == 0.2
    with pytest.raises(KeyError, match="valid names"):
        params.vector_from({"nope": 1})
    with pytest.raises(ValueError, match="shape"):
        params.vector_from(np.zeros(3))
    with pytest.raises(ValueError, match="non-finite"):
        params.vector_from({"B_max": float("nan")})
    with pytest.raises(ValueError, match="outside its bounds"):
        params.vector_from({"B_max": 100.0}, check_bounds=True)
    d = params.as_dict(params.manual_vector())
    assert d["beta_geo_col"] == 3 and isinstance(d["beta_geo_col"], int)

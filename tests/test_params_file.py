"""Parameter-set files: YAML and JSON, by name, round trip, clear errors."""

from __future__ import annotations

import json

import numpy as np
import pytest

from fabgen.params import PARAM_NAMES, index, manual_vector
from fabgen.params_file import ParamsFileError, load_params_file, read_params_file, save_params_file


@pytest.mark.parametrize("suffix", [".yaml", ".json"])
def test_round_trip(tmp_path, suffix):
    vec = manual_vector()
    vec[index("k_geo_col")] = 0.123
    vec[index("beta_fin_col")] = 4
    path = save_params_file(tmp_path / f"best{suffix}", vec, {"trial": 7, "cost": 0.25})
    np.testing.assert_array_equal(load_params_file(path), vec)
    if suffix == ".json":
        doc = json.loads(path.read_text())
        assert list(doc["params"]) == list(PARAM_NAMES) and doc["meta"] == {"trial": 7, "cost": 0.25}
        assert doc["params"]["beta_fin_col"] == 4  # integers stay integers


def test_partial_and_bare_mappings(tmp_path):
    p = tmp_path / "partial.yaml"
    p.write_text("params: {B_max: 9.0}\n")
    expected = manual_vector()
    expected[index("B_max")] = 9.0
    np.testing.assert_array_equal(load_params_file(p), expected)
    bare = tmp_path / "bare.json"
    bare.write_text('{"B_max": 9.0}')
    np.testing.assert_array_equal(load_params_file(bare), expected)


@pytest.mark.parametrize("text, match", [
    ("params: {k_geo: 1}\n", "unknown parameter 'k_geo'"),
    ("params: [1, 2]\n", "must hold a mapping"),
    ("params: {B_max: .nan}\n", "non-finite"),
    ("params: {B_max: [\n", "malformed YAML"),
    ("params: {B_max: '8'}\n", "B_max = '8' is not a number"),
    ("params: {B_max: true}\n", "B_max = True is not a number"),
    ("a: &x {B_max: 8}\nparams: *x\n", "aliases .* are not allowed"),
    ("params: !!python/object/apply:os.system [touch pwned]\n", "malformed YAML"),
])
def test_errors(tmp_path, text, match):
    p = tmp_path / "bad.yaml"
    p.write_text(text)
    with pytest.raises(ParamsFileError, match=match):
        load_params_file(p)
    with pytest.raises(ParamsFileError, match="does not exist"):
        load_params_file(tmp_path / "missing.yaml")


def test_file_size_and_encoding_are_bounded(tmp_path):
    big = tmp_path / "big.yaml"
    big.write_text("params: {B_max: 8}\n" + "#" * (1 << 20))
    with pytest.raises(ParamsFileError, match="more than the 1048576"):
        load_params_file(big)
    latin = tmp_path / "latin.yaml"
    latin.write_bytes(b"params: {B_max: 8} # \xe9\n")
    with pytest.raises(ParamsFileError, match="not UTF-8"):
        load_params_file(latin)


def test_the_planner_a_set_was_tuned_for(tmp_path):
    path = save_params_file(tmp_path / "best.yaml", manual_vector(), {"planner": "panda", "spec_hash": "ab" * 32})
    pf = read_params_file(path)
    assert (pf.planner, pf.spec_hash) == ("panda", "ab" * 32)
    assert pf.mismatch("panda", "ab" * 32) is None
    assert "tuned for planner panda (spec hash abababababab), not for planner ur5 (spec hash cdcdcdcdcdcd)" in \
        pf.mismatch("ur5", "cd" * 32)
    assert "not for planner panda (spec hash cdcdcdcdcdcd)" in pf.mismatch("panda", "cd" * 32)
    older = tmp_path / "older.yaml"   # written before meta.planner: the objective of its study names it
    older.write_text("params: {B_max: 8}\nmeta: {objective: {planner: ur5, spec_hash: ef}}\n")
    assert (read_params_file(older).planner, read_params_file(older).spec_hash) == ("ur5", "ef")
    for text in ("params: {B_max: 8}\n", "B_max: 8\n", "params: {B_max: 8}\nmeta: {trial: 3}\n"):
        older.write_text(text)
        pf = read_params_file(older)
        assert pf.planner is None and pf.spec_hash is None and pf.mismatch("panda", "ab") is None
        assert pf.vector[index("B_max")] == 8


@pytest.mark.parametrize("meta, match", [("[1, 2]", "meta must be a mapping"),
                                         ("{planner: 3}", "meta.planner must be a string, got 3"),
                                         ("{spec_hash: [a]}", "meta.spec_hash must be a string")])
def test_bad_meta_is_named(tmp_path, meta, match):
    p = tmp_path / "bad.yaml"
    p.write_text(f"params: {{B_max: 8}}\nmeta: {meta}\n")
    with pytest.raises(ParamsFileError, match=match):
        read_params_file(p)

"""Parameter-set files: YAML and JSON, by name, round trip, clear errors."""

from __future__ import annotations

import json

import numpy as np
import pytest

from fabgen.params import PARAM_NAMES, index, manual_vector
from fabgen.params_file import ParamsFileError, load_params_file, save_params_file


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

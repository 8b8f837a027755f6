"""The shipped Panda planner keeps its C API and its outputs (tests/_golden.py pins both): the header's macros,
entry points and struct fields are the golden file's, and qddot and the diagnostics on 1000 seeded random states
with moving spheres, planes, boxes and a moving goal agree with it to 1e-12 (relative to 1 + |value|)."""

from __future__ import annotations

import json
from functools import lru_cache

import numpy as np

import _golden
from _build import root
from fabgen import Planner
from fabgen.codegen import build_planner


@lru_cache(maxsize=None)
def _panda():
    return build_planner("panda", out_dir=root() / "panda_golden")


def test_header_api_is_the_golden_one():
    want = json.loads((_golden.DATA / "panda_golden.json").read_text())
    got = _golden.header_api(_panda().header.read_text())
    for key in ("macros", "declarations", "fields"):
        assert got[key] == want[key], key


def test_outputs_are_the_golden_ones():
    planner = Planner(_panda().dir)
    want = np.load(_golden.DATA / "panda_golden.npz")["outputs"]
    got = _golden.outputs(planner, _golden.states(planner.manifest))
    assert got.shape == want.shape
    np.testing.assert_array_equal(got[:, 0], want[:, 0])          # statuses
    assert np.all(np.abs(got - want) <= 1e-12 * (1 + np.abs(want)))
    assert np.count_nonzero(want[:, 0]) < len(want) // 2           # most states are valid steps


def test_golden_api_notices_a_change():
    """The API extraction is not blind: a renamed field or a changed macro value differs."""
    text = _panda().header.read_text()
    base = _golden.header_api(text)
    assert _golden.header_api(text.replace("int n_boxes;", "int n_box;"))["fields"] != base["fields"]
    assert _golden.header_api(text.replace("PANDA_BOX_STRIDE 7", "PANDA_BOX_STRIDE 8"))["macros"] != base["macros"]

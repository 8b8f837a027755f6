"""The broad phase (the spec's ``influence``, fabgen/fabric/leaves/distance.py ``within_influence`` and the
generated C's ``sum_obstacle_leaves``): a slot of a bounded world kind acts on a collision sphere or capsule
only within the influence distance, the C library skips the others before their leaves run, and its result is
still the tree's; every kind's C ball is its CasADi ball; the spec and the manifest refuse a bad distance."""

from __future__ import annotations

import ctypes
import dataclasses
import json
import re
import subprocess

import _build
import casadi as ca
import numpy as np
import pytest
import yaml

from fabgen.codegen import build_planner
from fabgen.codegen.compile import find_compiler
from fabgen.codegen.manifest import ManifestError, load_manifest
from fabgen.fabric import build_tree
from fabgen.runtime import Planner, Status
from fabgen.spec import MAX_OBSTACLES, SPECS_DIR, SpecError, load_spec, parse_spec
from fabgen.world import KINDS

INFLUENCE = 0.25


def _relative_error(got: np.ndarray, ref: np.ndarray) -> float:
    return float(np.max(np.abs(got - ref) / np.maximum(1.0, np.abs(ref))))


def _spec_path(**changes) -> str:
    """The Panda with its robot capsules, two capsule slots and ``changes``."""
    return _build.spec_file("panda", f"panda_broad_{len(changes)}", max_capsules=2,
                            collision_capsules=tuple(tuple(c.items()) for c in _build.ROBOT_CAPSULES), **changes)


def _batch(planner: Planner, st: dict[str, np.ndarray]):
    return planner.compute_batch(st["q"], st["qdot"], st["goal"], st["obstacles"], st["params"],
                                 goal_velocity=st["goal_velocity"], goal_acceleration=st["goal_acceleration"],
                                 planes=st["planes"], boxes=st["boxes"], capsules=st["capsules"])


def test_c_equals_the_tree_whose_far_slots_are_inactive_in_every_world_kind():
    path = _spec_path(influence=INFLUENCE)
    planner, tree = Planner(_build.build(path).dir), _build.tree(path)
    assert planner.influence == INFLUENCE
    st = _build.random_states(planner.manifest, 300, seed=23)
    ref = _build.evaluate_tree(tree, st)
    b = _batch(planner, st)
    np.testing.assert_array_equal(b.status, np.where(ref["contact"][:, 0] > 0.5, Status.CONTACT, Status.OK))
    assert _relative_error(b.qddot, ref["qddot"]) <= 1e-9
    for name in planner.diagnostic_names:
        assert _relative_error(b.diagnostic(name), ref[name][:, 0]) <= 1e-9, name
    # the cut is real: the tree that lets every slot act differs on most states, and not on those with no slot
    every = _build.evaluate_tree(_build.tree(_spec_path()), st)
    differs = np.max(np.abs(every["qddot"] - ref["qddot"]) / (1.0 + np.abs(ref["qddot"])), axis=1) > 1e-9
    empty = sum(st[f"n_{k.port}"] for k in KINDS if k.c_bound is not None) == 0
    assert differs.mean() > 0.5 and not differs[empty].any()


def test_the_header_states_the_work_area_the_library_has():
    built = _build.build(_spec_path(influence=INFLUENCE)).dir
    planner = Planner(built)
    stated = int(re.search(r"about (\d+) here", (built / f"{planner.name}.h").read_text()).group(1))
    size = getattr(planner._lib, f"{planner.name}_work_size")
    size.restype = ctypes.c_size_t
    assert stated <= size() <= stated + 64   # up to the struct's padding


def test_a_world_beyond_the_influence_is_the_empty_world():
    path = _spec_path(influence=INFLUENCE)
    planner = Planner(_build.build(path).dir)
    st = _build.random_states(planner.manifest, 60, seed=5)
    for port in ("obstacles", "boxes", "capsules"):   # every bounded slot 20 m away, beyond every sphere's reach
        st[port][:, :, 0] += 20.0
        if port == "capsules":
            st[port][:, :, 3] += 20.0
    st["n_planes"][:] = 0
    far = _batch(planner, st)
    for port in ("obstacles", "boxes", "capsules"):
        st[f"n_{port}"][:] = 0
    empty = _batch(planner, st)
    np.testing.assert_array_equal(far.qddot, empty.qddot)
    np.testing.assert_array_equal(far.diagnostics, empty.diagnostics)


@pytest.mark.parametrize("kind", [k for k in KINDS if k.c_bound is not None], ids=lambda k: k.name)
def test_a_kinds_c_ball_is_its_casadi_ball(kind, tmp_path):
    rng = np.random.default_rng(3)
    rows = rng.uniform(-1.0, 1.0, (50, kind.stride))
    src = tmp_path / "bound.c"
    body = "\n".join("        " + line for line in kind.c_bound.splitlines())
    src.write_text(f"""#include <math.h>
#include <stdio.h>
static const double k_rows[{len(rows)}][{kind.stride}] = {{
{",".join("{" + ", ".join(repr(float(v)) for v in r) + "}" for r in rows)}
}};
int main(void)
{{
    int i;
    for (i = 0; i < {len(rows)}; ++i) {{
        const double *slot = k_rows[i];
        double centre[3], reach;
{body}
        printf("%.17g %.17g %.17g %.17g\\n", centre[0], centre[1], centre[2], reach);
    }}
    return 0;
}}
""")
    exe = tmp_path / "bound"
    subprocess.run([find_compiler().path, "-std=c99", "-Wall", "-Werror", "-o", str(exe), str(src), "-lm"],
                   check=True)
    got = np.loadtxt(subprocess.run([str(exe)], check=True, capture_output=True, text=True).stdout.splitlines())
    slot = ca.SX.sym("slot", kind.stride)
    centre, reach = kind.bound(slot)
    fn = ca.Function("bound", [slot], [ca.vertcat(*[centre[i] for i in range(3)]), reach])
    for row, g in zip(rows, got):
        c, r = (np.array(v).ravel() for v in fn(row))
        np.testing.assert_allclose(g, np.r_[c, r], rtol=1e-14, atol=1e-15)


def test_ten_thousand_slots_build_and_equal_the_tree(tmp_path):
    spec = dataclasses.replace(load_spec("panda"), name="panda_10k", max_obstacles=MAX_OBSTACLES, influence=0.3)
    assert MAX_OBSTACLES == 10_000
    res = build_planner(spec, out_dir=tmp_path / "b", opt=("-O0",))
    planner = Planner(res.dir)
    st = _build.random_states(planner.manifest, 3, seed=1, world=False)
    rng = np.random.default_rng(0)
    st["n_obstacles"][:] = MAX_OBSTACLES
    st["obstacles"][:, :, :3] = rng.uniform([-6.0, -6.0, 0.0], [6.0, 6.0, 3.0], (3, MAX_OBSTACLES, 3))
    st["obstacles"][:, :, 3] = rng.uniform(0.02, 0.1, (3, MAX_OBSTACLES))
    ref = _build.evaluate_tree(build_tree(spec), st)
    b = planner.compute_batch(st["q"], st["qdot"], st["goal"], st["obstacles"], st["params"],
                              planes=st["planes"], boxes=st["boxes"])
    assert planner.max_obstacles == MAX_OBSTACLES and _relative_error(b.qddot, ref["qddot"]) <= 1e-9


def _spec_data(**changes) -> dict:
    data = yaml.safe_load((SPECS_DIR / "panda.yaml").read_text())
    data.update(changes)
    return data


@pytest.mark.parametrize("value, message", [(0, "must be > 0"), (-0.5, "must be > 0"), (101, "at most 100 m"),
                                            ("far", "expected a number")])
def test_the_spec_refuses_a_bad_influence(value, message):
    with pytest.raises(SpecError, match=rf"^influence: .*{message}"):
        parse_spec(_spec_data(influence=value), source=SPECS_DIR / "panda.yaml")


def test_influence_is_in_the_spec_hash_and_the_manifest_only_where_given(tmp_path):
    plain = parse_spec(_spec_data(), source=SPECS_DIR / "panda.yaml")
    near = parse_spec(_spec_data(influence=0.5), source=SPECS_DIR / "panda.yaml")
    assert "influence" not in plain.to_dict() and near.to_dict()["influence"] == 0.5
    assert plain.hash() == load_spec("panda").hash() != near.hash()
    assert "influence" not in load_manifest(_build.build("panda").dir)["codegen"]["stages"]
    built = _build.build(_spec_path(influence=INFLUENCE)).dir
    manifest = json.loads((built / "manifest.json").read_text())
    assert manifest["codegen"]["stages"]["influence"] == INFLUENCE
    for bad in (-1.0, "near", None):
        manifest["codegen"]["stages"]["influence"] = bad
        (tmp_path / "manifest.json").write_text(json.dumps(manifest))
        with pytest.raises(ManifestError, match=r"manifest.json: codegen\.stages\.influence must be a finite number > 0"):
            load_manifest(tmp_path)

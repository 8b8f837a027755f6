"""The distance-field world kind end to end (fabgen/world/field.py): a spec with ``distance_field: true`` builds a
planner with one field sample per collision sphere, whose C library equals its CasADi Function on random samples
(moving fields among them), whose leaf on exact samples of a box is the box planner's, and which refuses what it
cannot take with the fix."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
import yaml

import _build
from fabgen.fabric.leaves.family import X_FLOOR
from fabgen.runtime import Planner, Status
from fabgen.spec import SPECS_DIR, SpecError, parse_spec
from fabgen.world import SCENE_KINDS, by_port

FIELD = by_port("field")


def _spec(**extra):
    data = yaml.safe_load((SPECS_DIR / "panda.yaml").read_text())
    data.update(name="panda_field", **extra)
    return parse_spec(data, source=SPECS_DIR / "panda.yaml")


def _built():
    """The Panda with a field and four box slots (tests/_build.py's obstacle slots), built once per session."""
    path = _build.spec_file("panda", "panda_field", distance_field=True)
    return _build.build(path), _build.tree(path)


def _relative_error(got: np.ndarray, ref: np.ndarray) -> float:
    return float(np.max(np.abs(got - ref) / np.maximum(1.0, np.abs(ref))))


def test_spec_field_one_slot_per_obstacle_sphere():
    spec = _spec(distance_field=True)
    n = sum(s.obstacles for s in spec.collision_spheres)
    assert n == 7 and spec.slots("field") == n
    assert "distance_field" not in _spec().to_dict()           # the dict and hash of a spec without a field
    assert _spec().to_dict() == _spec(distance_field=False).to_dict()
    assert parse_spec(spec.to_dict()).slots("field") == n      # the dict reads back
    with pytest.raises(SpecError, match="distance_field: expected true or false"):
        _spec(distance_field="yes")
    with pytest.raises(SpecError, match="distance_field: expected true or false .* 7 here"):
        _spec(distance_field=3)
    capsule = {"link": "panda_link3", "radius": 0.06, "from": [0, 0, 0], "to": [0, 0, -0.1]}
    with pytest.raises(SpecError, match="distance_field: a field acts on collision spheres only"):
        _spec(distance_field=True, collision_capsules=[capsule])


def test_the_field_has_no_geometry_of_its_own():
    assert FIELD not in SCENE_KINDS and FIELD.per_sphere
    with pytest.raises(TypeError, match="a field slot is a sample at a collision sphere"):
        FIELD.distance(np.zeros(3), np.zeros(12))
    with pytest.raises(SpecError, match=r"field\[0\]: a scenario file has no field samples"):
        FIELD.parse_entry({}, "field[0]", SpecError)


def test_the_map_against_finite_differences():
    """x, g, xdot and the curvature of the map are those of the first-order field d(p + e) = d + grad . e +
    e^T H e / 2 (+ rate t), by central differences at seeded random samples."""
    rng = np.random.default_rng(7)
    p, pdot, slot, r = ca.SX.sym("p", 3), ca.SX.sym("pdot", 3), ca.SX.sym("s", 12), ca.SX.sym("r")
    m = FIELD.leaf_map(p, pdot, slot, r, X_FLOOR)
    fn = ca.Function("m", [p, pdot, slot, r], [m.x_raw, m.g, m.xdot, m.curvature, m.active])
    for _ in range(20):
        d0, grad, rate = rng.uniform(0.05, 0.5), rng.normal(size=3), rng.normal()
        H = rng.normal(size=(3, 3))
        H = H + H.T
        row = np.r_[d0, grad, rate, H[0, 0], H[0, 1], H[0, 2], H[1, 1], H[1, 2], H[2, 2], 1.0]
        p0, v, radius = rng.normal(size=3), rng.normal(size=3), rng.uniform(0.03, 0.2)

        def x_of(t):   # the leaf's x along the path p0 + v t in the field d0 + grad . e + e^T H e / 2 + rate t
            e = v * t
            return (d0 + grad @ e + 0.5 * e @ H @ e + rate * t) / radius - 1

        x, g, xdot, curv, active = (np.asarray(o).ravel() for o in fn(p0, v, row, radius))
        h = 1e-4
        assert active[0] == 1 and x[0] == pytest.approx(d0 / radius - 1, rel=1e-14)
        np.testing.assert_allclose(g, grad / radius, rtol=1e-14)
        assert xdot[0] == pytest.approx((x_of(h) - x_of(-h)) / (2 * h), rel=1e-7)
        assert curv[0] == pytest.approx((x_of(h) - 2 * x_of(0) + x_of(-h)) / h ** 2, rel=1e-5)
    unused = np.asarray(fn(np.zeros(3), np.zeros(3), np.zeros(12), 0.1)[4]).item()
    assert unused == 0


def test_c_equals_casadi_with_random_and_moving_samples():
    res, tree = _built()
    planner = Planner(res.dir)
    assert planner.slots("field") == 7 and [k.port for k in planner.kinds][-1] == "field"
    n = 200
    st = _build.random_states(planner.manifest, n, seed=2027)
    assert st["n_field"].max() == 7 and st["n_field"].min() == 0
    ref = _build.evaluate_tree(tree, st)
    b = planner.compute_batch(st["q"], st["qdot"], st["goal"], st["obstacles"], st["params"],
                              goal_velocity=st["goal_velocity"], goal_acceleration=st["goal_acceleration"],
                              planes=st["planes"], boxes=st["boxes"], field=st["field"])
    contact = ref["contact"][:, 0] > 0.5
    assert 10 < contact.sum() < n - 10   # samples inside and clear of contact
    np.testing.assert_array_equal(b.status, np.where(contact, Status.CONTACT, Status.OK))
    assert _relative_error(b.qddot, ref["qddot"]) <= 1e-9
    for name in planner.diagnostic_names:
        assert _relative_error(b.diagnostic(name), ref[name][:, 0]) <= 1e-9, name
    for i in range(40):   # one step with only the used rows: the wrapper disables the others
        r = planner.compute_ex(st["q"][i], st["qdot"][i], st["goal"][i], st["obstacles"][i, :st["n_obstacles"][i]],
                               st["params"][i], goal_velocity=st["goal_velocity"][i],
                               goal_acceleration=st["goal_acceleration"][i],
                               **{p: st[p][i, :st[f"n_{p}"][i]] for p in ("planes", "boxes", "field")})
        assert _relative_error(r.qddot, ref["qddot"][i]) <= 1e-9, i


def box_distance(p: np.ndarray, box: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
    """numpy: the signed distance of a point outside a yawed box (centre, half extents, yaw), its gradient and
    Hessian, from the nearest point of the box (independent of fabgen's CasADi box)."""
    c, s = np.cos(box[6]), np.sin(box[6])
    R = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    b = R.T @ (p - box[:3])
    v = b - np.clip(b, -box[3:6], box[3:6])
    dist = np.linalg.norm(v)
    assert dist > 0, "outside the box only"
    u = v / dist
    D = np.diag((np.abs(b) > box[3:6]).astype(float))
    H = D @ (np.eye(3) - np.outer(u, u)) @ D / dist
    return dist, R @ u, R @ H @ R.T


def test_exact_samples_of_a_box_are_the_box_planner():
    """A field sampled exactly from a box (distance, gradient, Hessian of the nearest point) gives the step of
    the same box as a box slot, to rounding: the field's map is the box kind's."""
    res, tree = _built()
    planner = Planner(res.dir)
    rng = np.random.default_rng(11)
    checked = 0
    for _ in range(60):
        q = rng.uniform(*_build.joint_box(planner.manifest))
        qdot = rng.normal(0.0, 0.5, 7)
        points = np.asarray(tree.stages.kinematics(q, qdot)[0])
        centres = [points[:3, k] for k, _ in tree.stages.obstacle_spheres]
        box = np.r_[rng.uniform([0.2, -0.4, 0.1], [0.6, 0.4, 0.5]), rng.uniform(0.03, 0.15, 3), rng.uniform(-3, 3)]
        samples = []
        for p in centres:
            c, s = np.cos(box[6]), np.sin(box[6])
            if np.all(np.abs(np.array([[c, s, 0], [-s, c, 0], [0, 0, 1]]) @ (p - box[:3])) <= box[3:6]):
                break   # a centre inside the box: the box's map pushes out through a face, a field's as sampled
            d, g, H = box_distance(p, box)
            samples.append(np.r_[d, g, 0.0, H[0, 0], H[0, 1], H[0, 2], H[1, 1], H[1, 2], H[2, 2], 1.0])
        else:
            goal = np.r_[rng.uniform([0.2, -0.4, 0.2], [0.6, 0.4, 0.7]), 0.0, 0.0, -1.0]
            with_box = planner.compute_ex(q, qdot, goal, boxes=box[None])
            with_field = planner.compute_ex(q, qdot, goal, field=np.array(samples))
            assert with_box.status == with_field.status
            assert _relative_error(with_field.qddot, with_box.qddot) <= 1e-9
            assert with_field.diagnostics["min_distance"] == pytest.approx(
                with_box.diagnostics["min_distance"], rel=1e-12)
            checked += 1
    assert checked >= 40

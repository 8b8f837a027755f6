"""Collision capsules on the robot (fabgen.spec.CollisionCapsule, WorldKind.segment_parameter, the capsule leaves of
fabgen/fabric/leaves/distance.py): the segment distance of every world kind against MuJoCo's capsule geoms, the
leaf's rate against finite differences of its distance, a capsule of zero length against the point leaf, the C
library against the CasADi Function, and the spec's schema and errors."""

from __future__ import annotations

import casadi as ca
import mujoco
import numpy as np
import pytest
import yaml

import _build
from fabgen.codegen.build import spec_document
from fabgen.fabric.leaves.distance import capsule_leaf_function, capsule_map, kind_leaf_function
from fabgen.fabric.leaves.obstacles import ObstacleLeaves
from fabgen.runtime import Planner, Status
from fabgen.spec import MAX_CAPSULES, SPECS_DIR, SpecError, parse_spec
from fabgen.world import SCENE_KINDS

CAPSULES = [{k: list(v) if isinstance(v, tuple) else v for k, v in c.items()} for c in _build.ROBOT_CAPSULES]


def _data(**extra) -> dict:
    data = yaml.safe_load((SPECS_DIR / "panda.yaml").read_text())
    data.update(name="panda_robot_capsules", **extra)
    return data


def _spec(**extra):
    return parse_spec(_data(**extra), source=SPECS_DIR / "panda.yaml")


def _row(kind, rng: np.random.Generator) -> np.ndarray:
    """A slot of ``kind`` in use, at rest, near the origin."""
    if kind.port == "obstacles":
        return np.r_[rng.uniform(-0.5, 0.5, 3), rng.uniform(0.05, 0.3), np.zeros(6)]
    if kind.port == "planes":
        n = rng.normal(size=3)
        return np.r_[n / np.linalg.norm(n) * rng.uniform(0.5, 2.0), rng.uniform(-1.0, 0.0)]
    if kind.port == "boxes":
        return np.r_[rng.uniform(-0.3, 0.3, 3), rng.uniform(0.05, 0.4, 3), rng.uniform(-3, 3)]
    if kind.port == "capsules":
        return np.r_[rng.uniform(-0.5, 0.5, 6), rng.uniform(0.03, 0.2), np.zeros(6)]
    raise AssertionError(f"no random slot for the kind {kind.name}: add one here")


def _mujoco_distance(kind, row, a, b, r) -> float:
    spec = mujoco.MjSpec()
    kind.add_geom(spec.worldbody, "obstacle", row)
    spec.worldbody.add_geom(name="capsule", type=mujoco.mjtGeom.mjGEOM_CAPSULE, size=[r, 0, 0],
                            fromto=list(np.r_[a, b]))
    model = spec.compile()
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    return mujoco.mj_geomDistance(model, data, model.geom("obstacle").id, model.geom("capsule").id, 10.0,
                                  np.zeros(6))


@pytest.mark.parametrize("kind", SCENE_KINDS, ids=[k.name for k in SCENE_KINDS])
def test_segment_distance_matches_mujoco_capsules(kind):
    rng = np.random.default_rng(11 + kind.order)
    clear = penetrating = 0
    for _ in range(150):
        row, r = _row(kind, rng), rng.uniform(0.02, 0.1)
        a = rng.uniform(-0.6, 0.6, 3)
        b = a + rng.uniform(-0.8, 0.8, 3)
        ours = float(kind.segment_distance(a, b, row)) - r
        theirs = _mujoco_distance(kind, row, a, b, r)
        if theirs > 1e-6:
            clear += 1
            assert ours == pytest.approx(theirs, abs=1e-9)
        elif theirs < -1e-6:
            penetrating += 1
            assert ours < 0
            if kind.port != "boxes":   # a box's: the depth of the deepest axis point, not MuJoCo's separation
                assert ours == pytest.approx(theirs, abs=1e-9)
    assert clear > 30 and penetrating > 5


@pytest.mark.parametrize("kind", SCENE_KINDS, ids=[k.name for k in SCENE_KINDS])
def test_capsule_rate_is_the_derivative_of_its_distance(kind):
    """``xdot = g . cdot`` at fixed ``t`` is ``d x / d tau`` along a motion of the ends (the envelope theorem)."""
    a, adot, b, bdot = (ca.SX.sym(n, 3) for n in ("a", "adot", "b", "bdot"))
    slot, r = ca.SX.sym("slot", kind.stride), ca.SX.sym("r")
    t, _, m = capsule_map(kind, a, adot, b, bdot, slot, r)
    fn = ca.Function("m", [a, adot, b, bdot, slot, r], [m.x_raw, m.xdot, t])
    rng = np.random.default_rng(5 + kind.order)
    checked = 0
    for _ in range(60):
        row, rad = _row(kind, rng), rng.uniform(0.02, 0.1)
        A, B = rng.uniform(-0.6, 0.6, 3), rng.uniform(-0.6, 0.6, 3)
        Ad, Bd = rng.uniform(-1, 1, 3), rng.uniform(-1, 1, 3)
        if kind.segment_distance(A, B, row) < 0.02:
            continue
        x, xdot, _ = (float(v) for v in fn(A, Ad, B, Bd, row, rad))
        h = 1e-6
        xp = float(fn(A + h * Ad, Ad, B + h * Bd, Bd, row, rad)[0])
        xm = float(fn(A - h * Ad, Ad, B - h * Bd, Bd, row, rad)[0])
        assert xdot == pytest.approx((xp - xm) / (2 * h), rel=1e-5, abs=1e-6)
        checked += 1
    assert checked > 20


@pytest.mark.parametrize("kind", SCENE_KINDS, ids=[k.name for k in SCENE_KINDS])
def test_a_capsule_of_zero_length_pulls_as_a_sphere(kind):
    """With ``a = b`` the two ends carry the point leaf between them: the 3x3 blocks of ``M6`` and the halves of
    ``f6`` add up to the sphere leaf's ``M3`` and ``f3``; contact, distance and energy terms are the same."""
    family = ObstacleLeaves(None)
    point, capsule = kind_leaf_function(family, kind), capsule_leaf_function(family, kind)
    rng = np.random.default_rng(3)
    params = _build.random_params(rng, 1)[0][:point.size1_in(4)]
    for _ in range(20):
        row, rad = _row(kind, rng), rng.uniform(0.02, 0.1)
        p, pdot = rng.uniform(-0.6, 0.6, 3), rng.uniform(-1, 1, 3)
        ref = [np.asarray(v) for v in point(p, pdot, row, rad, params)]
        got = [np.asarray(v) for v in capsule(p, pdot, p, pdot, row, rad, params)]
        M6 = got[0]
        np.testing.assert_allclose(M6[:3, :3] + M6[:3, 3:] + M6[3:, :3] + M6[3:, 3:], ref[0], rtol=1e-12,
                                   atol=1e-12)
        for k in (1, 2):
            np.testing.assert_allclose(got[k][:3] + got[k][3:], ref[k], rtol=1e-12, atol=1e-12)
        for k in (3, 4, 5, 6):
            np.testing.assert_allclose(got[k], ref[k], rtol=1e-12, atol=1e-12)


def _built():
    path = _build.robot_capsules_spec()
    return _build.build(path), _build.tree(path)


def test_c_equals_casadi_with_robot_capsules_in_every_world_kind():
    res, tree = _built()
    planner = Planner(res.dir)
    st = _build.random_states(planner.manifest, 200, seed=2027)
    ref = _build.evaluate_tree(tree, st)
    b = planner.compute_batch(st["q"], st["qdot"], st["goal"], st["obstacles"], st["params"],
                              goal_velocity=st["goal_velocity"], goal_acceleration=st["goal_acceleration"],
                              planes=st["planes"], boxes=st["boxes"], capsules=st["capsules"])
    contact = ref["contact"][:, 0] > 0.5
    assert 0 < contact.mean() < 1
    np.testing.assert_array_equal(b.status, np.where(contact, Status.CONTACT, Status.OK))
    scale = np.maximum(1.0, np.abs(ref["qddot"]))
    assert np.max(np.abs(b.qddot - ref["qddot"]) / scale) <= 1e-9
    for name in planner.diagnostic_names:
        np.testing.assert_allclose(b.diagnostic(name), ref[name][:, 0], rtol=1e-9, atol=1e-9, err_msg=name)
    stages = planner.manifest["codegen"]["stages"]
    assert [c["radius"] for c in stages["obstacle_capsules"]] == [c["radius"] for c in CAPSULES]
    assert [x["port"] for x in stages["capsule_leaves"]] == [k.port for k in planner.kinds]
    header = res.header.read_text()
    assert "Each collision capsule (2 here" in header
    assert "1 if a collision sphere or capsule penetrates" in header   # the contact output's documentation


def test_capsule_leaves_see_the_nearest_point_of_the_axis():
    """A box beside a capsule's axis: the planner's smallest distance is the spheres' or the capsules',
    ``x = clearance / r`` with the clearance of the segment, and the capsule's leaf changes the step."""
    res, tree = _built()
    planner = Planner(res.dir)
    plain = Planner(_build.build("panda").dir)   # the same spec without capsules
    kind = next(k for k in SCENE_KINDS if k.port == "boxes")
    q = np.array([0.0, -0.6, 0.0, -2.2, 0.0, 1.6, 0.8])
    qd = np.zeros(7)
    goal = np.r_[0.5, 0.0, 0.5, 0.0, 0.0, -1.0]
    points = np.asarray(tree.stages.kinematics(q, qd)[0])
    ends = [(points[:3, a], points[:3, b], r) for a, b, r in tree.stages.obstacle_capsules]
    A, B, radius = ends[1]
    side = np.eye(3)[np.argmin(np.abs(B - A))]              # the world axis most across the segment
    box = np.r_[0.5 * (A + B) + side * (radius + 0.03 + 0.04), 0.04, 0.04, 0.04, 0.0]
    clearances = [float(kind.segment_distance(a, b, box)) - r for a, b, r in ends]
    assert 0 < clearances[1] < 0.04
    r_cap = planner.compute_ex(q, qd, goal, boxes=box[None])
    r_plain = plain.compute_ex(q, qd, goal, boxes=box[None])
    x_caps = [c / r for c, (_, _, r) in zip(clearances, ends)]
    # the same spheres and leaves, and the capsules' distances, x = clearance / r
    assert r_cap.diagnostics["min_distance"] == pytest.approx(min(r_plain.diagnostics["min_distance"], *x_caps),
                                                              abs=1e-12)
    assert not np.allclose(r_cap.qddot, r_plain.qddot)


def test_spec_schema_round_trip_and_errors():
    spec = _spec(collision_capsules=CAPSULES)
    assert [c.link for c in spec.collision_capsules] == ["panda_link3", "panda_link5"]
    assert spec.collision_capsules[0].start == (0.0, 0.0, -0.12) and spec.collision_capsules[0].end == (0, 0, 0.08)
    assert parse_spec(spec_document(spec), source=SPECS_DIR / "panda.yaml") == spec
    assert "collision_capsules" not in _spec().to_dict()   # the dict and hash of a spec without capsules
    assert _spec().hash() != spec.hash()
    without_end = {k: v for k, v in CAPSULES[0].items() if k != "to"}
    for entry, message in [(without_end, r"collision_capsules\[0\]: missing required key\(s\) to"),
                           ({**CAPSULES[0], "radius": -1}, r"collision_capsules\[0\].radius: must be > 0"),
                           ({**CAPSULES[0], "from": [0, 1]}, r"collision_capsules\[0\].from"),
                           ({**CAPSULES[0], "link": "nowhere"}, r"collision_capsules\[0\].link: unknown link"),
                           ({**CAPSULES[0], "length": 2}, r"collision_capsules\[0\]: unknown key\(s\) length")]:
        with pytest.raises(SpecError, match=message):
            _spec(collision_capsules=[entry])
    with pytest.raises(SpecError, match=r"collision_capsules\[1\]: duplicate of collision_capsules\[0\]"):
        _spec(collision_capsules=[CAPSULES[0], CAPSULES[0]])
    with pytest.raises(SpecError, match=f"at most {MAX_CAPSULES} capsules"):
        _spec(collision_capsules=[CAPSULES[0]] * (MAX_CAPSULES + 1))
    with pytest.raises(SpecError, match="collision_capsules: expected a list"):
        _spec(collision_capsules={"link": "panda_link3"})


def test_an_episode_records_the_capsules_and_measures_their_clearance():
    """A `shelf` episode of the capsule planner in MuJoCo: the recorded ends are the planner's forward kinematics
    of the recorded states, the episode's clearance is the smaller of the spheres' and the capsules' (each
    capsule measured here from its ends against every box and plane), and the scene draws each capsule."""
    from fabgen.sim import PlannerPolicy, run_episode

    res, tree = _built()
    planner = Planner(res.dir)
    spec = tree.spec
    r = run_episode(PlannerPolicy(planner), "shelf", seed=1)
    assert r.capsules.shape == (len(r.t), 2, 2, 3)
    for k in (0, len(r.t) // 2, len(r.t) - 1):
        points = np.asarray(tree.stages.kinematics(r.q[k], r.qdot[k])[0])
        for c, (a, b, _) in enumerate(tree.stages.obstacle_capsules):
            np.testing.assert_allclose(r.capsules[k, c], points[:3, [a, b]].T, atol=1e-9)
    kinds = {k.port: k for k in SCENE_KINDS}
    rows = [(kinds["boxes"], row) for row in r.scenario.box_rows()] + \
        [(kinds["planes"], row) for row in r.scenario.plane_rows()]
    assert rows
    capsule_clear = np.array([min(float(kind.segment_distance(r.capsules[k, c, 0], r.capsules[k, c, 1], row))
                                  - spec.collision_capsules[c].radius for kind, row in rows for c in range(2))
                              for k in range(len(r.t))])
    assert np.all(r.clearance <= capsule_clear + 1e-12)
    assert np.any(np.abs(r.clearance - capsule_clear) < 1e-12) or r.clearance.min() < capsule_clear.min()
    assert r.metrics.min_clearance == pytest.approx(r.clearance.min())


def test_feasibility_checks_the_capsules():
    """The goal-pose problem and its independent check see the capsules: a box around a capsule's axis (clear
    of every sphere of the spec) makes the pose violate, labelled with the capsule."""
    from fabgen.scenarios.feasibility import World, pose_violation

    _, tree = _built()
    spec, robot = tree.spec, tree.robot
    q = np.array([0.0, -0.6, 0.0, -2.2, 0.0, 1.6, 0.8])
    points = np.asarray(tree.stages.kinematics(q, np.zeros(7))[0])
    a, b, _ = tree.stages.obstacle_capsules[0]
    mid = 0.5 * (points[:3, a] + points[:3, b])
    clear = pose_violation(robot, spec, q, world=World())
    assert clear == (0.0, "clear")
    box = np.r_[mid, 0.005, 0.005, 0.005, 0.0]   # inside the capsule, between its ends
    v, what = pose_violation(robot, spec, q, world=World(boxes=box[None]))
    assert v > 0.0 and what.startswith("capsule panda_link3")


def test_the_plot_draws_the_robot_capsules_and_every_world_kind():
    from fabgen.sim import PlannerPolicy, run_episode
    from fabgen.sim.plot import episode_figure

    res, tree = _built()
    r = run_episode(PlannerPolicy(Planner(res.dir)), "shelf", seed=1)
    fig = episode_figure(r)
    side = fig.axes[0]
    labels = [line.get_label() for line in side.lines]
    assert "collision capsules (start)" in labels and "collision capsules (end)" in labels
    # each capsule: two end circles and two sides, at the start and at the end, in the robot's colour
    drawn = [line for line in side.lines if line.get_color() == "tab:cyan"]
    assert len(drawn) == 2 * 2 * 4
    # every box of the shelf by its 12 projected edges
    assert sum(line.get_color() == "tab:brown" for line in side.lines) >= 12 * len(r.scenario.box_rows())


def test_capsules_alone_check_the_obstacles():
    """A spec whose spheres are self-collision only and whose capsules check obstacles: the capsules' leaves
    are the obstacle leaves (C equals CasADi, and a slot on a capsule's axis is a contact)."""
    spheres = yaml.safe_load((SPECS_DIR / "panda.yaml").read_text())["collision_spheres"]
    path = _build.spec_file("panda", "panda_capsules_only", max_capsules=1,
                            collision_capsules=tuple(tuple(c.items()) for c in _build.ROBOT_CAPSULES),
                            collision_spheres=tuple(tuple((k, tuple(v) if isinstance(v, list) else v)
                                                          for k, v in {**s, "obstacles": False}.items())
                                                    for s in spheres))
    res, tree = _build.build(path), _build.tree(path)
    planner = Planner(res.dir)
    assert tree.stages.obstacle_spheres == [] and len(tree.stages.obstacle_capsules) == 2
    st = _build.random_states(planner.manifest, 100, seed=11)
    ref = _build.evaluate_tree(tree, st)
    b = planner.compute_batch(st["q"], st["qdot"], st["goal"], st["obstacles"], st["params"],
                              goal_velocity=st["goal_velocity"], goal_acceleration=st["goal_acceleration"],
                              planes=st["planes"], boxes=st["boxes"], capsules=st["capsules"])
    assert np.max(np.abs(b.qddot - ref["qddot"]) / np.maximum(1.0, np.abs(ref["qddot"]))) <= 1e-9
    q = np.array([0.0, -0.6, 0.0, -2.2, 0.0, 1.6, 0.8])
    points = np.asarray(tree.stages.kinematics(q, np.zeros(7))[0])
    a, b_end, _ = tree.stages.obstacle_capsules[0]
    mid = 0.5 * (points[:3, a] + points[:3, b_end])
    r = planner.compute_ex(q, np.zeros(7), np.r_[0.5, 0.0, 0.5, 0.0, 0.0, -1.0], obstacles=np.r_[mid, 0.01][None])
    assert r.status == Status.CONTACT

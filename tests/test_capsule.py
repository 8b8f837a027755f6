"""Capsule obstacles end to end (fabgen/world/capsule.py): a spec with ``max_capsules`` builds a planner whose C
library equals its CasADi Function on random states with moving capsules, whose header and manifest carry the
capsule port, and which refuses what it cannot take with the fix; a planner without the field has none."""

from __future__ import annotations

import numpy as np
import pytest
import yaml

import _build
from fabgen.runtime import Planner, Status
from fabgen.spec import SPECS_DIR, SpecError, parse_spec
from fabgen.world import by_port

CAPSULE = by_port("capsules")


def _spec(**extra):
    data = yaml.safe_load((SPECS_DIR / "panda.yaml").read_text())
    data.update(name="panda_capsules", max_obstacles=2, **extra)
    return parse_spec(data, source=SPECS_DIR / "panda.yaml")


def _built():
    """The Panda with two capsule slots (and tests/_build.py's obstacle slots), built once per session."""
    path = _build.spec_file("panda", "panda_capsules", max_capsules=2)
    return _build.build(path), _build.tree(path)


def _relative_error(got: np.ndarray, ref: np.ndarray) -> float:
    return float(np.max(np.abs(got - ref) / np.maximum(1.0, np.abs(ref))))


def test_spec_field_and_its_limit():
    assert _spec(max_capsules=3).slots("capsules") == 3
    assert "max_capsules" not in _spec().to_dict()          # the dict and hash of a spec without capsules
    assert _spec().to_dict() == {k: v for k, v in _spec(max_capsules=0).to_dict().items()}
    assert _spec(max_capsules=2).to_dict()["max_capsules"] == 2
    with pytest.raises(SpecError, match="max_capsules: must be at most 100 capsule slots, got 101"):
        _spec(max_capsules=101)


def test_c_equals_casadi_with_moving_capsules():
    res, tree = _built()
    planner = Planner(res.dir)
    assert planner.slots("capsules") == 2 and [k.port for k in planner.kinds][-1] == "capsules"
    n = 200
    st = _build.random_states(planner.manifest, n, seed=2026)
    assert st["n_capsules"].max() == 2
    ref = _build.evaluate_tree(tree, st)
    b = planner.compute_batch(st["q"], st["qdot"], st["goal"], st["obstacles"], st["params"],
                              goal_velocity=st["goal_velocity"], goal_acceleration=st["goal_acceleration"],
                              planes=st["planes"], boxes=st["boxes"], capsules=st["capsules"])
    contact = ref["contact"][:, 0] > 0.5
    np.testing.assert_array_equal(b.status, np.where(contact, Status.CONTACT, Status.OK))
    assert _relative_error(b.qddot, ref["qddot"]) <= 1e-9
    for name in planner.diagnostic_names:
        assert _relative_error(b.diagnostic(name), ref[name][:, 0]) <= 1e-9, name
    for i in range(40):   # one step with only the used rows: the wrapper disables the others
        used = {p: st[p][i, :st[f"n_{p}"][i]] for p in ("planes", "boxes", "capsules")}
        r = planner.compute_ex(st["q"][i], st["qdot"][i], st["goal"][i], st["obstacles"][i, :st["n_obstacles"][i]],
                               st["params"][i], goal_velocity=st["goal_velocity"][i],
                               goal_acceleration=st["goal_acceleration"][i], **used)
        assert _relative_error(r.qddot, ref["qddot"][i]) <= 1e-9, i


def test_a_capsule_changes_the_step_and_rows_at_rest_are_zero_motion():
    res, _ = _built()
    planner = Planner(res.dir)
    q = np.array([0.0, -1.0, 0.0, -1.501, 0.0, 1.8675, 0.0])   # the Panda's start pose
    goal = np.r_[planner.forward_kinematics(q)[:3] + [0.2, 0.0, 0.0], 0.0, 0.0, -1.0]
    hand = planner.forward_kinematics(q)[:3]
    rest = np.r_[hand + [0.0, -0.3, 0.15], hand + [0.0, 0.3, 0.15], 0.03]
    free = planner.compute(q, np.zeros(7), goal)
    near = planner.compute(q, np.zeros(7), goal, capsules=rest[None])
    assert np.max(np.abs(near - free)) > 1e-3
    np.testing.assert_array_equal(planner.compute(q, np.zeros(7), goal, capsules=np.r_[rest, np.zeros(6)][None]),
                                  near)
    # a capsule through the hand: contact
    through = np.r_[hand - [0.0, 0.3, 0.0], hand + [0.0, 0.3, 0.0], 0.05]
    assert planner.compute_ex(q, np.zeros(7), goal, capsules=through[None]).status == Status.CONTACT
    # the unused row and a disabled one (radius 0) are no capsule
    np.testing.assert_array_equal(planner.compute(q, np.zeros(7), goal, capsules=np.array(CAPSULE.unused)[None]),
                                  free)


def test_what_a_planner_cannot_take_is_refused_with_the_fix():
    res, _ = _built()
    planner = Planner(res.dir)
    q, goal = np.zeros(7), np.r_[0.5, 0.0, 0.5, 0.0, 0.0, -1.0]
    with pytest.raises(ValueError, match="3 capsules given but planner panda_capsules has 2 capsules slots; drop the "
                                         "farthest ones or rebuild with a larger max_capsules"):
        planner.compute(q, np.zeros(7), goal, capsules=np.ones((3, 13)))
    with pytest.raises(ValueError, match="capsules has shape \\(7,\\): a flat capsule array is ambiguous"):
        planner.compute(q, np.zeros(7), goal, capsules=np.ones(7))
    with pytest.raises(TypeError, match="unexpected argument cones=; the world kinds' arguments are planes, boxes, "
                                        "capsules"):
        planner.compute(q, np.zeros(7), goal, cones=np.ones((1, 4)))
    plain = Planner(_build.build("panda").dir)
    assert plain.slots("capsules") == 0 and "capsules" not in plain.manifest["layout"]
    with pytest.raises(ValueError, match="capsules given but planner panda has no capsules slots; rebuild it with "
                                         "max_capsules in the spec"):
        plain.compute(q, np.zeros(7), goal, capsules=np.ones((1, 7)))
    assert plain.compute(q, np.zeros(7), goal, capsules=None).shape == (7,)   # None: no capsule


def test_header_and_manifest_carry_the_capsule_port():
    res, _ = _built()
    header = res.header.read_text()
    assert "#define PANDA_CAPSULES_MAX_CAPSULES 2" in header
    assert "#define PANDA_CAPSULES_CAPSULE_STRIDE 13" in header
    assert "const double *capsules;" in header and "int n_capsules;" in header
    assert "#define PANDA_CAPSULES_COUNT_CAPSULES 3" in header
    plain = _build.build("panda").header.read_text()
    assert "capsule" not in plain.lower()


def test_a_capsule_scenario_file_simulates_and_is_avoided():
    """A scenario file's capsule reaches the planner, the MuJoCo scene (a capsule geom named in the contact
    labels), the clearance metric and the goal-pose check; the planner keeps the arm off a bar across its way
    that the capsule-blind planner hits, and the file round-trips."""
    from fabgen.sim import PlannerPolicy, Simulator
    from fabgen.scenarios.scenario import ScenarioError, make_scenario, scenario_from_dict

    res, tree = _built()
    spec, robot = tree.spec, tree.robot
    ring = make_scenario("ring", robot, 0, spec=spec)
    start = np.array(ring.start)
    hand = Planner(res.dir).forward_kinematics(start)[:3]
    goal = hand + np.array([0.0, 0.0, -0.35])
    bar = {"from": list(hand + [0.0, -0.4, -0.17]), "to": list(hand + [0.0, 0.4, -0.17]), "radius": 0.03}
    data = {"name": "bar", "duration": 6.0, "start": list(start),
            "goal": {"position": list(goal), "direction": [0.0, 0.0, -1.0]}, "capsules": [bar]}
    sc = scenario_from_dict(data, robot, spec=spec)
    assert sc.counts()["capsules"] == 1 and scenario_from_dict(sc.to_dict(), robot, spec=spec) == sc
    sim = Simulator(spec, sc, robot=robot)
    geom = sim.scene.other_geoms["capsules"][0]
    assert sim.scene.geom_labels[geom] == "capsule 0"
    assert sim.model.geom_type[geom] == 3   # mjGEOM_CAPSULE
    r = sim.run(PlannerPolicy(res.dir, spec))
    # the clearance is the capsule's distance from the planner's spheres, from FK of the measured states
    row = sc.other_rows()["capsules"][0]
    want = np.array([np.min(CAPSULE.distance(c, row) - sim.scene.sphere_radii) for c in r.spheres])
    np.testing.assert_allclose(r.clearance, want, atol=1e-12)
    assert r.metrics.contact_steps == 0 and r.metrics.min_clearance > 0
    # the straight way down crosses the bar: the planner went around it (the hand's sphere never touched it)
    assert np.min(CAPSULE.distance(np.linspace(hand, goal, 50), row)) < 0.08
    # a planner without capsule slots is refused, naming the spec field
    with pytest.raises(ScenarioError, match="scenario bar has 1 capsules, planner 'panda' has 0 capsules slots; "
                                            "rebuild it with max_capsules: 1"):
        blind = PlannerPolicy(_build.build("panda", 10).dir)
        Simulator(blind.spec, sc, robot=robot).run(blind)

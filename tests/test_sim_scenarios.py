"""Scenarios: the paper's ring and table as the paper's experiments (the public optuna_fabrics harness) build them, deterministic by seed; YAML files."""

from __future__ import annotations

import numpy as np
import pytest

from fabgen.layout import OBSTACLE_STRIDE
from fabgen.sim.scenarios import (ROBOT_SETUPS, TABLE_TOP, UNUSED_SLOT, ScenarioError, load_scenario_file,
                                  make_scenario, ring_scenario, save_scenario_file, table_scenario)
from fabgen.spec import load_robot_for, load_spec

SEEDS = range(20)


@pytest.fixture(scope="module")
def panda():
    return load_robot_for(load_spec("panda"))


@pytest.mark.parametrize("kind", ["ring", "table"])
def test_deterministic_by_seed(panda, kind):
    a, b, c = (make_scenario(kind, panda, s) for s in (3, 3, 4))
    assert a == b
    assert a.obstacles != c.obstacles and a.goal != c.goal


def test_panda_start_pose_is_the_papers(panda):
    assert make_scenario("ring", panda, 0).start == (0.0, -1.0, 0.0, -1.501, 0.0, 1.8675, 0.0)
    assert make_scenario("table", panda, 0).start == (0.0, -1.0, 0.0, -1.501, 0.0, 1.8675, 0.0)


def test_ring_geometry(panda):
    for seed in SEEDS:
        sc = ring_scenario(panda, seed)
        g, n = np.array(sc.goal), np.array(sc.direction)
        assert np.all(g >= [0.5, -0.2, 0.6]) and np.all(g <= [0.7, 0.2, 0.7])
        obst = sc.obstacle_array()
        assert obst.shape == (10, 4)
        np.testing.assert_allclose(obst[:, 3], 0.08)
        np.testing.assert_allclose(np.linalg.norm(obst[:, :3] - g, axis=1), 0.27, atol=1e-12)
        np.testing.assert_allclose((obst[:, :3] - g) @ n, 0.0, atol=1e-12)  # in the plane normal to n
        assert abs(np.linalg.norm(n) - 1) < 1e-12
        tilt = np.arccos(n[0])
        assert 0 < tilt <= np.hypot(0.1, 0.1) + 1e-12  # near the base x axis, tilted by about 0.1 rad
        angles = np.sort(np.arctan2(*(np.linalg.svd(obst[:, :3] - g)[2][:2] @ (obst[:, :3] - g).T)))
        np.testing.assert_allclose(np.diff(angles), 2 * np.pi / 10, atol=1e-9)  # evenly spaced
        assert sc.table is None and sc.duration == 30.0 and sc.seed == seed


def test_table_geometry(panda):
    for seed in SEEDS:
        sc = table_scenario(panda, seed)
        g = np.array(sc.goal)
        assert g[2] == 0.07 and 0.4 <= g[0] <= 0.8 and -0.5 <= g[1] <= 0.5
        assert sc.direction == (0.0, 0.0, -1.0)
        obst = sc.obstacle_array()
        assert obst.shape == (10, 4)
        assert np.all(obst[:, :3] >= [0.2, -0.7, 0.0]) and np.all(obst[:, :3] <= [1.0, 0.7, 0.2])
        assert np.all((obst[:, 3] >= 0.05) & (obst[:, 3] <= 0.15))
        assert np.all(np.hypot(obst[:, 0] - g[0], obst[:, 1] - g[1]) >= 0.15)
        assert sc.table is not None and sc.table.top == TABLE_TOP


@pytest.mark.parametrize("name", ["ur5", "xarm7"])
def test_other_robots_have_start_poses_and_reachable_boxes(name):
    spec = load_spec(name)
    robot = load_robot_for(spec)
    setup = ROBOT_SETUPS[name]
    q = np.array(setup.start)
    assert q.shape == (robot.dof,) and np.all(q > robot.q_min) and np.all(q < robot.q_max)
    R, p = robot.fk_function([spec.goal.link])(q)
    axis = np.array(R) @ np.array(spec.goal.orientation.axis)
    assert axis[0] > 0.99  # the tool points forward, along the ring's approach direction
    sc = make_scenario("ring", robot, 0)
    assert sc.start == setup.start and len(sc.obstacles) == 10
    assert np.array(p).ravel()[0] < sc.goal[0] - 0.2  # starts behind the ring


def test_obstacle_vector_layout(panda):
    sc = make_scenario("ring", panda, 1)
    vec = sc.obstacle_vector(12)
    assert vec.shape == (12 * OBSTACLE_STRIDE,)
    np.testing.assert_array_equal(vec[:40].reshape(10, 4), sc.obstacle_array())
    np.testing.assert_array_equal(vec[40:].reshape(2, 4), [UNUSED_SLOT] * 2)
    with pytest.raises(ScenarioError, match="max_obstacles >= 10"):
        sc.obstacle_vector(5)
    assert sc.obstacle_vector(0).shape == (0,)  # a planner without obstacle leaves
    np.testing.assert_array_equal(sc.goal_vector(3), sc.goal)
    np.testing.assert_array_equal(sc.goal_vector(6), sc.goal + sc.direction)


def test_yaml_round_trip(panda, tmp_path):
    for kind in ("ring", "table"):
        sc = make_scenario(kind, panda, 5)
        path = tmp_path / f"{kind}.yaml"
        save_scenario_file(path, sc)
        back = load_scenario_file(path, panda)
        assert back == sc


def test_yaml_user_file(panda, tmp_path):
    path = tmp_path / "mine.yaml"
    path.write_text("goal: {position: [0.5, 0.1, 0.4], direction: [2, 0, 0]}\n"
                    "obstacles:\n  - {position: [0.4, 0, 0.6], radius: 0.1}\n"
                    "start: {panda: [0, -0.5, 0, -2.0, 0, 1.5, 0.7]}\nduration: 10\n")
    sc = make_scenario(path, panda)
    assert sc.name == "mine" and sc.duration == 10.0 and sc.seed is None and sc.table is None
    assert sc.direction == (1.0, 0.0, 0.0) and sc.obstacles == ((0.4, 0.0, 0.6, 0.1),)
    assert sc.start == (0, -0.5, 0, -2.0, 0, 1.5, 0.7)
    default = tmp_path / "default_start.yaml"
    default.write_text("goal: {position: [0.5, 0.1, 0.4]}\n")
    assert make_scenario(default, panda).start == ROBOT_SETUPS["panda"].start
    assert make_scenario(default, panda, duration=3.0).duration == 3.0


@pytest.mark.parametrize("text, match", [
    ("obstacles: []\n", "missing required key.*goal"),
    ("goal: {position: [0, 0]}\n", "goal.position: expected a list of 3 numbers"),
    ("goal: {position: [0, 0, 1], speed: 3}\n", "goal: unknown key.*speed"),
    ("goal: {position: [0, 0, 1]}\nobstacles: [{position: [0, 0, 0], radius: -1}]\n", r"obstacles\[0\].radius"),
    ("goal: {position: [0, 0, 1]}\nstart: [0, 0]\n", "start: expected a list of 7 numbers"),
    ("goal: {position: [0, 0, 1]}\nstart: {ur5: [0, 0, 0, 0, 0, 0]}\n", "no start pose for robot 'panda'"),
    ("goal: {position: [0, 0, 1]}\nstart: [5, 0, 0, -1, 0, 1, 0]\n", "outside the joint limits"),
    ("goal: {position: [0, 0, 1]}\nduration: 0\n", "duration: must be > 0"),
    ("goal: [0, 0\n", "malformed YAML"),
])
def test_yaml_errors_name_the_field(panda, tmp_path, text, match):
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    with pytest.raises(ScenarioError, match=match):
        load_scenario_file(path, panda)


def test_orientation_goal_needs_a_direction(panda, tmp_path):
    path = tmp_path / "nodir.yaml"
    path.write_text("goal: {position: [0.5, 0.1, 0.4]}\n")
    with pytest.raises(ScenarioError, match="goal.direction"):
        make_scenario(path, panda).goal_vector(6)


def test_unknown_scenario(panda):
    with pytest.raises(ScenarioError, match="unknown scenario 'rings'"):
        make_scenario("rings", panda)
    with pytest.raises(ScenarioError, match="does not exist"):
        make_scenario("nope.yaml", panda)


def test_shipped_example_loads(panda):
    from pathlib import Path

    import fabgen

    path = Path(fabgen.__file__).parent / "scenarios" / "under_shelf.yaml"
    sc = load_scenario_file(path, panda)
    assert sc.name == "under_shelf" and len(sc.obstacles) == 4 and sc.table is not None

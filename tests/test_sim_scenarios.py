"""Scenarios: the paper's ring and table as the paper's experiments (the public optuna_fabrics harness) build them,
the dynamic world's dynamic, shelf and tracking, the mobile manipulator's mobile_reach and mobile_picking,
deterministic by seed; YAML files."""

from __future__ import annotations

import ast
from pathlib import Path

import numpy as np
import pytest

import fabgen
from fabgen.layout import OBSTACLE_STRIDE, UNUSED_OBSTACLE
from fabgen.scenarios import arm as A
from fabgen.scenarios import mobile as M
from fabgen.scenarios.arm import ring_scenario, table_scenario, wrist_position
from fabgen.scenarios.model import UNUSED_SLOT
from fabgen.scenarios.motions import Circular, Linear, Smooth
from fabgen.scenarios.names import PAPER_MOBILE_SCENARIOS
from fabgen.scenarios.scenario import (BUILTIN, MOBILE_SCENARIOS, PANDA_REACH, ROBOT_SETUPS, TABLE_GOAL_Z, TABLE_TOP,
                                       ScenarioError, load_scenario_file, make_scenario, save_scenario_file)
from fabgen.spec import load_robot_for, load_spec
from fabgen.world import KINDS, by_port
from fabgen.world.kind import yaw_matrix

SEEDS = range(20)
#: the built-in scenarios of a fixed-base arm
ARM_SCENARIOS = [name for name in BUILTIN if name not in MOBILE_SCENARIOS]


@pytest.fixture(scope="module")
def panda():
    return load_robot_for(load_spec("panda"))


def test_the_builtin_names_are_the_generators():
    """The command line's names (fabgen.scenarios.names, light to import) are the generators' names, in order."""
    from fabgen.scenarios import names, scenario

    assert tuple(scenario.BUILTIN) == names.BUILTIN_NAMES and set(scenario._GENERATORS) == set(names.BUILTIN_NAMES)
    assert set(names.MOBILE_SCENARIOS) <= set(names.BUILTIN_NAMES) and not set(names.MOBILE_SCENARIOS) & set(
        names.ARM_SCENARIOS)


@pytest.mark.parametrize("kind", ARM_SCENARIOS)
def test_deterministic_by_seed(panda, kind):
    a, b, c = (make_scenario(kind, panda, s) for s in (3, 3, 4))
    assert a == b and hash(a) == hash(b)
    assert a != c and a.goal != c.goal
    assert a.name == kind and a.seed == 3 and a.duration == 30.0


@pytest.mark.parametrize("kind", [k for k in ARM_SCENARIOS if k != "arm_trap"])   # (it starts before its wall)
def test_panda_start_pose_is_the_papers(panda, kind):
    assert make_scenario(kind, panda, 0).start == (0.0, -1.0, 0.0, -1.501, 0.0, 1.8675, 0.0)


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
    for seed in SEEDS[:10]:   # each table draw solves for a feasible goal pose (about 2 s)
        sc = table_scenario(panda, seed)
        g = np.array(sc.goal)
        assert g[2] == TABLE_GOAL_Z == 0.14 and 0.4 <= g[0] <= 0.8 and -0.5 <= g[1] <= 0.5
        assert sc.direction == (0.0, 0.0, -1.0)
        obst = sc.obstacle_array()
        assert obst.shape == (10, 4)
        assert np.all(obst[:, :3] >= [0.2, -0.7, 0.0]) and np.all(obst[:, :3] <= [1.0, 0.7, 0.2])
        assert np.all((obst[:, 3] >= 0.05) & (obst[:, 3] <= 0.15))
        assert np.all(np.hypot(obst[:, 0] - g[0], obst[:, 1] - g[1]) >= 0.15)
        # the table top at the base height, given to the planner as the plane z >= 0
        assert sc.table is not None and sc.table.top == TABLE_TOP == 0.0 and sc.table.plane
        np.testing.assert_array_equal(sc.plane_rows(), [[0.0, 0.0, 1.0, 0.0]])
        assert sc.planes == () and sc.boxes == () and not sc.moving


def test_dynamic_spheres_cross_the_path_at_their_speed(panda):
    wrist = wrist_position(panda, ROBOT_SETUPS["panda"].start)
    low, high = ROBOT_SETUPS["panda"].ring_goal
    speeds = []
    for seed in SEEDS:
        sc = make_scenario("dynamic", panda, seed)
        g = np.array(sc.goal)
        assert np.all(g >= low) and np.all(g <= high) and sc.direction == (1.0, 0.0, 0.0)
        assert len(sc.obstacles) == len(sc.motions) == A.DYNAMIC_SPHERES and sc.moving
        line = (g - wrist) / np.linalg.norm(g - wrist)
        for (x, y, z, r), m in zip(sc.obstacles, sc.motions):
            assert isinstance(m, Linear) and A.DYNAMIC_RADIUS_RANGE[0] <= r <= A.DYNAMIC_RADIUS_RANGE[1]
            p0, v = np.array([x, y, z]), np.array(m.velocity)
            speed = np.linalg.norm(v)
            speeds.append(speed)
            assert 0.1 <= speed <= 0.5 and abs(v @ line) < 1e-12            # perpendicular to the path
            # its line meets the path: the closest approach to the segment's line is zero, at the crossing time
            t = -((p0 - wrist) - ((p0 - wrist) @ line) * line) @ v / speed ** 2
            crossing = p0 + t * v
            s = (crossing - wrist) @ line / np.linalg.norm(g - wrist)
            np.testing.assert_allclose(crossing, wrist + s * (g - wrist), atol=1e-12)
            assert A.DYNAMIC_CROSSING_RANGE[0] <= s <= A.DYNAMIC_CROSSING_RANGE[1]
            assert A.DYNAMIC_TIME_RANGE[0] <= t <= A.DYNAMIC_TIME_RANGE[1]
            assert speed * t >= r + A.DYNAMIC_START_CLEARANCE                  # starts away from the path
            assert abs(v[2]) <= speed * np.sin(A.DYNAMIC_ELEVATION) + 1e-12
    assert min(speeds) < 0.2 and max(speeds) > 0.4                            # the range is used


def test_shelf_goal_is_inside_the_opening_of_four_boxes(panda):
    depth, width, height = A.SHELF_INNER
    for seed in SEEDS:
        sc = make_scenario("shelf", panda, seed)
        assert sc.obstacles == () and sc.table is None and len(sc.boxes) == 4
        boxes = sc.box_rows()
        yaw = boxes[0, 6]
        assert np.all(boxes[:, 6] == yaw) and abs(yaw) <= A.SHELF_YAW
        axis = np.array([np.cos(yaw), np.sin(yaw), 0.0])
        np.testing.assert_allclose(sc.direction, axis, atol=1e-12)   # the tool points into the shelf
        g = np.array(sc.goal)
        bottom, top, left, right = boxes
        # the inner opening: height between the boards, width between the walls
        assert top[2] - top[5] - (bottom[2] + bottom[5]) == pytest.approx(height)
        assert np.linalg.norm(left[:2] - right[:2]) - left[4] - right[4] == pytest.approx(width)
        gaps = [float(by_port("boxes").distance(g, b)) for b in boxes]
        np.testing.assert_allclose(gaps, [height / 2, height / 2, width / 2, width / 2], atol=1e-12)
        # the goal lies SHELF_GOAL_DEPTH behind the front edge, which faces the robot
        front = bottom[:3] - depth / 2 * axis
        assert (g - front) @ axis == pytest.approx(A.SHELF_GOAL_DEPTH)
        assert front[:2] @ axis[:2] > 0.3
        low, high = ROBOT_SETUPS["panda"].shelf
        assert low[0] <= front[0] <= high[0] and low[1] <= front[1] <= high[1]
        assert low[2] <= bottom[2] + bottom[5] <= high[2]


def test_tracking_goal_path_stays_in_the_ring_box_at_its_peak_speed(panda):
    low, high = ROBOT_SETUPS["panda"].ring_goal
    for seed in SEEDS:
        sc = make_scenario("tracking", panda, seed)
        assert isinstance(sc.goal_path, Smooth) and sc.goal_path.seed == seed and sc.moving
        assert sc.obstacles == () and sc.direction == (1.0, 0.0, 0.0)
        t = np.linspace(0, sc.goal_path.period, 4000)
        p, v, _ = sc.goal_states(t)
        np.testing.assert_allclose(p[0], sc.goal)
        assert np.all(p >= np.array(low) - 1e-5) and np.all(p <= np.array(high) + 1e-5)   # extent sampled
        assert np.linalg.norm(v, axis=1).max() == pytest.approx(A.TRACKING_SPEED, rel=1e-3)
        np.testing.assert_allclose(p.max(axis=0) - p.min(axis=0), 2 * np.array(A.TRACKING_EXTENT), rtol=1e-3)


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
    vec = sc.obstacle_vector(12).reshape(12, OBSTACLE_STRIDE)
    np.testing.assert_array_equal(vec[:10, :4], sc.obstacle_array())
    np.testing.assert_array_equal(vec[:10, 4:], 0.0)             # at rest
    np.testing.assert_array_equal(vec[10:], [UNUSED_OBSTACLE] * 2)
    assert UNUSED_SLOT == UNUSED_OBSTACLE[:4]
    with pytest.raises(ScenarioError, match=r"has 10 obstacles, the planner has 5 obstacles slots; rebuild it with "
                                            r"max_obstacles: 10 \(or more\) in the spec"):
        sc.obstacle_vector(5)
    np.testing.assert_array_equal(sc.goal_vector(3), sc.goal)
    np.testing.assert_array_equal(sc.goal_vector(6), sc.goal + sc.direction)


def test_world_rows_carry_each_obstacles_motion(panda):
    sc = make_scenario("dynamic", panda, 2)
    t = np.array([0.0, 1.3, 2.0])
    rows = sc.obstacle_states(t)
    assert rows.shape == (3, len(sc.obstacles), OBSTACLE_STRIDE)
    for i, (o, m) in enumerate(zip(sc.obstacles, sc.motions)):
        p, v, a = m.state(o[:3], t)
        np.testing.assert_array_equal(rows[:, i, :3], p)
        np.testing.assert_array_equal(rows[:, i, 3], o[3])
        np.testing.assert_array_equal(rows[:, i, 4:7], v)
        np.testing.assert_array_equal(rows[:, i, 7:10], a)
    w = sc.world(1.3)
    np.testing.assert_array_equal(w.obstacles, rows[1])
    np.testing.assert_array_equal(w.goal_velocity, 0.0)
    tr = make_scenario("tracking", panda, 2)
    p, v, a = tr.goal_path.state(tr.goal, [4.0])
    w = tr.world(4.0)
    np.testing.assert_array_equal(w.goal_velocity, v[0])
    np.testing.assert_array_equal(w.goal_acceleration, a[0])
    np.testing.assert_array_equal(tr.goal_vector(6, p[0]), np.concatenate([p[0], tr.direction]))


def test_check_slots_names_the_spec_field(panda):
    table = make_scenario("table", panda, 0)
    table.check_slots({"obstacles": 10, "planes": 1, "boxes": 0})
    with pytest.raises(ScenarioError, match=r"^scenario table has 1 planes, the planner has 0 planes slots; rebuild "
                                            r"it with max_planes: 1 \(or more\) in the spec$"):
        table.check_slots({"obstacles": 10, "planes": 0, "boxes": 0})
    with pytest.raises(ScenarioError, match=r"max_boxes: 4"):
        make_scenario("shelf", panda, 0).check_slots({"obstacles": 0, "planes": 0, "boxes": 3})


def test_yaml_round_trip(panda, tmp_path):
    for kind in ARM_SCENARIOS:
        sc = make_scenario(kind, panda, 5)
        path = tmp_path / f"{kind}.yaml"
        save_scenario_file(path, sc)
        back = load_scenario_file(path, panda)
        assert back == sc


def test_yaml_user_file(panda, tmp_path):
    path = tmp_path / "mine.yaml"
    path.write_text("goal: {position: [0.5, 0.1, 0.4], direction: [2, 0, 0]}\n"
                    "obstacles:\n  - {position: [0.4, -0.4, 0.6], radius: 0.1}\n"
                    "start: {panda: [0, -0.5, 0, -2.0, 0, 1.5, 0.7]}\nduration: 10\n")
    sc = make_scenario(path, panda)
    assert sc.name == "mine" and sc.duration == 10.0 and sc.seed is None and sc.table is None
    assert sc.direction == (1.0, 0.0, 0.0) and sc.obstacles == ((0.4, -0.4, 0.6, 0.1),)
    assert sc.unreachable is None and sc.draws is None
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
    ("goal: {position: [0, 0, 1], path: {type: linear}}\n", r"goal.path: missing required key\(s\) velocity"),
    ("goal: {position: [0, 0, 1], path: {type: smooth, seed: 0, extent: [0.1, 0, 0], speed: -1}}\n",
     r"goal.path.speed: must be > 0"),
    ("goal: {position: [0, 0, 1]}\nobstacles: [{position: [0, 0, 0], radius: 0.1, motion: {type: orbit}}]\n",
     r"obstacles\[0\].motion.type: expected one of linear, circular, back_and_forth, smooth, got 'orbit'"),
    ("goal: {position: [0, 0, 1]}\nobstacles: [{position: [0, 0, 0], radius: 0.1, motion: {type: back_and_forth, "
     "direction: [0, 0, 0], amplitude: 0.1, period: 2}}]\n", r"obstacles\[0\].motion.direction: must be a non-zero"),
    ("goal: {position: [0, 0, 1]}\nobstacles: {position: [0, 0, 0]}\n", "obstacles: expected a list, got dict"),
    ("goal: {position: [0, 0, 1]}\nplanes: [{normal: [0, 0, 0], offset: 0}]\n", r"planes\[0\].normal: must be a "
                                                                               r"non-zero vector"),
    ("goal: {position: [0, 0, 1]}\nplanes: [{normal: [0, 0, 1]}]\n", r"planes\[0\]: missing required key\(s\) "
                                                                    r"offset"),
    ("goal: {position: [0, 0, 1]}\nboxes: [{center: [0, 0, 0], half_extents: [0.1, 0, 0.1]}]\n",
     r"boxes\[0\].half_extents: every half extent must be > 0"),
    ("goal: {position: [0, 0, 1]}\nboxes: [{center: [0, 0, 0], half_extents: [0.1, 0.1, 0.1], yaw: .inf}]\n",
     r"boxes\[0\].yaw: expected a finite number"),
    ("goal: {position: [0, 0, 1]}\nboxes: [{center: [0, 0, 0], size: [0.1, 0.1, 0.1]}]\n",
     r"boxes\[0\]: unknown key\(s\) size"),
    ("goal: {position: [0, 0, 1]}\ntable: {top: 0, plane: 1}\n", "table.plane: expected true or false"),
    ("goal: {position: [0, 0, 1]}\nseed: one\n", "seed: expected an integer"),
    ("goal: {position: [0, 0, 1]}\nplanes: [" + ", ".join(["{normal: [0, 0, 1], offset: 0}"] * 101) + "]\n",
     r"planes: 101 entries, more than the 100 that a planner may have \(max_planes is at most 100\)"),
])
def test_yaml_errors_name_the_field(panda, tmp_path, text, match):
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    with pytest.raises(ScenarioError, match=match):
        load_scenario_file(path, panda)


def test_yaml_dynamic_world(panda, tmp_path):
    path = tmp_path / "world.yaml"
    path.write_text(
        "goal:\n  position: [0.6, 0.0, 0.6]\n  direction: [1, 0, 0]\n"
        "  path: {type: circular, center: [0.6, 0.0, 0.5], axis: [1, 0, 0], angular_velocity: 0.5}\n"
        "obstacles:\n  - {position: [0.5, 0.3, 0.6], radius: 0.05, motion: {type: linear, velocity: [0, -0.2, 0]}}\n"
        "  - {position: [0.4, 0.0, 0.9], radius: 0.07}\n"
        "planes: [{normal: [0, -2, 0], offset: -1.0}]\n"
        "boxes: [{center: [0.7, 0, 0.3], half_extents: [0.1, 0.2, 0.01], yaw: 0.2}, "
        "{center: [0.7, 0, 0.1], half_extents: [0.1, 0.2, 0.01]}]\n"
        "table: {top: -0.05, plane: false}\n")
    sc = make_scenario(path, panda)
    assert sc.goal_path == Circular((0.6, 0.0, 0.5), (1.0, 0.0, 0.0), 0.5)
    assert sc.motions == (Linear((0.0, -0.2, 0.0)), None) and sc.moving
    assert sc.planes == ((0.0, -2.0, 0.0, -1.0),) and sc.boxes[1] == (0.7, 0.0, 0.1, 0.1, 0.2, 0.01, 0.0)
    assert not sc.table.plane
    np.testing.assert_array_equal(sc.plane_rows(), [[0.0, -2.0, 0.0, -1.0]])   # the table is not the planner's
    assert sc.counts() == {"obstacles": 2, "planes": 1, "boxes": 2}
    save_scenario_file(tmp_path / "again.yaml", sc)
    assert load_scenario_file(tmp_path / "again.yaml", panda) == sc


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

    folder = Path(fabgen.__file__).parent / "scenarios"
    sc = load_scenario_file(folder / "under_shelf.yaml", panda)
    assert sc.name == "under_shelf" and len(sc.obstacles) == 4 and sc.table is not None
    files = sorted(folder.glob("*.yaml"))
    assert len(files) >= 4
    for f in files:   # every shipped example loads, for the Panda
        assert load_scenario_file(f, panda).name == f.stem


# --- the mobile manipulator's scenarios ------------------------------------------------------------------------

MOBILE_SEEDS = range(40)
MOBILE_START = (0.0, 0.0, 0.0, 0.0, -1.0, 0.0, -1.501, 0.0, 1.8675, 0.0)


@pytest.fixture(scope="module")
def boxer_panda():
    return load_robot_for(load_spec("boxer_panda"))


def _footprint(robot, q) -> tuple[np.ndarray, np.ndarray, tuple]:
    """World centres (k, 3) and radii of the base's footprint spheres at ``q``, and the body's box row."""
    desc = robot.base.description
    R, p = (np.array(x, dtype=float) for x in robot.fk_function([desc.link])(np.asarray(q, dtype=float)))
    p = p.ravel()
    centres = np.array([p + R @ np.array(offset) for _, offset in desc.footprint_spheres])
    radii = np.array([radius for radius, _ in desc.footprint_spheres])
    box = tuple(p + R @ np.array(desc.body_center)) + tuple(0.5 * np.array(desc.body_size)) + (float(q[2]),)
    return centres, radii, box


def _middle(robot, seed) -> np.ndarray:
    """The goal line's middle: where mobile_picking's product is half way through the episode."""
    pick = make_scenario("mobile_picking", robot, seed)
    return pick.goal_states([pick.duration / 2])[0][0]


def test_mobile_scenarios_are_deterministic_and_share_one_world(boxer_panda):
    for kind in PAPER_MOBILE_SCENARIOS:
        a, b, c = (make_scenario(kind, boxer_panda, s) for s in (3, 3, 4))
        assert a == b and hash(a) == hash(b) and a != c and a.goal != c.goal
        assert a.name == kind and a.seed == 3 and a.duration == M.MOBILE_DURATION == 20.0 and a.start == MOBILE_START
    for seed in range(5):
        reach, pick = (make_scenario(kind, boxer_panda, seed) for kind in PAPER_MOBILE_SCENARIOS)
        assert reach.boxes == pick.boxes and reach.obstacles == pick.obstacles and reach.direction == pick.direction
        assert reach.planes == pick.planes == ((0.0, 0.0, 1.0, 0.0),)   # the floor, z >= 0
        assert reach.goal_path is None and isinstance(pick.goal_path, Linear) and not reach.moving
        assert len(reach.obstacles) == 2 and len(reach.boxes) == 2 and reach.counts() == {"obstacles": 2,
                                                                                       "planes": 1, "boxes": 2}


def test_mobile_goal_is_on_the_front_edge_of_a_shelf_3_to_4_m_away(boxer_panda):
    for seed in MOBILE_SEEDS:
        sc = make_scenario("mobile_reach", boxer_panda, seed)
        goal, shelf = np.array(sc.goal), np.array(sc.boxes[0])
        assert 3.0 - 0.05 <= np.hypot(goal[0], goal[1]) <= 3.95                # 3-3.9 m and the offset on the line
        assert 0.6 <= goal[2] <= 1.0 and abs(np.arctan2(goal[1], goal[0])) < 0.2 + 0.3 / 3.0
        assert shelf[2] - shelf[5] == pytest.approx(0.0, abs=1e-12)            # standing on the floor
        assert goal[2] - (shelf[2] + shelf[5]) == pytest.approx(M.MOBILE_GOAL_ABOVE)
        local = (goal - shelf[:3]) @ yaw_matrix(shelf[6])
        assert local[0] == pytest.approx(-shelf[3] + M.MOBILE_GOAL_DEPTH)       # above the front edge
        assert abs(local[1]) <= M.MOBILE_REACH_SPAN + 1e-12 and shelf[4] == 0.8
        np.testing.assert_allclose(sc.direction, yaw_matrix(shelf[6])[:, 0], atol=1e-12)   # reach into the shelf
        start_to_shelf = shelf[:2] / np.linalg.norm(shelf[:2])
        assert yaw_matrix(shelf[6])[:2, 0] @ start_to_shelf > np.cos(0.3 + 0.2 + 0.1)   # its opening faces the start


def test_mobile_obstacles_stand_beside_the_way_clear_of_the_start_and_the_goal(boxer_panda):
    for seed in MOBILE_SEEDS:
        sc = make_scenario("mobile_reach", boxer_panda, seed)
        crate = np.array(sc.boxes[1])
        assert crate[2] == pytest.approx(crate[5]) and np.all((0.15 <= crate[3:6]) & (crate[3:6] <= 0.3))
        spheres = np.array(sc.obstacles)
        np.testing.assert_allclose(spheres[:, 2], spheres[:, 3])                    # resting on the floor
        assert np.all((0.15 <= spheres[:, 3]) & (spheres[:, 3] <= 0.3))
        # footprints on the floor: the spheres' circles and the crate's bounding circle
        circles = [(spheres[i, :2], spheres[i, 3]) for i in range(len(spheres))]
        circles.append((crate[:2], float(np.hypot(crate[3], crate[4]))))
        middle = _middle(boxer_panda, seed)[:2]
        way = middle / np.linalg.norm(middle)
        sides = []
        for c, r in circles:
            across = way[0] * c[1] - way[1] * c[0]       # signed distance from the way's line
            assert 0.3 - 1e-9 <= abs(across) - r <= 0.6 + 1e-9 and abs(c[1]) - r >= 0.3 - 1e-9
            assert 0.0 < c @ way < np.linalg.norm(middle)                        # along the way
            assert np.linalg.norm(c) - r >= 0.7 - 1e-9
            sides.append(np.sign(across))
        for i in range(len(circles)):
            for j in range(i):
                gap = np.linalg.norm(circles[i][0] - circles[j][0]) - circles[i][1] - circles[j][1]
                assert gap >= (0.9 if sides[i] != sides[j] else 0.0) - 1e-9
        # the start: the base's footprint is clear of every obstacle
        centres, radii, _ = _footprint(boxer_panda, MOBILE_START)
        for o in spheres:
            assert np.min(np.linalg.norm(centres - o[:3], axis=1) - radii - o[3]) > 0.1
        assert np.min(by_port("boxes").distance(centres, crate) - radii) > 0.1
        # the goal line (the picking product's path too) keeps 1 m of floor free before it
        pick = make_scenario("mobile_picking", boxer_panda, seed)
        path = pick.goal_states(np.linspace(0.0, pick.duration, 41))[0]
        for c, r in circles:
            assert np.min(np.linalg.norm(path[:, :2] - c, axis=1)) - r >= 1.0 - 1e-9
            assert np.linalg.norm(np.array(sc.goal[:2]) - c) - r >= 1.0 - 1e-9


def test_every_mobile_goal_is_within_the_arms_reach_of_a_base_parked_at_the_shelf(boxer_panda):
    """The parked pose is built here from the robot's FK: the base faces the shelf, its footprint's front 5 cm from
    the shelf's face, in line with the goal; the goal is then within 0.9 of the Panda's 855 mm reach of joint 1."""
    start = np.array(MOBILE_START)
    worst = 0.0
    for seed in MOBILE_SEEDS:
        sc = make_scenario("mobile_reach", boxer_panda, seed)
        shelf = np.array(sc.boxes[0])
        yaw = shelf[6]
        h = yaw_matrix(yaw)[:, 0]
        q = start.copy()
        q[2] = yaw
        centres, radii, box = _footprint(boxer_panda, q)   # the reference point at the origin
        corners = np.array(box[:3]) + (np.array([[1, 1, 0], [1, -1, 0]]) * np.array(box[3:6])) @ yaw_matrix(yaw).T
        front = max(np.max(centres @ h + radii), np.max(corners @ h))
        face = shelf[:3] - shelf[3] * h                     # the middle of the shelf's front face
        goal = np.array(sc.goal)
        along = goal - face
        along -= (along @ h) * h
        q[:2] = (face + along - (front + M.MOBILE_PARK_GAP) * h)[:2]
        _, shoulder = boxer_panda.fk_function(["panda_joint1"])(q)
        distance = np.linalg.norm(goal - np.array(shoulder).ravel())
        worst = max(worst, distance)
        assert distance == pytest.approx(M.mobile_feasible(boxer_panda, goal), abs=1e-9)
        centres, radii, _ = _footprint(boxer_panda, q)
        assert np.min(by_port("boxes").distance(centres, shelf) - radii) >= M.MOBILE_PARK_GAP - 1e-9
    assert worst <= M.MOBILE_REACH_FRACTION * PANDA_REACH


def test_the_picking_product_moves_along_the_shelf_at_a_few_cm_per_second(boxer_panda):
    for seed in MOBILE_SEEDS:
        sc = make_scenario("mobile_picking", boxer_panda, seed)
        t = np.linspace(0.0, sc.duration, 81)
        p, v, a = sc.goal_states(t)
        speed = np.linalg.norm(v, axis=1)
        assert np.all((0.02 <= speed) & (speed <= 0.05)) and np.ptp(speed) == 0.0 and not a.any()
        shelf = np.array(sc.boxes[0])
        R = yaw_matrix(shelf[6])
        local = (p - shelf[:3]) @ R
        np.testing.assert_allclose(local[:, 0], -shelf[3] + M.MOBILE_GOAL_DEPTH, atol=1e-12)   # on the front edge
        np.testing.assert_allclose(p[:, 2], p[0, 2])
        middle = _middle(boxer_panda, seed)
        assert np.max(np.linalg.norm(p - middle, axis=1)) <= M.MOBILE_GOAL_HALF_SPAN + 1e-12
        np.testing.assert_allclose(sc.world(5.0).goal_velocity, v[0])   # given to the planner


def test_scenarios_are_offered_by_base(panda, boxer_panda):
    with pytest.raises(ScenarioError, match=r"scenario 'ring' is not offered for robot boxer_panda \(a robot on a "
                                            r"diff_drive base\); use one of mobile_reach, mobile_picking"):
        make_scenario("ring", boxer_panda, 0)
    for kind in ARM_SCENARIOS:
        with pytest.raises(ScenarioError, match=f"scenario '{kind}' is not offered for robot boxer_panda"):
            make_scenario(kind, boxer_panda, 0)
    with pytest.raises(ScenarioError, match=r"scenario 'mobile_reach' is not offered for robot panda \(a fixed-base "
                                            r"arm\); use one of ring, table, dynamic, shelf, tracking"):
        make_scenario("mobile_reach", panda, 0)


def test_mobile_yaml_round_trip(boxer_panda, tmp_path):
    for kind in MOBILE_SCENARIOS:
        sc = make_scenario(kind, boxer_panda, 7)
        path = tmp_path / f"{kind}.yaml"
        save_scenario_file(path, sc)
        assert load_scenario_file(path, boxer_panda) == sc
    path = tmp_path / "default_start.yaml"
    path.write_text("goal: {position: [3, 0, 0.8], direction: [1, 0, 0]}\nplanes: [{normal: [0, 0, 1], offset: 0}]\n")
    assert load_scenario_file(path, boxer_panda).start == MOBILE_START   # the base at the origin, arm travelling


def test_scenario_generation_does_not_import_the_simulator():
    """fabgen.scenarios sits below fabgen.sim: none of its modules imports the simulator (or MuJoCo)."""
    folder = Path(fabgen.__file__).parent / "scenarios"
    for path in folder.glob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom):
                names = [f"{'.' * node.level}{node.module or ''}"]
            elif isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            else:
                continue
            for name in names:
                assert not (name.startswith("..sim") or name.startswith("fabgen.sim") or name == "mujoco"), \
                    f"{path.name} imports {name}"


def test_mobile_blocked_puts_a_wall_or_a_sphere_across_the_way_and_keeps_room_around_it(boxer_panda):
    """mobile_blocked: mobile_reach's goal and world with a blocker on the straight way (a wall in the crate's box
    slot, or a sphere), at MOBILE_BLOCKER_AT from the start, the other obstacles MOBILE_BLOCKER_ROOM clear of it;
    deterministic, within boxer_panda's slots."""
    kinds = set()
    for seed in range(12):
        sc, reach = make_scenario("mobile_blocked", boxer_panda, seed), make_scenario("mobile_reach", boxer_panda, seed)
        assert sc == make_scenario("mobile_blocked", boxer_panda, seed) and sc.goal == reach.goal
        assert sc.duration == M.MOBILE_BLOCKED_DURATION and sc.boxes[0] == reach.boxes[0]   # the shelf
        middle = M.mobile_world(boxer_panda, seed, None).middle   # the goal line's middle: the way's end
        way = middle / np.linalg.norm(middle)
        if len(sc.boxes) == 2 and sc.boxes[1][3] == M.MOBILE_WALL_THICKNESS / 2:
            kinds.add("wall")
            centre, reach_r = np.array(sc.boxes[1][:2]), float(np.hypot(*sc.boxes[1][3:5]))
            assert M.MOBILE_WALL_WIDTH[0] <= 2 * sc.boxes[1][4] <= M.MOBILE_WALL_WIDTH[1]
            assert M.MOBILE_WALL_HEIGHT[0] <= 2 * sc.boxes[1][5] <= M.MOBILE_WALL_HEIGHT[1]
            others = list(sc.obstacles)
        else:
            kinds.add("sphere")
            centre, reach_r = np.array(sc.obstacles[-1][:2]), sc.obstacles[-1][3]
            assert M.MOBILE_BLOCKER_RADIUS[0] <= reach_r <= M.MOBILE_BLOCKER_RADIUS[1]
            others = list(sc.obstacles[:-1])
        d = float(centre @ way)
        assert M.MOBILE_BLOCKER_AT[0] <= d <= M.MOBILE_BLOCKER_AT[1] and abs(np.cross(way, centre)) < 1e-9
        for o in others:
            assert np.linalg.norm(np.array(o[:2]) - centre) >= reach_r + o[3] + M.MOBILE_BLOCKER_ROOM - 1e-9
        spec = load_spec("boxer_panda")
        sc.check_slots({k.port: spec.slots(k.port) for k in KINDS if k.port in sc.counts()})
    assert kinds == {"wall", "sphere"}

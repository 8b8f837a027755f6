"""Scenario setups (fabgen.scenarios.setups): the spec's setup section, its precedence over fabgen's table, and the
setup derived for an arm fabgen has none for (a collision-free start pose, goal boxes the arm reaches)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
import yaml

import fabgen.scenarios.scenario as S
from fabgen.codegen.build import spec_document
from fabgen.scenarios import setups as U
from fabgen.scenarios.feasibility import World, goal_pose_problem, pose_violation
from fabgen.spec import SPECS_DIR, SetupSpec, SpecError, load_robot_for, load_spec, parse_spec

# a small hand-made UR3 spec: the arm's links, the tool0 flange as goal with its approach axis z
UR3 = """name: ur3_test
robot: ur3
joints: [shoulder_pan_joint, shoulder_lift_joint, elbow_joint, wrist_1_joint, wrist_2_joint, wrist_3_joint]
collision_spheres:
  - {link: upper_arm_link, radius: 0.06, offset: [0, 0, 0.12]}
  - {link: forearm_link, radius: 0.05, offset: [0, 0, 0.1]}
  - {link: wrist_1_link, radius: 0.045}
  - {link: wrist_3_link, radius: 0.045}
  - {link: base_link, radius: 0.07, offset: [0, 0, 0.05], obstacles: false}
self_collision_pairs: [[wrist_3_link, base_link]]
max_planes: 1
goal: {link: tool0, orientation: {axis: [0, 0, 1]}}
"""


@pytest.fixture(scope="module")
def ur3():
    spec = parse_spec(yaml.safe_load(UR3))
    return spec, load_robot_for(spec)


def test_the_setup_section_round_trips_and_changes_the_hash():
    data = yaml.safe_load(UR3)
    plain = parse_spec(data)
    data["setup"] = {"start": [0, -1.5, 1.2, -1.2, -1.57, 0], "table_goal": {"low": [0.2, -0.2], "high": [0.3, 0.2]}}
    spec = parse_spec(data)
    assert spec.setup == SetupSpec(start=(0, -1.5, 1.2, -1.2, -1.57, 0), table_goal=((0.2, -0.2), (0.3, 0.2)))
    assert parse_spec(spec_document(spec)).setup == spec.setup and parse_spec(spec_document(spec)).hash() == spec.hash()
    assert spec.hash() != plain.hash() and "setup" not in plain.to_dict()


@pytest.mark.parametrize("setup, match", [
    ({"start": [0, 0]}, r"setup.start: expected a list of 6 joint positions"),
    ({"ring_goal": {"low": [0.5, 0, 0.6], "high": [0.4, 0.1, 0.7]}}, r"setup.ring_goal: low .* must not exceed high"),
    ({"table_goal": {"low": [0.2, 0.1]}}, r"setup.table_goal: missing required key.*high"),
    ({"table_goal": {"low": [0.2, 0.1, 0.0], "high": [0.3, 0.2, 0.1]}}, r"setup.table_goal.low: expected a list of 2"),
    ({"goal_box": {}}, r"setup: unknown key.*goal_box"),
])
def test_a_bad_setup_section_names_the_field(setup, match):
    data = yaml.safe_load(UR3)
    data["setup"] = setup
    with pytest.raises(SpecError, match=match):
        parse_spec(data)


def test_the_spec_setup_takes_precedence_over_fabgens_table():
    spec = load_spec("panda")
    robot = load_robot_for(spec)
    assert U.robot_setup(robot, "ring", spec).source == "fabgen"
    box = ((0.55, -0.1, 0.6), (0.6, 0.1, 0.65))
    mine = replace(spec, setup=SetupSpec(ring_goal=box))
    setup = U.robot_setup(robot, "ring", mine)
    assert setup.source == "spec + fabgen" and setup.ring_goal == box and setup.start == U.ROBOT_SETUPS["panda"].start
    sc = S.make_scenario("ring", robot, 3, spec=mine)
    assert all(lo <= g <= hi for g, lo, hi in zip(sc.goal, *box))
    outside = replace(spec, setup=SetupSpec(start=(3.0, 0, 0, -1.5, 0, 1.8, 0)))
    with pytest.raises(S.ScenarioError, match=r"setup.start .* within the joint limits"):
        S.make_scenario("ring", robot, 0, spec=outside)


def test_the_panda_constants_of_the_derivation_are_the_pandas():
    spec = load_spec("panda")
    robot = load_robot_for(spec)
    assert U.shoulder_position(robot) == pytest.approx(U.PANDA_SHOULDER, abs=1e-9)
    _, p = robot.fk_function([spec.goal.link])(np.array(U.ROBOT_SETUPS["panda"].start))
    assert np.array(p).ravel() == pytest.approx(U.PANDA_START_TOOL, abs=1e-4)
    assert U.sampled_reach(robot, spec.goal.link) == pytest.approx(U.PANDA_SAMPLED_REACH, abs=1e-4)


def test_a_derived_setup_starts_collision_free_and_its_boxes_are_reachable(ur3):
    spec, robot = ur3
    setup = U.robot_setup(robot, "table", spec)
    assert setup.source == "derived"
    start = np.array(setup.start)
    table = World(planes=np.array([[0.0, 0.0, 1.0, U.TABLE_TOP]]))
    assert pose_violation(robot, spec, start, world=table, margin=0.0) == (0.0, "clear")
    low, high = robot.sampling_box()
    limited = robot.limited
    assert np.all(start[limited] >= low[limited] + U.START_LIMIT_MARGIN - 1e-6)
    assert np.all(start[limited] <= high[limited] - U.START_LIMIT_MARGIN + 1e-6)
    # the tool above the shoulder, pointing forward (within the start tolerance and the axis tolerance)
    R, p = (np.array(v) for v in robot.fk_function([spec.goal.link])(start))
    assert p.ravel()[2] > U.shoulder_position(robot)[2] and (R @ [0, 0, 1])[0] > 0.99
    # the box is smaller than the Panda's scaled by the reach ratio, never larger, and its corners are reachable
    scale = U.sampled_reach(robot, spec.goal.link) / U.PANDA_SAMPLED_REACH
    assert 0.4 < scale < 0.8
    problem = goal_pose_problem(robot, spec, World(), True)
    for corner in U._box_points(*setup.ring_goal)[1:]:
        assert problem.solve(corner, U.FORWARD, World(), [start], rng=np.random.default_rng(0)).feasible
    for seed in range(3):
        for name in ("ring", "table"):
            sc = S.make_scenario(name, robot, seed, spec=spec)
            assert sc.start == setup.start and sc.draws >= 1
            assert S.check_scenario(sc, robot, spec, np.random.default_rng(seed)) is None


def test_a_long_tool_raises_the_derived_table_goal():
    data = yaml.safe_load(UR3)
    data["collision_spheres"].append({"link": "tool0", "radius": 0.04, "offset": [0, 0, 0.2]})   # a 24 cm tool
    spec = parse_spec(data)
    robot = load_robot_for(spec)
    assert U.tool_reach(robot, spec) == pytest.approx(0.24)
    # without it: wrist_3_link's sphere (0.045 m) sits 0.082 m behind tool0, reaching nothing beyond it
    assert U.tool_reach(robot, parse_spec(yaml.safe_load(UR3))) == 0.0
    setup = U.robot_setup(robot, "table", spec)
    assert setup.table_goal_z == pytest.approx(U.TABLE_TOP + 0.24 + U.TABLE_TOOL_CLEARANCE)
    sc = S.make_scenario("table", robot, 0, spec=spec)
    assert sc.goal[2] == pytest.approx(setup.table_goal_z)
    assert U.robot_setup(load_robot_for(load_spec("panda")), "table").table_goal_z == U.TABLE_GOAL_Z


def test_a_start_outside_the_joint_limits_is_refused_by_the_spec(tmp_path):
    """``setup.start`` outside a joint's limits is a spec error (``fabgen check`` and ``build`` refuse it as
    ``sim`` does), naming the joint, its value and its limits; one at a limit is accepted."""
    import subprocess
    import sys

    data = yaml.safe_load((SPECS_DIR / "panda.yaml").read_text())
    data["setup"] = {"start": [3.0, 0, 0, -1.5, 0, 1.8, 0]}
    with pytest.raises(SpecError, match=r"setup.start: panda_joint1 = 3 is outside its limits \[-2.8973, 2.8973\]"):
        parse_spec(data, source=SPECS_DIR / "panda.yaml")
    data["setup"] = {"start": [2.8973, 0, 0, -1.5, 0, 1.8, 0]}
    assert parse_spec(data, source=SPECS_DIR / "panda.yaml").setup.start[0] == 2.8973
    data["setup"] = {"start": [0.0, 0, 0, -1.5, 0, 4.0, 0]}
    path = tmp_path / "outside.yaml"
    path.write_text(yaml.safe_dump({**data, "robot": "panda"}))
    proc = subprocess.run([sys.executable, "-m", "fabgen.cli", "check", str(path)], capture_output=True, text=True)
    assert proc.returncode != 0 and "panda_joint6 = 4 is outside its limits" in proc.stderr, proc.stderr
    assert "Traceback" not in proc.stderr


def test_a_partial_setup_section_is_honoured_key_by_key(ur3):
    """Only the keys a spec's setup section gives are taken from it; the rest is derived, and a goal box that
    cannot be derived refuses only the scenarios that need it, with the way out (setup.table_goal). A given
    start is the start of the derivation (not derived, then overwritten)."""
    spec, robot = ur3
    derived = U.robot_setup(robot, "ring", spec)
    high = replace(spec, setup=SetupSpec(table_goal_z=1.5))   # above anything the UR3 reaches
    setup = U.robot_setup(robot, "ring", high)
    assert setup.source == "spec + derived" and setup.ring_goal == derived.ring_goal and setup.table_goal is None
    assert setup.table_goal_z == 1.5 and dict(setup.unavailable).keys() == {"table_goal"}
    with pytest.raises(S.ScenarioError, match=r"scenario 'table': .*give the spec a setup section with a "
                                              r"setup.table_goal box"):
        U.robot_setup(robot, "table", high)
    box = ((0.2, -0.1), (0.25, 0.1))
    given = replace(spec, setup=SetupSpec(start=derived.start, table_goal=box, table_goal_z=0.3))
    setup = U.robot_setup(robot, "table", given)
    assert setup.table_goal == box and setup.table_goal_z == 0.3 and setup.unavailable == ()
    assert setup.ring_goal == derived.ring_goal and setup.start == derived.start
    assert S.make_scenario("table", robot, 0, spec=given).goal[2] == pytest.approx(0.3)


@pytest.mark.parametrize("z, match", [(0.0, "must be > 0|positive"), (4.0, r"4 m is not in \(0, 3\] m"),
                                      ("high", "expected a number")])
def test_a_bad_table_goal_height_names_the_field(z, match):
    data = yaml.safe_load(UR3)
    data["setup"] = {"table_goal_z": z}
    with pytest.raises(SpecError, match=rf"setup.table_goal_z: .*({match})"):
        parse_spec(data)


def test_a_prismatic_joint_keeps_a_margin_in_metres():
    """Tiago's torso lift (prismatic, 0 to 0.35 m) keeps METRES_PER_RADIAN of the revolute margin from its
    limits, not 0.2 m (which left the start pose's box empty: an IPOPT error); no joint's margin takes more than
    MAX_MARGIN_SHARE of its range."""
    from fabgen.robot import load_robot
    from fabgen.scenarios.feasibility import MAX_MARGIN_SHARE, METRES_PER_RADIAN, limit_margins

    joints = ["torso_lift_joint"] + [f"arm_{i}_joint" for i in range(1, 8)]
    robot = load_robot("tiago", joints)
    assert robot.prismatic.tolist() == [True] + [False] * 7
    low, high = robot.sampling_box()
    m = limit_margins(robot, U.START_LIMIT_MARGIN)
    assert m[0] == pytest.approx(U.START_LIMIT_MARGIN * METRES_PER_RADIAN) and high[0] - low[0] == pytest.approx(0.35)
    assert np.all(m <= MAX_MARGIN_SHARE * (high - low) + 1e-12) and np.all(low + m < high - m)
    revolute = (high - low)[1:] >= U.START_LIMIT_MARGIN / MAX_MARGIN_SHARE
    assert np.all(m[1:][revolute] == U.START_LIMIT_MARGIN) and np.all(m[1:][~revolute] < U.START_LIMIT_MARGIN)

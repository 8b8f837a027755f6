"""The bridge's logic without ROS (fabgen.ros.core): joint states by name, refusals, stops, the command against
the planner called directly, markers read into the world kinds (and written back), velocity estimates, the
base types' odometry."""

from __future__ import annotations

import numpy as np
import pytest

from conftest import PANDA_Q0
from fabgen.bases import BASE_KINDS, base_type
from fabgen.ros.core import (ADD, DELETE, DELETEALL, BridgeCore, MarkerIn, marker_kind, matrix_quaternion,
                             quaternion_matrix, rotation_between)
from fabgen.ros.parameters import BridgeSettingsError, check_settings
from fabgen.runtime import Planner, Status
from fabgen.world import SCENE_KINDS, by_port

RNG = np.random.default_rng(7)


def random_rotation(rng) -> np.ndarray:
    q = rng.normal(size=4)
    return quaternion_matrix(*q)


def marker(ns="m", i=0, action=ADD, kind_type=2, position=(0.5, 0.0, 0.5), rotation=None, scale=(0.2, 0.2, 0.2),
           frame="world", stamp=0.0, lifetime=0.0) -> MarkerIn:
    return MarkerIn(ns, i, action, kind_type, np.array(position, dtype=float),
                    np.eye(3) if rotation is None else rotation, np.array(scale, dtype=float), frame, stamp, lifetime)


@pytest.fixture
def core(planner):
    c = BridgeCore(Planner(planner.path), check_settings({"command_horizon": 0.05}))
    names = list(c.arm_joints)
    c.joint_state(names, PANDA_Q0, np.zeros(7), 0.0)
    return c


# ---- rotations ------------------------------------------------------------------------------------------------
def test_quaternions_and_rotations_agree():
    for _ in range(50):
        R = random_rotation(RNG)
        assert np.allclose(R @ R.T, np.eye(3), atol=1e-12) and np.isclose(np.linalg.det(R), 1.0)
        assert np.allclose(quaternion_matrix(*matrix_quaternion(R)), R, atol=1e-12)
        a, b = RNG.normal(size=3), RNG.normal(size=3)
        assert np.allclose(rotation_between(a, b) @ (a / np.linalg.norm(a)), b / np.linalg.norm(b), atol=1e-12)
    a = np.array([0.0, 0.0, 1.0])
    assert np.allclose(rotation_between(a, -a) @ a, -a)
    with pytest.raises(ValueError, match="not a rotation"):
        quaternion_matrix(0, 0, 0, 0)


# ---- markers of the world kinds -------------------------------------------------------------------------------
def _random_row(kind, rng) -> np.ndarray:
    if kind.name == "sphere":
        return np.r_[rng.uniform(-1, 1, 3), rng.uniform(0.05, 0.3)]
    if kind.name == "plane":
        n = rng.normal(size=3)
        n /= np.linalg.norm(n)
        return np.r_[n, rng.uniform(-1, 1)]
    if kind.name == "box":
        return np.r_[rng.uniform(-1, 1, 3), rng.uniform(0.05, 0.4, 3), rng.uniform(-np.pi, np.pi)]
    if kind.name == "capsule":
        return np.r_[rng.uniform(-1, 1, 6), rng.uniform(0.05, 0.2)]
    raise AssertionError(f"a sampler for {kind.name}")


@pytest.mark.parametrize("kind", SCENE_KINDS, ids=[k.name for k in SCENE_KINDS])
def test_a_slot_and_its_marker_are_the_same_geometry(kind):
    """marker() then from_marker() gives the slot back, and the marker's shape is read as that kind."""
    for _ in range(30):
        row = _random_row(kind, RNG)
        marker_type, position, rotation, scale = kind.marker(row)
        assert marker_kind(marker_type, kind.name) is kind
        back = np.array(kind.from_marker(position, quaternion_matrix(*matrix_quaternion(rotation)), scale))
        if kind.name == "box":   # the same box, its yaw modulo a turn
            assert np.allclose(back[:6], row[:6], atol=1e-9)
            assert np.isclose(np.cos(back[6] - row[6]), 1.0, atol=1e-12)
        else:
            assert np.allclose(back, row[:len(back)], atol=1e-9)


def test_shapes_no_kind_holds_exactly_are_covered():
    """An ellipsoid by the sphere of its largest axis, a tilted cube by its box in the world's axes, a cylinder by
    the capsule of its axis: every point of the marker's surface is inside or on the slot."""
    sphere, box, capsule = by_port("obstacles"), by_port("boxes"), by_port("capsules")
    for _ in range(20):
        c, R = RNG.uniform(-1, 1, 3), random_rotation(RNG)
        s = RNG.uniform(0.1, 0.6, 3)
        u = RNG.normal(size=(500, 3))
        u /= np.linalg.norm(u, axis=1, keepdims=True)
        ellipsoid = c + (u * s / 2) @ R.T
        assert np.all(sphere.distance(ellipsoid, sphere.from_marker(c, R, s)) <= 1e-12)
        corners = c + (np.array(np.meshgrid(*[[-1, 1]] * 3)).reshape(3, -1).T * s / 2) @ R.T
        assert np.all(box.distance(corners, box.from_marker(c, R, s)) <= 1e-12)
        phi, z = RNG.uniform(0, 2 * np.pi, 500), RNG.uniform(-0.5, 0.5, 500)
        rim = np.c_[np.cos(phi) * s[0] / 2, np.sin(phi) * s[1] / 2, z * s[2]]
        assert np.all(capsule.distance(c + rim @ R.T, capsule.from_marker(c, R, s)) <= 1e-12)
    with pytest.raises(ValueError, match="finite number > 0"):
        sphere.from_marker(np.zeros(3), np.eye(3), np.array([0.1, 0.0, 0.1]))


def test_markers_pick_their_kind_by_type_and_by_namespace():
    assert marker_kind(2, "anything").name == "sphere"
    assert marker_kind(1, "anything").name == "box"
    assert marker_kind(1, "plane").name == "plane"
    assert marker_kind(3, "pipe").name == "capsule"
    assert marker_kind(0, "arrow") is None   # an ARROW is no obstacle


# ---- the bridge's settings ------------------------------------------------------------------------------------
def test_settings_refuse_what_they_do_not_understand():
    assert check_settings({"rate": 500})["rate"] == 500.0
    for bad, match in (({"speed": 1.0}, "unknown bridge parameter 'speed'"),
                       ({"command": "torque"}, "parameter command: expected one of velocity"),
                       ({"rate": 0.0}, "parameter rate: must be > 0"),
                       ({"state_timeout": float("nan")}, "state_timeout: must be a finite"),
                       ({"goal_tolerance": "5 cm"}, "goal_tolerance: expected a float")):
        with pytest.raises(BridgeSettingsError, match=match):
            check_settings(bad)


# ---- joint states, goals and the command ----------------------------------------------------------------------
def test_a_joint_state_is_read_by_name_in_any_order(planner):
    c = BridgeCore(Planner(planner.path), check_settings({}))
    names = ["finger"] + list(reversed(c.arm_joints))
    q = RNG.uniform(-1, 1, 7)
    c.joint_state(names, np.r_[0.04, q[::-1]], np.r_[1.0, 0.1 * q[::-1]], 1.0)
    assert np.array_equal(c.q, q) and np.array_equal(c.u, 0.1 * q)


def test_bad_joint_states_are_refused_and_keep_the_last_good_one(core):
    q_before = core.q.copy()
    names = list(core.arm_joints)
    with pytest.raises(ValueError, match="lacks the planner's joints panda_joint7"):
        core.joint_state(names[:6], np.zeros(6), np.zeros(6), 1.0)
    with pytest.raises(ValueError, match="non-finite values for panda_joint2"):
        core.joint_state(names, np.r_[0.0, np.nan, np.zeros(5)], np.zeros(7), 1.0)
    with pytest.raises(ValueError, match="a position and a velocity for every joint"):
        core.joint_state(names, np.zeros(7), [], 1.0)
    assert np.array_equal(core.q, q_before) and core.arm_time == 0.0


def test_the_command_is_the_planners_step_and_its_velocity_command(core, planner, goal):
    """An independent computation: the planner called directly on the same state, goal and world."""
    core.set_goal(goal[:3], None, 0.0)
    core.goal[3:] = goal[3:]
    core.markers([marker(position=(0.4, 0.1, 0.6))], 0.0)
    plan = core.plan(0.01)
    assert plan.stop is None and plan.status == 0 and plan.text == "ok"
    qddot = planner.compute(PANDA_Q0, np.zeros(7), goal, np.array([[0.4, 0.1, 0.6, 0.1]]))
    assert np.allclose(plan.qddot, qddot, rtol=1e-12, atol=1e-12)
    assert np.allclose(plan.velocity, np.clip(0.05 * qddot, -planner.velocity_limits, planner.velocity_limits))
    assert plan.goal_distance == pytest.approx(np.linalg.norm(planner.forward_kinematics(PANDA_Q0)[:3] - goal[:3]))


def test_a_pose_goal_turns_the_tool_axis(core, planner):
    axis = np.array(planner.manifest["goal"]["orientation"]["axis"])
    R = random_rotation(RNG)
    core.set_goal([0.4, 0.0, 0.5], R, 0.0)
    assert np.allclose(core.goal[3:], R @ axis)
    core.set_goal([0.5, 0.0, 0.5], None, 0.1)   # a point keeps the axis
    assert np.allclose(core.goal, np.r_[0.5, 0.0, 0.5, R @ axis])
    with pytest.raises(ValueError, match="not finite"):
        core.set_goal([np.nan, 0, 0], None, 0.2)


def test_the_robot_stops_without_a_fresh_state_a_goal_or_a_good_plan(planner, goal):
    c = BridgeCore(Planner(planner.path), check_settings({"state_timeout": 0.1, "world_timeout": 0.5}))
    assert c.plan(0.0).stop == "no joint state yet"
    c.joint_state(list(c.arm_joints), PANDA_Q0, np.full(7, 0.5), 0.0)
    stopped = c.plan(0.01)
    assert stopped.stop == "no goal yet" and np.array_equal(stopped.velocity, np.zeros(7))
    assert np.all(stopped.qddot * 0.01 == pytest.approx(-np.full(7, 0.5)))   # brakes to rest within the horizon
    c.set_goal(goal[:3], None, 0.0)
    assert c.plan(0.01).stop.startswith("no obstacle array yet")
    c.markers([], 0.0)
    assert c.plan(0.01).stop is None
    assert c.plan(0.6).stop.startswith("the joint state is older than state_timeout")
    c.joint_state(list(c.arm_joints), PANDA_Q0, np.zeros(7), 0.6)
    assert c.plan(0.61).stop.startswith("the obstacle array is older than world_timeout")
    c.markers([], 0.6)
    bad = c.plan(0.61, params=np.full(len(c.planner.params), np.nan))
    assert bad.stop.startswith(f"planner status {int(Status.NONFINITE_INPUT)}")
    assert np.all(np.isfinite(bad.qddot)) and np.array_equal(bad.velocity, np.zeros(7))


def test_contact_is_planned_through_and_reported(core, goal):
    core.set_goal(goal[:3], None, 0.0)
    ee = core.planner.forward_kinematics(core.q)[:3]
    core.markers([marker(position=ee, scale=(0.3, 0.3, 0.3))], 0.0)
    plan = core.plan(0.01)
    assert plan.status == Status.CONTACT and plan.stop is None and plan.text == "contact"
    assert np.all(np.isfinite(plan.velocity))


def test_markers_are_kept_deleted_and_expire_as_rviz_keeps_them(core):
    problems = core.markers([marker("a", 1), marker("a", 2, position=(0.5, 0.5, 0.5)),
                             marker("b", 1, kind_type=0), marker("c", 1, frame="camera"),
                             marker("d", 1, kind_type=3, scale=(0.1, 0.1, 0.3))], 0.0)
    assert len(core.world_rows(0.0)["obstacles"]) == 2
    assert any("b/1: type 0 is none of the world kinds" in p for p in problems)
    assert any("c/1: frame 'camera' is not the world frame 'world'" in p for p in problems)
    assert any("d/1: the planner has no capsules slots (max_capsules = 0)" in p for p in problems)
    core.markers([marker("a", 1, action=DELETE)], 0.1)
    assert np.allclose(core.world_rows(0.1)["obstacles"][:, :3], [[0.5, 0.5, 0.5]])
    core.markers([marker("a", 3, stamp=-50.0, lifetime=0.5)], 0.2)   # a lifetime counts from the arrival
    assert len(core.world_rows(0.6)["obstacles"]) == 2 and len(core.world_rows(0.8)["obstacles"]) == 1
    core.markers([marker("", 0, action=DELETEALL)], 0.9)
    assert core.world_rows(0.9) == {}


def test_more_markers_than_slots_keep_the_nearest(core):
    ee = core.planner.forward_kinematics(core.q)[:3]
    far = [marker("m", i, position=ee + [1.0 + i, 0, 0], scale=(0.1,) * 3) for i in range(4)]
    near = marker("m", 9, position=ee + [0.0, 0.0, 0.3], scale=(0.1,) * 3)
    core.markers(far + [near], 0.0)
    rows = core.world_rows(0.0)["obstacles"]
    assert len(rows) == core.planner.slots("obstacles") == 3
    assert np.allclose(rows[0, :3], near.position) and np.allclose(rows[1:, 0], ee[0] + [1.0, 2.0])


def test_a_moving_marker_gets_its_velocity_and_acceleration_from_its_stamps(core):
    v, a = np.array([0.2, -0.1, 0.05]), np.array([0.4, 0.0, -0.2])
    for t in (0.0, 0.04, 0.1):   # uneven stamps
        core.markers([marker("m", 0, position=np.array([0.5, 0.0, 0.5]) + v * t + 0.5 * a * t * t, stamp=t)], t)
    row = core.world_rows(0.1)["obstacles"][0]
    # backward differences: the velocity of the last interval's midpoint, the acceleration exact for a parabola
    assert np.allclose(row[4:7], v + a * 0.07, atol=1e-12) and np.allclose(row[7:10], a, atol=1e-9)
    core.settings["world_velocity"] = "zero"
    assert np.array_equal(core.world_rows(0.1)["obstacles"][0, 4:], np.zeros(6))


def test_the_velocity_command_holds_the_limits(core, goal):
    core.set_goal(goal[:3] + [0.0, 0.0, 0.0], None, 0.0)
    limits = core.planner.velocity_limits
    core.joint_state(list(core.arm_joints), PANDA_Q0, 0.999 * limits, 0.0)
    core.settings["command_horizon"] = 10.0
    plan = core.plan(0.0)
    assert np.all(np.abs(plan.velocity) <= limits) and np.any(np.isclose(np.abs(plan.velocity), limits))


# ---- the base types' odometry -------------------------------------------------------------------------------
@pytest.mark.parametrize("kind", [base_type(n) for n in BASE_KINDS if base_type(n).mobile], ids=lambda k: k.name)
def test_odometry_and_the_planners_coordinates_are_one_map(kind):
    """from_odometry inverts odometry; the world velocity of the reported twist is the planner's J(q) u."""
    for _ in range(20):
        q = np.r_[RNG.uniform(-2, 2, 2), RNG.uniform(-np.pi, np.pi)]
        u = RNG.normal(size=kind.n_velocity(3))
        pose, twist = kind.odometry(q, u, 0.2)
        q2, u2 = kind.from_odometry(pose, twist, 0.2)
        assert np.allclose(q2, q) and np.allclose(u2, u)
        J = kind.velocity_map(q, 0.2)
        world = (J @ u) if J is not None else u
        # the base frame's own velocity in the world: (R(yaw) (vx, vy), wz), moved to the planned point
        c, s = np.cos(q[2]), np.sin(q[2])
        v_frame = np.array([c * twist[0] - s * twist[1], s * twist[0] + c * twist[1]])
        if kind.reference_point:
            v_frame = v_frame + twist[2] * 0.2 * np.array([-s, c])
        assert np.allclose(world[:2], v_frame) and np.isclose(world[2], twist[2])


def test_the_readme_lists_the_bridge_parameters_as_the_code_defines_them():
    from pathlib import Path

    from fabgen.ros.parameters import markdown_table

    readme = (Path(__file__).parents[1] / "README.md").read_text()
    block = readme.split("<!-- ros-parameters -->\n", 1)[1].split("\n<!-- /ros-parameters -->", 1)[0]
    assert block == markdown_table()


def test_only_a_stream_of_positions_moves(core):
    """Two goals sent seconds apart are two goals at rest; a stream has a velocity while it comes; one that stops
    is at rest."""
    core.set_goal([0.4, 0.0, 0.5], None, 0.0)
    core.set_goal([0.5, 0.0, 0.5], None, 5.0)
    assert np.array_equal(core.goal_track.motion(5.0)[0], np.zeros(3))
    for k in range(3):
        core.set_goal([0.5 + 0.01 * k, 0.0, 0.5], None, 6.0 + 0.1 * k)
    assert np.allclose(core.goal_track.motion(6.2)[0], [0.1, 0.0, 0.0])
    assert np.array_equal(core.goal_track.motion(6.5)[0], np.zeros(3))   # no goal for more than two intervals
    core.set_goal([0.8, 0.0, 0.5], None, 6.25)   # a new goal right after: a jump, not 6 m/s
    assert np.array_equal(core.goal_track.motion(6.25)[0], np.zeros(3))
    core.markers([marker("m", 0, position=(0.5, 0.0, 0.5), stamp=0.0)], 0.0)
    core.markers([marker("m", 0, position=(0.9, 0.0, 0.5), stamp=3.0)], 3.0)   # moved, not moving
    assert np.array_equal(core.world_rows(3.0)["obstacles"][0, 4:], np.zeros(6))


def test_a_world_of_refused_markers_is_not_fresh_and_a_point_needs_a_state(planner, goal):
    c = BridgeCore(Planner(planner.path), check_settings({"world_timeout": 0.5, "state_timeout": 5.0}))
    with pytest.raises(ValueError, match="no joint state yet"):   # its tool axis would be the zero pose's
        c.set_goal(goal[:3], None, 0.0)
    c.joint_state(list(c.arm_joints), PANDA_Q0, np.zeros(7), 0.0)
    c.set_goal(goal[:3], None, 0.0)
    assert np.allclose(c.goal[3:], c.planner.forward_kinematics(PANDA_Q0)[3:])
    c.markers([marker(frame="camera")], 0.0)   # refused: the world is still missing
    assert c.plan(0.01).stop.startswith("no obstacle array yet")
    c.markers([], 0.1)
    assert c.plan(0.11).stop is None
    c.markers([marker(frame="camera")], 0.7)
    assert c.plan(0.71).stop.startswith("the obstacle array is older than world_timeout")


def test_a_goal_sent_again_is_a_new_goal_and_the_horizon_is_robust(core, goal):
    core.set_goal(goal[:3], None, 0.0)
    first = core.goal_serial
    core.set_goal(goal[:3], None, 0.01)   # a stream of the same goal: the same goal
    assert core.goal_serial == first
    core.set_goal(goal[:3], None, 3.0)    # sent again later: new (its first command is echoed)
    assert core.goal_serial == first + 1
    for k, t in enumerate([0.05, 0.1, 0.15, 0.3, 0.35, 0.4]):   # one state dropped at 0.25
        core.joint_state(list(core.arm_joints), PANDA_Q0, np.zeros(7), t, t)
    core.settings["command_horizon"] = 0.0
    assert core.horizon() == pytest.approx(0.05)

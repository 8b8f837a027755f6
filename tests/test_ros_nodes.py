"""The ROS 2 nodes as separate processes over real DDS on loopback (a ROS_DOMAIN_ID per test): the Panda reaches
the ring goal through the bridge (the same episode as in process), a parameter set at run time changes the next
command, a stale joint state stops the robot within its timeout, malformed messages are logged once and never
reach the command topic."""

from __future__ import annotations

import json
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

import _build
from _ros import claim_domain, ros_env, start_fabgen, stop as _stop
from conftest import PANDA_Q0

rclpy = pytest.importorskip("rclpy", reason="the ROS 2 wheels (pip install 'fabgen[ros]') run these tests")
from geometry_msgs.msg import PoseStamped  # noqa: E402
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue  # noqa: E402
from rcl_interfaces.srv import SetParameters  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from std_msgs.msg import Float64MultiArray, String  # noqa: E402
from visualization_msgs.msg import Marker, MarkerArray  # noqa: E402

from fabgen.ros.core import matrix_quaternion, rotation_between  # noqa: E402
from fabgen.runtime import Planner  # noqa: E402

@pytest.fixture
def domain():
    """A ROS domain of this test alone."""
    with claim_domain() as d:
        yield d


def _fabgen(*args: str, domain: int, log: Path) -> subprocess.Popen:
    return start_fabgen(list(args), domain, log)


class Robot:
    """The test's own node on the bridge's topics: publishes states and goals, collects the commands."""

    def __init__(self, domain: int) -> None:
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain)
        self.node = rclpy.create_node("test_robot", context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.commands: list[tuple[float, np.ndarray]] = []
        self.status: list[str] = []
        self.node.create_subscription(Float64MultiArray, "/forward_velocity_controller/commands",
                                      lambda m: self.commands.append((time.monotonic(), np.array(m.data))), 10)
        self.node.create_subscription(String, "/fabgen/status", lambda m: self.status.append(m.data), 10)
        self.joints = self.node.create_publisher(JointState, "/joint_states", 10)
        self.goals = self.node.create_publisher(PoseStamped, "/fabgen/goal_pose", 10)
        self.world = self.node.create_publisher(MarkerArray, "/fabgen/obstacles", 10)

    def spin(self, seconds: float, until=None) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end and not (until and until()):
            self.executor.spin_once(timeout_sec=0.01)

    def wait_for_bridge(self, command: str = "/forward_velocity_controller/commands") -> None:
        """Until the bridge subscribes to every topic this node publishes and publishes the command (DDS drops
        what is sent before the two ends matched)."""
        def matched() -> bool:
            return (all(p.get_subscription_count() > 0 for p in (self.joints, self.goals, self.world))
                    and self.node.count_publishers(command) > 0)

        self.spin(30.0, matched)
        assert matched(), "the bridge never matched the robot's topics"

    def state(self, names, q, qdot) -> None:
        msg = JointState(name=list(names), position=[float(v) for v in q], velocity=[float(v) for v in qdot])
        msg.header.stamp = self.node.get_clock().now().to_msg()
        self.joints.publish(msg)

    def goal(self, goal: np.ndarray, axis: np.ndarray) -> None:
        msg = PoseStamped()
        msg.header.frame_id = "world"
        msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = (float(v) for v in goal[:3])
        o = msg.pose.orientation
        o.x, o.y, o.z, o.w = matrix_quaternion(rotation_between(axis, goal[3:]))
        self.goals.publish(msg)

    def answer(self, send, timeout: float = 5.0) -> np.ndarray:
        """The first command other than a stop (all zeros: the watchdog's) that arrives after ``send()``."""
        n = len(self.commands)
        send()

        def moving() -> list:
            return [c for _, c in self.commands[n:] if np.any(c != 0)]

        self.spin(timeout, lambda: bool(moving()))
        assert moving(), "no command came back"
        return moving()[0]

    def set_parameters(self, **values) -> list:
        client = self.node.create_client(SetParameters, "/fabgen_bridge/set_parameters")
        assert client.wait_for_service(timeout_sec=10.0)
        params = []
        for name, v in values.items():
            params.append(Parameter(name=name, value=ParameterValue(type=ParameterType.PARAMETER_DOUBLE,
                                                                    double_value=float(v))))
        future = client.call_async(SetParameters.Request(parameters=params))
        self.spin(10.0, future.done)
        return future.result().results

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.shutdown(context=self.context)


@pytest.fixture
def bridge(panda_build, tmp_path, domain):
    """The bridge on the Panda planner (3 slots) and the test's robot node in the test's domain."""
    log = tmp_path / "bridge.log"
    # marker_rate:=0 is an integer to ROS: the bridge takes it for the number it is
    p = _fabgen("ros", str(panda_build.dir), "--ros-args", "-p", "command_horizon:=0.05", "-p",
                "state_timeout:=0.2", "-p", "marker_rate:=0", domain=domain, log=log)
    robot = Robot(domain)
    try:
        robot.wait_for_bridge()
        yield p, robot, log
    finally:
        robot.close()
        _stop(p)


@pytest.mark.parametrize("robot, slots, scenario, trigger", [("panda", 10, "ring", "joint_state"),
                                                            ("boxer_panda", 3, "mobile_reach", "synchronized")],
                         ids=["panda-ring", "boxer_panda-mobile_reach"])
def test_the_robot_reaches_the_goal_through_the_bridge(robot, slots, scenario, trigger, tmp_path, domain):
    """Bridge and simulated robot in two processes, lockstep: the episode is the in-process one (the same planner,
    state, goal and world each period; a mobile base's odometry and its arm's joint state planned from together),
    so its cost equals fabgen sim's."""
    from fabgen.scenarios.scenario import make_scenario
    from fabgen.sim.episode import simulator_for
    from fabgen.sim.policy import PlannerPolicy
    from fabgen.spec import load_robot_for

    build = _build.build(robot, slots)
    bridge = _fabgen("ros", str(build.dir), "--ros-args", "-p", "command_horizon:=0.05", "-p",
                     "state_timeout:=5.0", "-p", f"trigger:={trigger}", domain=domain, log=tmp_path / "bridge.log")
    out = tmp_path / "episode.json"
    try:
        sim = subprocess.run([sys.executable, "-m", "fabgen.cli", "ros-sim", str(build.dir), "--scenario", scenario,
                              "--duration", "8", "--out", str(out)], env=ros_env(domain), capture_output=True,
                             text=True, timeout=300)
    finally:
        _stop(bridge)
    assert sim.returncode == 0, sim.stderr + (tmp_path / "bridge.log").read_text()
    m = json.loads(out.read_text())
    assert m["success"] and m["contact_steps"] == 0 and m["refused_commands"] == 0
    policy = PlannerPolicy(build.dir)
    sc = make_scenario(scenario, load_robot_for(policy.spec), 0, 8.0, spec=policy.spec)
    local = simulator_for(policy.spec, sc).run(policy).metrics
    assert m["cost"] == pytest.approx(local.cost, rel=1e-9, abs=1e-12)
    assert m["final_distance"] == pytest.approx(local.final_distance, rel=1e-6, abs=1e-9)


def test_the_simulated_robot_takes_the_first_plan_not_a_stop_sent_before_it(panda_build, domain):
    """Lockstep's first period: a stop that reaches the robot after its first state (a bridge's watchdog stop sent
    before the state reached it) is not the answer; the plan whose active goal carries the state's stamp is. A
    bridge of the test's own publishes a stop, then (0.2 s later) the plan and its active goal."""
    from geometry_msgs.msg import PointStamped

    from fabgen.layout import WorldInputs
    from fabgen.ros.sim import FIRST_PLAN_WAIT_S, TopicRobot

    plan = np.linspace(0.1, 0.7, 7)
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=domain)
    rclpy.init(domain_id=domain)   # the robot's (TopicRobot uses the default context)
    fake = rclpy.create_node("test_bridge", context=ctx)
    command = fake.create_publisher(Float64MultiArray, "/forward_velocity_controller/commands", 10)
    active = fake.create_publisher(PointStamped, "/fabgen/active_goal", 10)

    def answer(msg: JointState) -> None:
        command.publish(Float64MultiArray(data=[0.0] * 7))   # the stop
        time.sleep(0.2)
        command.publish(Float64MultiArray(data=plan.tolist()))
        goal = PointStamped()
        goal.header.stamp = msg.header.stamp
        active.publish(goal)

    fake.create_subscription(JointState, "/joint_states", answer, 10)
    for topic in ("/fabgen/goal_pose", "/fabgen/obstacles"):   # a subscriber on what the robot publishes
        fake.create_subscription(PoseStamped if topic.endswith("pose") else MarkerArray, topic, lambda m: None, 10)
    executor = SingleThreadedExecutor(context=ctx)
    executor.add_node(fake)
    spinner = threading.Thread(target=executor.spin, daemon=True)
    spinner.start()
    try:
        robot = TopicRobot(str(panda_build.dir), 0.01)
        end = time.monotonic() + 30
        while time.monotonic() < end and not (robot.pub_joints.get_subscription_count() and
                                              robot.count_publishers("/fabgen/active_goal")):
            rclpy.spin_once(robot, timeout_sec=0.05)
        qdot = np.full(7, 0.05)
        t0 = time.monotonic()
        status, qddot = robot.step(PANDA_Q0, qdot, np.array([0.5, 0.0, 0.5, 0.0, 0.0, -1.0]), WorldInputs(),
                                   np.zeros(0))
        took = time.monotonic() - t0
        assert status == 0
        np.testing.assert_allclose(qdot + 0.01 * qddot, plan, rtol=0, atol=1e-12)
        # answered by the stamped active goal, not by the wait running out
        assert len(robot.planned_stamps) == 1 and took < FIRST_PLAN_WAIT_S
        robot.destroy_node()
    finally:
        executor.shutdown()
        spinner.join(5)
        fake.destroy_node()
        rclpy.try_shutdown()
        rclpy.shutdown(context=ctx)


def test_a_parameter_set_at_run_time_changes_the_next_command(bridge, panda_build, goal):
    p, robot, log = bridge
    planner = Planner(panda_build.dir)
    axis = np.array(planner.manifest["goal"]["orientation"]["axis"])
    names, qdot = planner.manifest["joints"], np.full(7, 0.1)
    names = [j["name"] for j in names]
    robot.goal(goal, axis)
    robot.spin(0.3)
    before = robot.answer(lambda: robot.state(names, PANDA_Q0, qdot))
    results = robot.set_parameters(**{"fabric.w_goal_position": 7.5})
    assert results[0].successful, results[0].reason
    after = robot.answer(lambda: robot.state(names, PANDA_Q0, qdot))
    want = {}
    for label, params in (("before", None), ("after", {"w_goal_position": 7.5})):
        qddot = planner.compute(PANDA_Q0, qdot, goal, params=params)
        want[label] = planner.velocity_command(qdot, qddot, 0.05).command
    assert np.allclose(before, want["before"], atol=1e-12) and np.allclose(after, want["after"], atol=1e-12)
    assert not np.allclose(before, after)
    refused = robot.set_parameters(**{"fabric.w_goal_position": float("nan")})
    assert not refused[0].successful and "finite number" in refused[0].reason
    again = robot.answer(lambda: robot.state(names, PANDA_Q0, qdot))
    assert np.allclose(again, after, atol=1e-12)   # the refused value never reached the planner


def test_a_stale_joint_state_stops_the_robot_within_its_timeout(bridge, panda_build, goal):
    p, robot, log = bridge
    planner = Planner(panda_build.dir)
    names = [j["name"] for j in planner.manifest["joints"]]
    robot.goal(goal, np.array(planner.manifest["goal"]["orientation"]["axis"]))
    robot.spin(0.3)
    for _ in range(10):   # a robot that moves: 50 Hz joint states
        robot.state(names, PANDA_Q0, np.full(7, 0.2))
        robot.spin(0.02)
    moving = robot.commands[-1][1]
    assert np.any(moving != 0)
    last_state = time.monotonic()
    n = len(robot.commands)
    robot.spin(2.0, lambda: any(np.all(c == 0) for _, c in robot.commands[n:]))
    stops = [t for t, c in robot.commands[n:] if np.all(c == 0)]
    assert stops, "no stop after the joint states stopped"
    # the timeout and the watchdog's period, with slack for a loaded machine's scheduling and DDS
    assert stops[0] - last_state <= 0.2 + 0.05 + 0.75
    robot.spin(1.0, lambda: len(robot.status) > 2)   # the status follows its command
    assert any(s.startswith("stopped: the joint state is older than state_timeout") for s in robot.status), \
        robot.status


def test_malformed_messages_are_logged_once_and_never_reach_the_command(bridge, panda_build, goal):
    p, robot, log = bridge
    planner = Planner(panda_build.dir)
    names = [j["name"] for j in planner.manifest["joints"]]
    robot.goal(goal, np.array(planner.manifest["goal"]["orientation"]["axis"]))
    bad_marker = Marker(ns="arrows", id=4, type=Marker.ARROW, action=Marker.ADD)
    bad_marker.header.frame_id = "world"
    bad_marker.pose.orientation.w = 1.0
    nan_marker = Marker(ns="blob", id=1, type=Marker.SPHERE, action=Marker.ADD)
    nan_marker.header.frame_id = "world"
    nan_marker.pose.position.x = float("nan")
    nan_marker.pose.orientation.w = 1.0
    nan_marker.scale.x = nan_marker.scale.y = nan_marker.scale.z = 0.1
    n = len(robot.commands)
    for _ in range(3):   # each malformed message three times: said once
        robot.world.publish(MarkerArray(markers=[bad_marker, nan_marker]))
        robot.state(["joint_a", "joint_b"], [0.0, 0.0], [0.0, 0.0])
        robot.state(names, np.r_[np.nan, PANDA_Q0[1:]], np.zeros(7))
        robot.spin(0.1)
    good = robot.answer(lambda: robot.state(names, PANDA_Q0, np.zeros(7)))
    # the refused messages left nothing behind: the answer is the planner's for the good state and an empty world
    want = planner.velocity_command(np.zeros(7), planner.compute(PANDA_Q0, np.zeros(7), goal), 0.05).command
    assert np.allclose(good, want, atol=1e-12)
    assert all(np.all(np.isfinite(c)) for _, c in robot.commands[n:])
    assert p.poll() is None, "the bridge died"
    _stop(p)
    text = log.read_text()
    for said in ("joint state lacks the planner's joints", "joint state has non-finite values for panda_joint1",
                 "marker arrows/4: type 0 is none of the world kinds", "marker blob/1: non-finite pose"):
        assert text.count(said) == 1, f"{said!r} said {text.count(said)} times:\n{text}"
    assert "Traceback" not in text


def test_a_trajectory_command_from_a_parameter_file_and_the_markers_of_what_the_planner_sees(panda_build, goal,
                                                                                           tmp_path, domain):
    """command trajectory: one point at q + h v with the velocities of the parameter file's planner; the markers
    output: the collision spheres where Pinocchio puts them, and the obstacle the planner was given."""
    import pinocchio as pin
    from trajectory_msgs.msg import JointTrajectory

    from fabgen.params_file import save_params_file
    from fabgen.spec import load_robot_for, load_spec

    planner = Planner(panda_build.dir)
    params = planner.params
    params[planner.table.index("w_goal_position")] = 4.0
    save_params_file(tmp_path / "best.yaml", params)
    log = tmp_path / "bridge.log"
    p = _fabgen("ros", str(panda_build.dir), "--ros-args", "-p", "command:=trajectory", "-p", "command_horizon:=0.05",
                "-p", f"params_file:={tmp_path / 'best.yaml'}", "-p", "marker_rate:=1000.0", "-p",
                "state_timeout:=5.0", domain=domain, log=log)
    robot = Robot(domain)
    trajectories, markers = [], []
    robot.node.create_subscription(JointTrajectory, "/joint_trajectory_controller/joint_trajectory",
                                   trajectories.append, 10)
    robot.node.create_subscription(MarkerArray, "/fabgen/markers", markers.append, 10)
    try:
        robot.wait_for_bridge("/joint_trajectory_controller/joint_trajectory")
        names = [j["name"] for j in planner.manifest["joints"]]
        robot.goal(goal, np.array(planner.manifest["goal"]["orientation"]["axis"]))
        sphere = Marker(ns="ball", id=0, type=Marker.SPHERE, action=Marker.ADD)
        sphere.header.frame_id = "world"
        sphere.pose.position.x, sphere.pose.position.y, sphere.pose.position.z = 0.3, 0.4, 0.9
        sphere.pose.orientation.w = 1.0
        sphere.scale.x = sphere.scale.y = sphere.scale.z = 0.2
        robot.world.publish(MarkerArray(markers=[sphere]))
        robot.spin(0.5)
        qdot = np.full(7, 0.1)
        robot.state(names, PANDA_Q0, qdot)
        robot.spin(10.0, lambda: trajectories and markers)
    finally:
        robot.close()
        _stop(p)
    assert trajectories and markers, log.read_text()
    t = trajectories[0]
    assert list(t.joint_names) == names and len(t.points) == 1
    qddot = planner.compute(PANDA_Q0, qdot, goal, np.array([[0.3, 0.4, 0.9, 0.1]]), params=params)
    velocity = planner.velocity_command(qdot, qddot, 0.05).command
    point = t.points[0]
    assert np.allclose(point.velocities, velocity, atol=1e-12) and np.allclose(point.accelerations, qddot)
    assert np.allclose(point.positions, PANDA_Q0 + 0.05 * velocity, atol=1e-12)
    assert point.time_from_start.sec == 0 and point.time_from_start.nanosec == 50_000_000
    shown = {(m.ns, m.id): m for m in markers[-1].markers if m.action == Marker.ADD}
    spec = load_spec(panda_build.dir / "spec.yaml")
    robot_model = load_robot_for(spec)
    data = robot_model.model.createData()
    pin.framesForwardKinematics(robot_model.model, data, robot_model.pinocchio_q(PANDA_Q0))
    for i, s in enumerate(spec.collision_spheres):
        M = data.oMf[robot_model.model.getFrameId(s.link)]
        m = shown[("collision_spheres", i)]
        centre = np.array([m.pose.position.x, m.pose.position.y, m.pose.position.z])
        assert np.allclose(centre, M.translation + M.rotation @ np.array(s.offset), atol=1e-9)
        assert m.scale.x == pytest.approx(2 * s.radius)
    ball = shown[("planner_sphere", 0)]
    assert (ball.pose.position.x, ball.pose.position.y, ball.pose.position.z, ball.scale.x) == \
        pytest.approx((0.3, 0.4, 0.9, 0.2))


@pytest.mark.parametrize("args, said", [
    (["ros", "{planner}", "--ros-args", "-p", "command:=torque"],
     "fabgen ros: error: parameter command: expected one of velocity, acceleration, trajectory, got 'torque'"),
    (["ros", "{planner}", "--ros-args", "-p", "fabric.m_base:=abc"],
     "fabgen ros: error: parameter fabric.m_base: must be a finite number, got 'abc'"),
    (["ros", "{tmp}"], "is not a planner folder"),
    (["ros-sim", "{planner}", "--wait", "1", "--duration", "1"],
     "fabgen ros-sim: error: no bridge answered on the robot's topics within --wait 1 s"),
], ids=["choice", "fabric-value", "folder", "no-bridge"])
def test_bad_input_is_one_line_naming_the_problem(args, said, panda_build, tmp_path, domain):
    args = [a.format(planner=panda_build.dir, tmp=tmp_path) for a in args]
    p = subprocess.run([sys.executable, "-m", "fabgen.cli", *args], env=ros_env(domain), capture_output=True,
                       text=True, timeout=120)
    assert p.returncode == 2 and said in p.stderr and "Traceback" not in p.stderr, p.stderr

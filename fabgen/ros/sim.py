"""``fabgen ros-sim``: a simulated robot behind the topics a real driver offers, for the bridge and for tests.

The MuJoCo episode of ``fabgen sim`` runs unchanged (:class:`fabgen.sim.episode.Simulator`: scene, controller,
moving world, contacts, metrics); only its policy is :class:`TopicRobot`, the robot's side of the topics. At
each control period ``k`` (sim time ``t_k = SIM_EPOCH + k dt``: a stamp of zero means "not stamped") it publishes::

    /clock                      rosgraph_msgs/Clock, t_k (a bridge with use_sim_time follows it)
    goal                        PoseStamped (a planner with an orientation goal: a pose whose rotation turns the
                                tool axis onto the goal's axis) or PointStamped, stamped t_k
    obstacles                   MarkerArray: every slot in use of each world kind, ns = the kind's name, id = the
                                slot, the kind's own marker (WorldKind.marker), stamped t_k
    /joint_states               the arm's joints, q and qdot as the planner is given them (measured, with the
                                hardware controller's noise), stamped t_k
    /odom                       a mobile base's pose and twist (BaseType.odometry)

and takes the robot's command: ``std_msgs/Float64MultiArray`` of joint velocities (or accelerations, or a
``JointTrajectory``'s first point's velocities) and a base's ``Twist``. The command goes to the episode's
controller exactly as a planner's would (``qddot = (command - qdot) / dt``, so ``qdot + dt qddot`` is the
command to rounding). Two ways of keeping time:

* ``lockstep`` (default): each period waits for the command that answers its state (the first one to arrive
  after it), up to ``command_timeout`` seconds of wall time; none in time fails the episode ("no command").
  The episode then runs as fast as the bridge answers, and it is reproducible. The first period's answer is the
  bridge's first plan toward the goal: velocity commands carry no stamp, and a stop its watchdog sent before the
  state reached it would arrive after the state, so that period also waits (at most :data:`FIRST_PLAN_WAIT_S`)
  for the bridge's active goal stamped with the state's stamp (published with that plan), then takes the latest
  command. A bridge that stopped instead (it held no goal yet) sends none, nor does one that was given the same
  goal before (a second episode against a running bridge); the period then takes the latest command after that
  wait. Without a publisher on the active goal's topic there is no wait.
* ``realtime``: each period lasts ``dt`` of wall time, and the latest command received by its end is applied
  (zero before the first); the bridge's latency is then the robot's.

At the end the episode's metrics (``fabgen sim``'s) are printed as one JSON line and written to ``--out``.

``--serve`` makes it a robot that is always there, for ``fabgen tune --backend ros``: it publishes no goal (the
goal is whoever commands the bridge's), a lockstep period without a command in time holds the robot still
(zero velocity) instead of failing, and episodes of ``--duration`` (:data:`SERVE_DURATION` by default) follow one
another, each from the scenario's start (the robot is put back there), until Ctrl-C or SIGTERM. A served robot
also takes a reset (``std_msgs/Empty`` on :data:`RESET_TOPIC`): its episode ends at the next period, and the next
one starts at the scenario's start, at rest, as a simulator (not a robot) can.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np
import rclpy
from geometry_msgs.msg import PointStamped, PoseStamped, Twist
from nav_msgs.msg import Odometry
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from trajectory_msgs.msg import JointTrajectory
from visualization_msgs.msg import Marker, MarkerArray

from ..bases import base_type
from ..layout import WorldInputs
from ..runtime import Planner
from ..spec import load_spec
from ..world import KINDS, SCENE_KINDS
from .core import matrix_quaternion
from .node import goal_message, time_msg
from .parameters import BRIDGE_PARAMETERS
#: the topics' defaults are the bridge's
TOPIC_DEFAULTS = {p.name: p.default for p in BRIDGE_PARAMETERS if p.name.endswith("_topic")}

STATUS_NO_COMMAND = 2
#: the status that ends a served episode on a reset request (the next one starts at the scenario's start)
STATUS_RESET = 3
#: ``std_msgs/Empty`` on this topic puts a served robot back at its scenario's start, at rest
RESET_TOPIC = "/fabgen_sim/reset"
#: the sim time [s] of an episode's first period: a stamp of zero means "not stamped" to ROS
SIM_EPOCH = 1.0
#: seconds of one episode of ``--serve`` [s]: the robot is put back at the scenario's start after each
SERVE_DURATION = 600.0
#: lockstep: wall seconds the first period waits for the bridge's active goal stamped with its state (module
#: docstring), after the first command came
FIRST_PLAN_WAIT_S = 1.0




class TopicRobot(Node):
    """The simulated robot's side of the topics, as the episode's policy (:mod:`fabgen.sim.policy`'s protocol;
    module docstring).

    Topics are not ordered among each other: the first period waits :attr:`SETTLE` seconds after the goal and the
    world before it publishes the first joint state; later periods may meet a world one period old (a moving
    obstacle's marker arriving after the state), as on a robot.

    Args:
        planner_dir: the planner's build folder (its spec, joints, slots and goal size; the planner itself is not
            run here).
        dt: the episode's control period [s].
        timing: ``lockstep`` or ``realtime``.
        command: what the robot takes: ``velocity``, ``acceleration`` or ``trajectory``.
        command_timeout: lockstep: wall seconds a period waits for its command.
        topics: topic names over :data:`TOPIC_DEFAULTS` (keys as the bridge's parameters).
        frame: the world frame of the goal and the markers.
    """

    #: wall seconds between the first goal and world and the first joint state
    SETTLE = 0.3

    def __init__(self, planner_dir: str, dt: float, timing: str = "lockstep", command: str = "velocity",
                 command_timeout: float = 5.0, topics: dict[str, str] | None = None, frame: str = "world",
                 node_name: str = "fabgen_sim", serve: bool = False) -> None:
        super().__init__(node_name)
        planner = Planner(planner_dir)
        self.spec = load_spec(planner.path / "spec.yaml")
        self.dof, self.n_velocity, self.goal_size = planner.dof, planner.n_velocity, planner.goal_size
        self.slots = planner.slots
        for k in KINDS:
            setattr(self, k.spec_field, planner.slots(k.port))
        self.base = base_type(planner.base)
        self.n_base = 3 if self.base.mobile else 0
        self.offset = float((planner.manifest.get("base") or {}).get("reference_offset") or 0.0)
        names = [j["name"] for j in planner.manifest["joints"]]
        self.arm_joints = names[self.n_base:]
        self.axis = (np.array(planner.manifest["goal"]["orientation"]["axis"], dtype=float)
                     if self.goal_size == 6 else None)
        self.dt, self.timing, self.command, self.timeout, self.frame = dt, timing, command, command_timeout, frame
        self.serve = serve
        t = {**TOPIC_DEFAULTS, **(topics or {})}
        self.pub_clock = self.create_publisher(Clock, "/clock", 10)
        self.pub_goal = (self.create_publisher(PoseStamped, t["goal_pose_topic"], 10) if self.axis is not None else
                         self.create_publisher(PointStamped, t["goal_point_topic"], 10))
        self.pub_world = self.create_publisher(MarkerArray, t["obstacles_topic"], 10)
        self.pub_joints = self.create_publisher(JointState, t["joint_state_topic"], 10)
        if self.base.mobile:
            self.pub_odom = self.create_publisher(Odometry, t["odometry_topic"], 10)
            self.create_subscription(Twist, t["base_command_topic"], self._on_twist, 10)
        if command == "trajectory":
            self.create_subscription(JointTrajectory, t["trajectory_topic"], self._on_trajectory, 10)
        else:
            self.create_subscription(Float64MultiArray, t["command_topic"], self._on_command, 10)
        self.arm = np.zeros(len(self.arm_joints))      # the latest command's arm entries
        self.base_u = np.zeros(self.n_velocity - len(self.arm_joints))
        self.arm_count = self.base_count = 0
        self._twist = np.zeros(3)
        self.command_topic = t["trajectory_topic"] if command == "trajectory" else t["command_topic"]
        self.planned_stamps: set[tuple[int, int]] = set()   # stamps of the states the bridge's new goals answer
        self.active_goal_topic = t["active_goal_topic"]
        self.create_subscription(PointStamped, self.active_goal_topic, self._on_active_goal, 10)
        self.refused: list[str] = []
        self.reset_asked = False
        if serve:
            from std_msgs.msg import Empty

            self.create_subscription(Empty, RESET_TOPIC, self._on_reset, 10)
        self.k = 0            # periods of this episode
        self.periods = 0      # periods since the robot started
        self._start = None

    # ---- the commands -----------------------------------------------------------------------------------
    def _on_reset(self, msg) -> None:
        self.reset_asked = True

    def _take(self, values) -> None:
        v = np.asarray(values, dtype=float)
        if v.shape != self.arm.shape or not np.all(np.isfinite(v)):
            self.refused.append(f"command of {v.size} values (expected {self.arm.size} finite)")
            return
        self.arm[:] = v
        self.arm_count += 1

    def _on_command(self, msg: Float64MultiArray) -> None:
        self._take(msg.data)

    def _on_trajectory(self, msg: JointTrajectory) -> None:
        if not msg.points or list(msg.joint_names) != self.arm_joints:
            self.refused.append("trajectory without points or of other joints")
            return
        self._take(msg.points[0].velocities)

    def _on_active_goal(self, msg: PointStamped) -> None:
        if len(self.planned_stamps) < 1000:
            self.planned_stamps.add((msg.header.stamp.sec, msg.header.stamp.nanosec))

    def _on_twist(self, msg: Twist) -> None:
        twist = np.array([msg.linear.x, msg.linear.y, msg.angular.z])
        if not np.all(np.isfinite(twist)):
            self.refused.append("twist with non-finite values")
            return
        self._twist = twist
        self.base_count += 1

    def _drain(self, most: int = 1000) -> None:
        """Take every message already received (commands sent before this state, a bridge's stops among them), so
        that the next one to arrive answers the state published next."""
        for _ in range(most):
            before = (self.arm_count, self.base_count, len(self.refused))
            rclpy.spin_once(self, timeout_sec=0.0)
            if (self.arm_count, self.base_count, len(self.refused)) == before:
                return

    # ---- the policy -------------------------------------------------------------------------------------
    def step(self, q: np.ndarray, qdot: np.ndarray, goal: np.ndarray, world: WorldInputs,
             params: np.ndarray) -> tuple[int, np.ndarray]:
        if self.reset_asked:   # the episode ends here; the next starts at the scenario's start
            self.reset_asked = False
            return STATUS_RESET, np.full(self.n_velocity, np.nan)
        t = SIM_EPOCH + self.periods * self.dt   # sim time runs on over the served episodes
        self.k += 1
        self.periods += 1
        stamp = time_msg(t)
        self.pub_clock.publish(Clock(clock=stamp))
        if not self.serve:
            self._publish_goal(goal, stamp)
        self._publish_world(world, stamp)
        if self.base.mobile:
            pose, twist = self.base.odometry(q[:3], qdot[:self.n_velocity - len(self.arm_joints)], self.offset)
            o = Odometry()
            o.header.stamp, o.header.frame_id, o.child_frame_id = stamp, self.frame, "base_link"
            o.pose.pose.position.x, o.pose.pose.position.y = float(pose[0]), float(pose[1])
            o.pose.pose.orientation.z = float(np.sin(pose[2] / 2))
            o.pose.pose.orientation.w = float(np.cos(pose[2] / 2))
            o.twist.twist.linear.x, o.twist.twist.linear.y, o.twist.twist.angular.z = (float(v) for v in twist)
            self.pub_odom.publish(o)
        js = JointState(name=list(self.arm_joints), position=[float(v) for v in q[self.n_base:]],
                        velocity=[float(v) for v in qdot[self.n_velocity - len(self.arm_joints):]])
        js.header.stamp = stamp
        if self.k == 1 and not self.serve:   # the first period: the goal and the world reach the bridge first
            settle = time.monotonic() + self.SETTLE
            while time.monotonic() < settle:
                rclpy.spin_once(self, timeout_sec=0.01)
        self._drain()
        arm0, base0 = self.arm_count, self.base_count   # a command after this answers this state
        self.pub_joints.publish(js)
        if self.timing == "lockstep":
            deadline = time.monotonic() + self.timeout
            while self.arm_count == arm0 or (self.base.mobile and self.base_count == base0):
                if time.monotonic() > deadline:
                    if self.serve:   # nobody commands the robot: it holds still
                        return 0, -qdot / self.dt
                    return STATUS_NO_COMMAND, np.full(self.n_velocity, np.nan)
                rclpy.spin_once(self, timeout_sec=0.01)
            if self.k == 1 and not self.serve:
                self._await_first_plan((stamp.sec, stamp.nanosec))
        else:
            if self._start is None:
                self._start = time.monotonic()
            end = self._start + self.k * self.dt
            while True:   # at least once: a robot behind its time still reads its commands
                rclpy.spin_once(self, timeout_sec=max(0.0, end - time.monotonic()))
                if time.monotonic() >= end:
                    break
        nb = self.n_velocity - len(self.arm_joints)
        command = np.empty(self.n_velocity)
        command[nb:] = self.arm
        if nb:
            pose, _ = self.base.odometry(q[:3], qdot[:nb], self.offset)
            command[:nb] = (self.base.from_odometry(pose, self._twist, self.offset)[1]
                            if self.base_count else np.zeros(nb))
        if self.command == "acceleration":
            command[nb:] = qdot[nb:] + self.dt * self.arm
        return 0, (command - qdot) / self.dt

    def _await_first_plan(self, stamp: tuple[int, int]) -> None:
        """Lockstep's first period (module docstring): wait for the bridge's active goal stamped ``stamp``, at
        most :data:`FIRST_PLAN_WAIT_S`, then take every command already received (the plan's own, published before
        its active goal)."""
        if not self.count_publishers(self.active_goal_topic):
            return   # a bridge that publishes no active goal: the first command is the answer
        end = time.monotonic() + FIRST_PLAN_WAIT_S
        while stamp not in self.planned_stamps and time.monotonic() < end:
            rclpy.spin_once(self, timeout_sec=0.01)
        self._drain()

    def _publish_goal(self, goal: np.ndarray, stamp) -> None:
        self.pub_goal.publish(goal_message(goal, self.axis, self.frame, stamp))

    def _publish_world(self, world: WorldInputs, stamp) -> None:
        out = MarkerArray()
        for kind in SCENE_KINDS:
            rows = getattr(world, kind.port)
            for i, row in enumerate(rows):
                if not kind.in_use(row[None])[0]:
                    continue
                marker_type, position, rotation, scale = kind.marker(row)
                m = Marker(ns=kind.name, id=i, type=marker_type, action=Marker.ADD)
                m.header.stamp, m.header.frame_id = stamp, self.frame
                m.pose.position.x, m.pose.position.y, m.pose.position.z = (float(v) for v in position)
                o = m.pose.orientation
                o.x, o.y, o.z, o.w = matrix_quaternion(rotation)
                m.scale.x, m.scale.y, m.scale.z = (float(v) for v in scale)
                m.color.r, m.color.g, m.color.b, m.color.a = (float(v) for v in kind.rgba)
                out.markers.append(m)
        self.pub_world.publish(out)


def run(planner_dir: str, scenario: str | None, seed: int, *, timing: str = "lockstep", command: str = "velocity",
        controller: str = "ideal", duration: float | None = None, command_timeout: float = 5.0,
        wait_for_bridge: float = 30.0, args: list[str] | None = None, serve: bool = False) -> dict[str, Any]:
    """One episode on the topics (module docstring); returns its ``fabgen sim`` metrics. ``serve``: episodes
    until interrupted; returns the last finished one's metrics (empty when none finished)."""
    from ..scenarios.names import MOBILE_SCENARIOS
    from ..scenarios.scenario import make_scenario
    from ..sim.control import ControlConfig
    from ..sim.episode import simulator_for
    from ..spec import load_robot_for

    spec = load_spec(f"{planner_dir}/spec.yaml")
    robot = load_robot_for(spec)
    default = "ring" if robot.base is None else MOBILE_SCENARIOS[0]
    if serve and duration is None:
        duration = SERVE_DURATION
    sc = make_scenario(scenario or default, robot, seed, duration, spec=spec, strict=False)
    control = ControlConfig(controller=controller)
    sim = simulator_for(spec, sc, control)
    rclpy.init(args=args)
    out: dict[str, Any] = {}
    try:
        node = TopicRobot(planner_dir, control.dt, timing, command, command_timeout, serve=serve)
        # wait for the bridge: a subscriber on every topic the robot publishes (DDS drops what is sent before the
        # two ends matched) and a publisher of the command
        outputs = [node.pub_joints, node.pub_goal, node.pub_world] + ([node.pub_odom] if node.base.mobile else [])
        deadline = time.monotonic() + wait_for_bridge
        def matched() -> bool:
            return all(p.get_subscription_count() > 0 for p in outputs) and node.count_publishers(node.command_topic)

        while not serve and time.monotonic() < deadline and not matched():
            rclpy.spin_once(node, timeout_sec=0.05)
        if not serve and not matched():
            raise ValueError(f"no bridge answered on the robot's topics within --wait {wait_for_bridge:g} s (start "
                             f"`fabgen ros {planner_dir}` in the same ROS_DOMAIN_ID)")
        try:
            while True:
                node.k, node._start = 0, None   # a new episode: its periods from now
                result = sim.run(node, observe="state")
                out = {"scenario": sc.name, "seed": sc.seed, "timing": timing, "controller": controller,
                       "refused_commands": len(node.refused), **result.metrics.to_dict()}
                if not serve:
                    break
        except (KeyboardInterrupt, rclpy.executors.ExternalShutdownException):
            if not serve:
                raise
        except Exception:   # noqa: BLE001 - a call cut short by the shutdown of a signal (its context is gone)
            if rclpy.ok():
                raise
        node.destroy_node()
    finally:
        rclpy.try_shutdown()
    return out

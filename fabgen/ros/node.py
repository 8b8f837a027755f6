"""``fabgen ros``: the compiled planner as a ROS 2 node on a robot's topics (:class:`BridgeNode`).

The node reads the robot's state, the goal and the world from their topics, asks :class:`~fabgen.ros.core.
BridgeCore` for the command (every rule of safety is there) and publishes it; the topics, rates and modes are
the ROS parameters of :data:`fabgen.ros.parameters.BRIDGE_PARAMETERS`, the planner's tuning parameters the ROS
parameters ``fabric.<name>``, changeable at run time (``ros2 param set /fabgen_bridge fabric.w_goal_position 3.0``; a
value that is not a finite number is refused with the reason, and the next command uses the new one).

Inputs that cannot be used (a joint state that lacks a planner joint or holds NaN, a marker of an unknown type
or in another frame, a goal with NaN) are logged once per distinct problem and never reach the command; the
node never publishes NaN. Times are the node's clock (``use_sim_time`` makes it the ``/clock`` topic's):
staleness is measured from a message's arrival, velocity estimates from the messages' stamps (their arrival
when a stamp is zero).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import rclpy
from builtin_interfaces.msg import Duration, Time
from geometry_msgs.msg import Point, PointStamped, PoseStamped, Twist
from nav_msgs.msg import Odometry
from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool, Float64MultiArray, MultiArrayDimension, String
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint
from visualization_msgs.msg import Marker, MarkerArray

from ..runtime import Planner
from ..world import KINDS
from .core import BridgeCore, MarkerIn, Plan, matrix_quaternion, quaternion_matrix, rotation_between
from .parameters import BRIDGE_PARAMETERS, FABRIC_PREFIX, BridgeSettingsError, check_settings

#: bridge parameters a running node takes at once (the others are read at start-up: topics, trigger, rates)
LIVE_SETTINGS = ("goal_tolerance", "state_timeout", "world_timeout", "command_horizon", "world_velocity")
#: distinct problems logged before the node stops saying new ones (each is said once)
MAX_PROBLEMS = 1000


def stamp_seconds(stamp: Any) -> float:
    return stamp.sec + 1e-9 * stamp.nanosec


def time_msg(t: float) -> Time:
    """A stamp of ``t`` seconds."""
    sec = math.floor(t)
    return Time(sec=int(sec), nanosec=min(999_999_999, int(round((t - sec) * 1e9))))


def marker_in(m: Marker, stamp: float) -> MarkerIn:
    """A marker message as the bridge reads it, stamped ``stamp`` [s]; ValueError for a pose whose orientation is
    no rotation (a DELETE or DELETEALL needs none)."""
    o, p = m.pose.orientation, m.pose.position
    try:
        rotation = quaternion_matrix(o.x, o.y, o.z, o.w)
    except ValueError:
        if m.action not in (Marker.DELETE, Marker.DELETEALL):
            raise
        rotation = np.eye(3)
    return MarkerIn(m.ns, int(m.id), int(m.action), int(m.type), np.array([p.x, p.y, p.z]), rotation,
                    np.array([m.scale.x, m.scale.y, m.scale.z]), m.header.frame_id, stamp, stamp_seconds(m.lifetime))


def goal_message(goal: np.ndarray, axis: np.ndarray | None, frame: str, stamp: Time) -> PoseStamped | PointStamped:
    """The message of a goal input: a pose whose rotation turns the tool ``axis`` onto the goal's axis (a planner
    with an orientation goal), else a point."""
    if axis is None:
        msg = PointStamped()
        msg.point.x, msg.point.y, msg.point.z = (float(v) for v in goal[:3])
    else:
        msg = PoseStamped()
        msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = (float(v) for v in goal[:3])
        o = msg.pose.orientation
        o.x, o.y, o.z, o.w = matrix_quaternion(rotation_between(axis, goal[3:]))
    msg.header.stamp, msg.header.frame_id = stamp, frame
    return msg


def yaw_of(q: Any) -> float:
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


class BridgeNode(Node):
    """The bridge (module docstring).

    Args:
        planner_dir: the folder ``fabgen build`` wrote.
        node_name: the node's name [fabgen_bridge].
        parameter_overrides: ROS parameters given by the caller (``--ros-args -p`` come through rclpy itself).

    Raises:
        BridgeSettingsError: a bridge parameter the node does not understand (the message names it).
    """

    def __init__(self, planner_dir: str, node_name: str = "fabgen_bridge", **kwargs: Any) -> None:
        super().__init__(node_name, **kwargs)
        self.planner = Planner(planner_dir)
        # any type is declared (the checks are check_settings', which names the parameter): `-p rate:=500` is an
        # integer to ROS, and a typed declaration would raise on it
        anything = ParameterDescriptor(dynamic_typing=True)
        for p in BRIDGE_PARAMETERS:
            self.declare_parameter(p.name, p.default, anything)
        settings = check_settings({p.name: self.get_parameter(p.name).value for p in BRIDGE_PARAMETERS})
        if settings["params_file"]:
            self.planner.set_params(settings["params_file"])
        self.core = BridgeCore(self.planner, settings)
        self.settings = self.core.settings
        table = self.planner.table
        self._fabric = {FABRIC_PREFIX + p.name: i for i, p in enumerate(table.parameters)}
        for name, i in self._fabric.items():
            self.declare_parameter(name, float(self.planner.params[i]), anything)
        given = {n: self.get_parameter(n).value for n in self._fabric}
        bad = [n for n, v in given.items() if isinstance(v, bool) or not isinstance(v, (int, float))
               or not math.isfinite(v)]
        if bad:
            raise BridgeSettingsError(f"parameter {bad[0]}: must be a finite number, got {given[bad[0]]!r}")
        self.planner.set_params({n[len(FABRIC_PREFIX):]: float(v) for n, v in given.items()})
        self.add_on_set_parameters_callback(self._on_parameters)
        self._said: set[str] = set()
        self._status = ""
        self._last_publish = -math.inf   # when the last command went out (the node's clock)
        self._last_markers = -math.inf
        self._odometry_stamp: float | None = None   # trigger synchronized: the last odometry's stamp, the last
        self._joint_stamp: float | None = None      # joint state's (as sent: zero included)
        self._planned_stamp: float | None = None    # and the stamp last planned from
        self._spheres = None   # the robot and its collision spheres, for the markers output
        if self.settings["marker_rate"] > 0:   # their kinematics made now, not in the first control period
            from ..spec import load_robot_for, load_spec

            spec = load_spec(self.planner.path / "spec.yaml")
            self._spheres = (load_robot_for(spec), spec.collision_spheres)
            self._spheres[0].sphere_states(spec.collision_spheres, np.zeros((1, self.planner.dof)))

        s = self.settings
        self.sub_joints = self.create_subscription(JointState, s["joint_state_topic"], self._on_joint_state, 10)
        if self.core.base.mobile:
            self.sub_odom = self.create_subscription(Odometry, s["odometry_topic"], self._on_odometry, 10)
        self.sub_pose = self.create_subscription(PoseStamped, s["goal_pose_topic"], self._on_goal_pose, 10)
        self.sub_point = self.create_subscription(PointStamped, s["goal_point_topic"], self._on_goal_point, 10)
        self.sub_world = self.create_subscription(MarkerArray, s["obstacles_topic"], self._on_markers, 10)
        if s["command"] == "trajectory":
            self.pub_trajectory = self.create_publisher(JointTrajectory, s["trajectory_topic"], 10)
        else:
            self.pub_command = self.create_publisher(Float64MultiArray, s["command_topic"], 10)
        if self.core.base.mobile:
            self.pub_twist = self.create_publisher(Twist, s["base_command_topic"], 10)
        self.pub_markers = self.create_publisher(MarkerArray, s["markers_topic"], 10)
        self.pub_reached = self.create_publisher(Bool, s["goal_reached_topic"], 10)
        self.pub_active = self.create_publisher(PointStamped, s["active_goal_topic"], 10)
        self.pub_status = self.create_publisher(String, s["status_topic"], 10)
        if s["trigger"] == "timer":
            self.timer = self.create_timer(1.0 / s["rate"], self._tick)
        # the watchdog: a stop within a quarter of the timeout when the inputs or the commands stop
        self.watchdog = self.create_timer(s["state_timeout"] / 4.0, self._watch)
        self.get_logger().info(f"planner {self.planner.name}: joints {', '.join(self.core.arm_joints)}; command "
                               f"{s['command']} on {self.pub_topic()}, trigger {s['trigger']}")

    # ---- helpers ----------------------------------------------------------------------------------------
    def pub_topic(self) -> str:
        """The topic the command goes to."""
        s = self.settings
        return s["trajectory_topic"] if s["command"] == "trajectory" else s["command_topic"]

    def now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def say_once(self, problem: str) -> None:
        """Log a problem the first time it is seen (a malformed stream says the same thing at every message)."""
        if problem not in self._said and len(self._said) < MAX_PROBLEMS:
            self._said.add(problem)
            self.get_logger().warning(problem)

    def _stamp(self, header: Any, now: float) -> float:
        t = stamp_seconds(header.stamp)
        return t if t > 0 else now

    # ---- inputs -----------------------------------------------------------------------------------------
    def _on_joint_state(self, msg: JointState) -> None:
        now = self.now()
        try:
            self.core.joint_state(list(msg.name), msg.position, msg.velocity, now, self._stamp(msg.header, now))
        except ValueError as e:
            self.say_once(f"joint state refused: {e}")
            return
        self._joint_stamp = stamp_seconds(msg.header.stamp)
        trigger = self.settings["trigger"]
        if trigger == "joint_state" or (trigger == "synchronized" and self._synchronized()):
            self._tick()

    def _on_odometry(self, msg: Odometry) -> None:
        p, t = msg.pose.pose, msg.twist.twist
        now = self.now()
        try:
            self.core.odometry((p.position.x, p.position.y, yaw_of(p.orientation)),
                               (t.linear.x, t.linear.y, t.angular.z), now)
        except ValueError as e:
            self.say_once(f"odometry refused: {e}")
            return
        self._odometry_stamp = stamp_seconds(msg.header.stamp)
        if self.settings["trigger"] == "synchronized" and self._synchronized():
            self._tick()

    def _synchronized(self) -> bool:
        """Whether the joint state and the odometry of one stamp are in, and not yet planned from (a fixed base:
        every joint state)."""
        if not self.core.base.mobile:
            return True
        stamp = self._joint_stamp
        if stamp == 0.0 or self._odometry_stamp == 0.0:
            self.say_once("trigger synchronized pairs the joint state and the odometry by their stamps, and one of "
                          "them is not stamped; the robot is stopped (use trigger joint_state)")
            return False
        if stamp is None or stamp != self._odometry_stamp or stamp == self._planned_stamp:
            return False
        self._planned_stamp = stamp
        return True

    def _frame_ok(self, frame: str, what: str) -> bool:
        if frame in ("", self.settings["world_frame"]):
            return True
        self.say_once(f"{what} in frame {frame!r} ignored: the planner's world frame is "
                      f"{self.settings['world_frame']!r} (parameter world_frame)")
        return False

    def _on_goal_pose(self, msg: PoseStamped) -> None:
        if not self._frame_ok(msg.header.frame_id, "goal pose"):
            return
        p, o = msg.pose.position, msg.pose.orientation
        try:
            now = self.now()
            self.core.set_goal((p.x, p.y, p.z), quaternion_matrix(o.x, o.y, o.z, o.w), self._stamp(msg.header, now),
                               now)
        except ValueError as e:
            self.say_once(f"goal pose refused: {e}")

    def _on_goal_point(self, msg: PointStamped) -> None:
        if not self._frame_ok(msg.header.frame_id, "goal point"):
            return
        p = msg.point
        try:
            now = self.now()
            self.core.set_goal((p.x, p.y, p.z), None, self._stamp(msg.header, now), now)
        except ValueError as e:
            self.say_once(f"goal point refused: {e}")

    def _on_markers(self, msg: MarkerArray) -> None:
        now = self.now()
        markers = []
        for m in msg.markers:
            try:
                markers.append(marker_in(m, self._stamp(m.header, now)))
            except ValueError as e:
                self.say_once(f"marker {m.ns}/{m.id} refused: {e}")
        for problem in self.core.markers(markers, now):
            self.say_once(f"{problem}; ignored")

    def _on_parameters(self, params: list) -> SetParametersResult:
        """Take new tuning parameters (``fabric.*``) and the live settings; refuse the rest with the reason."""
        fabric, live = {}, {}
        for p in params:
            if p.name in self._fabric:
                v = p.value
                if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                    return SetParametersResult(successful=False,
                                               reason=f"{p.name}: must be a finite number, got {v!r}")
                fabric[p.name[len(FABRIC_PREFIX):]] = float(v)
            elif p.name in LIVE_SETTINGS:
                live[p.name] = p.value
            elif p.name in self.settings or p.name == "use_sim_time":
                if p.name != "use_sim_time" and p.value != self.settings[p.name]:
                    return SetParametersResult(successful=False, reason=f"{p.name} is read at start-up only: "
                                                                        "restart the node with the new value")
        if live:
            try:
                checked = check_settings({**self.settings, **live})
            except BridgeSettingsError as e:
                return SetParametersResult(successful=False, reason=str(e))
            self.settings.update({k: checked[k] for k in live})
            if "state_timeout" in live:   # the watchdog keeps a quarter of the timeout
                self.destroy_timer(self.watchdog)
                self.watchdog = self.create_timer(self.settings["state_timeout"] / 4.0, self._watch)
        if fabric:
            self.planner.set_params({**self.planner.table.as_dict(self.planner.params), **fabric})
        return SetParametersResult(successful=True)

    # ---- outputs ----------------------------------------------------------------------------------------
    def _watch(self) -> None:
        """Publish a stop, again at the watchdog's rate, while there is no joint state or it is stale (the joint
        states stopped coming: no callback would publish it), while a mobile base's odometry is, and while no
        command went out for ``state_timeout`` (``trigger: synchronized`` with stamps that do not pair)."""
        now, timeout = self.now(), self.settings["state_timeout"]
        stale = [t is None or now - t > timeout for t in
                 ((self.core.arm_time, self.core.base_time) if self.core.base.mobile else (self.core.arm_time,))]
        if any(stale):
            self._tick()
        elif now - self._last_publish > timeout:
            self.publish(self.core.stop(f"no command planned for state_timeout ({timeout:g} s): with trigger "
                                        "synchronized, the joint state's and the odometry's stamps do not pair"))

    def _tick(self) -> None:
        now = self.now()
        plan = self.core.plan(now)
        self.publish(plan)
        if self._spheres is not None and plan.q is not None and \
                now - self._last_markers >= 1.0 / self.settings["marker_rate"]:
            self._last_markers = now
            self.pub_markers.publish(self.markers(plan.q, now))

    def publish(self, plan: Plan) -> None:
        s, core = self.settings, self.core
        if s["command"] == "trajectory":
            msg = JointTrajectory()
            msg.header.stamp = self.get_clock().now().to_msg()
            msg.joint_names = list(core.arm_joints)
            point = JointTrajectoryPoint()
            velocity = core.arm_command(plan)
            q = plan.q[core.n_base:] if plan.q is not None else np.zeros(len(core.arm_joints))
            point.positions = (q + plan.horizon * velocity).tolist()
            point.velocities = velocity.tolist()
            point.accelerations = plan.qddot[core.n_velocity - len(core.arm_joints):].tolist()
            point.time_from_start = Duration(sec=int(plan.horizon), nanosec=int(1e9 * (plan.horizon % 1.0)))
            msg.points = [point]
            if plan.q is not None:   # never a trajectory from a state that was never reported
                self.pub_trajectory.publish(msg)
        else:
            values = core.arm_command(plan) if s["command"] == "velocity" else \
                plan.qddot[core.n_velocity - len(core.arm_joints):]
            msg = Float64MultiArray()
            msg.layout.dim = [MultiArrayDimension(label="joints", size=len(values), stride=len(values))]
            msg.data = [float(v) for v in values]
            self.pub_command.publish(msg)
        if plan.twist is not None:
            tw = Twist()
            tw.linear.x, tw.linear.y, tw.angular.z = (float(v) for v in plan.twist)
            self.pub_twist.publish(tw)
        if plan.new_goal:
            active = PointStamped()
            active.header.frame_id = s["world_frame"]
            active.header.stamp = time_msg(plan.stamp)
            active.point.x, active.point.y, active.point.z = (float(v) for v in core.goal[:3])
            self.pub_active.publish(active)
        reached = plan.goal_distance is not None and plan.goal_distance <= s["goal_tolerance"]
        self.pub_reached.publish(Bool(data=bool(reached)))
        if plan.text != self._status:
            self._status = plan.text
            self.pub_status.publish(String(data=plan.text))
            if plan.stop is None:   # (an rclpy call site logs at one severity only)
                self.get_logger().info(f"status: {plan.text}")
            else:
                self.get_logger().warning(f"status: {plan.text}")
        self._last_publish = self.now()

    def markers(self, q: np.ndarray, now: float) -> MarkerArray:
        """The collision spheres at ``q`` (ns ``collision_spheres``) and the world the planner sees (ns
        ``planner_<kind>``)."""
        robot, spheres = self._spheres
        stamp = self.get_clock().now().to_msg()
        out = MarkerArray()
        clear = Marker(action=Marker.DELETEALL)
        clear.header.frame_id = self.settings["world_frame"]
        out.markers.append(clear)

        def add(ns: str, i: int, kind_type: int, position, rotation, scale, rgba) -> None:
            m = Marker(ns=ns, id=i, type=kind_type, action=Marker.ADD)
            m.header.frame_id, m.header.stamp = self.settings["world_frame"], stamp
            m.pose.position = Point(x=float(position[0]), y=float(position[1]), z=float(position[2]))
            m.pose.orientation.x, m.pose.orientation.y, m.pose.orientation.z, m.pose.orientation.w = \
                matrix_quaternion(rotation)
            m.scale.x, m.scale.y, m.scale.z = (float(v) for v in scale)
            m.color.r, m.color.g, m.color.b, m.color.a = (float(v) for v in rgba)
            out.markers.append(m)

        for i, (x, r) in enumerate(zip(*np.split(robot.sphere_states(spheres, q[None])[0], [3], axis=1))):
            add("collision_spheres", i, Marker.SPHERE, x, np.eye(3), np.full(3, 2.0 * float(r[0])),
                (0.2, 0.8, 0.9, 0.4))
        world = self.core.world_rows(now)
        for kind in KINDS:
            for n, row in enumerate(world.get(kind.port, ())):
                try:
                    marker_type, position, rotation, scale = kind.marker(row)
                except ValueError:   # a slot with no marker shape (a capsule of zero length)
                    continue
                add(f"planner_{kind.name}", n, marker_type, position, rotation, scale, kind.rgba[:3] + (0.5,))
        return out


def spin(planner_dir: str, args: list[str] | None = None, node_name: str = "fabgen_bridge") -> int:
    """Run the bridge until Ctrl-C (or SIGTERM); ``args`` are ROS arguments (``--ros-args -p name:=value``)."""
    rclpy.init(args=args)
    try:
        node = BridgeNode(planner_dir, node_name)
    except BridgeSettingsError as e:
        rclpy.try_shutdown()
        raise SystemExit(f"fabgen ros: error: {e}") from None
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, rclpy.executors.ExternalShutdownException):
        pass
    except Exception:   # noqa: BLE001 - a callback cut short by the shutdown of a signal (its context is gone)
        if rclpy.ok():
            raise
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0

"""The ROS parameters of ``fabgen ros`` (the bridge node), defined once: name, type, default and meaning.

The node declares every entry of :data:`BRIDGE_PARAMETERS` (``--ros-args -p name:=value`` or a parameter file
set them), the README's table is this table, and :func:`check_settings` refuses a value it does not understand
with a message naming the parameter. The planner's tuning parameters are ROS parameters too, named
``fabric.<name>`` (:data:`FABRIC_PREFIX`), declared from the planner's own parameter table with its current
values (the manual values, or ``params_file``'s) and changeable at run time (``ros2 param set``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

#: prefix of the planner's tuning parameters among the node's ROS parameters (``fabric.w_goal_position``)
FABRIC_PREFIX = "fabric."

#: what the node publishes as the robot's command (the ``command`` parameter)
COMMAND_MODES = ("velocity", "acceleration", "trajectory")
#: when the node plans: on each joint state's arrival, or on a timer at ``rate``
TRIGGERS = ("joint_state", "timer", "synchronized")
#: how ``fabgen ros-sim``'s simulated robot keeps time (:mod:`fabgen.ros.sim`)
SIM_TIMINGS = ("lockstep", "realtime")
#: how the velocity of a moving obstacle or goal is estimated from its poses (messages carry none)
VELOCITY_ESTIMATES = ("difference", "zero")


@dataclass(frozen=True)
class BridgeParameter:
    name: str
    default: Any
    doc: str
    choices: tuple[str, ...] | None = None
    minimum: float | None = None     # for numbers: the smallest value taken (exclusive when ``positive``)
    positive: bool = False

    @property
    def kind(self) -> type:
        return type(self.default)


BRIDGE_PARAMETERS: tuple[BridgeParameter, ...] = (
    BridgeParameter("joint_state_topic", "/joint_states",
                    "sensor_msgs/JointState in: the arm's joints by name, in any order (others ignored)"),
    BridgeParameter("odometry_topic", "/odom",
                    "nav_msgs/Odometry in (a planner on a mobile base): the base's pose in world_frame and its "
                    "velocity in its own frame"),
    BridgeParameter("goal_pose_topic", "/fabgen/goal_pose",
                    "geometry_msgs/PoseStamped in: the goal link's position (and, for a planner with an orientation "
                    "goal, its tool axis rotated by the pose)"),
    BridgeParameter("goal_point_topic", "/fabgen/goal_point",
                    "geometry_msgs/PointStamped in: the goal link's position (the tool axis stays as it was)"),
    BridgeParameter("obstacles_topic", "/fabgen/obstacles",
                    "visualization_msgs/MarkerArray in: the world (SPHERE -> sphere, CUBE -> box, CYLINDER -> "
                    "capsule, a marker's ns naming a kind picks it: ns 'plane' with a CUBE is a plane)"),
    BridgeParameter("command_topic", "/forward_velocity_controller/commands",
                    "std_msgs/Float64MultiArray out (command velocity or acceleration): the arm's joints in the "
                    "planner's order"),
    BridgeParameter("trajectory_topic", "/joint_trajectory_controller/joint_trajectory",
                    "trajectory_msgs/JointTrajectory out (command trajectory): one point, time_from_start = "
                    "the command horizon"),
    BridgeParameter("base_command_topic", "/cmd_vel",
                    "geometry_msgs/Twist out (a planner on a mobile base): the base's velocity in its own frame"),
    BridgeParameter("markers_topic", "/fabgen/markers",
                    "visualization_msgs/MarkerArray out: the collision spheres and the world the planner sees"),
    BridgeParameter("active_goal_topic", "/fabgen/active_goal",
                    "geometry_msgs/PointStamped out: a new goal's position, once, when the first command toward it "
                    "goes out, stamped with the joint state it was planned from (where an episode toward it starts)"),
    BridgeParameter("goal_reached_topic", "/fabgen/goal_reached",
                    "std_msgs/Bool out: the goal link within goal_tolerance of the goal"),
    BridgeParameter("status_topic", "/fabgen/status",
                    "std_msgs/String out: 'ok', 'contact', 'stopped: <why>' at every change"),
    BridgeParameter("world_frame", "world",
                    "the frame of the planner's world: goals and markers in another frame are ignored (logged once)"),
    BridgeParameter("command", "velocity", "what the node publishes: the next period's joint velocity "
                    "(qdot + h qddot, clipped to the limits), the planner's acceleration, or a trajectory point",
                    choices=COMMAND_MODES),
    BridgeParameter("trigger", "joint_state", "plan on each joint state's arrival, on a timer at rate, or (a "
                    "mobile base) once the joint state and the odometry of one stamp have both arrived, as a "
                    "simulator stamps them (fabgen ros-sim)", choices=TRIGGERS),
    BridgeParameter("rate", 100.0, "the timer's rate [Hz] (trigger timer)", minimum=0.0, positive=True),
    BridgeParameter("command_horizon", 0.0, "h [s] of the velocity command qdot + h qddot; 0: the time between "
                    "joint states' stamps (the median of the last nine) or 1 / rate (trigger timer)", minimum=0.0),
    BridgeParameter("state_timeout", 0.1, "a joint state (or odometry) older than this [s] stops the robot",
                    minimum=0.0, positive=True),
    BridgeParameter("world_timeout", 0.0, "an obstacle array older than this [s] stops the robot; 0: the world "
                    "never goes stale (a static scene published once)", minimum=0.0),
    BridgeParameter("goal_tolerance", 0.05, "distance [m] of the goal link to the goal that counts as reached",
                    minimum=0.0, positive=True),
    BridgeParameter("world_velocity", "difference", "a moving obstacle's or goal's velocity: the difference of "
                    "its last two stamped poses, or zero (a static-world planner re-planning)",
                    choices=VELOCITY_ESTIMATES),
    BridgeParameter("marker_rate", 10.0, "rate [Hz] of the markers output; 0: none", minimum=0.0),
    BridgeParameter("params_file", "", "a parameter file (best.yaml of fabgen tune) loaded at start-up"),
)

_BY_NAME = {p.name: p for p in BRIDGE_PARAMETERS}


class BridgeSettingsError(ValueError):
    """A bridge parameter with a value the node does not understand (the message names it)."""


def check_settings(values: dict[str, Any]) -> dict[str, Any]:
    """The bridge's settings: every parameter of :data:`BRIDGE_PARAMETERS`, ``values`` over the defaults.

    Raises BridgeSettingsError naming the parameter: an unknown name (with the known ones), a value of another
    type, a choice not among the choices, a number that is not finite or below its minimum.
    """
    out = {p.name: p.default for p in BRIDGE_PARAMETERS}
    for name, value in values.items():
        p = _BY_NAME.get(name)
        if p is None:
            raise BridgeSettingsError(f"unknown bridge parameter {name!r}; known: {', '.join(_BY_NAME)}")
        if p.kind is float and isinstance(value, int) and not isinstance(value, bool):
            value = float(value)
        if not isinstance(value, p.kind) or isinstance(value, bool):
            raise BridgeSettingsError(f"parameter {name}: expected a {p.kind.__name__}, got {value!r}")
        if p.choices is not None and value not in p.choices:
            raise BridgeSettingsError(f"parameter {name}: expected one of {', '.join(p.choices)}, got {value!r}")
        if p.kind is float:
            if not math.isfinite(value):
                raise BridgeSettingsError(f"parameter {name}: must be a finite number, got {value!r}")
            if p.minimum is not None and (value < p.minimum or (p.positive and value <= p.minimum)):
                bound = f"> {p.minimum:g}" if p.positive else f">= {p.minimum:g}"
                raise BridgeSettingsError(f"parameter {name}: must be {bound}, got {value!r}")
        if p.kind is str and len(value) > 4096:
            raise BridgeSettingsError(f"parameter {name}: longer than 4096 characters")
        out[name] = value
    return out


def markdown_table() -> str:
    """The parameters as the README's markdown table (a test keeps the README's copy equal to it)."""
    rows = ["| parameter | default | meaning |", "|---|---|---|"]
    for p in BRIDGE_PARAMETERS:
        default = (p.default or '""') if isinstance(p.default, str) else f"{p.default:g}"
        choices = f" (one of {', '.join(p.choices)})" if p.choices else ""
        rows.append(f"| `{p.name}` | `{default}` | {p.doc}{choices} |")
    return "\n".join(rows)

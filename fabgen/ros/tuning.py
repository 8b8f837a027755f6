"""Tuning through ROS 2 (``fabgen tune --backend ros``): each trial is an episode of whatever robot answers on the
topics, the simulated one of ``fabgen ros-sim --serve`` in tests, a real arm in deployment.

The tuner talks to a running bridge (``fabgen ros``) and its robot; it never commands the robot itself. One
trial, :meth:`RosObjective.__call__`:

1. **Back to the start, by the planner.** The bridge gets the manual parameters and the goal pose of the start
   configuration (its forward kinematics: position and tool axis); the trial waits until the goal link is within
   1 cm of it and every joint slower than :data:`SETTLED_SPEED`, at most ``return_timeout`` seconds. A planner in
   task space brings the goal link back, not every joint: the joints' distance to the start configuration is
   recorded (``start_error``). Where the planner does not get there in time (it stalls, or circles the pose), a
   simulated robot that takes resets (``fabgen ros-sim --serve``) is put back at its start (``reset`` in the
   trial's metrics); a robot without one fails the trial.
2. **The episode.** The bridge gets the trial's parameters (its ROS parameters ``fabric.<name>``, through the
   parameter service) and the scenario's goal; the trial records the joint states the robot reports and the
   obstacle markers it publishes for ``duration`` seconds of the robot's time (the joint states' stamps).
3. **The cost** is computed from what the robot reported: the goal link's path by the planner's forward
   kinematics, the clearance of the planner's collision spheres from the world of the markers (each kind's
   distance), and the paper's terms (:func:`fabgen.sim.metrics.episode_metrics`); steps where a collision
   sphere penetrates the world count as contact steps (a robot reports no contacts of its own).

An episode that cannot run is a :class:`RobotError` (no joint state for ``state_timeout``, no bridge, a return
or an episode that does not finish in time): the trial fails and is never counted, as a local trial whose
objective raises (``fabgen.tune.workers``); heartbeats are the study's.
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..tune.objective import (EPISODE_METRICS, OBJECTIVES, Evaluation, ObjectiveError, Weights, asdict_weights,
                              episode_constraints)

#: the joints' speed [rad/s or m/s] below which the robot counts as at rest at its start
SETTLED_SPEED = 0.02
#: how close [rad or m] a reset robot's reported joints are to the start (a measured state is noisy)
RESET_TOLERANCE = 1e-3
#: wall seconds an episode may take beyond its duration in robot time before it is failed
EPISODE_SLACK_S = 30.0
#: wall seconds the bridge may take to subscribe to the goal topic, and to plan toward a new goal
BRIDGE_TIMEOUT_S = 10.0
#: joint states kept between episodes (an episode starts at the state the bridge planned its first command from)
KEPT_STATES = 400


class RobotError(RuntimeError):
    """The robot or the bridge did not answer as a trial needs (the message says what and how long)."""


@dataclass(frozen=True)
class RosRecipe:
    """The objective of ``fabgen tune --backend ros`` (module docstring); picklable, built where it runs.

    Attributes:
        planner_dir: the planner the bridge runs (its build folder: parameters, kinematics, spheres).
        scenario, seed: the scenario whose start and goal the episodes use (the world is the robot's).
        weights: weights of the cost terms.
        duration: episode length [s of robot time] (None: the scenario's).
        bridge: the bridge node's name.
        return_timeout: wall seconds the return to the start may take.
        state_timeout: wall seconds without a joint state after which the robot is lost.
        objectives: the terms of a multi-objective study (empty: the weighted cost).
    """

    planner_dir: str
    scenario: str = "ring"
    seed: int = 0
    weights: Weights = field(default_factory=Weights.paper)
    duration: float | None = None
    bridge: str = "fabgen_bridge"
    return_timeout: float = 60.0
    state_timeout: float = 5.0
    objectives: tuple[str, ...] = ()
    domain: str = field(default_factory=lambda: os.environ.get("ROS_DOMAIN_ID", "0"))

    def describe(self) -> dict[str, Any]:
        from ..codegen.manifest import load_manifest
        from ..tune.objective import check_planner_dir

        m = load_manifest(check_planner_dir(self.planner_dir))
        out = {"kind": "ros", "planner": m["name"], "spec_hash": m["spec_hash"], "scenario": self.scenario,
               "seeds": [self.seed], "weights": asdict_weights(self.weights), "duration": self.duration,
               "bridge": self.bridge}
        if self.objectives:
            del out["weights"]
            out["objectives"] = list(self.objectives)
        return out

    def check(self) -> None:
        """The checks that need no robot: the planner, a fixed base, the scenario and a goal at rest (an
        :class:`ObjectiveError` names the problem), before any trial starts."""
        scenario_for(self)

    def build(self) -> "RosObjective":
        return RosObjective(self)


def scenario_for(recipe: RosRecipe):
    """``(planner, spec, robot, scenario)`` of a recipe, or an :class:`ObjectiveError` that names what cannot be
    tuned through ROS."""
    from ..runtime import Planner, PlannerLoadError
    from ..scenarios.scenario import ScenarioError, make_scenario
    from ..spec import load_robot_for, load_spec
    from ..tune.objective import check_planner_dir

    try:
        planner = Planner(check_planner_dir(recipe.planner_dir))
    except PlannerLoadError as e:
        raise ObjectiveError(str(e)) from None
    spec = load_spec(planner.path / "spec.yaml")
    robot = load_robot_for(spec)
    if robot.base is not None:
        raise ObjectiveError("--backend ros tunes fixed-base arms: a mobile base's return to its start is not "
                             "planned by the bridge")
    try:
        scenario = make_scenario(recipe.scenario, robot, recipe.seed, recipe.duration, spec=spec)
    except ScenarioError as e:
        raise ObjectiveError(str(e)) from None
    if scenario.goal_path is not None:
        raise ObjectiveError(f"scenario {scenario.name} has a moving goal; --backend ros tunes reaching a goal at "
                             "rest (ring, table, dynamic, shelf or a scenario file)")
    return planner, spec, robot, scenario


class RosObjective:
    """Episodes on the robot behind the topics (module docstring). Owns a ROS context of its own."""

    def __init__(self, recipe: RosRecipe) -> None:
        import rclpy
        from geometry_msgs.msg import PointStamped, PoseStamped
        from rcl_interfaces.srv import SetParameters
        from rclpy.executors import SingleThreadedExecutor
        from sensor_msgs.msg import JointState
        from std_msgs.msg import Empty
        from visualization_msgs.msg import MarkerArray

        from .core import BridgeCore
        from .parameters import check_settings
        from .sim import RESET_TOPIC

        self.recipe = recipe
        self.planner, self.spec, self.robot, self.scenario = scenario_for(recipe)
        self.duration = float(self.scenario.duration)
        self.spheres = self.spec.obstacle_spheres()
        self.radii = np.array([s.radius for s in self.spheres])
        # the world as the bridge reads it: the same markers, the same kinds (velocities by their stamps)
        self.world = BridgeCore(self.planner, check_settings({}))
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=int(recipe.domain))
        self.node = rclpy.create_node("fabgen_tuner", context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        #: the recent joint states (arrival, stamp, q, qdot) and the world at each; all of an episode's
        self.states: list[tuple[float, float, np.ndarray, np.ndarray]] = []
        self.rows: list[dict[str, np.ndarray]] = []
        self.recording = False
        self.active: list[tuple[float, np.ndarray]] = []   # the bridge's new goals: (stamp, position)
        self.node.create_subscription(JointState, "/joint_states", self._on_state, 100)
        self.node.create_subscription(MarkerArray, "/fabgen/obstacles", self._on_markers, 10)
        self.node.create_subscription(PointStamped, "/fabgen/active_goal", self._on_active, 10)
        # the goal as the simulated robot sends it (fabgen.ros.sim): a pose with an orientation goal, else a point
        self.axis = (np.array(self.planner.manifest["goal"]["orientation"]["axis"], dtype=float)
                     if self.planner.goal_size == 6 else None)
        self.goal_topic = "/fabgen/goal_pose" if self.axis is not None else "/fabgen/goal_point"
        self.pub_goal = self.node.create_publisher(PoseStamped if self.axis is not None else PointStamped,
                                                   self.goal_topic, 10)
        self.pub_reset = self.node.create_publisher(Empty, RESET_TOPIC, 10)
        self.params_client = self.node.create_client(SetParameters, f"/{recipe.bridge}/set_parameters")

    # ---- topics -----------------------------------------------------------------------------------------
    def _now(self) -> float:
        return time.monotonic()

    def _on_state(self, msg) -> None:
        from .node import stamp_seconds

        stamp = stamp_seconds(msg.header.stamp)
        try:   # by name, as the bridge reads it: a state it refuses is not taken here either
            self.world.joint_state(list(msg.name), msg.position, msg.velocity, self._now(), stamp)
        except ValueError:
            return
        q, qdot = self.world.q.copy(), self.world.u.copy()   # a fixed base: q and u are the arm's
        self.states.append((self._now(), stamp, q, qdot))
        self.rows.append(self.world.world_rows(self._now(), every=True))   # the cost measures every marker
        if not self.recording and len(self.states) > KEPT_STATES:
            del self.states[:-KEPT_STATES], self.rows[:-KEPT_STATES]

    def _on_active(self, msg) -> None:
        from .node import stamp_seconds

        p = msg.point
        self.active.append((stamp_seconds(msg.header.stamp), np.array([p.x, p.y, p.z])))

    def _on_markers(self, msg) -> None:
        from .node import marker_in, stamp_seconds

        markers = []
        for m in msg.markers:
            try:
                markers.append(marker_in(m, stamp_seconds(m.header.stamp)))
            except ValueError:   # refused by the bridge as well
                continue
        self.world.markers(markers, self._now())

    def _spin_until(self, done, timeout: float, what: str) -> None:
        end = time.monotonic() + timeout
        while not done():
            if time.monotonic() > end:
                raise RobotError(f"{what} within {timeout:g} s")
            if self.states and time.monotonic() - self.states[-1][0] > self.recipe.state_timeout:
                raise RobotError(f"no joint state for {self.recipe.state_timeout:g} s (the robot is lost) while "
                                 f"waiting for {what}")
            self.executor.spin_once(timeout_sec=0.01)

    def set_params(self, params: np.ndarray) -> None:
        """The bridge's ``fabric.<name>`` parameters to ``params`` (the table's order)."""
        from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
        from rcl_interfaces.srv import SetParameters

        if not self.params_client.wait_for_service(timeout_sec=10.0):
            raise RobotError(f"no bridge: the parameter service /{self.recipe.bridge}/set_parameters did not "
                             "appear within 10 s (start `fabgen ros PLANNER_DIR`)")
        request = SetParameters.Request(parameters=[
            Parameter(name=f"fabric.{name}", value=ParameterValue(type=ParameterType.PARAMETER_DOUBLE,
                                                                  double_value=float(v)))
            for name, v in zip(self.planner.table.names, params)])
        future = self.params_client.call_async(request)
        self._spin_until(future.done, 10.0, "the bridge's answer to its new parameters")
        refused = [r.reason for r in future.result().results if not r.successful]
        if refused:
            raise RobotError(f"the bridge refused the parameters: {refused[0]}")

    def send_goal(self, goal: np.ndarray) -> float:
        """Send a goal and wait until the bridge plans toward it; returns the stamp of the joint state its first
        command toward it was planned from (``/fabgen/active_goal``)."""
        from .node import goal_message

        self._spin_until(lambda: self.pub_goal.get_subscription_count() > 0
                         and self.node.count_publishers("/fabgen/active_goal") > 0, BRIDGE_TIMEOUT_S,
                         f"a bridge subscribed to {self.goal_topic} and publishing /fabgen/active_goal")
        self.active.clear()
        self.pub_goal.publish(goal_message(goal, self.axis, "world", self.node.get_clock().now().to_msg()))

        def taken() -> bool:
            return any(np.allclose(p, goal[:3], rtol=0, atol=1e-9) for _, p in self.active)

        self._spin_until(taken, BRIDGE_TIMEOUT_S, "the bridge's first command toward the goal (/fabgen/active_goal)")
        return next(t for t, p in self.active if np.allclose(p, goal[:3], rtol=0, atol=1e-9))

    # ---- one trial --------------------------------------------------------------------------------------
    def go_to_start(self) -> float:
        """Bring the robot back to the start pose with the manual parameters; returns the joints' distance to the
        start configuration [rad]."""
        start = np.asarray(self.scenario.start, dtype=float)
        target = self.planner.forward_kinematics(start)
        self.set_params(self.planner.table.manual_vector())
        self.send_goal(target)

        def settled() -> bool:
            if not self.states:
                return False
            q, qdot = self.states[-1][2], self.states[-1][3]
            return (np.linalg.norm(self.planner.forward_kinematics(q)[:3] - target[:3]) <= 0.01
                    and float(np.abs(qdot).max()) <= SETTLED_SPEED)

        t0 = time.monotonic()
        self._spin_until(lambda: bool(self.states), self.recipe.state_timeout, "a first joint state")
        self.reset = False
        try:
            self._spin_until(settled, self.recipe.return_timeout, "the return to the start pose")
        except RobotError as e:
            q, qdot = self.states[-1][2], self.states[-1][3]
            gap = np.linalg.norm(self.planner.forward_kinematics(q)[:3] - target[:3])
            why = f"{e} (the goal link {gap:.3f} m from it, the joints at up to {np.abs(qdot).max():.3f} rad/s)"
            if self.pub_reset.get_subscription_count() == 0:   # a robot: nobody can put it back but the planner
                raise RobotError(why) from None
            self._reset(start, why)
        self.return_s = time.monotonic() - t0
        return float(np.linalg.norm(self.states[-1][2] - start))

    def _reset(self, start: np.ndarray, why: str) -> None:
        """A simulated robot put back at its start (``fabgen ros-sim --serve``), where the planner did not bring it
        back; the trial records it (``reset``)."""
        from std_msgs.msg import Empty

        self.pub_reset.publish(Empty())
        self._spin_until(lambda: np.abs(self.states[-1][2] - start).max() <= RESET_TOLERANCE
                         and np.abs(self.states[-1][3]).max() <= SETTLED_SPEED, BRIDGE_TIMEOUT_S,
                         f"the simulated robot's reset, asked for after: {why}")
        self.reset = True

    def __call__(self, params: np.ndarray) -> Evaluation:
        from ..sim.metrics import clearance, episode_metrics, weighted_cost

        start_error = self.go_to_start()
        self.set_params(np.asarray(params, dtype=float))
        goal_input = self._goal_input()
        self.recording = True
        try:
            t0 = self.send_goal(goal_input)
            self._spin_until(lambda: self.states[-1][1] - t0 >= self.duration - 1e-9,
                             self.duration + EPISODE_SLACK_S, f"the episode's {self.duration:g} s of robot time")
        finally:
            self.recording = False
        first = next((i for i, s in enumerate(self.states) if s[1] >= t0 - 1e-9), None)
        if first is None:
            raise RobotError("the joint state the bridge planned from was not received")
        end = next(i for i, s in enumerate(self.states) if s[1] - t0 >= self.duration - 1e-9) + 1
        states, world = self.states[first:end], self.rows[first:end]
        stamps = np.array([s[1] for s in states])
        qs = np.array([s[2] for s in states])
        ee = np.array([self.planner.forward_kinematics(q)[:3] for q in qs])
        centres = self.robot.sphere_states(self.spheres, qs)[:, :, :3]
        clear = np.array([clearance(centres[i:i + 1], self.radii, rows.get("obstacles", np.zeros((0, 4)))[:, :4],
                                    rows.get("planes"), None, world={p: r for p, r in rows.items()
                                                                      if p not in ("obstacles", "planes")})[0]
                          for i, rows in enumerate(world)])
        dt = float(np.median(np.diff(stamps))) if len(stamps) > 1 else self.duration
        contact = int(np.sum(clear < 0))
        m = episode_metrics(ee, goal_input[:3], clear, dt=dt, contact_steps=contact,
                            max_penetration=float(max(0.0, -clear.min())) if len(clear) else 0.0)
        w = self.recipe.weights
        cost = weighted_cost(m.c_dist, m.c_path, m.c_clear, weights=(w.dist, w.path, w.clear))
        metrics = {k: float(getattr(m, k)) for k in EPISODE_METRICS if getattr(m, k, None) is not None}
        metrics["start_error"] = start_error
        metrics["return_s"] = self.return_s
        metrics["reset"] = float(self.reset)
        duration = len(states) * dt
        values = {"dist": m.c_dist, "path": m.c_path, "clear": m.c_clear,
                  "time": 1.0 if m.time_to_goal is None else float(m.time_to_goal) / duration}
        return Evaluation(cost=float(cost), metrics=metrics, failed=False,
                          values={k: float(values[k]) for k in OBJECTIVES}, constraints=episode_constraints([m]))

    def _goal_input(self) -> np.ndarray:
        """The scenario's goal input at its start (a goal at rest: the episodes tune reaching)."""
        return np.asarray(self.scenario.goal_vector(self.planner.goal_size), dtype=float)

    def close(self) -> None:
        """Shut the node and its ROS context down (once; the study that built this objective calls it)."""
        import rclpy

        if not self.context.ok():
            return
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.shutdown(context=self.context)

    def __del__(self) -> None:
        try:
            if self.context.ok():
                self.close()
        except Exception:   # noqa: BLE001 - at interpreter exit the ROS libraries may be gone
            pass

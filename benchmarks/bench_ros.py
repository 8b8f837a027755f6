"""Benchmark of the ROS 2 bridge (``fabgen ros``): the time from a joint state's arrival to the publication of the
velocity command that answers it, at 100 Hz and at 500 Hz.

The compiled Panda planner (the shipped spec with 10 sphere slots) runs as the bridge, a separate process
(``python -m fabgen.cli ros PLANNER --ros-args -p marker_rate:=0.0 -p command_horizon:=0.01``: no markers
output, and a fixed command horizon so that a command is a function of its joint state alone; the trigger is the
default, each joint state's arrival). This process is the robot: it publishes a goal pose (the hand's pose at the
ring scenario's start, 5 cm further along x; the rotation turns the spec's tool axis onto the hand's), the ring
scenario's 10 sphere obstacles as markers, then stamped joint states at 100 Hz and at 500 Hz (``--seconds``
each, in one stream, after a warm-up at 100 Hz), and takes the commands. Every node is on this host only
(``ROS_LOCALHOST_ONLY``, ``ROS_AUTOMATIC_DISCOVERY_RANGE``) in its own ``ROS_DOMAIN_ID`` (``--domain-id``).

**What is measured**, for each joint state from its publication here (the system clock just before the call, the
clock of the DDS timestamps on this host):

* ``round_trip``: to the callback here of the command that answers it, i.e. the DDS delivery in + the bridge's
  arrival-to-publication + the delivery out + this process's executor. The bridge plans in its joint-state
  callback, so this over-estimates the arrival-to-publication time by the delivery both ways; the targets are of
  it.
* ``publication``: to the command's publication by the bridge (its DDS sample's source timestamp) = the delivery
  in + the arrival-to-publication.
* the delivery alone, measured in the same run before the bridge starts by an echo node (this script with
  ``--echo``, a separate process like the bridge) that republishes each joint state stamped with the time its
  DDS reader received it: ``echo.delivery`` is a joint state's one-way delivery (publication here to reception
  there), ``echo.round_trip`` the round trip through a bare callback.
* ``estimate`` = ``publication`` - the echo's median delivery at the same rate: the bridge's arrival-to-publication
  (its executor's wake-up and take, its core, the command's message), an estimate since the delivery varies.

The command that answers a state is found by its content, not by its order: every state carries other joint
velocities, so every command is different, and the bridge's logic (:class:`fabgen.ros.core.BridgeCore`) run here
on the same messages' values gives the very same numbers. A late answer is then not taken for a later state's,
stops and other commands are not answers, and a state without an answer within :data:`DRAIN_S` of the last one
is *missed*.

Baseline of the same run: the planner step alone in this process (:meth:`fabgen.Planner.compute` on the start
state, the goal and the world, ``--repeats`` calls, median) and the bridge's core alone (the joint state and
:meth:`BridgeCore.plan`, median over the streamed states); ``ratio`` is each rate's round-trip median over the
step's.

Targets: at 100 Hz, median round trip <= 2 ms and 99th percentile <= 5 ms; at 500 Hz, no missed state and median
round trip <= 2 ms. Prints a table and the targets with ``(met)`` or ``(MISSED)`` and writes
``benchmarks/results/bench_ros.json`` (or ``--out``) with the machine, the settings and every figure.

    python benchmarks/bench_ros.py [--planner DIR] [--seconds 5] [--repeats 2000] [--domain-id N] [--out FILE]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import signal
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, NamedTuple

import numpy as np

import fabgen
from fabgen.codegen.build import build_planner
from fabgen.ros.core import ADD, BridgeCore, MarkerIn, matrix_quaternion, quaternion_matrix, rotation_between
from fabgen.ros.parameters import BRIDGE_PARAMETERS, check_settings
from fabgen.runtime import Planner
from fabgen.scenarios.scenario import make_scenario
from fabgen.spec import load_robot_for, load_spec
from fabgen.world import KINDS

RATES = (100.0, 500.0)
SECONDS = 5.0
REPEATS = 2000
#: seconds of 100 Hz states after the bridge's first answer and before the measured streams
WARMUP_S = 1.0
#: seconds to wait for late answers after the last state
DRAIN_S = 1.0
#: seconds for a process to appear on the topics, and for the bridge's first answer
START_TIMEOUT_S = 60.0
#: the bridge's parameters of this benchmark (the others are the defaults)
BRIDGE_PARAMS = {"marker_rate": 0.0, "command_horizon": 0.01}
#: the goal: the hand's position at the start pose, moved by this [m]
GOAL_OFFSET = (0.05, 0.0, 0.0)
#: the bridge's topics (their defaults)
TOPICS = {p.name: p.default for p in BRIDGE_PARAMETERS if p.name.endswith("_topic")}
COMMAND_TOPIC = TOPICS["command_topic"]
#: the echo node's topics
PING, PONG = "/fabgen_bench/ping", "/fabgen_bench/pong"
#: states of the warm-up, published in turn until the bridge answers one
N_WARMUP_STATES = 50
#: the largest joint velocity of the streamed states [rad/s] (they ramp up to it, one state after another)
MAX_STATE_VELOCITY = 0.3
RESULTS = Path(__file__).parent / "results" / "bench_ros.json"
#: (name, rate, figure, bound): the targets, each a figure of a rate's row (its round trip's, or ``missed``) <= a
#: bound
TARGETS = (("100 Hz median round trip <= 2 ms", 100.0, "median_ms", 2.0),
           ("100 Hz p99 round trip <= 5 ms", 100.0, "p99_ms", 5.0),
           ("500 Hz missed states == 0", 500.0, "missed", 0),
           ("500 Hz median round trip <= 2 ms", 500.0, "median_ms", 2.0))


def machine() -> dict[str, Any]:
    """What ran the benchmark."""
    model = ""
    try:
        model = next(line.split(":", 1)[1].strip() for line in Path("/proc/cpuinfo").read_text().splitlines()
                     if line.startswith("model name"))
    except (OSError, StopIteration):
        pass
    import rclpy

    return {"cpus": os.cpu_count(), "cpu_model": model, "platform": platform.platform(),
            "python": platform.python_version(), "load_average": [round(x, 2) for x in os.getloadavg()],
            "rmw": rclpy.get_rmw_implementation_identifier()}


def ros_env(domain_id: int) -> dict[str, str]:
    """The environment of this process's and its children's ROS nodes: this host only, its own domain, and the
    children's fabgen this process's."""
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain_id), ROS_LOCALHOST_ONLY="1",
               ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    root = str(Path(fabgen.__file__).resolve().parents[1])
    env["PYTHONPATH"] = os.pathsep.join([root, *filter(None, [os.environ.get("PYTHONPATH")])])
    return env


# ---- the processes ------------------------------------------------------------------------------------------
def echo_main() -> None:
    """The echo node (``--echo``): each joint state on :data:`PING` republished on :data:`PONG`, until SIGTERM."""
    import rclpy
    from rclpy.executors import ExternalShutdownException
    from sensor_msgs.msg import JointState

    rclpy.init()
    node = rclpy.create_node("fabgen_bench_echo")
    pub = node.create_publisher(JointState, PONG, 100)

    def echo(msg: JointState, info) -> None:   # the stamp: when this node's reader received the ping
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(info["received_timestamp"], 1_000_000_000)
        pub.publish(msg)

    node.create_subscription(JointState, PING, echo, 100)
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


class Child:
    """A child process (its output in a log file), ended on :meth:`stop`: SIGTERM, then SIGKILL after 5 s."""

    def __init__(self, argv: list[str], env: dict[str, str], log: Path) -> None:
        self.log = log
        self._file = log.open("w")
        self.proc = subprocess.Popen(argv, env=env, stdout=self._file, stderr=subprocess.STDOUT)

    def tail(self, lines: int = 20) -> str:
        self._file.flush()
        return "\n".join(self.log.read_text(errors="replace").splitlines()[-lines:])

    def check(self, what: str) -> None:
        if self.proc.poll() is not None:
            raise RuntimeError(f"{what} exited with status {self.proc.returncode}:\n{self.tail()}")

    def stop(self) -> None:
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
            try:
                self.proc.wait(timeout=5.0)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        self._file.close()


# ---- the scene --------------------------------------------------------------------------------------------
@dataclass
class Scene:
    """The planner's inputs of the benchmark: the start pose, the goal pose, the obstacles as markers."""

    planner: Planner
    q0: np.ndarray
    goal_position: np.ndarray
    goal_quaternion: tuple[float, float, float, float]
    markers: list[tuple[int, int, np.ndarray, tuple[float, float, float, float], np.ndarray]]  # id, type, p, o, s
    velocities: list[np.ndarray]   # of each streamed state: the warm-up's, then each rate's

    @property
    def joints(self) -> list[str]:
        return [j["name"] for j in self.planner.manifest["joints"]]


def make_scene(planner: Planner, n_states: int) -> Scene:
    """The benchmark's scene with the joint velocities of ``n_states`` states (:func:`state_velocity`)."""
    spec = load_spec(planner.path / "spec.yaml")
    sc = make_scenario("ring", load_robot_for(spec), 0, spec=spec)
    q0 = np.array(sc.start, dtype=float)
    fk = planner.forward_kinematics(q0)
    quaternion = (0.0, 0.0, 0.0, 1.0)
    if planner.goal_size == 6:
        quaternion = matrix_quaternion(rotation_between(planner.manifest["goal"]["orientation"]["axis"], fk[3:]))
    sphere = next(k for k in KINDS if k.port == "obstacles")
    markers = []
    for i, row in enumerate(sc.obstacle_array()[:planner.slots("obstacles")]):
        marker_type, position, rotation, scale = sphere.marker(row)
        markers.append((i, int(marker_type), np.asarray(position, dtype=float), matrix_quaternion(rotation),
                        np.asarray(scale, dtype=float)))
    velocities = [state_velocity(i, n_states, planner.n_velocity) for i in range(n_states)]
    return Scene(planner, q0, fk[:3] + np.array(GOAL_OFFSET), quaternion, markers, velocities)


def stream_sizes(seconds: float) -> list[int]:
    """The number of states of each rate's stream."""
    return [max(1, int(round(seconds * r))) for r in RATES]


def state_velocity(i: int, n: int, dof: int) -> np.ndarray:
    """The joint velocities of state ``i`` of ``n``: a ramp to :data:`MAX_STATE_VELOCITY`, signs alternating by
    joint (every state different, so every command)."""
    return MAX_STATE_VELOCITY * (i + 1) / n * np.array([(-1.0) ** j for j in range(dof)])


def scene_core(scene: Scene, settings: dict[str, Any]) -> tuple[BridgeCore, float]:
    """The bridge's core given the scene's markers and goal as the node reads them from the messages, and the
    time [s] it was given them at."""
    core = BridgeCore(scene.planner, settings)
    now = time.time()
    core.markers([MarkerIn("sphere", i, ADD, t, p, quaternion_matrix(*o), s, "world", now, 0.0)
                  for i, t, p, o, s in scene.markers], now)
    core.set_goal(scene.goal_position, quaternion_matrix(*scene.goal_quaternion), now)
    return core, now


def predicted_commands(scene: Scene, settings: dict[str, Any], velocities: list[np.ndarray]
                       ) -> tuple[list[tuple[float, ...]], list[float]]:
    """The command the bridge publishes for each state (its core on the same messages' values) and the time of
    each core call (state and plan) [s]."""
    core, now = scene_core(scene, settings)
    out, times = [], []
    for u in velocities:
        t0 = time.perf_counter()
        core.joint_state(scene.joints, scene.q0, u, now, now)
        plan = core.plan(now)
        times.append(time.perf_counter() - t0)
        if plan.stop is not None:
            raise RuntimeError(f"the bridge's core stops on the benchmark's state: {plan.stop}")
        out.append(tuple(float(v) for v in core.arm_command(plan)))
    if len(set(out)) != len(out):
        raise RuntimeError("two streamed states give the same command: they could not be told apart")
    return out, times


def step_times(scene: Scene, settings: dict[str, Any], repeats: int) -> list[float]:
    """The planner step alone on the start state (the middle stream's velocity), the goal and the world [s]."""
    core, now = scene_core(scene, settings)
    world = core.world_rows(now)
    u = scene.velocities[len(scene.velocities) // 2]
    out = np.empty(scene.planner.n_velocity)
    for _ in range(min(100, repeats)):   # warm-up
        scene.planner.compute(scene.q0, u, core.goal, out=out, **world)
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        scene.planner.compute(scene.q0, u, core.goal, out=out, **world)
        times.append(time.perf_counter() - t0)
    return times


# ---- the streams ------------------------------------------------------------------------------------------
class Arrival(NamedTuple):
    """A message received here: when this process's callback ran, when the sender published it and when this
    process's DDS reader received it (the DDS sample's source and reception timestamps) [ns of the system clock],
    and the message's content (a command's values, an echo's tag)."""

    callback: int
    source: int
    received: int
    content: Any
    echo_received: int = 0   # an echo: when the echo node's reader received the ping [ns]


class Robot:
    """This process's node: the goal, the world and the joint states out, the commands (and the echoes) in; every
    arrival recorded with its times."""

    def __init__(self, scene: Scene) -> None:
        import rclpy
        from geometry_msgs.msg import PoseStamped
        from rclpy.executors import SingleThreadedExecutor
        from sensor_msgs.msg import JointState
        from std_msgs.msg import Float64MultiArray
        from visualization_msgs.msg import Marker, MarkerArray

        self.JointState = JointState
        self.node = rclpy.create_node("fabgen_bench_robot")
        self.executor = SingleThreadedExecutor()
        self.executor.add_node(self.node)
        self.scene = scene
        self.pub_goal = self.node.create_publisher(PoseStamped, TOPICS["goal_pose_topic"], 10)
        self.pub_world = self.node.create_publisher(MarkerArray, TOPICS["obstacles_topic"], 10)
        self.pub_joints = self.node.create_publisher(JointState, TOPICS["joint_state_topic"], 10)
        self.pub_ping = self.node.create_publisher(JointState, PING, 100)
        self.commands: list[Arrival] = []
        self.pongs: list[Arrival] = []

        def on_command(msg, info) -> None:
            self.commands.append(Arrival(time.time_ns(), info["source_timestamp"], info["received_timestamp"],
                                         tuple(msg.data)))

        def on_pong(msg, info) -> None:
            s = msg.header.stamp
            self.pongs.append(Arrival(time.time_ns(), info["source_timestamp"], info["received_timestamp"],
                                      msg.header.frame_id, s.sec * 1_000_000_000 + s.nanosec))

        self.node.create_subscription(Float64MultiArray, COMMAND_TOPIC, on_command, 1000)
        self.node.create_subscription(JointState, PONG, on_pong, 1000)
        stamp = self.node.get_clock().now().to_msg()
        self.goal = PoseStamped()
        self.goal.header.frame_id, self.goal.header.stamp = "world", stamp
        p, o = self.goal.pose.position, self.goal.pose.orientation
        p.x, p.y, p.z = (float(v) for v in scene.goal_position)
        o.x, o.y, o.z, o.w = scene.goal_quaternion
        self.world = MarkerArray()
        for i, marker_type, position, quaternion, scale in scene.markers:
            m = Marker(ns="sphere", id=i, type=marker_type, action=Marker.ADD)
            m.header.frame_id, m.header.stamp = "world", stamp
            m.pose.position.x, m.pose.position.y, m.pose.position.z = (float(v) for v in position)
            m.pose.orientation.x, m.pose.orientation.y, m.pose.orientation.z, m.pose.orientation.w = quaternion
            m.scale.x, m.scale.y, m.scale.z = (float(v) for v in scale)
            m.color.a = 1.0
            self.world.markers.append(m)

    def joint_state(self, u: np.ndarray, tag: str = ""):
        msg = self.JointState(name=self.scene.joints, position=[float(v) for v in self.scene.q0],
                              velocity=[float(v) for v in u])
        msg.header.frame_id = tag
        return msg

    def spin_for(self, seconds: float) -> None:
        end = time.perf_counter() + seconds
        while (left := end - time.perf_counter()) > 0:
            self.executor.spin_once(timeout_sec=left)

    def wait_for(self, what: str, ready: Callable[[], bool], child: Child, timeout: float = START_TIMEOUT_S) -> None:
        deadline = time.perf_counter() + timeout
        while not ready():
            child.check(what)
            if time.perf_counter() > deadline:
                raise RuntimeError(f"{what}: not ready after {timeout:g} s:\n{child.tail()}")
            self.executor.spin_once(timeout_sec=0.05)

    def stream(self, publisher, messages: list, rate: float, until: Callable[[], bool] | None = None) -> np.ndarray:
        """Publish ``messages`` at ``rate`` on the schedule ``t0 + i / rate`` (a late one goes at once, the
        schedule kept), each stamped with its time; ``until``: cycle through them until it holds. Returns each
        message's time of publication (just before the call) [ns of the system clock]."""
        period, clock = 1e9 / rate, self.node.get_clock()
        times: list[int] = []
        t0 = time.time_ns()
        i = 0
        while (i < len(messages)) if until is None else not until():
            due = t0 + i * period
            while (left := due - time.time_ns()) > 0:
                self.executor.spin_once(timeout_sec=1e-9 * left)
            msg = messages[i % len(messages)]
            msg.header.stamp = clock.now().to_msg()
            times.append(time.time_ns())
            publisher.publish(msg)
            i += 1
        return np.array(times, dtype=np.int64)


def figures(latencies_ns: np.ndarray) -> dict[str, float]:
    """Median, 99th percentile and worst [ms] of latencies [ns] (NaN: none)."""
    lat = latencies_ns[np.isfinite(latencies_ns)] * 1e-6
    if not len(lat):
        return {"median_ms": float("nan"), "p99_ms": float("nan"), "worst_ms": float("nan")}
    return {"median_ms": float(np.median(lat)), "p99_ms": float(np.percentile(lat, 99)), "worst_ms": float(lat.max())}


def schedule(times_ns: np.ndarray, rate: float) -> dict[str, float]:
    """How well this process kept the rate: the rate achieved and the latest publication after its due time."""
    t = (times_ns - times_ns[0]) * 1e-9
    return {"sent_hz": float((len(t) - 1) / t[-1]) if len(t) > 1 else float("nan"),
            "latest_ms": float(1e3 * (t - np.arange(len(t)) / rate).max())}


def answers(sent_ns: np.ndarray, keys: list, arrivals: list[Arrival]) -> dict[str, np.ndarray]:
    """Per message sent (its key: a command's content, an echo's tag), the times [ns] from its publication to its
    answer's callback here (``round_trip``), publication by the answering node (``publication``) and, for an echo,
    reception by the echo node (``delivery``); NaN for a message without an answer."""
    first: dict[Any, Arrival] = {}
    for a in arrivals:
        first.setdefault(a.content, a)
    out = {name: np.full(len(keys), np.nan) for name in ("round_trip", "publication", "delivery")}
    for i, (key, t) in enumerate(zip(keys, sent_ns)):
        a = first.get(key)
        if a is not None:
            out["round_trip"][i] = a.callback - t
            out["publication"][i] = a.source - t
            out["delivery"][i] = a.echo_received - t if a.echo_received else np.nan
    return out


def measure_echo(robot: Robot, echo: Child, seconds: float) -> list[dict[str, Any]]:
    """The echo node's figures at each rate (one stream after a warm-up)."""
    robot.wait_for("the echo node", lambda: robot.pub_ping.get_subscription_count() > 0 and
                   robot.node.count_publishers(PONG) > 0, echo)
    warm = [robot.joint_state(robot.scene.velocities[0], "warm-up")]
    robot.stream(robot.pub_ping, warm, 100.0, until=lambda: bool(robot.pongs))
    warm_end = time.perf_counter() + WARMUP_S
    robot.stream(robot.pub_ping, warm, 100.0, until=lambda: time.perf_counter() > warm_end)
    tags = [[f"{r:g}/{k}" for k in range(m)] for r, m in zip(RATES, stream_sizes(seconds))]
    msgs = [[robot.joint_state(robot.scene.velocities[k], tag) for k, tag in enumerate(ts)] for ts in tags]
    robot.pongs.clear()
    sent = [robot.stream(robot.pub_ping, ms, r) for r, ms in zip(RATES, msgs)]
    robot.spin_for(DRAIN_S)
    rows = []
    for r, ts, t in zip(RATES, tags, sent):
        a = answers(t, ts, robot.pongs)
        answered = int(np.isfinite(a["round_trip"]).sum())
        rows.append({"rate_hz": r, "states": len(ts), "answered": answered, "missed": len(ts) - answered,
                     "round_trip": figures(a["round_trip"]), "publication": figures(a["publication"]),
                     "delivery": figures(a["delivery"]), **schedule(t, r)})
    return rows


def measure_bridge(robot: Robot, bridge: Child, settings: dict[str, Any], seconds: float
                   ) -> tuple[list[dict[str, Any]], list[float], dict[float, np.ndarray], int]:
    """The bridge's figures at each rate, its core's time per state in this process [s], each rate's times to
    publication [ns] (:func:`answers`) and the number of commands received that answer no measured state (stops,
    late answers of the warm-up)."""
    scene = robot.scene
    expected, core_times = predicted_commands(scene, settings, scene.velocities)
    known = set(expected)
    msgs = [robot.joint_state(u) for u in scene.velocities]
    robot.wait_for("the bridge", lambda: robot.pub_joints.get_subscription_count() > 0 and
                   robot.node.count_publishers(COMMAND_TOPIC) > 0 and
                   robot.pub_goal.get_subscription_count() > 0 and robot.pub_world.get_subscription_count() > 0,
                   bridge)
    deadline = time.perf_counter() + START_TIMEOUT_S
    last_world = [-1.0]

    def bridge_answers() -> bool:   # a warm-up state answered as predicted; until then the goal and world again
        if any(a.content in known for a in robot.commands):
            return True
        bridge.check("the bridge")
        if time.perf_counter() > deadline:
            seen = robot.commands[-1].content if robot.commands else "none"
            raise RuntimeError(f"the bridge did not answer as its core predicts within {START_TIMEOUT_S:g} s (last "
                               f"command {seen}):\n{bridge.tail()}")
        if time.perf_counter() - last_world[0] > 0.2:
            robot.pub_goal.publish(robot.goal)
            robot.pub_world.publish(robot.world)
            last_world[0] = time.perf_counter()
        return False

    warm = msgs[:N_WARMUP_STATES]
    robot.stream(robot.pub_joints, warm, 100.0, until=bridge_answers)
    warm_end = time.perf_counter() + WARMUP_S
    robot.stream(robot.pub_joints, warm, 100.0, until=lambda: time.perf_counter() > warm_end)
    robot.commands.clear()
    parts, start = [], N_WARMUP_STATES
    for m in stream_sizes(seconds):
        parts.append(range(start, start + m))
        start += m
    # one stream: the 100 Hz states, then at once the 500 Hz ones
    sent = [robot.stream(robot.pub_joints, [msgs[i] for i in part], r) for r, part in zip(RATES, parts)]
    robot.spin_for(DRAIN_S)
    unmatched = sum(a.content not in known for a in robot.commands)
    rows, publication = [], {}
    for r, part, t in zip(RATES, parts, sent):
        a = answers(t, [expected[i] for i in part], robot.commands)
        answered = int(np.isfinite(a["round_trip"]).sum())
        publication[r] = a["publication"]
        rows.append({"rate_hz": r, "states": len(part), "answered": answered, "missed": len(part) - answered,
                     "round_trip": figures(a["round_trip"]), "publication": figures(a["publication"]),
                     **schedule(t, r)})
    return rows, core_times, publication, unmatched


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--planner", default=None, help="a Panda planner folder [built: the shipped spec, 10 sphere "
                                                    "slots, into a temporary folder]")
    ap.add_argument("--seconds", type=float, default=SECONDS, help=f"seconds of states at each rate [{SECONDS:g}]")
    ap.add_argument("--repeats", type=int, default=REPEATS, help=f"timed planner steps of the baseline [{REPEATS}]")
    ap.add_argument("--domain-id", type=int, default=1 + os.getpid() % 100,
                    help="the ROS_DOMAIN_ID of the benchmark's nodes [1 + pid mod 100]")
    ap.add_argument("--out", default=str(RESULTS), help="the JSON file to write [benchmarks/results/bench_ros.json]")
    ap.add_argument("--echo", action="store_true", help="run the echo node only (the benchmark starts it itself)")
    args = ap.parse_args()
    if args.echo:
        echo_main()
        return
    if args.seconds <= 0 or args.repeats < 1 or not 0 <= args.domain_id <= 101:
        ap.error("--seconds must be > 0, --repeats >= 1 and --domain-id within 0..101")
    env = ros_env(args.domain_id)
    os.environ.update({k: env[k] for k in ("ROS_DOMAIN_ID", "ROS_LOCALHOST_ONLY", "ROS_AUTOMATIC_DISCOVERY_RANGE")})
    import rclpy

    info = machine()   # its load before the run
    settings = check_settings(BRIDGE_PARAMS)
    ros_args = [a for k, v in BRIDGE_PARAMS.items() for a in ("-p", f"{k}:={v!r}")]
    with tempfile.TemporaryDirectory() as tmp:
        planner_dir = args.planner or str(build_planner("panda", out_dir=Path(tmp) / "panda", max_obstacles=10).dir)
        planner = Planner(planner_dir)
        scene = make_scene(planner, N_WARMUP_STATES + sum(stream_sizes(args.seconds)))
        step = np.array(step_times(scene, settings, args.repeats))
        rclpy.init()
        children: list[Child] = []
        try:
            robot = Robot(scene)
            echo = Child([sys.executable, str(Path(__file__).resolve()), "--echo"], env, Path(tmp) / "echo.log")
            children.append(echo)
            echo_rows = measure_echo(robot, echo, args.seconds)
            echo.stop()
            bridge = Child([sys.executable, "-m", "fabgen.cli", "ros", planner_dir, "--ros-args", *ros_args], env,
                           Path(tmp) / "bridge.log")
            children.append(bridge)
            rows, core_times, publication, others = measure_bridge(robot, bridge, settings, args.seconds)
            bridge.check("the bridge")
            robot.node.destroy_node()
        finally:
            for child in children:
                child.stop()
            rclpy.try_shutdown()
    step_us = float(np.median(step) * 1e6)
    core_us = float(np.median(core_times) * 1e6)
    for row, e in zip(rows, echo_rows):
        row["echo"] = e
        row["estimate"] = figures(publication[row["rate_hz"]] - 1e6 * e["delivery"]["median_ms"])
        row["ratio_to_step"] = row["round_trip"]["median_ms"] * 1e3 / step_us
    print(f"{'':>25} {'round trip [ms]':^26} {'to publication':^17} {'echo [ms]':^17} {'estimate [ms]':^26}")
    print(f"{'rate [Hz]':>9} {'states':>6} {'missed':>6} {'median':>8} {'p99':>8} {'worst':>8} {'median':>8} "
          f"{'p99':>8} {'delivery':>8} {'round':>8} {'median':>8} {'p99':>8} {'worst':>8} {'ratio':>6} "
          f"{'sent [Hz]':>9}")
    for r in rows:
        e, t, p, x = r["echo"], r["round_trip"], r["publication"], r["estimate"]
        print(f"{r['rate_hz']:>9g} {r['states']:>6} {r['missed']:>6} {t['median_ms']:>8.3f} {t['p99_ms']:>8.3f} "
              f"{t['worst_ms']:>8.3f} {p['median_ms']:>8.3f} {p['p99_ms']:>8.3f} {e['delivery']['median_ms']:>8.3f} "
              f"{e['round_trip']['median_ms']:>8.3f} {x['median_ms']:>8.3f} {x['p99_ms']:>8.3f} {x['worst_ms']:>8.3f} "
              f"{r['ratio_to_step']:>6.1f} {r['sent_hz']:>9.1f}")
    print(f"round trip: a state's publication here to its command's callback here; to publication: to the command's "
          f"publication (its DDS source timestamp); echo: a joint state's one-way delivery (to the echo node's DDS "
          f"reception) and round trip through a bare echo node (median); estimate: to publication - the echo's "
          f"delivery, the bridge's arrival-to-publication; ratio: round-trip median / planner step ({step_us:.1f} us, "
          f"median of {args.repeats}; the bridge's core {core_us:.1f} us per state, in this process)")
    by_rate = {r["rate_hz"]: r for r in rows}
    targets = {}
    for name, rate, key, bound in TARGETS:
        value = by_rate[rate][key] if key == "missed" else by_rate[rate]["round_trip"][key]
        met = bool(value <= bound)
        targets[name] = {"rate_hz": rate, "figure": key, "value": value, "target": bound, "met": met}
        print(f"target {name}: {value if key == 'missed' else f'{value:.3f} ms'} ({'met' if met else 'MISSED'})")
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps({
        "benchmark": "ros", "machine": info,
        "settings": {"planner": {"dir": args.planner, "name": planner.name, "dof": planner.dof,
                                 "sphere_slots": planner.slots("obstacles")}, "seconds": args.seconds,
                     "rates_hz": list(RATES), "warmup_s": WARMUP_S, "repeats": args.repeats,
                     "domain_id": args.domain_id, "bridge_parameters": BRIDGE_PARAMS, "obstacles": len(scene.markers),
                     "goal_offset_m": list(GOAL_OFFSET), "max_state_velocity": MAX_STATE_VELOCITY},
        "baseline": {"step_us": step_us, "step_p99_us": float(np.percentile(step, 99) * 1e6), "core_plan_us": core_us},
        "rows": rows, "other_commands": others, "targets": targets}, indent=2) + "\n")
    print(f"wrote {out}")


if __name__ == "__main__":
    main()

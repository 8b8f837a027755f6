"""Scenarios: start pose, goal, sphere obstacles, optional table and duration of one episode.

The paper's two experiments, as the public tuning harness (optuna_fabrics) builds them, randomized by a seed
(``numpy.random.default_rng(seed)``; the same seed gives the same scenario):

* ``ring`` (reaching-in-ring): goal position uniform in the robot's ring box (the Panda's:
  [0.5, 0.7] x [-0.2, 0.2] x [0.6, 0.7] in the base frame); ring normal ``n = Rz(yaw) Ry(pitch) e_x`` with
  yaw and pitch uniform in [-0.1, 0.1] rad; 10 spheres of radius 0.08 at ``goal + 0.27 (cos t_i u + sin t_i v)``,
  ``t_i = 2 pi i / 10``, with ``u = n x e_z / |n x e_z|`` and ``v = n x u`` spanning the ring plane. The
  desired tool axis is ``n``: the end effector points along the approach direction, through the ring.
* ``table`` (reaching-on-table): goal ``(x, y, 0.07)`` with x, y uniform in the robot's table box (the
  Panda's: [0.4, 0.8] x [-0.5, 0.5]); 10 spheres with centres uniform in [0.2, 1.0] x [-0.7, 0.7] x [0, 0.2]
  and radii uniform in [0.05, 0.15], a centre within 0.15 m (in xy) of the goal is drawn again. The desired
  tool axis points down (-z). The reference gives no table geometry; ours is a static box whose top lies at
  ``TABLE_TOP`` = -0.1 m, 0.1 m below the robot's base (a base on a riser): with the hand's origin at the
  goal height 0.07 m and the tool pointing down, the Panda's closed fingertips reach down to -0.043 m, so a
  table at the base height 0 would make every goal unreachable without contact, and one at -0.06 m was
  still touched by the fingertips while the hand settles.

Start poses and goal boxes are per robot (:data:`ROBOT_SETUPS`): the Panda's are the paper's; the UR5 and
xArm7 (shorter reach) get boxes that keep every goal reachable with the tool axis along the approach
direction, and a start pose that, like the Panda's, holds the tool above and behind the goal region,
pointing forward. Other robots start at their mid-range pose with the Panda's boxes.

Users' scenarios are YAML files (:func:`load_scenario_file`)::

    name: shelf                         # [file stem]
    duration: 30.0                      # episode length [s], > 0 and at most MAX_DURATION (3600) [30]
    start: [0, -1, 0, -1.501, 0, 1.8675, 0]   # joint positions, planner order; or {robot: [...], ...};
                                        # [the robot's default start pose]
    goal:
      position: [0.6, 0.0, 0.65]        # [m], robot base frame
      direction: [1, 0, 0]              # desired tool axis (needed by planners with an orientation goal)
    obstacles:                          # spheres [none]
      - {position: [0.6, 0.27, 0.65], radius: 0.08}
    table: {top: -0.1, center: [0.4, 0.0], size: [1.6, 1.6, 0.05]}   # optional, see scene.Table
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from .. import validation
from ..layout import OBSTACLE_STRIDE
from ..robot import Robot
from .scene import Table

Vec3 = tuple[float, float, float]

#: ring of the reaching-in-ring scenario
RING_RADIUS = 0.27
RING_SPHERES = 10
RING_SPHERE_RADIUS = 0.08
RING_TILT = 0.1
#: reaching-on-table scenario
TABLE_GOAL_Z = 0.07
TABLE_SPHERES = 10
TABLE_OBSTACLE_LOW = (0.2, -0.7, 0.0)
TABLE_OBSTACLE_HIGH = (1.0, 0.7, 0.2)
TABLE_RADIUS_RANGE = (0.05, 0.15)
TABLE_GOAL_EXCLUSION = 0.15
TABLE_TOP = -0.1
#: episode length of the paper's experiments [s]
DEFAULT_DURATION = 30.0
#: the longest episode [s]: one hour, 72 000 control steps (the trajectory buffers are allocated up front)
MAX_DURATION = 3600.0
#: centre and radius of an unused obstacle slot of the planner input (radius <= 0 disables it; the centre is
#: far away so that no leaf formula meets a zero distance)
UNUSED_SLOT = (0.0, 0.0, -1000.0, 0.0)


class ScenarioError(ValueError):
    """An invalid scenario or scenario file; the message names the field."""


def check_duration(value: Any) -> float:
    """``value`` as an episode length [s]: a finite number in ``(0, MAX_DURATION]``."""
    is_number = isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, (bool, np.bool_))
    if not (is_number and 0.0 < float(value) <= MAX_DURATION):   # NaN fails the comparison too
        raise ScenarioError(f"duration: must be > 0 and at most {MAX_DURATION:g} (the episode length in seconds), "
                            f"got {value!r}")
    return float(value)


@dataclass(frozen=True)
class RobotSetup:
    """Per-robot start pose and goal boxes of the built-in scenarios.

    Attributes:
        start: start joint positions (planner order).
        ring_goal: (low, high) corners of the ring scenario's goal box [m].
        table_goal: (low, high) of the table scenario's goal x, y [m].
    """

    start: tuple[float, ...]
    ring_goal: tuple[Vec3, Vec3]
    table_goal: tuple[tuple[float, float], tuple[float, float]]


_PANDA_RING = ((0.5, -0.2, 0.6), (0.7, 0.2, 0.7))
_PANDA_TABLE = ((0.4, -0.5), (0.8, 0.5))

ROBOT_SETUPS: dict[str, RobotSetup] = {
    "panda": RobotSetup((0.0, -1.0, 0.0, -1.501, 0.0, 1.8675, 0.0), _PANDA_RING, _PANDA_TABLE),
    # tool0 at (0.15, 0.10, 0.75), pointing +x, elbow up
    "ur5": RobotSetup((-0.15, -1.87, 0.77, 1.1, 1.42, 0.0), ((0.4, -0.2, 0.4), (0.6, 0.2, 0.5)),
                      ((0.35, -0.35), (0.6, 0.35))),
    # link_eef at (0.05, 0.0, 0.80), pointing +x
    "xarm7": RobotSetup((0.0, -1.15, 0.0, 1.17, 0.0, 0.75, 0.0), ((0.35, -0.2, 0.4), (0.55, 0.2, 0.5)),
                        ((0.3, -0.3), (0.55, 0.3))),
}


@dataclass(frozen=True)
class Scenario:
    """One episode's world, for one robot.

    Attributes:
        name: ``ring``, ``table`` or a file's name.
        start: start joint positions (planner order); the robot starts at rest.
        goal: goal position [m] in the robot base frame.
        direction: desired unit tool axis, or ``None``.
        obstacles: sphere obstacles ``(x, y, z, radius)``.
        table: the table, or ``None``.
        duration: episode length [s].
        seed: the seed of a generated scenario, else ``None``.
    """

    name: str
    start: tuple[float, ...]
    goal: Vec3
    direction: Vec3 | None = None
    obstacles: tuple[tuple[float, float, float, float], ...] = ()
    table: Table | None = None
    duration: float = DEFAULT_DURATION
    seed: int | None = None

    def __post_init__(self) -> None:
        # every scenario (built in, from a file, or a copy with another duration) has a valid length
        object.__setattr__(self, "duration", check_duration(self.duration))

    def goal_vector(self, goal_size: int) -> np.ndarray:
        """The planner's goal input: position (3), or position and desired tool axis (6)."""
        if goal_size == 3:
            return np.array(self.goal, dtype=float)
        if goal_size == 6:
            if self.direction is None:
                raise ScenarioError(f"scenario {self.name}: the planner has an orientation goal; give the "
                                    "desired tool axis as goal.direction")
            return np.array(self.goal + self.direction, dtype=float)
        raise ScenarioError(f"unsupported goal size {goal_size} (3 or 6)")

    def obstacle_array(self) -> np.ndarray:
        """Obstacles as an (n, 4) array of centres and radii."""
        return np.array(self.obstacles, dtype=float).reshape(-1, OBSTACLE_STRIDE)

    def obstacle_vector(self, max_obstacles: int) -> np.ndarray:
        """The planner's flat obstacle input (``4 * max_obstacles``), unused slots disabled.

        A planner without obstacle slots (its spec turns the obstacle leaves off) gets an empty input: the
        obstacles are then only in the simulation.
        """
        if max_obstacles == 0:
            return np.zeros(0)
        if len(self.obstacles) > max_obstacles:
            raise ScenarioError(f"scenario {self.name} has {len(self.obstacles)} obstacles, the planner "
                                f"{max_obstacles} slots; rebuild it with max_obstacles >= {len(self.obstacles)}")
        slots = np.tile(np.array(UNUSED_SLOT), (max_obstacles, 1))
        slots[:len(self.obstacles)] = self.obstacle_array()
        return slots.reshape(-1)

    def to_dict(self) -> dict[str, Any]:
        """The YAML form (see the module docstring)."""
        goal: dict[str, Any] = {"position": list(self.goal)}
        if self.direction is not None:
            goal["direction"] = list(self.direction)
        d: dict[str, Any] = {"name": self.name, "duration": self.duration, "start": list(self.start), "goal": goal,
                             "obstacles": [{"position": list(o[:3]), "radius": o[3]} for o in self.obstacles]}
        if self.table is not None:
            d["table"] = self.table.to_dict()
        if self.seed is not None:
            d["seed"] = self.seed
        return d


def robot_setup(robot: Robot) -> RobotSetup:
    """The robot's entry of :data:`ROBOT_SETUPS`, or its mid-range pose with the Panda's boxes."""
    setup = ROBOT_SETUPS.get(robot.name)
    if setup is None or len(setup.start) != robot.dof:
        return RobotSetup(tuple(float(v) for v in robot.neutral()), _PANDA_RING, _PANDA_TABLE)
    return setup


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v)


def _floats(v) -> tuple[float, ...]:
    return tuple(float(x) for x in v)


def ring_scenario(robot: Robot, seed: int, duration: float = DEFAULT_DURATION) -> Scenario:
    """reaching-in-ring (see the module docstring), deterministic for ``seed``."""
    rng = np.random.default_rng(seed)
    setup = robot_setup(robot)
    goal = rng.uniform(setup.ring_goal[0], setup.ring_goal[1])
    yaw, pitch = rng.uniform(-RING_TILT, RING_TILT, size=2)
    cy, sy, cp, sp = np.cos(yaw), np.sin(yaw), np.cos(pitch), np.sin(pitch)
    normal = np.array([cy * cp, sy * cp, -sp])  # Rz(yaw) Ry(pitch) e_x
    u = _unit(np.cross(normal, [0.0, 0.0, 1.0]))
    v = np.cross(normal, u)
    angles = 2 * np.pi * np.arange(RING_SPHERES) / RING_SPHERES
    centres = goal + RING_RADIUS * (np.cos(angles)[:, None] * u + np.sin(angles)[:, None] * v)
    obstacles = tuple(_floats(c) + (RING_SPHERE_RADIUS,) for c in centres)
    return Scenario("ring", setup.start, _floats(goal), _floats(normal), obstacles, None, duration, seed)


def table_scenario(robot: Robot, seed: int, duration: float = DEFAULT_DURATION) -> Scenario:
    """reaching-on-table (see the module docstring), deterministic for ``seed``."""
    rng = np.random.default_rng(seed)
    setup = robot_setup(robot)
    xy = rng.uniform(setup.table_goal[0], setup.table_goal[1])
    goal = (float(xy[0]), float(xy[1]), TABLE_GOAL_Z)
    obstacles = []
    while len(obstacles) < TABLE_SPHERES:
        c = rng.uniform(TABLE_OBSTACLE_LOW, TABLE_OBSTACLE_HIGH)
        r = rng.uniform(*TABLE_RADIUS_RANGE)
        if np.hypot(c[0] - goal[0], c[1] - goal[1]) >= TABLE_GOAL_EXCLUSION:
            obstacles.append(_floats(c) + (float(r),))
    return Scenario("table", setup.start, goal, (0.0, 0.0, -1.0), tuple(obstacles), Table(top=TABLE_TOP),
                    duration, seed)


BUILTIN = {"ring": ring_scenario, "table": table_scenario}


def _vec(v: Any, path: str, n: int = 3) -> tuple[float, ...]:
    return validation.vector(v, path, n, error=ScenarioError)


def _number(v: Any, path: str) -> float:
    return validation.number(v, path, error=ScenarioError)


def _keys(d: Any, path: str, allowed: set[str], required: set[str] = frozenset()) -> dict:
    return validation.mapping(d, path, allowed, required, error=ScenarioError)


def scenario_from_dict(d: Any, robot: Robot, default_name: str = "custom") -> Scenario:
    """Parse and validate the YAML form of a scenario for ``robot``."""
    d = _keys(d, "scenario", {"name", "duration", "start", "goal", "obstacles", "table", "seed"}, {"goal"})
    start = d.get("start")
    if isinstance(start, dict):
        if robot.name not in start:
            raise ScenarioError(f"start: no start pose for robot {robot.name!r} (given for {', '.join(start)})")
        start_path, start = f"start.{robot.name}", start[robot.name]
    else:
        start_path = "start"
    start = robot_setup(robot).start if start is None else _vec(start, start_path, robot.dof)
    q = np.array(start)
    if np.any(q < robot.q_min - 1e-9) or np.any(q > robot.q_max + 1e-9):
        raise ScenarioError(f"{start_path}: {list(start)} is outside the joint limits [{robot.q_min.tolist()}, "
                            f"{robot.q_max.tolist()}]")
    g = _keys(d["goal"], "goal", {"position", "direction"}, {"position"})
    direction = None
    if g.get("direction") is not None:
        dvec = np.array(_vec(g["direction"], "goal.direction"))
        if np.linalg.norm(dvec) < 1e-9:
            raise ScenarioError("goal.direction: must be a non-zero vector")
        direction = _floats(_unit(dvec))
    obstacles = []
    raw = d.get("obstacles") or []
    if not isinstance(raw, list):
        raise ScenarioError(f"obstacles: expected a list, got {raw!r}")
    for i, o in enumerate(raw):
        o = _keys(o, f"obstacles[{i}]", {"position", "radius"}, {"position", "radius"})
        r = _number(o["radius"], f"obstacles[{i}].radius")
        if r <= 0:
            raise ScenarioError(f"obstacles[{i}].radius: must be > 0, got {r}")
        obstacles.append(_vec(o["position"], f"obstacles[{i}].position") + (r,))
    table = None
    if d.get("table") is not None:
        t = _keys(d["table"], "table", {"top", "center", "size"})
        table = Table(top=_number(t.get("top", 0.0), "table.top"),
                      center=_vec(t.get("center", Table.center), "table.center", 2),
                      size=_vec(t.get("size", Table.size), "table.size"))
        if min(table.size) <= 0:
            raise ScenarioError(f"table.size: every extent must be > 0, got {list(table.size)}")
    duration = check_duration(d.get("duration", DEFAULT_DURATION))
    seed = d.get("seed")
    return Scenario(str(d.get("name", default_name)), start, _vec(g["position"], "goal.position"), direction,
                    tuple(obstacles), table, duration, None if seed is None else int(seed))


def load_scenario_file(path: str | Path, robot: Robot) -> Scenario:
    """A scenario from a YAML file (format in the module docstring)."""
    p = Path(path)
    if not p.is_file():
        where = "is a folder" if p.is_dir() else "does not exist"
        raise ScenarioError(f"scenario file {str(path)!r} {where}; use ring, table or a YAML file")
    data = validation.load_yaml_file(p, "scenario file", error=ScenarioError)
    try:
        return scenario_from_dict(data, robot, default_name=p.stem)
    except ScenarioError as e:
        raise ScenarioError(f"{p}: {e}") from None


def save_scenario_file(path: str | Path, scenario: Scenario) -> None:
    """Write ``scenario`` in the YAML form that :func:`load_scenario_file` reads."""
    Path(path).write_text(yaml.safe_dump(scenario.to_dict(), sort_keys=False))


def make_scenario(name_or_file: str | Path, robot: Robot, seed: int = 0,
                  duration: float | None = None) -> Scenario:
    """``ring`` or ``table`` with ``seed``, or a YAML file; ``duration`` overrides the scenario's.

    Raises:
        ScenarioError: an unknown scenario, an invalid file, or a duration outside ``(0, MAX_DURATION]`` s.
    """
    key = str(name_or_file)
    if key in BUILTIN:
        sc = BUILTIN[key](robot, seed)
    elif key.endswith((".yaml", ".yml")) or Path(key).is_file():
        sc = load_scenario_file(key, robot)
    else:
        raise ScenarioError(f"unknown scenario {key!r}; use one of {', '.join(BUILTIN)} or a YAML file")
    if duration is not None:
        sc = replace(sc, duration=check_duration(duration))
    return sc

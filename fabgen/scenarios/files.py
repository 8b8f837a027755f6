"""Scenario files: a scenario's YAML form (:func:`scenario_from_dict`, :func:`load_scenario_file`,
:func:`save_scenario_file`).

Users' scenarios are YAML files (:func:`load_scenario_file`), parsed as plain data (no tags, no aliases)::

    name: shelf                         # [file stem]
    duration: 30.0                      # episode length [s], > 0 and at most MAX_DURATION (3600) [30]
    start: [0, -1, 0, -1.501, 0, 1.8675, 0]   # joint positions, planner order; or {robot: [...], ...};
                                        # [the robot's default start pose]
    goal:
      position: [0.6, 0.0, 0.65]        # [m], robot base frame (at t = 0 for a moving goal)
      direction: [1, 0, 0]              # desired tool axis (needed by planners with an orientation goal)
      path: {type: smooth, seed: 0, extent: [0.05, 0.15, 0.08], speed: 0.1}   # optional goal motion
    obstacles:                          # spheres [none]; position at t = 0
      - {position: [0.6, 0.27, 0.65], radius: 0.08}
      - {position: [0.4, -0.5, 0.5], radius: 0.06, motion: {type: linear, velocity: [0, 0.3, 0]}}
    planes:                             # half-spaces n . p >= d (planner and MuJoCo plane geom) [none]
      - {normal: [0, -1, 0], offset: -0.6}
    boxes:                              # boxes (planner and MuJoCo box geom) [none]
      - {center: [0.6, 0.0, 0.3], half_extents: [0.15, 0.2, 0.01], yaw: 0.0}
    capsules:                           # capsules at rest (planner and MuJoCo capsule geom) [none]; every
      - {from: [0.3, -0.3, 0.9], to: [0.3, 0.3, 0.9], radius: 0.04}   # world kind has its list (fabgen.world)
    props:                              # convex objects of the simulation (fabgen.mesh: cone, prism, rock) [none];
      - {shape: cone, size: [0.1, 0.25, 8], position: [0.5, 0.2, 0.0], yaw: 0.3}   # the planner gets their
                                        # covering boxes (counted as boxes), a camera their true shape
    table: {top: 0.0, center: [0.4, 0.0], size: [1.6, 1.6, 0.05], plane: true}   # optional, see Table

Motions (``motion:`` of an obstacle, ``path:`` of the goal; formulas in :mod:`fabgen.scenarios.motions`)::

    {type: linear, velocity: [vx, vy, vz]}
    {type: circular, center: [x, y, z], axis: [0, 0, 1], angular_velocity: 0.5}    # axis [0, 0, 1]
    {type: back_and_forth, direction: [0, 1, 0], amplitude: 0.2, period: 4.0}
    {type: smooth, seed: 0, extent: [ex, ey, ez], speed: 0.1, harmonics: 3}        # harmonics [3]

Lists hold at most as many entries as a planner may have slots (each kind's limit, :mod:`fabgen.world`: 1000
obstacles, 100 planes, 100 boxes, 100 capsules); a planner needs at least as many slots as the scenario has
objects of a kind (the table counts as one plane when ``plane`` is true), or it refuses to run it
(:meth:`Scenario.check_slots`).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import yaml

from .. import validation
from ..mesh import SHAPES, MeshError, Prop
from ..robot import Robot
from ..spec import PlannerSpec
from ..world import SCENE_KINDS, by_port
from .model import DEFAULT_DURATION, Scenario, Table, check_duration, floats
from .motions import Motion, motion_from_dict
from .setups import SETUP_FIELDS, ScenarioError, robot_setup

#: the most props a scenario file may list
MAX_PROPS = 100

def _vec(v: Any, path: str, n: int = 3) -> tuple[float, ...]:
    return validation.vector(v, path, n, error=ScenarioError)


def _number(v: Any, path: str, positive: bool = False) -> float:
    return validation.number(v, path, positive=positive, error=ScenarioError)


def _keys(d: Any, path: str, allowed: set[str], required: set[str] = frozenset()) -> dict:
    return validation.mapping(d, path, allowed, required, error=ScenarioError)


def _entries(d: dict, key: str, limit: int, spec_field: str) -> list:
    """The list ``d[key]`` (empty when absent), at most ``limit`` long (a planner's most slots)."""
    raw = d.get(key)
    if raw is None:
        return []
    if not isinstance(raw, list):
        raise ScenarioError(f"{key}: expected a list, got {type(raw).__name__}")
    if len(raw) > limit:
        raise ScenarioError(f"{key}: {len(raw)} entries, more than the {limit} that a planner may have "
                            f"({spec_field} is at most {limit})")
    return raw


def _motion(d: Any, path: str) -> Motion:
    return motion_from_dict(d, path, error=ScenarioError)


def scenario_from_dict(d: Any, robot: Robot, default_name: str = "custom",
                       spec: PlannerSpec | None = None) -> Scenario:
    """Parse and validate the YAML form of a scenario for ``robot`` (``spec``: the planner's, whose setup gives
    the default start pose)."""
    d = _keys(d, "scenario", {"name", "duration", "start", "goal", "table", "seed", "props",
                              *(k.port for k in SCENE_KINDS)}, {"goal"})
    start = d.get("start")
    if isinstance(start, dict):
        if robot.name not in start:
            raise ScenarioError(f"start: no start pose for robot {robot.name!r} (given for {', '.join(start)})")
        start_path, start = f"start.{robot.name}", start[robot.name]
    else:
        start_path = "start"
    start = robot_setup(robot, spec=spec).start if start is None else _vec(start, start_path, robot.dof)
    q = np.array(start)
    if np.any(q < robot.q_min - 1e-9) or np.any(q > robot.q_max + 1e-9):
        raise ScenarioError(f"{start_path}: {list(start)} is outside the joint limits [{robot.q_min.tolist()}, "
                            f"{robot.q_max.tolist()}]")
    g = _keys(d["goal"], "goal", {"position", "direction", "path"}, {"position"})
    direction = None
    if g.get("direction") is not None:
        dvec = np.array(_vec(g["direction"], "goal.direction"))
        if np.linalg.norm(dvec) < 1e-9:
            raise ScenarioError("goal.direction: must be a non-zero vector")
        # normalized; a unit vector (as save_scenario_file writes one) is kept as written, so a file round-trips
        direction = floats(dvec if abs(np.linalg.norm(dvec) - 1.0) <= 1e-12 else dvec / np.linalg.norm(dvec))
    goal_path = None if g.get("path") is None else _motion(g["path"], "goal.path")
    obstacles, motions = [], []
    sphere = by_port("obstacles")
    for i, o in enumerate(_entries(d, "obstacles", sphere.limit, sphere.spec_field)):
        obstacles.append(sphere.parse_entry(o, f"obstacles[{i}]", ScenarioError))
        motions.append(None if o.get("motion") is None else _motion(o["motion"], f"obstacles[{i}].motion"))
    rows = {k.port: tuple(k.parse_entry(e, f"{k.port}[{i}]", ScenarioError)
                          for i, e in enumerate(_entries(d, k.port, k.limit, k.spec_field)))
            for k in SCENE_KINDS if k is not sphere}   # spheres have motions: above
    planes, boxes = rows.pop("planes"), rows.pop("boxes")
    table = None
    if d.get("table") is not None:
        t = _keys(d["table"], "table", {"top", "center", "size", "plane"})
        plane = t.get("plane", True)
        if not isinstance(plane, bool):
            raise ScenarioError(f"table.plane: expected true or false (whether the planner sees the table top "
                                f"as a plane), got {plane!r}")
        table = Table(top=_number(t.get("top", 0.0), "table.top"),
                      center=_vec(t.get("center", Table.center), "table.center", 2),
                      size=_vec(t.get("size", Table.size), "table.size"), plane=plane)
        if min(table.size) <= 0:
            raise ScenarioError(f"table.size: every extent must be > 0, got {list(table.size)}")
    props = tuple(_prop(e, f"props[{i}]") for i, e in enumerate(_entries(d, "props", MAX_PROPS, "props")))
    duration = check_duration(d.get("duration", DEFAULT_DURATION))
    seed = d.get("seed")
    if seed is not None:
        seed = validation.integer(seed, "seed", error=ScenarioError)
    return Scenario(str(d.get("name", default_name)), start, _vec(g["position"], "goal.position"), direction,
                    tuple(obstacles), table, duration, seed, motions=tuple(motions), planes=planes,
                    boxes=boxes, goal_path=goal_path, others=tuple((p, r) for p, r in rows.items() if r),
                    props=props)


def _prop(e: Any, path: str) -> Prop:
    """One entry of ``props``: ``{shape, size, position, yaw}`` (:class:`fabgen.mesh.Prop`)."""
    e = _keys(e, path, {"shape", "size", "position", "yaw"}, {"shape", "size", "position"})
    shape = e["shape"]
    if shape not in SHAPES:
        raise ScenarioError(f"{path}.shape: expected one of {', '.join(SHAPES)}, got {shape!r}")
    size = _vec(e["size"], f"{path}.size", len(SHAPES[shape]))
    try:
        return Prop(shape, size, _vec(e["position"], f"{path}.position"), _number(e.get("yaw", 0.0), f"{path}.yaw"))
    except MeshError as err:
        raise ScenarioError(f"{path}: {err}") from None


def load_scenario_file(path: str | Path, robot: Robot, spec: PlannerSpec | None = None) -> Scenario:
    """A scenario from a YAML file (the format above); ``spec`` gives the default start pose."""
    p = Path(path)
    if not p.is_file():
        where = "is a folder" if p.is_dir() else "does not exist"
        raise ScenarioError(f"scenario file {str(path)!r} {where}; use {', '.join(SETUP_FIELDS)} or a YAML file")
    data = validation.load_yaml_file(p, "scenario file", error=ScenarioError)
    try:
        return scenario_from_dict(data, robot, default_name=p.stem, spec=spec)
    except ScenarioError as e:
        raise ScenarioError(f"{p}: {e}") from None


def save_scenario_file(path: str | Path, scenario: Scenario) -> None:
    """Write ``scenario`` in the YAML form that :func:`load_scenario_file` reads."""
    Path(path).write_text(yaml.safe_dump(scenario.to_dict(), sort_keys=False))

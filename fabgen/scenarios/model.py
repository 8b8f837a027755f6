"""The scenario: one episode's world for one robot (start pose, goal, optionally moving, sphere obstacles,
optionally moving, planes, boxes, the rows of the other world kinds, an optional table, the duration), and its
checks: a valid episode length (:func:`check_duration`), enough planner slots (:meth:`Scenario.check_slots`) and
feasibility for a planner's collision spheres (:func:`check_scenario`).

Positions are in the robot base frame (a mobile robot's: the world frame), obstacles and a moving goal at
``t = 0``. A planner needs at least as many slots as the scenario has objects of a kind (the table counts as one
plane when ``Table.plane`` is true), or it refuses to run it.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..layout import (BOX_STRIDE, OBSTACLE_STATIC_STRIDE, OBSTACLE_STRIDE, PLANE_STRIDE, UNUSED_OBSTACLE,
                      WorldInputs, pack_slots)
from ..mesh import Prop
from ..robot import Robot
from ..spec import SPECS_DIR, PlannerSpec, load_spec
from ..world import SCENE_KINDS, by_port
from .feasibility import World, goal_pose_problem, pose_violation
from .motions import Motion
from .durations import DEFAULT_DURATION, ScenarioError, check_duration

Vec3 = tuple[float, float, float]

#: points of a moving goal's path whose goal pose is checked, evenly in time over the episode
GOAL_PATH_CHECKS = 8
#: centre and radius of an unused obstacle slot (the static part of :data:`fabgen.layout.UNUSED_OBSTACLE`)
UNUSED_SLOT = UNUSED_OBSTACLE[:OBSTACLE_STATIC_STRIDE]
#: the world kinds without a field of their own in :class:`Scenario` (rows at rest in ``Scenario.others``)
OTHER_KINDS = tuple(k for k in SCENE_KINDS if not k.always_compiled)


@dataclass(frozen=True)
class Table:
    """A table: a static box whose top face lies at height ``top``.

    Attributes:
        top: height of the table's top face [m] in the robot base frame.
        center: (x, y) of the top face's centre [m].
        size: (length x, width y, thickness) [m].
        plane: whether the planner sees the top face, as the plane ``z >= top`` (the scenario gives it as
            the first plane row); false: the table exists only in the simulation.
    """

    top: float = 0.0
    center: tuple[float, float] = (0.4, 0.0)
    size: tuple[float, float, float] = (1.6, 1.6, 0.05)
    plane: bool = True

    def to_dict(self) -> dict:
        return {"top": self.top, "center": list(self.center), "size": list(self.size), "plane": self.plane}


@dataclass(frozen=True)
class Scenario:
    """One episode's world, for one robot.

    Attributes:
        name: a built-in scenario's name or a file's name.
        start: start joint positions (planner order); the robot starts at rest.
        goal: goal position [m] in the robot base frame, at ``t = 0``.
        direction: desired unit tool axis, or ``None``.
        obstacles: sphere obstacles ``(x, y, z, radius)``, centres at ``t = 0``.
        table: the table, or ``None``.
        duration: episode length [s].
        seed: the seed of a generated scenario, else ``None``.
        motions: per obstacle its motion or ``None`` (at rest); empty: every obstacle at rest.
        planes: half-spaces ``(nx, ny, nz, d)``, free side ``n . p >= d`` (the table's plane is not among them).
        boxes: boxes ``(x, y, z, hx, hy, hz, yaw)``.
        others: the rows at rest of the other world kinds (:data:`OTHER_KINDS`), ``(port, rows)`` pairs in
            kind order, only kinds with rows: capsules ``(ax, ay, az, bx, by, bz, radius)``, ...
        goal_path: motion of the goal position, or ``None`` (a goal at rest).
        props: convex objects of the simulation that the planner is given only as the boxes covering them
            (:class:`fabgen.mesh.Prop`: cones, prisms, rocks; a camera sees their true shape), at rest.
        draws: how many worlds the generator drew until one was feasible (:func:`check_scenario`); ``None``: not
            checked (a file's scenario, or no spec to check against).
        unreachable: why a file's scenario is infeasible for the planner
            (:func:`~fabgen.scenarios.scenario.make_scenario` with ``strict=False``), else ``None``. Neither takes
            part in comparisons: they say how the scenario was made, not what it is.
    """

    name: str
    start: tuple[float, ...]
    goal: Vec3
    direction: Vec3 | None = None
    obstacles: tuple[tuple[float, float, float, float], ...] = ()
    table: Table | None = None
    duration: float = DEFAULT_DURATION
    seed: int | None = None
    motions: tuple[Motion | None, ...] = ()
    planes: tuple[tuple[float, float, float, float], ...] = ()
    boxes: tuple[tuple[float, ...], ...] = ()
    goal_path: Motion | None = None
    others: tuple[tuple[str, tuple[tuple[float, ...], ...]], ...] = ()
    props: tuple[Prop, ...] = ()
    draws: int | None = field(default=None, compare=False)
    unreachable: str | None = field(default=None, compare=False)

    def __post_init__(self) -> None:
        # every scenario (built in, from a file, or a copy with another duration) has a valid length
        object.__setattr__(self, "duration", check_duration(self.duration))
        if self.motions and len(self.motions) != len(self.obstacles):
            raise ScenarioError(f"scenario {self.name}: {len(self.motions)} motions for {len(self.obstacles)} "
                                "obstacles; give one motion (or None) per obstacle")
        if not any(m is not None for m in self.motions):
            object.__setattr__(self, "motions", ())

    # --- the goal ---------------------------------------------------------------------------------------
    def goal_states(self, t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Goal position, velocity and acceleration at the times ``t``, each ``(len(t), 3)``."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        if self.goal_path is None:
            return np.tile(np.array(self.goal, dtype=float), (len(t), 1)), np.zeros((len(t), 3)), np.zeros((len(t), 3))
        return self.goal_path.state(self.goal, t)

    def goal_vector(self, goal_size: int, position=None) -> np.ndarray:
        """The planner's goal input: position (3), or position and desired tool axis (6); ``position`` replaces
        the goal position (a moving goal's at some time)."""
        p = np.array(self.goal if position is None else position, dtype=float)
        if goal_size == 3:
            return p
        if goal_size == 6:
            if self.direction is None:
                raise ScenarioError(f"scenario {self.name}: the planner has an orientation goal; give the "
                                    "desired tool axis as goal.direction")
            return np.concatenate([p, self.direction])
        raise ScenarioError(f"unsupported goal size {goal_size} (3 or 6)")

    # --- the world ------------------------------------------------------------------------------------
    @property
    def moving(self) -> bool:
        """Whether an obstacle or the goal moves."""
        return bool(self.motions) or self.goal_path is not None

    def obstacle_array(self) -> np.ndarray:
        """Obstacles as an (n, 4) array of centres (at ``t = 0``) and radii."""
        return np.array(self.obstacles, dtype=float).reshape(-1, OBSTACLE_STATIC_STRIDE)

    def obstacle_states(self, t) -> np.ndarray:
        """Obstacle rows of the planner layout at the times ``t``: ``(len(t), n, 10)``, each row centre,
        radius, velocity and acceleration (zero for an obstacle at rest)."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        base = self.obstacle_array()
        rows = np.zeros((len(t), len(base), OBSTACLE_STRIDE))
        rows[:, :, :OBSTACLE_STATIC_STRIDE] = base[None]
        for i, m in enumerate(self.motions):
            if m is not None:
                p, v, a = m.state(base[i, :3], t)
                rows[:, i, :3], rows[:, i, 4:7], rows[:, i, 7:10] = p, v, a
        return rows

    def plane_rows(self) -> np.ndarray:
        """The planner's planes, ``(k, 4)``: the table's top (when ``table.plane``), then :attr:`planes`."""
        rows = [(0.0, 0.0, 1.0, self.table.top)] if self.table is not None and self.table.plane else []
        return np.array(rows + list(self.planes), dtype=float).reshape(-1, PLANE_STRIDE)

    def box_rows(self) -> np.ndarray:
        """The planner's boxes, ``(k, 7)``: :attr:`boxes`, then the box covering each prop (:meth:`Prop.cover`)."""
        return np.array(list(self.boxes) + [p.cover() for p in self.props], dtype=float).reshape(-1, BOX_STRIDE)

    def scene_box_rows(self) -> np.ndarray:
        """The boxes of the simulation, ``(k, 7)``: :attr:`boxes` (a prop is its own mesh there)."""
        return np.array(self.boxes, dtype=float).reshape(-1, BOX_STRIDE)

    def other_rows(self) -> dict[str, np.ndarray]:
        """The planner's rows of the other world kinds by port (:attr:`others`; every kind of
        :data:`OTHER_KINDS`, empty where the scenario has none), padded to the kind's stride (at rest)."""
        given = dict(self.others)
        return {k.port: k.rows(np.array(given.get(k.port, ()), dtype=float).reshape(-1, k.static_stride or k.stride))
                for k in OTHER_KINDS}

    def world(self, t: float = 0.0) -> WorldInputs:
        """The world at time ``t`` as the planner sees it (true positions, velocities and accelerations)."""
        _, v, a = self.goal_states([t])
        return WorldInputs(goal_velocity=v[0], goal_acceleration=a[0], obstacles=self.obstacle_states([t])[0],
                           planes=self.plane_rows(), boxes=self.box_rows(), **self.other_rows())

    def counts(self) -> dict[str, int]:
        """Objects per world kind (the rows the planner gets): spheres, planes, boxes, and the other kinds the
        scenario has."""
        return {"obstacles": len(self.obstacles), "planes": len(self.plane_rows()),
                "boxes": len(self.boxes) + len(self.props),
                **{port: len(rows) for port, rows in self.others}}

    def check_slots(self, slots: dict[str, int], planner: str = "the planner has") -> None:
        """Raise a :class:`ScenarioError` naming the spec field when a family of ``slots`` (family -> slots) has
        more objects than slots."""
        counts = self.counts()
        for family, n_slots in slots.items():
            if counts[family] > n_slots:
                n, field = counts[family], by_port(family).spec_field
                raise ScenarioError(f"scenario {self.name} has {n} {family}, {planner} {n_slots} {family} slots; "
                                    f"rebuild it with {field}: {n} (or more) in the spec")

    def obstacle_vector(self, max_obstacles: int) -> np.ndarray:
        """The planner's flat obstacle input at ``t = 0`` (``10 * max_obstacles``), unused slots disabled."""
        self.check_slots({"obstacles": max_obstacles})
        return pack_slots(self.obstacle_states([0.0])[0], max_obstacles, OBSTACLE_STRIDE, UNUSED_OBSTACLE,
                          "obstacles")

    def to_dict(self) -> dict[str, Any]:
        """The YAML form (:mod:`fabgen.scenarios.files`)."""
        goal: dict[str, Any] = {"position": list(self.goal)}
        if self.direction is not None:
            goal["direction"] = list(self.direction)
        if self.goal_path is not None:
            goal["path"] = self.goal_path.to_dict()
        motions = self.motions or (None,) * len(self.obstacles)
        obstacles = []
        for o, m in zip(self.obstacles, motions):
            entry: dict[str, Any] = {"position": list(o[:3]), "radius": o[3]}
            if m is not None:
                entry["motion"] = m.to_dict()
            obstacles.append(entry)
        d: dict[str, Any] = {"name": self.name, "duration": self.duration, "start": list(self.start), "goal": goal,
                             "obstacles": obstacles}
        for port, rows in (("planes", self.planes), ("boxes", self.boxes), *self.others):
            if rows:
                d[port] = [by_port(port).entry(r) for r in rows]
        if self.props:
            d["props"] = [p.to_dict() for p in self.props]
        if self.table is not None:
            d["table"] = self.table.to_dict()
        if self.seed is not None:
            d["seed"] = self.seed
        return d


def floats(v) -> tuple[float, ...]:
    """``v`` as a tuple of Python floats (the rows of a scenario)."""
    return tuple(float(x) for x in v)


def spec_to_check(robot: Robot, spec: PlannerSpec | None) -> PlannerSpec | None:
    """``spec``, else the shipped spec named like the robot (``panda``, ``ur5``, ...) when it is that robot's, else
    ``None`` (no spheres to check a scenario against)."""
    if spec is not None or not (SPECS_DIR / f"{robot.name}.yaml").is_file():
        return spec
    shipped = load_spec(robot.name)
    return shipped if (shipped.robot == robot.name and shipped.base is None and robot.base is None
                       and len(shipped.joints or ()) == robot.dof) else None


def check_scenario(sc: Scenario, robot: Robot, spec: PlannerSpec,
                   rng: np.random.Generator | None = None) -> str | None:
    """Why ``sc`` is infeasible for ``spec``'s collision spheres, or ``None`` when it is feasible: the start pose
    is collision-free (every obstacle, plane and box at ``t = 0``, and the self-collision pairs) and a
    collision-free goal pose exists (:mod:`fabgen.scenarios.feasibility`, the obstacles at rest; a moving goal at
    :data:`GOAL_PATH_CHECKS` times of the episode; moving obstacles pass, so they are left out)."""
    start = np.array(sc.start, dtype=float)
    others = {port: rows[:, :by_port(port).static_stride or by_port(port).stride]
              for port, rows in sc.other_rows().items()}
    now = World(sc.obstacle_array(), sc.plane_rows(), sc.box_rows(), **others)
    v, what = pose_violation(robot, spec, start, world=now, margin=0.0)
    if v > 0.0:
        return f"the start pose collides: {what} by {v:.3f} m"
    motions = sc.motions or (None,) * len(sc.obstacles)
    resting = World(np.array([o for o, m in zip(sc.obstacles, motions) if m is None]).reshape(-1, 4),
                    sc.plane_rows(), sc.box_rows(), **others)
    if sc.goal_path is None:
        goals = np.array([sc.goal], dtype=float)
    else:
        goals = sc.goal_states(np.linspace(0.0, sc.duration, GOAL_PATH_CHECKS))[0]
    problem = goal_pose_problem(robot, spec, resting, orientation=sc.direction is not None)
    guesses = [start]
    for goal in goals:
        result = problem.solve(goal, sc.direction, resting, guesses, q_ref=start, rng=rng)
        if not result.feasible:
            return (f"no collision-free pose of the goal link at {np.round(goal, 3).tolist()}"
                    + (f" with the tool along {np.round(sc.direction, 3).tolist()}" if sc.direction else "")
                    + f" (the closest violates {result.what} by {result.violation:.3g})")
        guesses = [result.q, start]
    return None


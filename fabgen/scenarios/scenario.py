"""Scenarios: start pose, goal (optionally moving), sphere obstacles (optionally moving), planes, boxes, an
optional table and the duration of one episode.

Built-in scenarios are randomized by a seed (``numpy.random.default_rng(seed)``; the same seed gives the same
scenario). The paper's two experiments, as the public tuning harness (optuna_fabrics) builds them:

* ``ring`` (reaching-in-ring): goal position uniform in the robot's ring box (the Panda's:
  [0.5, 0.7] x [-0.2, 0.2] x [0.6, 0.7] in the base frame); ring normal ``n = Rz(yaw) Ry(pitch) e_x`` with
  yaw and pitch uniform in [-0.1, 0.1] rad; 10 spheres of radius 0.08 at ``goal + 0.27 (cos t_i u + sin t_i v)``,
  ``t_i = 2 pi i / 10``, with ``u = n x e_z / |n x e_z|`` and ``v = n x u`` spanning the ring plane. The
  desired tool axis is ``n``: the end effector points along the approach direction, through the ring.
* ``table`` (reaching-on-table): goal ``(x, y, TABLE_GOAL_Z)`` with x, y uniform in the robot's table box (the
  Panda's: [0.4, 0.8] x [-0.5, 0.5]); 10 spheres with centres uniform in [0.2, 1.0] x [-0.7, 0.7] x [0, 0.2]
  and radii uniform in [0.05, 0.15], a centre within 0.15 m (in xy) of the goal is drawn again. The desired
  tool axis points down (-z). The table is a box whose top lies at the robot base height ``TABLE_TOP = 0``
  (the base rests on it), and the planner sees that top as a plane (``Table.plane``). The goal height is the
  hand's: the Panda's closed fingertips reach :data:`PANDA_FINGERTIP_REACH` = 0.113 m beyond the hand origin
  along the tool axis (their collision boxes, measured in the scene), so a goal at ``TABLE_GOAL_Z = 0.14`` m
  puts them 2.7 cm above the table when the goal is reached with the tool pointing down (the paper's "goal
  just above the surface"); its hand spheres (0.1 m, 0.08 m) then keep 4 cm and 6 cm from the plane.

Scenarios of the dynamic world (the planner sees each object's true position, velocity and acceleration):

* ``dynamic``: the ring's goal box, tool axis +x, no ring; :data:`DYNAMIC_SPHERES` spheres (radius uniform in
  :data:`DYNAMIC_RADIUS_RANGE`) cross the path at constant velocity. The path is the segment from the wrist
  at the start pose (the frame of the last actuated joint, ``w``) to the goal ``g``; sphere ``i`` crosses it at
  ``c_i = w + s_i (g - w)``, ``s_i`` uniform in :data:`DYNAMIC_CROSSING_RANGE`, at the time ``t_i`` uniform in
  :data:`DYNAMIC_TIME_RANGE` s, moving at a speed uniform in :data:`DYNAMIC_SPEED_RANGE` (0.1 .. 0.5 m/s) along
  ``u_i = cos(e_i) h + sin(e_i) (l x h)``, perpendicular to the path: ``l = (g - w) / |g - w|``,
  ``h = +-(l x e_z) / |l x e_z|`` (horizontal, a random side) and the elevation ``e_i`` uniform in
  ``[-DYNAMIC_ELEVATION, DYNAMIC_ELEVATION]``. It starts at ``c_i - speed t_i u_i``; a draw whose start lies
  within :data:`DYNAMIC_START_CLEARANCE` + its radius of the path is drawn again (no sphere starts on the robot).
* ``shelf``: a shelf of four boxes (bottom and top boards, two side walls; no back) whose opening faces the
  robot; the goal is inside, :data:`SHELF_GOAL_DEPTH` past the front edge at mid-height, the tool axis along
  the shelf's depth axis. The shelf's front-edge centre is uniform in the robot's shelf box (the Panda's:
  [0.45, 0.55] x [-0.2, 0.2], bottom board's top at [0.3, 0.45]) and its yaw uniform in
  ``[-SHELF_YAW, SHELF_YAW]``. The inner opening is :data:`SHELF_INNER` (depth, width, height), boards
  :data:`SHELF_BOARD` thick: at mid-height the Panda's largest hand sphere (0.1 m, at the hand origin) keeps
  9 cm from the top and bottom boards. (With a 0.32 m high opening the uncovered fingers touched the top
  board's front edge on the way in, in 4 of 10 seeds.)
* ``tracking`` (a visual-servoing stand-in): the goal moves along a seeded smooth closed path
  (:class:`~fabgen.scenarios.motions.Smooth`, the scenario's seed) of peak speed :data:`TRACKING_SPEED` (0.1 m/s),
  spanning ``+-`` :data:`TRACKING_EXTENT` about a centre drawn so that the whole path stays in the ring goal
  box (where every goal is reachable with the tool along +x); tool axis +x, no obstacles. Near the box's far
  corners (the Panda's x = 0.72 m, z = 0.74 m) the wrist joint nears its limit and the lag grows threefold.

Scenarios of a mobile manipulator (:data:`MOBILE_SCENARIOS`; world frame, the floor ``z = 0`` given as the plane
``z >= 0``; the robot starts at rest with its base's reference point at the origin heading +x and the arm in
its travel pose, the Panda's ring start pose, which holds the hand 1.33 m high over the base):

* ``mobile_reach``: a goal at shelf height 3-3.9 m away, past obstacles on the floor. The goal line's middle ``m``
  lies at a distance uniform in :attr:`MobileGoal.distance` ([3, 3.9] m for the Boxer's Panda) and a bearing
  uniform in ``+-`` :attr:`MobileGoal.bearing` (0.2 rad) from the start; the shelf faces the start, turned by a
  yaw uniform in ``+-`` :data:`MOBILE_SHELF_YAW`. The shelf is a box standing on the floor
  (:data:`MOBILE_SHELF`: 0.4 m deep, 1.6 m wide) whose front face holds the goal line, the line along the
  face through ``m`` at the goal height (uniform in :attr:`MobileGoal.height`, [0.6, 1.0] m),
  :data:`MOBILE_GOAL_ABOVE` above the shelf's top and :data:`MOBILE_GOAL_DEPTH` past its front edge (0: above
  the edge); the goal lies on that line ``+-`` :data:`MOBILE_REACH_SPAN` from ``m``, and the desired tool axis
  is the shelf's depth axis (the hand reaches in horizontally). On the floor stand a crate (a box, half extents
  uniform in :data:`MOBILE_CRATE_HALF`, yaw uniform) and :data:`MOBILE_SPHERES` spheres (radius uniform in
  :data:`MOBILE_RADIUS_RANGE`, resting on the floor): beside the way, the segment from the start to ``m``, each on
  a side drawn at random, its surface (the crate's bounding circle) at a gap uniform in :data:`MOBILE_WAY_GAP`
  from the way's line and at least as far from the start heading's line (so that a base that drives straight on
  before it turns meets them too), at least :data:`MOBILE_START_CLEARANCE` from the start, at least
  :data:`MOBILE_GOAL_CLEARANCE` from the goal line (room to park before the shelf), not overlapping each other,
  and two on opposite sides of the way leave a passage of :data:`MOBILE_PASSAGE` (wider than the base) between
  them. With the base's footprint 0.33 m to either side of its heading, an obstacle with a gap below 0.33 m
  stands partly in the way of a base that drives the straight line. Why not closer: a reactive planner (no
  path search) stops before an obstacle that blocks the way head-on, a saddle of the fabric where the
  obstacle's push balances the attractor's pull, and with the manual parameters grazes one that stands less
  than about 0.25 m from its straight path (measured: docs/mobile.md).
* ``mobile_picking``: the same world (the same seed gives the same shelf and obstacles) with the goal, a
  product on a conveyor along the shelf, moving at constant velocity along the goal line at a speed uniform in
  :data:`MOBILE_PICKING_SPEED` (2-5 cm/s) in a random direction, so that over :data:`MOBILE_DURATION` it
  crosses the goal line's middle and stays within ``+-`` :data:`MOBILE_GOAL_HALF_SPAN` of it; the planner gets
  the goal's velocity (the dynamic-world goal input, as ``tracking`` does), the paper's visual servoing
  stand-in.

Every generated mobile world is feasible: the start and the goal line are clear of the obstacles by
construction, and :func:`mobile_feasible` checks that the goal lies within :data:`MOBILE_REACH_FRACTION` of the
arm's reach (:attr:`MobileGoal.reach`, the Panda's 0.855 m) of the arm's first joint when the base is parked
before the shelf, facing it, its footprint's front :data:`MOBILE_PARK_GAP` from the shelf's face (a robot whose
arm is too short for the goal region is refused with a :class:`ScenarioError`).

Start poses and goal boxes are per robot (:mod:`fabgen.scenarios.setups`): the spec's ``setup`` section, fabgen's
table :data:`ROBOT_SETUPS` (the Panda's are the paper's; the UR5, xArm7 and iiwa7 get boxes that keep every goal
reachable with the tool axis along the approach direction, and a start pose that, like the Panda's, holds the
tool above and behind the goal region, pointing forward), else a setup derived from the arm and the spec's
spheres. A robot on a mobile base (``boxer_panda``) is offered the mobile scenarios only, a fixed-base arm the
others only (a :class:`ScenarioError` names the scenarios offered).

Every built-in scenario of a fixed-base arm is feasible for the planner's spec (:func:`check_scenario`): the
generator draws its world again, continuing the seed's generator, until the start pose is collision-free and a
collision-free goal pose exists for the spec's collision spheres (:mod:`fabgen.scenarios.feasibility`), at most
:data:`MAX_DRAWS` times; :attr:`Scenario.draws` records how many it took. Without a spec (and no shipped spec of
the robot's name) the first draw is taken unchecked. A scenario file is checked once (:func:`make_scenario`).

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
    table: {top: 0.0, center: [0.4, 0.0], size: [1.6, 1.6, 0.05], plane: true}   # optional, see Table

Motions (``motion:`` of an obstacle, ``path:`` of the goal; formulas in :mod:`fabgen.scenarios.motions`)::

    {type: linear, velocity: [vx, vy, vz]}
    {type: circular, center: [x, y, z], axis: [0, 0, 1], angular_velocity: 0.5}    # axis [0, 0, 1]
    {type: back_and_forth, direction: [0, 1, 0], amplitude: 0.2, period: 4.0}
    {type: smooth, seed: 0, extent: [ex, ey, ez], speed: 0.1, harmonics: 3}        # harmonics [3]

Lists hold at most as many entries as a planner may have slots (each kind's limit, :mod:`fabgen.world`: 1000
obstacles, 100 planes, 100 boxes, 100 capsules); a planner needs at least as many slots as the scenario has objects of a kind (the table counts as
one plane when ``plane`` is true), or it refuses to run it (:meth:`Scenario.check_slots`).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from .. import validation
from ..bases import BASE_JOINTS
from ..layout import (BOX_STRIDE, OBSTACLE_STATIC_STRIDE, OBSTACLE_STRIDE, PLANE_STRIDE, UNUSED_OBSTACLE,
                      WorldInputs, pack_slots)
from ..robot import Robot
from ..spec import SPECS_DIR, PlannerSpec, load_spec
from ..world import KINDS, by_port
from .feasibility import World, goal_pose_problem, pose_violation
from .motions import Linear, Motion, Smooth, motion_from_dict
from .setups import (PANDA_REACH, ROBOT_SETUPS, TABLE_GOAL_Z, TABLE_OBSTACLE_HIGH, TABLE_OBSTACLE_LOW,
                     TABLE_RADIUS_RANGE, TABLE_TOP, MobileGoal, RobotSetup, ScenarioError, robot_setup)

__all__ = ["PANDA_REACH", "ROBOT_SETUPS", "TABLE_GOAL_Z", "TABLE_OBSTACLE_HIGH", "TABLE_OBSTACLE_LOW",
           "TABLE_RADIUS_RANGE", "TABLE_TOP", "MobileGoal", "RobotSetup", "Scenario", "ScenarioError", "check_scenario",
           "load_scenario_file", "make_scenario", "robot_setup", "save_scenario_file", "scenario_from_dict"]

Vec3 = tuple[float, float, float]

#: ring of the reaching-in-ring scenario
RING_RADIUS = 0.27
RING_SPHERES = 10
RING_SPHERE_RADIUS = 0.08
RING_TILT = 0.1
#: how far the Panda's closed fingertips reach beyond the hand origin along the tool axis [m]
PANDA_FINGERTIP_REACH = 0.113
TABLE_SPHERES = 10
TABLE_GOAL_EXCLUSION = 0.15
#: dynamic scenario: spheres crossing the path from the start to the goal
DYNAMIC_SPHERES = 2
DYNAMIC_RADIUS_RANGE = (0.05, 0.08)
DYNAMIC_SPEED_RANGE = (0.1, 0.5)
DYNAMIC_CROSSING_RANGE = (0.3, 0.8)
DYNAMIC_TIME_RANGE = (1.0, 4.0)
DYNAMIC_ELEVATION = 0.3
DYNAMIC_START_CLEARANCE = 0.2
#: shelf scenario: inner opening (depth x, width y, height z) [m], board thickness [m], goal depth past the front
SHELF_INNER = (0.3, 0.4, 0.38)
SHELF_BOARD = 0.02
SHELF_GOAL_DEPTH = 0.12
SHELF_YAW = 0.3
#: tracking scenario: peak goal speed [m/s] and the path's half span per axis [m]
TRACKING_SPEED = 0.1
TRACKING_EXTENT = (0.05, 0.15, 0.05)
#: mobile scenarios: the shelf (depth along its axis, width along its face) [m], how far the goal lies past its
#: front edge and above its top [m], the goal line's half span and the reach goal's span on it [m], the shelf's
#: yaw from facing the start [rad]
MOBILE_SHELF = (0.4, 1.6)
MOBILE_GOAL_DEPTH = 0.0
MOBILE_GOAL_ABOVE = 0.25
MOBILE_GOAL_HALF_SPAN = 0.5
MOBILE_REACH_SPAN = 0.3
MOBILE_SHELF_YAW = 0.3
#: obstacles on the floor: spheres and their radii, the crate's half extents [m]; the gap of their surfaces (the
#: crate's bounding circle) from the way's line [m]; their clearances from the start (the reference point) and from
#: the goal line [m]; the smallest gap between two obstacles on opposite sides of the way [m]
MOBILE_SPHERES = 2
MOBILE_RADIUS_RANGE = (0.15, 0.3)
MOBILE_CRATE_HALF = ((0.15, 0.15, 0.15), (0.3, 0.3, 0.3))
MOBILE_WAY_GAP = (0.3, 0.6)
MOBILE_START_CLEARANCE = 0.7
MOBILE_GOAL_CLEARANCE = 1.0
MOBILE_PASSAGE = 0.9
#: draws of one obstacle's position before the set is drawn again
MOBILE_PLACEMENT_TRIES = 100
#: feasibility: the parked base's gap to the shelf [m], the share of the arm's reach a goal may need
MOBILE_PARK_GAP = 0.05
MOBILE_REACH_FRACTION = 0.9
#: mobile_picking: the product's speed along the shelf [m/s]
MOBILE_PICKING_SPEED = (0.02, 0.05)
#: the floor, z >= 0
MOBILE_FLOOR = (0.0, 0.0, 1.0, 0.0)
#: episode length of the mobile scenarios [s]
MOBILE_DURATION = 20.0
#: episode length of the paper's experiments [s]
DEFAULT_DURATION = 30.0
#: the most draws of a built-in scenario's world until one is feasible (:func:`check_scenario`)
MAX_DRAWS = 20
#: points of a moving goal's path whose goal pose is checked, evenly in time over the episode
GOAL_PATH_CHECKS = 8
#: the longest episode [s]: one hour, 72 000 control steps (the trajectory buffers are allocated up front)
MAX_DURATION = 3600.0
#: centre and radius of an unused obstacle slot (the static part of :data:`fabgen.layout.UNUSED_OBSTACLE`)
UNUSED_SLOT = UNUSED_OBSTACLE[:OBSTACLE_STATIC_STRIDE]
#: the world kinds without a field of their own in :class:`Scenario` (rows at rest in ``Scenario.others``)
OTHER_KINDS = tuple(k for k in KINDS if not k.always_compiled)


def check_duration(value: Any) -> float:
    """``value`` as an episode length [s]: a finite number in ``(0, MAX_DURATION]``."""
    is_number = isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, (bool, np.bool_))
    if not (is_number and 0.0 < float(value) <= MAX_DURATION):   # NaN fails the comparison too
        raise ScenarioError(f"duration: must be > 0 and at most {MAX_DURATION:g} (the episode length in seconds), "
                            f"got {value!r}")
    return float(value)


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
        draws: how many worlds the generator drew until one was feasible (:func:`check_scenario`); ``None``: not
            checked (a file's scenario, or no spec to check against).
        unreachable: why a file's scenario is infeasible for the planner (:func:`make_scenario` with
            ``strict=False``), else ``None``. Neither takes part in comparisons: they say how the scenario was
            made, not what it is.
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
        """The planner's boxes, ``(k, 7)``."""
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
        return {"obstacles": len(self.obstacles), "planes": len(self.plane_rows()), "boxes": len(self.boxes),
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
        """The YAML form (see the module docstring)."""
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
        if self.table is not None:
            d["table"] = self.table.to_dict()
        if self.seed is not None:
            d["seed"] = self.seed
        return d


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v)


def _floats(v) -> tuple[float, ...]:
    return tuple(float(x) for x in v)


def _yaw(psi: float) -> np.ndarray:
    c, s = np.cos(psi), np.sin(psi)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def wrist_position(robot: Robot, q) -> np.ndarray:
    """Position of the frame of the robot's last actuated joint at ``q`` (the wrist: where the path of the
    dynamic scenario starts)."""
    _, p = robot.fk_function([robot.joint_names[-1]])(np.asarray(q, dtype=float))
    return np.array(p, dtype=float).ravel()


def _spec_for(robot: Robot, spec: PlannerSpec | None) -> PlannerSpec | None:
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


def _feasible_draw(name: str, robot: Robot, spec: PlannerSpec | None, seed: int, draw) -> Scenario:
    """The first of ``draw()``'s worlds (each draw continues the seeded generator, so a seed's first draw is the
    scenario it always was) that :func:`check_scenario` passes, with its number of draws; without a spec, the
    first draw unchecked.

    Raises:
        ScenarioError: none of :data:`MAX_DRAWS` draws is feasible: the robot's goal region is out of reach.
    """
    spec = _spec_for(robot, spec)
    if spec is None:
        return draw()
    rng = np.random.default_rng([seed, 3])
    for n in range(1, MAX_DRAWS + 1):
        sc = draw()
        reason = check_scenario(sc, robot, spec, rng)
        if reason is None:
            return replace(sc, draws=n)
    raise ScenarioError(f"scenario {name}, seed {seed}: none of {MAX_DRAWS} draws is feasible for spec {spec.name}'s "
                        f"collision spheres (the last: {reason}); the robot's goal region is out of its reach: give "
                        "the spec a setup section (docs/scenarios.md) with goal boxes that it reaches")


def ring_scenario(robot: Robot, seed: int, duration: float = DEFAULT_DURATION,
                  spec: PlannerSpec | None = None) -> Scenario:
    """reaching-in-ring (see the module docstring), deterministic for ``seed``."""
    rng = np.random.default_rng(seed)
    setup = robot_setup(robot, "ring", spec)

    def draw() -> Scenario:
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

    return _feasible_draw("ring", robot, spec, seed, draw)


def table_scenario(robot: Robot, seed: int, duration: float = DEFAULT_DURATION,
                   spec: PlannerSpec | None = None) -> Scenario:
    """reaching-on-table (see the module docstring), deterministic for ``seed``."""
    rng = np.random.default_rng(seed)
    setup = robot_setup(robot, "table", spec)

    def draw() -> Scenario:
        xy = rng.uniform(setup.table_goal[0], setup.table_goal[1])
        goal = (float(xy[0]), float(xy[1]), setup.table_goal_z)
        obstacles = []
        while len(obstacles) < TABLE_SPHERES:
            c = rng.uniform(*setup.table_obstacles)
            r = rng.uniform(*setup.table_radii)
            if np.hypot(c[0] - goal[0], c[1] - goal[1]) >= TABLE_GOAL_EXCLUSION:
                obstacles.append(_floats(c) + (float(r),))
        return Scenario("table", setup.start, goal, (0.0, 0.0, -1.0), tuple(obstacles), Table(top=TABLE_TOP),
                        duration, seed)

    return _feasible_draw("table", robot, spec, seed, draw)


def dynamic_scenario(robot: Robot, seed: int, duration: float = DEFAULT_DURATION,
                     spec: PlannerSpec | None = None) -> Scenario:
    """Spheres crossing the path from the start to the goal at constant velocity (see the module docstring),
    deterministic for ``seed``."""
    rng = np.random.default_rng(seed)
    setup = robot_setup(robot, "dynamic", spec)
    wrist = wrist_position(robot, setup.start)

    def draw() -> Scenario:
        goal = rng.uniform(setup.ring_goal[0], setup.ring_goal[1])
        line = _unit(goal - wrist)
        across = np.cross(line, [0.0, 0.0, 1.0])
        h0 = _unit(across) if np.linalg.norm(across) > 1e-6 else np.array([0.0, 1.0, 0.0])
        obstacles, motions = [], []
        while len(obstacles) < DYNAMIC_SPHERES:
            r = rng.uniform(*DYNAMIC_RADIUS_RANGE)
            crossing = wrist + rng.uniform(*DYNAMIC_CROSSING_RANGE) * (goal - wrist)
            h = h0 * rng.choice([-1.0, 1.0])
            e = rng.uniform(-DYNAMIC_ELEVATION, DYNAMIC_ELEVATION)
            u = np.cos(e) * h + np.sin(e) * np.cross(line, h)
            speed, t_cross = rng.uniform(*DYNAMIC_SPEED_RANGE), rng.uniform(*DYNAMIC_TIME_RANGE)
            if speed * t_cross < r + DYNAMIC_START_CLEARANCE:
                continue
            obstacles.append(_floats(crossing - speed * t_cross * u) + (float(r),))
            motions.append(Linear(_floats(speed * u)))
        return Scenario("dynamic", setup.start, _floats(goal), (1.0, 0.0, 0.0), tuple(obstacles), None, duration,
                        seed, motions=tuple(motions))

    return _feasible_draw("dynamic", robot, spec, seed, draw)


def shelf_boxes(front: np.ndarray, bottom: float, yaw: float) -> tuple[tuple[float, ...], ...]:
    """The four boxes of a shelf: front-edge centre ``front`` (x, y), top of the bottom board at ``bottom``,
    depth axis ``Rz(yaw) e_x`` (the opening faces ``-Rz(yaw) e_x``); inner opening :data:`SHELF_INNER`."""
    depth, width, height = SHELF_INNER
    t = SHELF_BOARD
    R = _yaw(yaw)
    mid = np.array([front[0], front[1], 0.0]) + R @ np.array([depth / 2, 0.0, 0.0])

    def box(dy: float, z: float, half: tuple[float, float, float]) -> tuple[float, ...]:
        c = mid + R @ np.array([0.0, dy, 0.0]) + np.array([0.0, 0.0, z])
        return _floats(c) + _floats(half) + (float(yaw),)

    board = (depth / 2, width / 2 + t, t / 2)
    wall = (depth / 2, t / 2, height / 2)
    return (box(0.0, bottom - t / 2, board), box(0.0, bottom + height + t / 2, board),
            box(width / 2 + t / 2, bottom + height / 2, wall), box(-width / 2 - t / 2, bottom + height / 2, wall))


def shelf_scenario(robot: Robot, seed: int, duration: float = DEFAULT_DURATION,
                   spec: PlannerSpec | None = None) -> Scenario:
    """Reaching into a shelf of four boxes (see the module docstring), deterministic for ``seed``."""
    rng = np.random.default_rng(seed)
    setup = robot_setup(robot, "shelf", spec)

    def draw() -> Scenario:
        x, y, bottom = rng.uniform(setup.shelf[0], setup.shelf[1])
        yaw = rng.uniform(-SHELF_YAW, SHELF_YAW)
        axis = _yaw(yaw)[:, 0]
        goal = np.array([x, y, bottom + SHELF_INNER[2] / 2]) + SHELF_GOAL_DEPTH * axis
        return Scenario("shelf", setup.start, _floats(goal), _floats(axis), (), None, duration, seed,
                        boxes=shelf_boxes(np.array([x, y]), bottom, yaw))

    return _feasible_draw("shelf", robot, spec, seed, draw)


def tracking_scenario(robot: Robot, seed: int, duration: float = DEFAULT_DURATION,
                      spec: PlannerSpec | None = None) -> Scenario:
    """A goal on a seeded smooth path (see the module docstring), deterministic for ``seed``."""
    rng = np.random.default_rng(seed)
    setup = robot_setup(robot, "tracking", spec)
    extent = np.array(TRACKING_EXTENT)
    low, high = np.array(setup.ring_goal[0]) + extent, np.array(setup.ring_goal[1]) - extent
    low = np.minimum(low, high)   # an axis the path spans fully (rounding) has one centre
    path = Smooth(int(seed), TRACKING_EXTENT, TRACKING_SPEED)

    def draw() -> Scenario:
        centre = rng.uniform(low, high)
        start = centre - path.midrange   # the path spans centre +- TRACKING_EXTENT
        return Scenario("tracking", setup.start, _floats(start), (1.0, 0.0, 0.0), (), None, duration, seed,
                        goal_path=path)

    return _feasible_draw("tracking", robot, spec, seed, draw)


@dataclass(frozen=True)
class MobileWorld:
    """The world of the mobile scenarios (module docstring), before the goal is placed on its line.

    Attributes:
        middle: (x, y) of the goal line's middle [m]; ``height`` the goal's height [m].
        axis: the shelf's depth axis (x, y), horizontal, into the shelf: the desired tool axis.
        along: the goal line's direction (x, y), along the shelf's front face.
        boxes: the shelf (cabinet) box, then the crate; ``obstacles`` the spheres ``(x, y, z, r)`` on the floor.
    """

    middle: np.ndarray
    height: float
    axis: np.ndarray
    along: np.ndarray
    boxes: tuple[tuple[float, ...], ...]
    obstacles: tuple[tuple[float, float, float, float], ...]

    def goal(self, offset: float) -> np.ndarray:
        """The goal ``offset`` [m] along the goal line from its middle."""
        return np.r_[self.middle + offset * self.along, self.height]


def base_front(robot: Robot) -> float:
    """How far [m] the base's footprint (its body box and footprint spheres) reaches ahead of its reference
    frame (the planned point ``reference_offset`` ahead of the axle for a differential drive)."""
    desc = robot.base.description
    front = max([desc.body_center[0] + desc.body_size[0] / 2]
                + [offset[0] + radius for radius, offset in desc.footprint_spheres])
    return front - robot.base.reference_offset


def mobile_feasible(robot: Robot, goal, start=None) -> float:
    """The distance [m] of ``goal`` from the arm's first joint frame when the base is parked before the shelf:
    heading along the shelf's depth axis, in line with the goal, the footprint's front
    :data:`MOBILE_PARK_GAP` before the shelf's face (which lies :data:`MOBILE_GOAL_DEPTH` before the goal), the arm
    in its ``start`` pose [the robot's setup's]. The goal is reachable when this is at most
    :data:`MOBILE_REACH_FRACTION` of the arm's reach (:class:`MobileGoal`)."""
    start = np.array(robot_setup(robot).start if start is None else start, dtype=float)
    start[:3] = 0.0
    _, shoulder = robot.fk_function([robot.joint_names[len(BASE_JOINTS)]])(start)   # the base frame at the origin
    shoulder = np.array(shoulder, dtype=float).ravel()
    ahead = MOBILE_GOAL_DEPTH + MOBILE_PARK_GAP + base_front(robot) - shoulder[0]
    return float(np.hypot(np.hypot(ahead, shoulder[1]), float(goal[2]) - shoulder[2]))


def mobile_world(robot: Robot, seed: int, spec: PlannerSpec | None = None) -> MobileWorld:
    """The seeded world of ``mobile_reach`` and ``mobile_picking`` (module docstring).

    Raises:
        ScenarioError: a robot without a mobile base, or an arm too short for the goal region.
    """
    setup = robot_setup(robot, "mobile_reach", spec)
    goal_region = setup.mobile
    rng = np.random.default_rng(seed)
    distance = rng.uniform(*goal_region.distance)
    bearing = rng.uniform(-goal_region.bearing, goal_region.bearing)
    height = rng.uniform(*goal_region.height)
    facing = bearing + rng.uniform(-MOBILE_SHELF_YAW, MOBILE_SHELF_YAW)
    middle = distance * np.array([np.cos(bearing), np.sin(bearing)])
    axis = np.array([np.cos(facing), np.sin(facing)])
    along = np.array([-axis[1], axis[0]])
    reach = mobile_feasible(robot, np.r_[middle, height], setup.start)
    if reach > MOBILE_REACH_FRACTION * goal_region.reach:
        raise ScenarioError(f"robot {robot.name}: a goal {height:.2f} m high is {reach:.2f} m from the arm's first "
                            f"joint with the base parked at the shelf, more than {MOBILE_REACH_FRACTION:g} of its "
                            f"{goal_region.reach:g} m reach; give the robot a MobileGoal with lower goal heights")
    depth, width = MOBILE_SHELF
    top = height - MOBILE_GOAL_ABOVE
    centre = middle + (depth / 2 - MOBILE_GOAL_DEPTH) * axis
    shelf = _floats(centre) + (top / 2, depth / 2, width / 2, top / 2, float(facing))
    # the obstacles beside the way (module docstring); when an obstacle finds no room in MOBILE_PLACEMENT_TRIES
    # draws, the set (sizes and positions) is drawn again
    way, across = middle / distance, np.array([-middle[1], middle[0]]) / distance
    line = (middle - MOBILE_GOAL_HALF_SPAN * along, middle + MOBILE_GOAL_HALF_SPAN * along)

    def place(radius: float, placed: list[tuple[np.ndarray, float, float]]) -> bool:
        for _ in range(MOBILE_PLACEMENT_TRIES):
            side = float(rng.choice([-1.0, 1.0]))
            gap = radius + rng.uniform(*MOBILE_WAY_GAP)
            c = rng.uniform(0.0, distance) * way + side * gap * across
            if (abs(c[1]) >= gap and np.linalg.norm(c) >= radius + MOBILE_START_CLEARANCE
                    and _segment_distance(c, *line) >= radius + MOBILE_GOAL_CLEARANCE
                    and all(np.linalg.norm(c - p) >= radius + r + (MOBILE_PASSAGE if s != side else 0.0)
                            for p, r, s in placed)):
                placed.append((c, radius, side))
                return True
        return False

    while True:
        half = rng.uniform(*MOBILE_CRATE_HALF)
        crate_yaw = float(rng.uniform(-np.pi / 2, np.pi / 2))
        radii = [float(np.hypot(half[0], half[1]))] + list(rng.uniform(*MOBILE_RADIUS_RANGE, MOBILE_SPHERES))
        placed: list[tuple[np.ndarray, float, float]] = []
        if all(place(float(r), placed) for r in radii):
            break
    crate = placed[0][0]
    obstacles = tuple(_floats(c) + (r, r) for c, r, _ in placed[1:])
    return MobileWorld(middle, float(height), axis, along,
                       (shelf, _floats(crate) + (float(half[2]),) + _floats(half) + (crate_yaw,)), obstacles)


def _segment_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    """Distance of the point ``p`` from the segment ``a b`` (in the plane)."""
    t = np.clip((p - a) @ (b - a) / ((b - a) @ (b - a)), 0.0, 1.0)
    return float(np.linalg.norm(p - a - t * (b - a)))


def _mobile_scenario(name: str, robot: Robot, seed: int, world: MobileWorld, goal: np.ndarray, duration: float,
                     spec: PlannerSpec | None, path: Motion | None = None) -> Scenario:
    return Scenario(name, robot_setup(robot, spec=spec).start, _floats(goal), _floats(np.r_[world.axis, 0.0]),
                    world.obstacles, None, duration, seed, planes=(MOBILE_FLOOR,), boxes=world.boxes,
                    goal_path=path)


def mobile_reach_scenario(robot: Robot, seed: int, duration: float = MOBILE_DURATION,
                          spec: PlannerSpec | None = None) -> Scenario:
    """Driving past obstacles on the floor to a shelf 3-4 m away and reaching a goal on it (module docstring),
    deterministic for ``seed``."""
    world = mobile_world(robot, seed, spec)
    offset = np.random.default_rng([seed, 1]).uniform(-MOBILE_REACH_SPAN, MOBILE_REACH_SPAN)
    return _mobile_scenario("mobile_reach", robot, seed, world, world.goal(offset), duration, spec)


def mobile_picking_scenario(robot: Robot, seed: int, duration: float = MOBILE_DURATION,
                            spec: PlannerSpec | None = None) -> Scenario:
    """The world of ``mobile_reach`` with the goal (a product) carried along the shelf at 2-5 cm/s while the
    robot approaches (module docstring), deterministic for ``seed``."""
    world = mobile_world(robot, seed, spec)
    rng = np.random.default_rng([seed, 2])
    velocity = rng.uniform(*MOBILE_PICKING_SPEED) * rng.choice([-1.0, 1.0]) * world.along
    travel = min(MOBILE_GOAL_HALF_SPAN, 0.5 * np.linalg.norm(velocity) * MOBILE_DURATION)
    start = world.goal(-travel * np.sign(velocity @ world.along))
    return _mobile_scenario("mobile_picking", robot, seed, world, start, duration, spec,
                            Linear(_floats(np.r_[velocity, 0.0])))


BUILTIN = {"ring": ring_scenario, "table": table_scenario, "dynamic": dynamic_scenario, "shelf": shelf_scenario,
           "tracking": tracking_scenario, "mobile_reach": mobile_reach_scenario,
           "mobile_picking": mobile_picking_scenario}
#: the built-in scenarios of a robot on a mobile base (the others are a fixed-base arm's)
MOBILE_SCENARIOS = ("mobile_reach", "mobile_picking")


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
    d = _keys(d, "scenario", {"name", "duration", "start", "goal", "table", "seed", *(k.port for k in KINDS)},
              {"goal"})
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
        direction = _floats(dvec if abs(np.linalg.norm(dvec) - 1.0) <= 1e-12 else _unit(dvec))
    goal_path = None if g.get("path") is None else _motion(g["path"], "goal.path")
    obstacles, motions = [], []
    sphere = by_port("obstacles")
    for i, o in enumerate(_entries(d, "obstacles", sphere.limit, sphere.spec_field)):
        obstacles.append(sphere.parse_entry(o, f"obstacles[{i}]", ScenarioError))
        motions.append(None if o.get("motion") is None else _motion(o["motion"], f"obstacles[{i}].motion"))
    rows = {k.port: tuple(k.parse_entry(e, f"{k.port}[{i}]", ScenarioError)
                          for i, e in enumerate(_entries(d, k.port, k.limit, k.spec_field)))
            for k in KINDS if k is not sphere}   # spheres have motions: above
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
    duration = check_duration(d.get("duration", DEFAULT_DURATION))
    seed = d.get("seed")
    if seed is not None:
        seed = validation.integer(seed, "seed", error=ScenarioError)
    return Scenario(str(d.get("name", default_name)), start, _vec(g["position"], "goal.position"), direction,
                    tuple(obstacles), table, duration, seed, motions=tuple(motions), planes=planes,
                    boxes=boxes, goal_path=goal_path, others=tuple((p, r) for p, r in rows.items() if r))


def load_scenario_file(path: str | Path, robot: Robot, spec: PlannerSpec | None = None) -> Scenario:
    """A scenario from a YAML file (format in the module docstring); ``spec`` gives the default start pose."""
    p = Path(path)
    if not p.is_file():
        where = "is a folder" if p.is_dir() else "does not exist"
        raise ScenarioError(f"scenario file {str(path)!r} {where}; use {', '.join(BUILTIN)} or a YAML file")
    data = validation.load_yaml_file(p, "scenario file", error=ScenarioError)
    try:
        return scenario_from_dict(data, robot, default_name=p.stem, spec=spec)
    except ScenarioError as e:
        raise ScenarioError(f"{p}: {e}") from None


def save_scenario_file(path: str | Path, scenario: Scenario) -> None:
    """Write ``scenario`` in the YAML form that :func:`load_scenario_file` reads."""
    Path(path).write_text(yaml.safe_dump(scenario.to_dict(), sort_keys=False))


def make_scenario(name_or_file: str | Path, robot: Robot, seed: int = 0, duration: float | None = None, *,
                  spec: PlannerSpec | None = None, strict: bool = True) -> Scenario:
    """A built-in scenario (:data:`BUILTIN`) with ``seed``, or a YAML file; ``duration`` overrides the
    scenario's. ``spec`` is the planner's spec [the shipped spec of the robot's name, when there is one]: its
    setup section and collision spheres decide the start pose, goal regions and feasibility.

    A built-in scenario is drawn until it is feasible for the spec (:func:`check_scenario`; ``draws`` records
    how many draws it took). A file's scenario is checked once: when it is infeasible, ``strict`` raises, else
    the reason is kept in ``unreachable`` (``fabgen sim`` warns and runs it).

    Raises:
        ScenarioError: an unknown scenario, an invalid file, a duration outside ``(0, MAX_DURATION]`` s, a
            built-in scenario with no feasible draw, or (``strict``) an infeasible file.
    """
    key = str(name_or_file)
    length = {} if duration is None else {"duration": check_duration(duration)}
    if key in BUILTIN:
        return BUILTIN[key](robot, seed, spec=spec, **length)
    if not (key.endswith((".yaml", ".yml")) or Path(key).is_file()):
        raise ScenarioError(f"unknown scenario {key!r}; use one of {', '.join(BUILTIN)} or a YAML file")
    sc = replace(load_scenario_file(key, robot, spec), **length)
    checked = _spec_for(robot, spec)
    if checked is not None and robot.base is None:
        reason = check_scenario(sc, robot, checked, np.random.default_rng(0))
        if reason is not None and strict:
            raise ScenarioError(f"{key}: infeasible for spec {checked.name}'s collision spheres: {reason}; move the "
                                "goal or the obstacles (fabgen sim runs it anyway and shows the episode)")
        sc = replace(sc, unreachable=reason)
    return sc

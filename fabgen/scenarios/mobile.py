"""The built-in scenarios of a mobile manipulator, ``mobile_reach``, ``mobile_picking`` and ``mobile_blocked``, and
their world.

World frame, the floor ``z = 0`` given as the plane ``z >= 0``; the robot starts at rest with its base's reference
point at the origin heading +x and the arm in its travel pose, the Panda's ring start pose, which holds the hand
1.33 m high over the base. Each scenario is randomized by a seed (the same seed gives the same scenario):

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
* ``mobile_blocked``: the world of ``mobile_reach`` (the same seed, the same goal) with a blocker across the
  straight way, which a reactive planner stalls before: a box wall (width uniform in
  :data:`MOBILE_WALL_WIDTH` across the way, height in :data:`MOBILE_WALL_HEIGHT`, :data:`MOBILE_WALL_THICKNESS`
  thick) or a sphere on the floor (radius in :data:`MOBILE_BLOCKER_RADIUS`), each with probability one half,
  centred on the way's line at a distance uniform in :data:`MOBILE_BLOCKER_AT` from the start; the spheres and
  the crate nearer to it than :data:`MOBILE_BLOCKER_ROOM` (surface to surface) are left out, so that there is
  room to go around, and a wall takes the crate's place (the shipped spec's two box slots). Its episodes last
  :data:`MOBILE_BLOCKED_DURATION` (the way around is longer). A route
  (:mod:`fabgen.sim.route`) finds it.

Every generated mobile world is feasible: the start and the goal line are clear of the obstacles by
construction, and :func:`mobile_feasible` checks that the goal lies within :data:`MOBILE_REACH_FRACTION` of the
arm's reach (:attr:`MobileGoal.reach`, the Panda's 0.855 m) of the arm's first joint when the base is parked
before the shelf, facing it, its footprint's front :data:`MOBILE_PARK_GAP` from the shelf's face (a robot whose
arm is too short for the goal region is refused with a :class:`ScenarioError`). Only a robot on a mobile base
(``boxer_panda``) is offered these scenarios, and only these (:mod:`fabgen.scenarios.setups`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..bases import BASE_JOINTS
from ..robot import Robot
from ..spec import PlannerSpec
from .durations import MOBILE_DURATION
from .model import Scenario, floats
from .motions import Linear, Motion
from .setups import ScenarioError, robot_setup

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
    shelf = floats(centre) + (top / 2, depth / 2, width / 2, top / 2, float(facing))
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
    obstacles = tuple(floats(c) + (r, r) for c, r, _ in placed[1:])
    return MobileWorld(middle, float(height), axis, along,
                       (shelf, floats(crate) + (float(half[2]),) + floats(half) + (crate_yaw,)), obstacles)


def _segment_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    """Distance of the point ``p`` from the segment ``a b`` (in the plane)."""
    t = np.clip((p - a) @ (b - a) / ((b - a) @ (b - a)), 0.0, 1.0)
    return float(np.linalg.norm(p - a - t * (b - a)))


def _mobile_scenario(name: str, robot: Robot, seed: int, world: MobileWorld, goal: np.ndarray, duration: float,
                     spec: PlannerSpec | None, path: Motion | None = None) -> Scenario:
    return Scenario(name, robot_setup(robot, spec=spec).start, floats(goal), floats(np.r_[world.axis, 0.0]),
                    world.obstacles, None, duration, seed, planes=(MOBILE_FLOOR,), boxes=world.boxes,
                    goal_path=path)


def mobile_reach_scenario(robot: Robot, seed: int, duration: float = MOBILE_DURATION,
                          spec: PlannerSpec | None = None) -> Scenario:
    """Driving past obstacles on the floor to a shelf 3-4 m away and reaching a goal on it (module docstring),
    deterministic for ``seed``."""
    world = mobile_world(robot, seed, spec)
    offset = np.random.default_rng([seed, 1]).uniform(-MOBILE_REACH_SPAN, MOBILE_REACH_SPAN)
    return _mobile_scenario("mobile_reach", robot, seed, world, world.goal(offset), duration, spec)


#: mobile_blocked (module docstring): the wall's width across the way, its height and thickness [m], the sphere's
#: radius [m], the blocker's distance from the start along the way [m], the room kept free about it [m] and the
#: episode's length [s]
MOBILE_WALL_WIDTH = (1.0, 1.6)
MOBILE_WALL_HEIGHT = (0.4, 0.6)
MOBILE_WALL_THICKNESS = 0.2
MOBILE_BLOCKER_RADIUS = (0.25, 0.4)
MOBILE_BLOCKER_AT = (1.4, 2.0)
MOBILE_BLOCKER_ROOM = 1.3
MOBILE_BLOCKED_DURATION = 40.0


def mobile_blocked_scenario(robot: Robot, seed: int, duration: float = MOBILE_BLOCKED_DURATION,
                            spec: PlannerSpec | None = None) -> Scenario:
    """``mobile_reach``'s world and goal with a wall or a sphere across the straight way (module docstring),
    deterministic for ``seed``."""
    world = mobile_world(robot, seed, spec)
    offset = np.random.default_rng([seed, 1]).uniform(-MOBILE_REACH_SPAN, MOBILE_REACH_SPAN)
    rng = np.random.default_rng([seed, 3])
    way = world.middle / np.linalg.norm(world.middle)
    centre = rng.uniform(*MOBILE_BLOCKER_AT) * way
    if rng.uniform() < 0.5:
        width, height = rng.uniform(*MOBILE_WALL_WIDTH), rng.uniform(*MOBILE_WALL_HEIGHT)
        yaw = float(np.arctan2(way[1], way[0]))
        blocker_box = floats(centre) + (height / 2, MOBILE_WALL_THICKNESS / 2, width / 2, height / 2, yaw)
        reach, blocker_sphere = float(np.hypot(MOBILE_WALL_THICKNESS, width) / 2), None
    else:
        r = float(rng.uniform(*MOBILE_BLOCKER_RADIUS))
        blocker_box, blocker_sphere, reach = None, floats(centre) + (r, r), r

    def clear(xy, radius: float) -> bool:
        return float(np.linalg.norm(np.asarray(xy[:2]) - centre)) >= reach + radius + MOBILE_BLOCKER_ROOM

    obstacles = tuple(o for o in world.obstacles if clear(o, o[3])) + \
        ((blocker_sphere,) if blocker_sphere is not None else ())
    shelf, crate = world.boxes
    if blocker_box is not None:   # the wall takes the crate's place (the shipped spec's two box slots)
        boxes = (shelf, blocker_box)
    else:
        boxes = (shelf,) + ((crate,) if clear(crate, float(np.hypot(crate[3], crate[4]))) else ())
    blocked = MobileWorld(world.middle, world.height, world.axis, world.along, boxes, obstacles)
    return _mobile_scenario("mobile_blocked", robot, seed, blocked, world.goal(offset), duration, spec)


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
                            Linear(floats(np.r_[velocity, 0.0])))

"""Per-robot setups of the built-in scenarios: the start pose and the goal regions.

A robot's setup comes from, in this order (later sources fill what earlier ones leave out):

1. the spec's ``setup`` section (:class:`fabgen.spec.SetupSpec`: start pose, ring/table/shelf goal boxes);
2. fabgen's table :data:`ROBOT_SETUPS` for the robots it ships specs for (the Panda's are the paper's; the UR5,
   xArm7 and iiwa7 boxes keep every goal reachable with the tool axis along the approach direction);
3. for any other fixed-base arm, a setup derived from the robot and the spec's collision spheres
   (:func:`derive_setup`), the Panda's scaled to the arm:

   * the arm's reach ``R``: the largest distance of the goal link's origin from the shoulder (the frame of the
     second actuated joint) over :data:`REACH_SAMPLES` seeded random configurations; the Panda's, measured the
     same way, is :data:`PANDA_SAMPLED_REACH`; the scale is ``s = R / PANDA_SAMPLED_REACH``;
   * a point ``p`` of the Panda's setup maps to ``o + s (p - o_panda)`` (boxes: both corners), where ``o`` is
     the point of the first joint's vertical axis (its frame's x, y) at the shoulder's height, ``o_panda`` the
     Panda's (:data:`PANDA_SHOULDER`): an arm whose shoulder sits beside its base axis (the UR arms) gets boxes
     centred on the base axis as the Panda's;
   * the goal boxes are checked at their centre and corners (:func:`_box_points`): a collision-free pose with the
     goal link there and the scenario's tool axis (ring, shelf: +x; table: -z above the table top) must exist
     (:mod:`fabgen.scenarios.feasibility`); while one is missing, the box shrinks by :data:`SHRINK` about its centre
     and its centre moves :data:`PULL` of the way towards the shoulder (at most :data:`SHRINK_STEPS` times);
   * the start pose holds the tool above and behind the goal region, pointing forward, as the Panda's does: a
     collision-free pose (self-collision pairs, the table top) :data:`START_LIMIT_MARGIN` inside the joint
     limits (a prismatic joint's margin in metres: :func:`fabgen.scenarios.feasibility.limit_margins`), nearest
     to the middle of the joint ranges (of the poses found from every initial guess), whose goal
     link is within :data:`START_TOLERANCE` of the mapped Panda start position (:data:`PANDA_START_TOOL`) with
     the tool along +x; when there is none, the target moves :data:`PULL` of the way towards the shoulder, up to
     :data:`SHRINK_STEPS` times;
   * the table scenario's obstacle region is the Panda's mapped in x and y (its heights stay), its obstacle radii
     the Panda's times ``min(1, s)`` (a smaller arm gets smaller clutter), and its goal height
     :data:`TABLE_GOAL_Z` or, for a tool whose spheres reach farther along the tool axis than
     ``TABLE_GOAL_Z - TABLE_TOOL_CLEARANCE`` beyond the goal link (a gripper whose goal frame is at its wrist),
     that reach plus :data:`TABLE_TOOL_CLEARANCE` (:func:`tool_reach`).

   A robot on a mobile base gets the Panda's mobile goal region and its mid-range arm pose.

A built-in scenario that the robot's setup does not offer (the fixed-arm scenarios for a robot on a mobile base,
the mobile ones for an arm) is refused with a :class:`ScenarioError` naming the ones offered.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from ..robot import Robot
from ..spec import PlannerSpec, SetupSpec, start_problem
from .durations import ScenarioError
from .feasibility import World, goal_pose_problem

Vec3 = tuple[float, float, float]


@dataclass(frozen=True)
class MobileGoal:
    """Where the mobile scenarios put the shelf's goal, for a robot on a mobile base (see
    :mod:`fabgen.scenarios.mobile`).

    Attributes:
        distance: (low, high) horizontal distance [m] of the goal line's middle from the start (the origin).
        bearing: the largest angle [rad] of that point's direction from the start heading (+x), either side.
        height: (low, high) of the goal's height above the floor [m].
        reach: the arm's reach [m]: the largest distance of the goal link from the arm's first joint frame (the
            feasibility check, :func:`fabgen.scenarios.mobile.mobile_feasible`).
    """

    distance: tuple[float, float]
    bearing: float
    height: tuple[float, float]
    reach: float


#: reaching-on-table scenario: the table top at the base height, the goal just above it
TABLE_TOP = 0.0
TABLE_GOAL_Z = 0.14
#: the table scenario's obstacle radii, the Panda's [m]
TABLE_RADIUS_RANGE = (0.05, 0.15)
#: how far [m] a derived table goal keeps the tool's spheres above the table top
TABLE_TOOL_CLEARANCE = 0.03
#: the table scenario's region of obstacle centres, the Panda's [m]
TABLE_OBSTACLE_LOW = (0.2, -0.7, 0.0)
TABLE_OBSTACLE_HIGH = (1.0, 0.7, 0.2)


@dataclass(frozen=True)
class RobotSetup:
    """Per-robot start pose and goal regions of the built-in scenarios; a scenario whose region is ``None`` is
    not offered for the robot (the fixed-arm scenarios for a robot on a mobile base, the mobile ones for an arm).

    Attributes:
        start: start joint positions (planner order).
        ring_goal: (low, high) corners of the ring scenario's goal box [m] (also dynamic and tracking).
        table_goal: (low, high) of the table scenario's goal x, y [m].
        shelf: (low, high) of the shelf's front-edge centre x, y and bottom board top z [m].
        mobile: the goal region of ``mobile_reach`` and ``mobile_picking``.
        table_obstacles: (low, high) of the table scenario's obstacle centres [m].
        table_goal_z: the table scenario's goal height [m].
        table_radii: (low, high) of the table scenario's obstacle radii [m].
        source: where the setup comes from: ``fabgen`` (:data:`ROBOT_SETUPS`), ``derived``, ``spec``, or
            ``spec + derived`` / ``spec + fabgen`` when the spec gives part of it.
        unavailable: (field, reason) of each derived goal box that could not be fitted (its field is ``None``).
    """

    start: tuple[float, ...]
    ring_goal: tuple[Vec3, Vec3] | None = None
    table_goal: tuple[tuple[float, float], tuple[float, float]] | None = None
    shelf: tuple[Vec3, Vec3] | None = None
    mobile: MobileGoal | None = None
    table_obstacles: tuple[Vec3, Vec3] = (TABLE_OBSTACLE_LOW, TABLE_OBSTACLE_HIGH)
    table_goal_z: float = TABLE_GOAL_Z
    table_radii: tuple[float, float] = TABLE_RADIUS_RANGE
    source: str = "fabgen"
    unavailable: tuple[tuple[str, str], ...] = ()


_PANDA_RING = ((0.5, -0.2, 0.6), (0.7, 0.2, 0.7))
_PANDA_TABLE = ((0.4, -0.5), (0.8, 0.5))
_PANDA_SHELF = ((0.45, -0.2, 0.3), (0.55, 0.2, 0.45))
_PANDA_START = (0.0, -1.0, 0.0, -1.501, 0.0, 1.8675, 0.0)
#: the Panda's reach, 855 mm (Franka Emika's data sheet)
PANDA_REACH = 0.855
_MOBILE_GOAL = MobileGoal(distance=(3.0, 3.9), bearing=0.2, height=(0.6, 1.0), reach=PANDA_REACH)

ROBOT_SETUPS: dict[str, RobotSetup] = {
    "panda": RobotSetup(_PANDA_START, _PANDA_RING, _PANDA_TABLE, _PANDA_SHELF),
    # tool0 at (0.15, 0.10, 0.75), pointing +x, elbow up
    "ur5": RobotSetup((-0.15, -1.87, 0.77, 1.1, 1.42, 0.0), ((0.4, -0.2, 0.4), (0.6, 0.2, 0.5)),
                      ((0.35, -0.35), (0.6, 0.35)), ((0.3, -0.15, 0.25), (0.4, 0.15, 0.35))),
    # link_eef at (0.05, 0.0, 0.80), pointing +x
    "xarm7": RobotSetup((0.0, -1.15, 0.0, 1.17, 0.0, 0.75, 0.0), ((0.35, -0.2, 0.4), (0.55, 0.2, 0.5)),
                        ((0.3, -0.3), (0.55, 0.3)), ((0.25, -0.15, 0.25), (0.35, 0.15, 0.35))),
    # iiwa_link_ee (the flange) at (0.15, 0.0, 0.81), pointing +x, the elbow up (a seeded IK on fabgen's FK: the
    # flange's position and tool axis, near the middle of the joint ranges, 0.2 rad inside them); with the manual
    # parameters 8/10 ring and 9/10 table seeds (0-9) reach the goal without contact
    "iiwa7": RobotSetup((0.0, -0.888, 0.0, -1.894, 0.0, 0.565, 0.0), ((0.4, -0.2, 0.4), (0.6, 0.2, 0.5)),
                        ((0.35, -0.3), (0.6, 0.3)), ((0.3, -0.15, 0.25), (0.4, 0.15, 0.35))),
    # the Boxer at the origin heading +x, the Panda in its ring start pose (the hand 1.33 m above the floor over
    # the base, pointing forward): the travel pose of the mobile scenarios
    "boxer_panda": RobotSetup((0.0, 0.0, 0.0) + _PANDA_START, mobile=_MOBILE_GOAL),
}

#: the field of :class:`RobotSetup` that each built-in scenario needs
SETUP_FIELDS = {"ring": "ring_goal", "table": "table_goal", "dynamic": "ring_goal", "shelf": "shelf",
                "tracking": "ring_goal", "circle": "ring_goal", "arm_trap": "table_goal", "perceived": "table_goal", "mobile_reach": "mobile", "mobile_picking": "mobile",
                "mobile_blocked": "mobile"}

#: the Panda's shoulder (its second joint's frame) [m] and the hand's position at the start pose [m], by
#: fabgen's FK of the shipped spec
PANDA_SHOULDER = (0.0, 0.0, 0.333)
PANDA_START_TOOL = (0.0134, 0.0, 1.0141)
#: seeded random configurations of the reach estimate, and the Panda's reach (panda_hand from the shoulder) by it
REACH_SAMPLES = 4000
PANDA_SAMPLED_REACH = 0.8576
#: a derived box's shrink factor per step, how far its centre (or the start target) moves to the shoulder per step,
#: and the most steps
SHRINK = 0.8
PULL = 0.1
SHRINK_STEPS = 6
#: how far inside its revolute joints' limits a derived start pose stays [rad] (a prismatic joint's:
#: limit_margins), and how far its goal link may be from
#: the target [m]
START_LIMIT_MARGIN = 0.2
START_TOLERANCE = 0.1
#: the ring and shelf scenarios' nominal tool axis and the table's
FORWARD = (1.0, 0.0, 0.0)
DOWN = (0.0, 0.0, -1.0)


def shoulder_position(robot: Robot, q=None) -> np.ndarray:
    """The frame origin of the robot's second actuated joint (its first when it has one) at ``q`` [mid-range]."""
    joint = robot.joint_names[1 if robot.dof > 1 else 0]
    _, p = robot.fk_function([joint])(robot.neutral() if q is None else np.asarray(q, dtype=float))
    return np.array(p, dtype=float).ravel()


def sampled_reach(robot: Robot, link: str, samples: int = REACH_SAMPLES, seed: int = 0) -> float:
    """The largest distance [m] of ``link``'s origin from :func:`shoulder_position` over ``samples`` seeded
    random configurations (the shoulder moves with the configuration for an arm whose first joint offsets it)."""
    rng = np.random.default_rng(seed)
    Q = np.array([robot.random_configuration(rng) for _ in range(samples)]).T
    f = robot.fk_function([robot.joint_names[1 if robot.dof > 1 else 0], link]).map(samples)
    _, shoulder, _, tool = f(Q)
    return float(np.linalg.norm(np.array(tool) - np.array(shoulder), axis=0).max())


def tool_reach(robot: Robot, spec: PlannerSpec) -> float:
    """How far [m] the spheres that move with the goal link (their links hang on its joint) reach beyond the goal
    link's origin along the tool axis (the spec's orientation axis; 0 without one)."""
    if spec.goal.orientation is None:
        return 0.0
    frames = robot.model.frames
    goal = frames[robot.frame_id(spec.goal.link)]
    axis = np.array(spec.goal.orientation.axis)
    reach = 0.0
    for sphere in spec.collision_spheres:
        f = frames[robot.frame_id(sphere.link)]
        if f.parentJoint == goal.parentJoint:
            centre = goal.placement.actInv(f.placement.act(np.array(sphere.offset, dtype=float)))
            reach = max(reach, float(centre @ axis) + sphere.radius)
    return reach


def _box_points(low, high) -> np.ndarray:
    """A box's centre and corners."""
    low, high = np.asarray(low, dtype=float), np.asarray(high, dtype=float)
    corners = np.array(np.meshgrid(*zip(low, high), indexing="ij")).reshape(len(low), -1).T
    return np.vstack([(low + high) / 2, corners])


def _reachable(robot: Robot, spec: PlannerSpec, points: np.ndarray, direction, world: World, start) -> bool:
    """Whether a collision-free goal pose exists at every point (with the tool along ``direction``)."""
    problem = goal_pose_problem(robot, spec, world, orientation=True)
    rng = np.random.default_rng(0)
    return all(problem.solve(p, direction, world, [start, robot.neutral()], q_ref=robot.neutral(), rng=rng).feasible
               for p in points)


def _fit_box(robot: Robot, spec: PlannerSpec, low, high, shoulder: np.ndarray, direction, world: World, start,
             what: str, z: float | None = None) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """Shrink the box ``(low, high)`` towards the shoulder until every point of :func:`_box_points` is reachable
    (``z``: the height of a 2-D box's goals)."""
    low, high = np.asarray(low, dtype=float), np.asarray(high, dtype=float)
    for _ in range(SHRINK_STEPS + 1):
        points = _box_points(low, high)
        goals = points if z is None else np.c_[points, np.full(len(points), z)]
        if _reachable(robot, spec, goals, direction, world, start):
            return tuple(map(float, low)), tuple(map(float, high))
        centre, half = (low + high) / 2, SHRINK * (high - low) / 2
        centre = centre + PULL * (shoulder[:len(centre)] - centre)
        low, high = centre - half, centre + half
    raise ScenarioError(f"robot {robot.name}: no {what} goal box near the Panda's, scaled to the arm, is reachable "
                        f"with collision-free poses of spec {spec.name}'s spheres; give the spec a setup section "
                        f"with a setup.{what}_goal box that the arm reaches")


def _start_pose(robot: Robot, spec: PlannerSpec, target: np.ndarray, shoulder: np.ndarray) -> np.ndarray:
    """The derived start pose (module docstring)."""
    table = World(planes=np.array([[0.0, 0.0, 1.0, TABLE_TOP]]))
    problem = goal_pose_problem(robot, spec, table, orientation=True, limit_margin=START_LIMIT_MARGIN,
                                position_tolerance=START_TOLERANCE)
    rng = np.random.default_rng(0)
    for _ in range(SHRINK_STEPS + 1):
        result = problem.solve(target, FORWARD, table, [robot.neutral()], rng=rng, nearest=True)
        if result.feasible:
            return result.q
        target = target + PULL * (shoulder - target)
    raise ScenarioError(f"robot {robot.name}: found no collision-free start pose of spec {spec.name}'s spheres "
                        f"with the tool near the Panda's start, scaled to the arm (above the shoulder), pointing "
                        f"forward (the closest violates {result.what} by {result.violation:.3g}); give the spec a "
                        "setup section with setup.start")


_DERIVED: dict[str, RobotSetup] = {}


def derive_setup(robot: Robot, spec: PlannerSpec) -> RobotSetup:
    """The setup of a fixed-base arm that fabgen has none for (module docstring); cached per spec. What the
    spec's setup section gives is taken as it is, key by key, and not derived (a given start is the start of the
    derived boxes' poses); a goal box that no shrunk box fits is ``None``, with the reason in
    :attr:`RobotSetup.unavailable` (the scenarios that need it say it)."""
    key = spec.hash()
    if key in _DERIVED:
        return _DERIVED[key]
    given = spec.setup if spec.setup is not None else SetupSpec()
    shoulder = shoulder_position(robot)
    _, base_axis = robot.fk_function([robot.joint_names[0]])(robot.neutral())
    origin = np.r_[np.array(base_axis, dtype=float).ravel()[:2], shoulder[2]]
    s = sampled_reach(robot, spec.goal.link) / PANDA_SAMPLED_REACH

    def mapped(p) -> np.ndarray:
        p = np.asarray(p, dtype=float)
        return origin[:len(p)] + s * (p - np.asarray(PANDA_SHOULDER)[:len(p)])

    start = (np.asarray(given.start, dtype=float) if given.start is not None
             else _start_pose(robot, spec, mapped(PANDA_START_TOOL), shoulder))
    free = World()
    table = World(planes=np.array([[0.0, 0.0, 1.0, TABLE_TOP]]))
    goal_z = (given.table_goal_z if given.table_goal_z is not None
              else max(TABLE_GOAL_Z, TABLE_TOP + tool_reach(robot, spec) + TABLE_TOOL_CLEARANCE))
    boxes: dict[str, Any] = {}
    unavailable: dict[str, str] = {}
    fits = {"ring_goal": (_PANDA_RING, FORWARD, free, None), "table_goal": (_PANDA_TABLE, DOWN, table, goal_z)}
    for name, (box, direction, world, z) in fits.items():
        if getattr(given, name) is not None:
            boxes[name] = getattr(given, name)
            continue
        try:
            boxes[name] = _fit_box(robot, spec, mapped(box[0]), mapped(box[1]), shoulder, direction, world, start,
                                   name.removesuffix("_goal"), z=z)
        except ScenarioError as e:
            boxes[name], unavailable[name] = None, str(e)
    shelf = given.shelf if given.shelf is not None else \
        tuple(tuple(map(float, mapped(corner))) for corner in _PANDA_SHELF)
    obstacles_low = np.r_[mapped(TABLE_OBSTACLE_LOW[:2]), TABLE_OBSTACLE_LOW[2]]
    obstacles_high = np.r_[mapped(TABLE_OBSTACLE_HIGH[:2]), TABLE_OBSTACLE_HIGH[2]]
    radii = tuple(float(r * min(1.0, s)) for r in TABLE_RADIUS_RANGE)
    setup = RobotSetup(tuple(map(float, start)), boxes["ring_goal"], boxes["table_goal"], shelf,
                       table_obstacles=(tuple(map(float, obstacles_low)), tuple(map(float, obstacles_high))),
                       table_goal_z=float(goal_z), table_radii=radii,
                       source="spec + derived" if given.to_dict() else "derived",
                       unavailable=tuple(unavailable.items()))
    _DERIVED[key] = setup
    return setup


#: the fields of :class:`RobotSetup` that a spec's setup section may give
_GIVEN = ("start", "ring_goal", "table_goal", "shelf", "table_goal_z")


def _own_setup(robot: Robot, spec: PlannerSpec | None) -> RobotSetup:
    """The robot's entry of :data:`ROBOT_SETUPS` with the spec's setup section over it key by key, else a
    derived setup (an arm with a spec: :func:`derive_setup`, which takes the section's keys itself) or the
    mid-range pose with the Panda's regions (a robot on a mobile base; an arm without a spec)."""
    setup = ROBOT_SETUPS.get(robot.name)
    if setup is None or len(setup.start) != robot.dof:
        start = tuple(float(v) for v in robot.neutral())
        if robot.base is not None:
            setup = RobotSetup(start, mobile=_MOBILE_GOAL, source="derived")
        elif spec is None:
            setup = RobotSetup(start, _PANDA_RING, _PANDA_TABLE, _PANDA_SHELF, source="derived")
        else:
            return derive_setup(robot, spec)
    given = spec.setup if spec is not None else None
    fields = {k: getattr(given, k) for k in _GIVEN if given is not None and getattr(given, k) is not None}
    return replace(setup, **fields, source=f"spec + {setup.source}") if fields else setup


def robot_setup(robot: Robot, scenario: str | None = None, spec: PlannerSpec | None = None) -> RobotSetup:
    """The robot's setup (module docstring): the spec's ``setup`` section over the robot's own setup.

    Raises:
        ScenarioError: ``scenario`` (a built-in scenario's name) is not offered for the robot, or the spec's
            setup.start is outside the joint limits.
    """
    given = spec.setup if spec is not None else None
    if given is not None and all(getattr(given, k) is not None for k in ("start", "ring_goal", "table_goal", "shelf")):
        setup = RobotSetup(given.start, given.ring_goal, given.table_goal, given.shelf, source="spec")
        if given.table_goal_z is not None:
            setup = replace(setup, table_goal_z=given.table_goal_z)
    else:
        setup = _own_setup(robot, spec)
    if given is not None and given.start is not None:
        if start_problem(given.start, robot) is not None:
            raise ScenarioError(f"spec {spec.name}: setup.start {list(given.start)} is not {robot.dof} joint "
                                f"positions within the joint limits [{robot.q_min.tolist()}, {robot.q_max.tolist()}]")
    field = SETUP_FIELDS.get(scenario)
    if field is not None and getattr(setup, field) is None:
        reason = dict(setup.unavailable).get(field)
        if reason is not None:
            raise ScenarioError(f"scenario {scenario!r}: {reason}")
        offered = ", ".join(name for name, f in SETUP_FIELDS.items() if getattr(setup, f) is not None)
        kind = (f"a robot on a {robot.base.kind} base" if robot.base is not None else "a fixed-base arm")
        raise ScenarioError(f"scenario {scenario!r} is not offered for robot {robot.name} ({kind}); use one of "
                            f"{offered} or a YAML file")
    return setup

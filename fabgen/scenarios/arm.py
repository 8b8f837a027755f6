"""The built-in scenarios of a fixed-base arm: ``ring``, ``table``, ``dynamic``, ``shelf``, ``tracking``,
``circle``, ``arm_trap`` and ``perceived``.

Each is randomized by a seed (``numpy.random.default_rng(seed)``; the same seed gives the same scenario). The
paper's two experiments, as the public tuning harness (optuna_fabrics) builds them:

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

* ``circle``: the goal goes round a circle of radius :data:`CIRCLE_RADIUS` (0.15 m) at :data:`CIRCLE_SPEED`
  (0.2 m/s, a lap in 4.7 s; :class:`~fabgen.scenarios.motions.Circular`) about a centre uniform in the ring goal
  box (shrunk by the radius where it is wide enough), in a plane of uniformly random normal; it starts at
  ``c + r e``, ``e`` the plane's direction nearest the horizontal ``k x e_z``; the tool axis along the normal
  ``k``, signed away from the base and down (``k . (u_xy - e_z) >= 0``, ``u_xy`` the centre's horizontal
  direction); no obstacles. A draw is kept only when the circle can be followed within the joint velocity limits
  (:func:`lap_speed`: a lap of damped least-squares inverse kinematics from the goal pose nearest the start needs
  at most :data:`CIRCLE_SPEED_SHARE` of every joint's limit, and keeps the joints :data:`CIRCLE_LIMIT_MARGIN`
  inside their ranges), else the plane is drawn again (up to :data:`CIRCLE_DRAWS` times). With the tool held
  along +x instead (the tracking scenario's), a circle in most planes passes near a wrist singularity or limit,
  where it needs several times the limits (no planner follows it there).

A goal a reactive planner stalls at (a way around: :mod:`fabgen.sim.arm_route`):

* ``arm_trap``: the table scenario's table, tool down, the goal at a distance uniform in
  :data:`TRAP_GOAL_DISTANCE` from the base at a bearing uniform in ``+-`` :data:`TRAP_BEARING`; with even odds
  either a wall (a box on the table, :data:`TRAP_WALL_THICKNESS` thick, as high as :data:`TRAP_WALL_HEIGHT`, as
  wide as :data:`TRAP_WALL_WIDTH`, facing the base) :data:`TRAP_WALL_GAP` before the goal, the goal at a height
  in :data:`TRAP_GOAL_HEIGHT` (lower, the Panda's hand has no pose behind such a wall), or at the table
  scenario's goal height inside a U of three such walls around the goal (inner width :data:`TRAP_U_INNER`, as
  high as :data:`TRAP_U_HEIGHT`: the forearm must pass over the near wall with the hand down inside), open away
  from the base. No sphere obstacles; sized for the Panda (other arms get the same numbers). The arm
  starts with its hand low before the (near) wall: the collision-free pose nearest the setup's start with the
  hand :data:`TRAP_START_BEFORE` before the wall's face along the bearing at :data:`TRAP_START_HEIGHT`, tool down
  (the setup's start where there is none), so that the attractor pulls the hand into the wall.

A perceived world (what a camera sees, :mod:`fabgen.sim.camera`; the planner plans against its field, or against
the true primitives where it is told them):

* ``perceived``: the table scenario's goal and table; on the table two crates (boxes, half extents in
  :data:`PERCEIVED_CRATE_HALF`, yawed), a cone and a rock (:class:`~fabgen.mesh.Prop` meshes, which a planner of
  primitives gets as the boxes that cover them), each placed uniformly in the table's obstacle box, clear of the
  goal and of each other; above it two spheres (radius in :data:`PERCEIVED_SPHERE_RADIUS`) moving back and forth
  (:class:`~fabgen.scenarios.motions.BackAndForth`, amplitude :data:`PERCEIVED_AMPLITUDE`, peak speed uniform in
  :data:`PERCEIVED_SPEED_RANGE`: 0.1 .. 0.3 m/s) across the way from the wrist to the goal, about points at
  :data:`PERCEIVED_SHARES` of it offset sideways by :data:`PERCEIVED_OFFSET` (a random side), at a height in
  :data:`PERCEIVED_HEIGHT`. Tool axis down (-z).

Start poses and goal boxes are per robot (:mod:`fabgen.scenarios.setups`): the spec's ``setup`` section, fabgen's
table :data:`~fabgen.scenarios.setups.ROBOT_SETUPS` (the Panda's are the paper's; the UR5, xArm7 and iiwa7 get
boxes that keep every goal reachable with the tool axis along the approach direction, and a start pose that, like
the Panda's, holds the tool above and behind the goal region, pointing forward), else a setup derived from the arm
and the spec's spheres. A robot on a mobile base is offered the mobile scenarios only
(:mod:`fabgen.scenarios.mobile`; a :class:`ScenarioError` names the scenarios offered).

Every scenario here is feasible for the planner's spec (:func:`~fabgen.scenarios.model.check_scenario`): the
generator draws its world again, continuing the seed's generator, until the start pose is collision-free and a
collision-free goal pose exists for the spec's collision spheres (:mod:`fabgen.scenarios.feasibility`), at most
:data:`MAX_DRAWS` times; :attr:`Scenario.draws` records how many it took. Without a spec (and no shipped spec of
the robot's name) the first draw is taken unchecked.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Callable

import numpy as np

from ..mesh import Prop
from ..robot import Robot
from ..spec import PlannerSpec, velocity_bounds
from ..world.kind import yaw_matrix
from . import cache as scenario_cache
from .model import DEFAULT_DURATION, Scenario, Table, check_scenario, floats, spec_to_check
from .motions import BackAndForth, Circular, Linear, Smooth
from .setups import TABLE_TOP, RobotSetup, ScenarioError, robot_setup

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
#: circle scenario: radius [m] and speed [m/s] of the goal's circle; the largest share of a joint's velocity
#: limit a lap may need, the margin [rad or m] it keeps from the joint limits, and the draws of a plane per world
CIRCLE_RADIUS = 0.15
CIRCLE_SPEED = 0.2
CIRCLE_SPEED_SHARE = 0.8
CIRCLE_LIMIT_MARGIN = 0.05
CIRCLE_DRAWS = 20
#: arm_trap scenario (sized for the Panda; other arms get the same numbers, a draw they cannot reach is drawn
#: again): the goal's distance from the base [m], bearing [rad] and height behind a wall [m]; a wall's height,
#: width, thickness and gap before the goal [m]; a U's inner width and its walls' height [m]
TRAP_GOAL_DISTANCE = (0.58, 0.68)
TRAP_GOAL_HEIGHT = (0.22, 0.3)
TRAP_BEARING = 0.5
TRAP_WALL_HEIGHT = (0.3, 0.4)
TRAP_WALL_WIDTH = (0.5, 0.7)
TRAP_WALL_THICKNESS = 0.04
TRAP_WALL_GAP = (0.2, 0.25)
TRAP_U_INNER = 0.36
TRAP_U_HEIGHT = (0.2, 0.25)
#: where the arm starts: its hand this far [m] before the (near) wall's face, at this height [m]
TRAP_START_BEFORE = 0.16
TRAP_START_HEIGHT = 0.2
#: perceived scenario: two crates (boxes), a cone and a rock (props) on the table, two spheres moving back and
#: forth above it at a peak speed in PERCEIVED_SPEED_RANGE [m/s] with PERCEIVED_AMPLITUDE [m]
PERCEIVED_CRATE_HALF = (0.04, 0.08)
PERCEIVED_CONE = ((0.05, 0.09), (0.15, 0.3))         # radius, height [m]
PERCEIVED_ROCK = (0.06, 0.1)                          # radius [m]
PERCEIVED_SPHERE_RADIUS = (0.05, 0.08)
PERCEIVED_SPEED_RANGE = (0.1, 0.3)
PERCEIVED_AMPLITUDE = 0.15
PERCEIVED_HEIGHT = (0.25, 0.45)
#: where the moving spheres' sweeps lie: at these shares of the way from the wrist to the goal, their centres of
#: motion offset sideways by PERCEIVED_OFFSET [m] (their centres come within 0.15 .. 0.25 m of the way)
PERCEIVED_SHARES = (0.5, 0.85)
PERCEIVED_OFFSET = (0.3, 0.4)
#: the most draws of a built-in scenario's world until one is feasible (:func:`check_scenario`)
MAX_DRAWS = 20


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v)


def wrist_position(robot: Robot, q) -> np.ndarray:
    """Position of the frame of the robot's last actuated joint at ``q`` (the wrist: where the path of the
    dynamic scenario starts)."""
    _, p = robot.fk_function([robot.joint_names[-1]])(np.asarray(q, dtype=float))
    return np.array(p, dtype=float).ravel()


def _feasible_draw(name: str, robot: Robot, spec: PlannerSpec | None, seed: int, duration: float,
                   draw: Callable[[np.random.Generator, RobotSetup], Scenario]) -> Scenario:
    """The first of the worlds ``draw(rng, setup)`` gives (``rng`` seeded with ``seed``, each draw continuing it, so a
    seed's first draw is the scenario it always was; ``setup``: the robot's for scenario ``name``) that
    :func:`check_scenario` passes, with its number of draws; without a spec, the first draw unchecked. A feasible
    draw is kept on disk and read back on the next call with the same inputs (:mod:`fabgen.scenarios.cache`),
    before anything is drawn, set up or solved.

    Raises:
        ScenarioError: none of :data:`MAX_DRAWS` draws is feasible: the robot's goal region is out of reach.
    """
    checked = spec_to_check(robot, spec)
    entry = None
    if checked is not None:
        entry = scenario_cache.key(name, seed, duration, robot, checked, given=spec is not None)
        kept = scenario_cache.load(entry, robot, checked)
        if kept is not None:
            return kept
    rng = np.random.default_rng(seed)
    setup = robot_setup(robot, name, spec)
    if checked is None:
        return draw(rng, setup)
    check_rng = np.random.default_rng([seed, 3])
    for n in range(1, MAX_DRAWS + 1):
        sc = draw(rng, setup)
        reason = check_scenario(sc, robot, checked, check_rng)
        if reason is None:
            sc = replace(sc, draws=n)
            scenario_cache.store(entry, sc, robot, checked)
            return sc
    raise ScenarioError(f"scenario {name}, seed {seed}: none of {MAX_DRAWS} draws is feasible for spec {checked.name}'s "
                        f"collision spheres (the last: {reason}); the robot's goal region is out of its reach: give "
                        "the spec a setup section (docs/scenarios.md) with goal boxes that it reaches")


def ring_scenario(robot: Robot, seed: int, duration: float = DEFAULT_DURATION,
                  spec: PlannerSpec | None = None) -> Scenario:
    """reaching-in-ring (see the module docstring), deterministic for ``seed``."""

    def draw(rng: np.random.Generator, setup: RobotSetup) -> Scenario:
        goal = rng.uniform(setup.ring_goal[0], setup.ring_goal[1])
        yaw, pitch = rng.uniform(-RING_TILT, RING_TILT, size=2)
        cy, sy, cp, sp = np.cos(yaw), np.sin(yaw), np.cos(pitch), np.sin(pitch)
        normal = np.array([cy * cp, sy * cp, -sp])  # Rz(yaw) Ry(pitch) e_x
        u = _unit(np.cross(normal, [0.0, 0.0, 1.0]))
        v = np.cross(normal, u)
        angles = 2 * np.pi * np.arange(RING_SPHERES) / RING_SPHERES
        centres = goal + RING_RADIUS * (np.cos(angles)[:, None] * u + np.sin(angles)[:, None] * v)
        obstacles = tuple(floats(c) + (RING_SPHERE_RADIUS,) for c in centres)
        return Scenario("ring", setup.start, floats(goal), floats(normal), obstacles, None, duration, seed)

    return _feasible_draw("ring", robot, spec, seed, duration, draw)


def table_scenario(robot: Robot, seed: int, duration: float = DEFAULT_DURATION,
                   spec: PlannerSpec | None = None) -> Scenario:
    """reaching-on-table (see the module docstring), deterministic for ``seed``."""

    def draw(rng: np.random.Generator, setup: RobotSetup) -> Scenario:
        xy = rng.uniform(setup.table_goal[0], setup.table_goal[1])
        goal = (float(xy[0]), float(xy[1]), setup.table_goal_z)
        obstacles = []
        while len(obstacles) < TABLE_SPHERES:
            c = rng.uniform(*setup.table_obstacles)
            r = rng.uniform(*setup.table_radii)
            if np.hypot(c[0] - goal[0], c[1] - goal[1]) >= TABLE_GOAL_EXCLUSION:
                obstacles.append(floats(c) + (float(r),))
        return Scenario("table", setup.start, goal, (0.0, 0.0, -1.0), tuple(obstacles), Table(top=TABLE_TOP),
                        duration, seed)

    return _feasible_draw("table", robot, spec, seed, duration, draw)


def dynamic_scenario(robot: Robot, seed: int, duration: float = DEFAULT_DURATION,
                     spec: PlannerSpec | None = None) -> Scenario:
    """Spheres crossing the path from the start to the goal at constant velocity (see the module docstring),
    deterministic for ``seed``."""

    wrists: dict[tuple[float, ...], np.ndarray] = {}   # the start's wrist, computed once for every draw

    def draw(rng: np.random.Generator, setup: RobotSetup) -> Scenario:
        if setup.start not in wrists:
            wrists[setup.start] = wrist_position(robot, setup.start)
        wrist = wrists[setup.start]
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
            obstacles.append(floats(crossing - speed * t_cross * u) + (float(r),))
            motions.append(Linear(floats(speed * u)))
        return Scenario("dynamic", setup.start, floats(goal), (1.0, 0.0, 0.0), tuple(obstacles), None, duration,
                        seed, motions=tuple(motions))

    return _feasible_draw("dynamic", robot, spec, seed, duration, draw)


def perceived_scenario(robot: Robot, seed: int, duration: float = DEFAULT_DURATION,
                       spec: PlannerSpec | None = None) -> Scenario:
    """A goal on a table among objects of five shapes (see the module docstring), deterministic for ``seed``."""

    wrists: dict[tuple[float, ...], np.ndarray] = {}

    def draw(rng: np.random.Generator, setup: RobotSetup) -> Scenario:
        if setup.start not in wrists:
            wrists[setup.start] = wrist_position(robot, setup.start)
        xy = rng.uniform(setup.table_goal[0], setup.table_goal[1])
        goal = np.array([xy[0], xy[1], setup.table_goal_z])
        (x0, y0, _), (x1, y1, _) = setup.table_obstacles
        placed: list[tuple[np.ndarray, float]] = [(goal[:2], TABLE_GOAL_EXCLUSION)]

        def spot(reach: float) -> np.ndarray:   # a free place on the table for an object of that reach
            while True:
                c = rng.uniform([x0, y0], [x1, y1])
                if all(np.linalg.norm(c - q) >= reach + r for q, r in placed):
                    placed.append((c, reach))
                    return c

        boxes = []
        for _ in range(2):
            half = rng.uniform(*PERCEIVED_CRATE_HALF, 3)
            c = spot(float(np.hypot(half[0], half[1])))
            boxes.append(floats([c[0], c[1], TABLE_TOP + half[2]]) + floats(half) + (float(rng.uniform(-np.pi, np.pi)),))
        r_cone, h_cone = rng.uniform(*PERCEIVED_CONE[0]), rng.uniform(*PERCEIVED_CONE[1])
        c = spot(r_cone)
        props = [Prop("cone", (float(r_cone), float(h_cone), 8), floats([c[0], c[1], TABLE_TOP]),
                      float(rng.uniform(-np.pi, np.pi)))]
        r_rock = rng.uniform(*PERCEIVED_ROCK)
        c = spot(r_rock)
        props.append(Prop("rock", (float(r_rock), int(rng.integers(0, 1000))), floats([c[0], c[1], TABLE_TOP + 0.6 * r_rock]),
                          float(rng.uniform(-np.pi, np.pi))))
        wrist = wrists[setup.start]
        line = _unit(goal - wrist)
        across = _unit(np.cross(line, [0.0, 0.0, 1.0]))
        obstacles, motions = [], []
        for share in PERCEIVED_SHARES:   # beside the way from the start to the goal, moving across it
            side = rng.choice([-1.0, 1.0])
            centre = wrist + share * (goal - wrist) + side * rng.uniform(*PERCEIVED_OFFSET) * across
            centre[2] = rng.uniform(*PERCEIVED_HEIGHT)
            speed = rng.uniform(*PERCEIVED_SPEED_RANGE)
            obstacles.append(floats(centre) + (float(rng.uniform(*PERCEIVED_SPHERE_RADIUS)),))
            motions.append(BackAndForth(floats(across * side), PERCEIVED_AMPLITUDE,
                                        float(2 * np.pi * PERCEIVED_AMPLITUDE / speed)))
        return Scenario("perceived", setup.start, floats(goal), (0.0, 0.0, -1.0), tuple(obstacles),
                        Table(top=TABLE_TOP), duration, seed, motions=tuple(motions), boxes=tuple(boxes),
                        props=tuple(props))

    return _feasible_draw("perceived", robot, spec, seed, duration, draw)


def shelf_boxes(front: np.ndarray, bottom: float, yaw: float) -> tuple[tuple[float, ...], ...]:
    """The four boxes of a shelf: front-edge centre ``front`` (x, y), top of the bottom board at ``bottom``,
    depth axis ``Rz(yaw) e_x`` (the opening faces ``-Rz(yaw) e_x``); inner opening :data:`SHELF_INNER`."""
    depth, width, height = SHELF_INNER
    t = SHELF_BOARD
    R = yaw_matrix(yaw)
    mid = np.array([front[0], front[1], 0.0]) + R @ np.array([depth / 2, 0.0, 0.0])

    def box(dy: float, z: float, half: tuple[float, float, float]) -> tuple[float, ...]:
        c = mid + R @ np.array([0.0, dy, 0.0]) + np.array([0.0, 0.0, z])
        return floats(c) + floats(half) + (float(yaw),)

    board = (depth / 2, width / 2 + t, t / 2)
    wall = (depth / 2, t / 2, height / 2)
    return (box(0.0, bottom - t / 2, board), box(0.0, bottom + height + t / 2, board),
            box(width / 2 + t / 2, bottom + height / 2, wall), box(-width / 2 - t / 2, bottom + height / 2, wall))


def shelf_scenario(robot: Robot, seed: int, duration: float = DEFAULT_DURATION,
                   spec: PlannerSpec | None = None) -> Scenario:
    """Reaching into a shelf of four boxes (see the module docstring), deterministic for ``seed``."""

    def draw(rng: np.random.Generator, setup: RobotSetup) -> Scenario:
        x, y, bottom = rng.uniform(setup.shelf[0], setup.shelf[1])
        yaw = rng.uniform(-SHELF_YAW, SHELF_YAW)
        axis = yaw_matrix(yaw)[:, 0]
        goal = np.array([x, y, bottom + SHELF_INNER[2] / 2]) + SHELF_GOAL_DEPTH * axis
        return Scenario("shelf", setup.start, floats(goal), floats(axis), (), None, duration, seed,
                        boxes=shelf_boxes(np.array([x, y]), bottom, yaw))

    return _feasible_draw("shelf", robot, spec, seed, duration, draw)


def lap_speed(robot: Robot, spec: PlannerSpec, sc: Scenario, dt: float = 0.01) -> float:
    """The largest share of a joint's velocity limit that following ``sc``'s goal path for one period needs
    (``inf`` where it leaves the joint limits less :data:`CIRCLE_LIMIT_MARGIN`, or has no pose at the path's
    start): from the collision-free pose nearest ``sc.start`` at the path's start
    (:mod:`fabgen.scenarios.feasibility`), damped least-squares inverse kinematics of the spec's goal link (and its
    tool axis along ``sc.direction``) stepped at ``dt`` along the path with the path's velocity, a feedback of 5/s
    on the error and the self-motion towards the middle of the joint ranges."""
    import casadi as ca

    o = spec.goal.orientation
    q_sym = ca.SX.sym("q", robot.dof)
    R, p = robot.fk_function([spec.goal.link])(q_sym)
    task = p if (o is None or sc.direction is None) else ca.vertcat(p, R @ ca.DM(np.asarray(o.axis, dtype=float)))
    fn = ca.Function("task", [q_sym], [task, ca.jacobian(task, q_sym)])
    limits = np.array([np.inf if v is None else v for _, v, _ in velocity_bounds(spec, robot)])
    lo, hi = robot.q_min + CIRCLE_LIMIT_MARGIN, robot.q_max - CIRCLE_LIMIT_MARGIN
    period = 2.0 * np.pi / abs(sc.goal_path.angular_velocity)
    times = np.arange(0.0, period, dt)
    pos, vel, _ = sc.goal_states(times)
    extra = task.shape[0] - 3

    def target(i: int) -> np.ndarray:
        return np.r_[pos[i], sc.direction] if extra else pos[i]

    limited = robot.limited
    mid = np.where(limited, 0.5 * (robot.q_min + robot.q_max), 0.0)
    half = np.where(limited, 0.5 * (robot.q_max - robot.q_min), 1.0)

    def step(q: np.ndarray, goal: np.ndarray, v: np.ndarray) -> np.ndarray:
        """The joint velocity at ``q`` that follows ``goal`` moving at ``v``."""
        t, J = (np.array(a, dtype=float) for a in fn(q))
        A = J @ J.T + 1e-6 * np.eye(J.shape[0])
        qd = J.T @ np.linalg.solve(A, v + 5.0 * (goal - t.ravel()))
        # the self-motion towards the middle of the joint ranges (the planner's posture term's direction,
        # fabgen.fabric.moving_goal, at a unit gain)
        posture = np.where(limited, -(q - mid) / (half * half), 0.0)
        return qd + posture - J.T @ np.linalg.solve(A, J @ posture)

    from .feasibility import World, goal_pose_problem

    world = World(sc.obstacle_array(), sc.plane_rows(), sc.box_rows())
    first = goal_pose_problem(robot, spec, world, orientation=extra > 0).solve(
        pos[0], sc.direction, world, [np.array(sc.start, dtype=float)])
    if not first.feasible:
        return float("inf")
    q = np.array(first.q, dtype=float)
    worst = 0.0
    for i in range(len(times)):
        qd = step(q, target(i), np.r_[vel[i], np.zeros(extra)])
        worst = max(worst, float(np.max(np.abs(qd) / limits)))
        q = q + dt * qd
        if np.any(q[limited] < lo[limited]) or np.any(q[limited] > hi[limited]):
            return float("inf")
    return worst


def circle_scenario(robot: Robot, seed: int, duration: float = DEFAULT_DURATION,
                    spec: PlannerSpec | None = None) -> Scenario:
    """The goal on a circle (see the module docstring), deterministic for ``seed``."""
    checked = spec_to_check(robot, spec)

    def draw(rng: np.random.Generator, setup: RobotSetup) -> Scenario:
        low, high = np.array(setup.ring_goal[0]) + CIRCLE_RADIUS, np.array(setup.ring_goal[1]) - CIRCLE_RADIUS
        low, high = np.minimum(low, high), np.maximum(low, high)   # an axis narrower than the circle: its middle
        middle = 0.5 * (np.array(setup.ring_goal[0]) + np.array(setup.ring_goal[1]))
        low, high = np.where(low > high, middle, low), np.where(low > high, middle, high)
        for _ in range(CIRCLE_DRAWS):
            centre = rng.uniform(low, high)
            k = _unit(rng.normal(size=3))
            e = np.cross(k, [0.0, 0.0, 1.0])
            e = _unit(e) if np.linalg.norm(e) > 1e-6 else _unit(np.cross(k, [1.0, 0.0, 0.0]))
            away = np.array([centre[0], centre[1], 0.0]) / max(np.hypot(centre[0], centre[1]), 1e-9)
            tool = k if k @ (away - np.array([0.0, 0.0, 1.0])) >= 0 else -k   # away from the base and down
            sc = Scenario("circle", setup.start, floats(centre + CIRCLE_RADIUS * e), floats(tool), (), None,
                          duration, seed, goal_path=Circular(floats(centre), floats(k),
                                                             CIRCLE_SPEED / CIRCLE_RADIUS))
            if checked is None or lap_speed(robot, checked, sc) <= CIRCLE_SPEED_SHARE:
                return sc
        raise ScenarioError(f"scenario circle, seed {seed}: none of {CIRCLE_DRAWS} circles about centres in the "
                            f"ring goal box can be followed within {CIRCLE_SPEED_SHARE:g} of {robot.name}'s joint "
                            "velocity limits; give the robot a ring goal box it reaches with the tool along x "
                            "(the spec's setup.ring_goal)")

    return _feasible_draw("circle", robot, spec, seed, duration, draw)


def arm_trap_scenario(robot: Robot, seed: int, duration: float = DEFAULT_DURATION,
                      spec: PlannerSpec | None = None) -> Scenario:
    """A goal behind a wall or inside a U (see the module docstring), deterministic for ``seed``."""

    def draw(rng: np.random.Generator, setup: RobotSetup) -> Scenario:
        bearing = rng.uniform(-TRAP_BEARING, TRAP_BEARING)
        reach = rng.uniform(*TRAP_GOAL_DISTANCE)
        u = np.array([np.cos(bearing), np.sin(bearing), 0.0])   # from the base towards the goal
        side = np.array([-u[1], u[0], 0.0])
        u_shape = rng.uniform() >= 0.5
        z = setup.table_goal_z if u_shape else rng.uniform(*TRAP_GOAL_HEIGHT)
        goal = reach * u + np.array([0.0, 0.0, z])
        height = rng.uniform(*(TRAP_U_HEIGHT if u_shape else TRAP_WALL_HEIGHT))
        t = TRAP_WALL_THICKNESS / 2

        def wall(centre_xy: np.ndarray, half_along: float, half_across: float, yaw: float) -> tuple[float, ...]:
            return floats(np.r_[centre_xy[:2], height / 2]) + (half_along, half_across, height / 2, float(yaw))

        if not u_shape:   # a wall between the arm and the goal
            gap = rng.uniform(*TRAP_WALL_GAP)
            width = rng.uniform(*TRAP_WALL_WIDTH)
            boxes = (wall((reach - gap) * u, t, width / 2, bearing),)
            face = reach - gap - t
        else:                     # a U around the goal, open away from the arm
            inner = TRAP_U_INNER / 2
            near = wall((reach - inner - t) * u, t, inner + 2 * t, bearing)
            face = reach - inner - 2 * t
            length = 2 * inner + t
            sides = tuple(wall((reach - inner - t + length / 2) * u + s * (inner + t) * side, length / 2, t, bearing)
                          for s in (-1.0, 1.0))
            boxes = (near,) + sides
        start = setup.start
        if checked is not None:   # the hand low before the (near) wall: the pose nearest the setup's start
            from .feasibility import World, goal_pose_problem

            world = World(planes=[(0.0, 0.0, 1.0, TABLE_TOP)], boxes=np.array(boxes))
            before = np.r_[(face - TRAP_START_BEFORE) * u[:2], TRAP_START_HEIGHT]
            pose = goal_pose_problem(robot, checked, world, orientation=checked.goal.orientation is not None).solve(
                before, (0.0, 0.0, -1.0), world, [np.array(setup.start, dtype=float)], rng=rng)
            if pose.feasible:
                start = floats(pose.q)
        return Scenario("arm_trap", start, floats(goal), (0.0, 0.0, -1.0), (), Table(top=TABLE_TOP), duration, seed,
                        boxes=boxes)

    checked = spec_to_check(robot, spec)
    return _feasible_draw("arm_trap", robot, spec, seed, duration, draw)


def tracking_scenario(robot: Robot, seed: int, duration: float = DEFAULT_DURATION,
                      spec: PlannerSpec | None = None) -> Scenario:
    """A goal on a seeded smooth path (see the module docstring), deterministic for ``seed``."""
    path = Smooth(int(seed), TRACKING_EXTENT, TRACKING_SPEED)

    def draw(rng: np.random.Generator, setup: RobotSetup) -> Scenario:
        extent = np.array(TRACKING_EXTENT)
        low, high = np.array(setup.ring_goal[0]) + extent, np.array(setup.ring_goal[1]) - extent
        low = np.minimum(low, high)   # an axis the path spans fully (rounding) has one centre
        centre = rng.uniform(low, high)
        start = centre - path.midrange   # the path spans centre +- TRACKING_EXTENT
        return Scenario("tracking", setup.start, floats(start), (1.0, 0.0, 0.0), (), None, duration, seed,
                        goal_path=path)

    return _feasible_draw("tracking", robot, spec, seed, duration, draw)


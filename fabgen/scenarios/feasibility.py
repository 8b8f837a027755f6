"""Is a scenario feasible for a planner? A collision-free configuration that puts the goal link on the goal.

For the spec's collision spheres ``c_i(q)`` (link frame ``(R_l(q), p_l(q))``, offset ``o_i``:
``c_i = p_l + R_l o_i``, radius ``r_i``), a world of sphere obstacles ``(o_j, rho_j)``, half-spaces
``n_k . p >= d_k`` and boxes, the goal position ``g`` and, when the spec has an orientation goal and the
scenario a tool direction, the desired axis ``a*``, the goal pose problem is::

    find q  in [q_min + m, q_max - m]                            (joints with limits; m: limit_margins)
    min     |q - q_ref|^2                                       (the nearest such pose to a reference)
    s.t.    |p_goal(q) - g|^2               <= POSITION_TOLERANCE^2
            a(q) . a*                       >= cos(AXIS_TOLERANCE)      a(q) = R_goal(q) axis
            sd_w(c_i) - r_i                 >= MARGIN              obstacle spheres i, every slot w of every
                                                                   world kind (its smooth signed distance,
                                                                   fabgen.world); >= 0 for a half-space (the
                                                                   spheres of the links next to the base may
                                                                   rest on a table top)
            |c_a - c_b| - r_a - r_b         >= 0                   the spec's self-collision sphere pairs

and for each collision capsule ``(a(q), b(q), r)`` the constraint of a sphere of radius ``r`` at the point of its
axis nearest each slot (:meth:`fabgen.world.WorldKind.segment_parameter`), checked with the exact segment distance
(:meth:`fabgen.world.WorldKind.segment_distance`).

It is solved by IPOPT (CasADi's ``nlpsol``, the forward kinematics of :mod:`fabgen.robot`) from a few seeded
initial guesses, and a solution counts only when an independent check passes: Pinocchio's forward kinematics
of the same model, every constraint evaluated in numpy (:func:`pose_violation`). A pose that this finds proves
that the scenario is feasible for the planner's own model of the robot (its spheres cover the links, so the
links are collision-free too); a failure after every guess is taken as infeasible (IPOPT is a local method:
this can refuse a feasible scenario, never accept an infeasible one).

The scenario generators of a fixed-base arm (:mod:`fabgen.scenarios.arm`) redraw a world until its goal pose is
feasible and its start pose collision-free, and record how many draws it took.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Callable, Sequence

import numpy as np
import pinocchio as pin

from ..robot import Robot
from ..spec import PlannerSpec
from ..world import KINDS, WorldKind

if TYPE_CHECKING:   # CasADi is imported by the goal pose problem's build: a scenario read back from the cache
    import casadi as ca   # (fabgen.scenarios.cache), as a tuner's usually are, needs none

#: clearance [m] that the goal pose keeps from every obstacle, plane and box (room for the fabric's barrier)
MARGIN = 0.01
#: how far [m] the goal link's origin may be from the goal
POSITION_TOLERANCE = 1e-3
#: largest angle [rad] between the tool axis and the desired axis
AXIS_TOLERANCE = 0.1
#: distance [rad] that the pose keeps from every revolute joint's limits (a prismatic joint's: :func:`limit_margins`)
LIMIT_MARGIN = 0.05
#: a prismatic joint's margin [m] per radian of a revolute one's: the travel of a point 0.1 m from a revolute
#: joint's axis
METRES_PER_RADIAN = 0.1
#: the largest share of a joint's range that its margin takes from either end
MAX_MARGIN_SHARE = 0.25
#: slack of the independent check [m]: IPOPT meets constraints to its tolerance (1e-8), not exactly
CHECK_SLACK = 1e-6
#: how much stricter than the check IPOPT's constraints are: the position tolerance is halved and the clearances
#: grow by SOLVER_SLACK [m], so that a solution within IPOPT's tolerance passes the check
SOLVER_SLACK = 1e-4
#: IPOPT iterations per initial guess
MAX_ITERATIONS = 300
#: random initial guesses tried after the given ones
RANDOM_GUESSES = 8


def _width(kind: WorldKind) -> int:
    """Values of a slot at rest: the kind's static width (spheres 4, capsules 7) or its stride."""
    return kind.static_stride or kind.stride


class World:
    """The obstacles a pose must clear, at rest: rows per world kind (``World(obstacles, planes, boxes,
    capsules=...)``): spheres ``(n, 4)`` (centre, radius), half-spaces ``(k, 4)`` (``n . p >= d``, ``n`` any
    length), boxes ``(m, 7)`` (centre, half extents, yaw), capsules ``(c, 7)`` (end points, radius), ...; each
    port is an attribute."""

    def __init__(self, obstacles=(), planes=(), boxes=(), **others) -> None:
        rows = {"obstacles": obstacles, "planes": planes, "boxes": boxes, **others}
        self.rows = {k.port: np.asarray(rows.get(k.port, ()), dtype=float).reshape(-1, _width(k)) for k in KINDS}
        unknown = set(rows) - set(self.rows)
        if unknown:
            raise TypeError(f"World got {', '.join(sorted(unknown))}; the world kinds are {', '.join(self.rows)}")

    def __getattr__(self, port: str) -> np.ndarray:
        try:
            return self.__dict__["rows"][port]
        except KeyError:
            raise AttributeError(port) from None

    @property
    def counts(self) -> tuple[int, ...]:
        """Rows per world kind, in :data:`fabgen.world.KINDS` order."""
        return tuple(len(self.rows[k.port]) for k in KINDS)


@dataclass(frozen=True)
class PoseResult:
    """The outcome of a goal pose search.

    Attributes:
        feasible: a pose passed the independent check.
        q: that pose (planner order), or the best pose found (the one that violated the constraints least).
        violation: the largest violation of ``q`` [m, or the axis's ``1 - cos``]: 0 when feasible.
        what: the constraint that ``q`` violates most (``"clear"`` when feasible).
        clearance: the smallest clearance [m] of ``q`` from the world (inf without obstacles).
        guesses: initial guesses tried.
    """

    feasible: bool
    q: np.ndarray
    violation: float
    what: str
    clearance: float
    guesses: int


def _pnorm(v: ca.SX) -> ca.SX:
    """Euclidean norm, smooth at 0 (``sqrt(|v|^2 + 1e-12)``) so that IPOPT's derivatives exist everywhere."""
    import casadi as ca

    return ca.sqrt(ca.sumsqr(v) + 1e-12)


def limit_margins(robot: Robot, margin: float) -> np.ndarray:
    """Per joint, how far a pose keeps from each of its limits: ``margin`` [rad] for a revolute joint,
    ``margin * METRES_PER_RADIAN`` [m] for a prismatic one, never more than :data:`MAX_MARGIN_SHARE` of the
    joint's range (so that the box inside the margins is never empty); 0 for an unlimited coordinate."""
    low, high = robot.sampling_box()
    nominal = np.where(robot.prismatic, margin * METRES_PER_RADIAN, margin)
    return np.where(robot.limited, np.minimum(nominal, MAX_MARGIN_SHARE * (high - low)), 0.0)


class GoalPoseProblem:
    """The goal pose problem (module docstring) of one spec for worlds of fixed counts, built once."""

    def __init__(self, robot: Robot, spec: PlannerSpec, counts: tuple[int, ...], orientation: bool,
                 limit_margin: float = LIMIT_MARGIN, position_tolerance: float = POSITION_TOLERANCE):
        import casadi as ca

        self.robot, self.spec, self.counts = robot, spec, counts
        self.position_tolerance = position_tolerance
        self.orientation = orientation and spec.goal.orientation is not None
        dof = robot.dof
        q = ca.SX.sym("q", dof)
        goal, axis_star, q_ref = ca.SX.sym("goal", 3), ca.SX.sym("axis", 3), ca.SX.sym("q_ref", dof)
        slots = [(k, ca.SX.sym(k.port, _width(k), n)) for k, n in zip(KINDS, counts)]
        pose = link_poses(robot, q)
        g: list[ca.SX] = []
        self.labels: list[str] = []
        R_goal, p_goal = pose(spec.goal.link)
        g.append(ca.sumsqr(p_goal - goal) - (position_tolerance / 2) ** 2)
        self.labels.append("goal position")
        if self.orientation:
            a = R_goal @ ca.DM(spec.goal.orientation.axis)
            g.append(np.cos(AXIS_TOLERANCE) + SOLVER_SLACK - ca.dot(a, axis_star))
            self.labels.append("tool axis")
        world_terms, pair_terms = clearance_terms(spec, pose, [(k, [sym[:, j] for j in range(sym.shape[1])])
                                                               for k, sym in slots])
        for label, kind, radius, distance in world_terms:
            margin = MARGIN if not kind.support else 0.0
            g.append(radius + margin + SOLVER_SLACK - distance)
            self.labels.append(label)
        for label, radii, distance in pair_terms:
            g.append(radii + SOLVER_SLACK - distance)
            self.labels.append(label)
        low, high = robot.sampling_box()
        margin = limit_margins(robot, limit_margin)
        self.lbx, self.ubx = low + margin, high - margin
        scale = 1.0 / np.maximum(high - low, 1e-3) ** 2
        p = ca.vertcat(goal, axis_star, q_ref, *(ca.vec(sym) for _, sym in slots))
        f = ca.sum1(ca.DM(scale) * (q - q_ref) ** 2)
        self._g = ca.Function("g", [q, p], [ca.vertcat(*g)])
        self.solver = ca.nlpsol("goal_pose", "ipopt", {"x": q, "p": p, "f": f, "g": ca.vertcat(*g)},
                                {"ipopt.print_level": 0, "ipopt.sb": "yes", "print_time": False,
                                 "ipopt.max_iter": MAX_ITERATIONS, "ipopt.tol": 1e-8,
                                 "ipopt.constr_viol_tol": 1e-8, "error_on_fail": False})
        self.ng = len(g)

    def parameters(self, goal, direction, q_ref, world: World) -> np.ndarray:
        axis = np.zeros(3) if direction is None else np.asarray(direction, dtype=float)
        return np.concatenate([np.asarray(goal, dtype=float), axis, np.asarray(q_ref, dtype=float),
                               *(world.rows[k.port].ravel() for k in KINDS)])

    def solve(self, goal, direction, world: World, guesses: Sequence[np.ndarray], q_ref=None,
              rng: np.random.Generator | None = None, nearest: bool = False) -> PoseResult:
        """Try each guess (then :data:`RANDOM_GUESSES` random ones from ``rng``) until a pose passes
        :func:`pose_violation`; ``q_ref`` [the first guess] is the pose that the solution stays near. With
        ``nearest``, every guess is tried and the passing pose nearest ``q_ref`` (the objective) is taken."""
        guesses = [np.asarray(g, dtype=float) for g in guesses]
        if rng is not None:
            guesses += [self.robot.random_configuration(rng) for _ in range(RANDOM_GUESSES)]
        q_ref = guesses[0] if q_ref is None else np.asarray(q_ref, dtype=float)
        p = self.parameters(goal, direction, q_ref, world)
        best: tuple[float, np.ndarray, str] | None = None
        found: tuple[float, np.ndarray] | None = None
        for n, x0 in enumerate(guesses, 1):
            sol = self.solver(x0=np.clip(x0, self.lbx, self.ubx), p=p, lbx=self.lbx, ubx=self.ubx,
                              ubg=np.zeros(self.ng))
            q = np.array(sol["x"], dtype=float).ravel()
            v, what = pose_violation(self.robot, self.spec, q, goal, direction if self.orientation else None, world,
                                     position_tolerance=self.position_tolerance)
            if best is None or v < best[0]:
                best = (v, q, what)
            if v <= 0.0:
                if not nearest:
                    return PoseResult(True, q, 0.0, "clear", clearance(self.robot, self.spec, q, world), n)
                if found is None or float(sol["f"]) < found[0]:
                    found = (float(sol["f"]), q)
        if found is not None:
            q = found[1]
            return PoseResult(True, q, 0.0, "clear", clearance(self.robot, self.spec, q, world), len(guesses))
        v, q, what = best
        return PoseResult(False, q, v, what, clearance(self.robot, self.spec, q, world), len(guesses))


_PROBLEMS: dict[tuple, GoalPoseProblem] = {}


def goal_pose_problem(robot: Robot, spec: PlannerSpec, world: World, orientation: bool,
                      limit_margin: float = LIMIT_MARGIN,
                      position_tolerance: float = POSITION_TOLERANCE) -> GoalPoseProblem:
    """The (cached) :class:`GoalPoseProblem` of ``spec`` for worlds with ``world``'s counts."""
    key = (spec.hash(), robot.name, world.counts, orientation and spec.goal.orientation is not None, limit_margin,
           position_tolerance)
    if key not in _PROBLEMS:
        _PROBLEMS[key] = GoalPoseProblem(robot, spec, world.counts, orientation, limit_margin, position_tolerance)
    return _PROBLEMS[key]


def link_poses(robot: Robot, q: "ca.SX") -> Callable[[str], tuple["ca.SX", "ca.SX"]]:
    """``pose(link) -> (R, p)`` of the links at the symbolic configuration ``q``, each link's built once."""
    poses = robot.joint_poses(q)
    frames: dict[str, tuple[ca.SX, ca.SX]] = {}

    def pose(link: str) -> tuple["ca.SX", "ca.SX"]:
        if link not in frames:
            frames[link] = robot.frame_pose(q, link, poses)
        return frames[link]

    return pose


def clearance_terms(spec: PlannerSpec, pose: Callable[[str], tuple["ca.SX", "ca.SX"]],
                    slots: Sequence[tuple[WorldKind, Sequence["ca.SX"]]]
                    ) -> tuple[list[tuple[str, WorldKind, float, "ca.SX"]], list[tuple[str, float, "ca.SX"]]]:
    """The terms of the goal pose problem's clearances (module docstring), for the goal pose problem and for the
    sampling planner's state check (:class:`fabgen.sim.arm_route.Clearance`): ``pose(link) -> (R, p)`` of the
    configuration, ``slots`` each world kind with its rows at rest (symbolic or numeric columns of the kind's
    static width). Returns ``(label, kind, radius, distance)`` for each obstacle sphere, then each collision
    capsule, against each slot (the smooth distance from the slot of the sphere's centre, of the capsule axis'
    point nearest the slot), and ``(label, radius_a + radius_b, distance of the centres)`` of each self-collision
    pair (a norm smooth at 0)."""
    import casadi as ca

    spheres = spec.collision_spheres
    centres = [pose(s.link)[1] + pose(s.link)[0] @ ca.DM(s.offset) for s in spheres]
    world: list[tuple[str, WorldKind, float, ca.SX]] = []
    for i, s in enumerate(spheres):
        if not s.obstacles:
            continue
        for kind, rows in slots:
            for j, row in enumerate(rows):
                world.append((f"sphere {s.label} - {kind.slot} {j}", kind, s.radius,
                              kind.smooth_distance(centres[i], row)))
    for c in spec.collision_capsules:
        R, p_link = pose(c.link)
        a, b = p_link + R @ ca.DM(c.start), p_link + R @ ca.DM(c.end)
        for kind, rows in slots:
            for j, row in enumerate(rows):
                t = kind.segment_parameter(a, b, _full_row(kind, row))
                world.append((f"capsule {c.label} - {kind.slot} {j}", kind, c.radius,
                              kind.smooth_distance((1 - t) * a + t * b, row)))
    pairs = [(f"sphere {spheres[a_i].label} - sphere {spheres[b_i].label}", spheres[a_i].radius + spheres[b_i].radius,
              _pnorm(centres[a_i] - centres[b_i])) for a_i, b_i in spec.sphere_pairs()]
    return world, pairs


def _full_row(kind: WorldKind, row: ca.SX) -> ca.SX:
    """A slot at rest of ``kind`` (its static width) padded with zero motion to its stride."""
    import casadi as ca

    return row if row.shape[0] == kind.stride else ca.vertcat(row, ca.SX.zeros(kind.stride - row.shape[0]))


def _sphere_centres(robot: Robot, spec: PlannerSpec, q: np.ndarray) -> tuple[np.ndarray, dict[str, pin.SE3]]:
    """Sphere centres ``(n, 3)`` and the link placements by Pinocchio's forward kinematics (independent of
    fabgen's CasADi walker)."""
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, robot.pinocchio_q(q))
    links = {s.link for s in spec.collision_spheres} | {c.link for c in spec.collision_capsules} | {spec.goal.link}
    placements = {link: data.oMf[robot.frame_id(link)] for link in links}
    centres = np.array([placements[s.link].act(np.array(s.offset, dtype=float)) for s in spec.collision_spheres])
    return centres.reshape(-1, 3), placements


def _capsule_ends(spec: PlannerSpec, placements: dict[str, pin.SE3]) -> list[tuple[np.ndarray, np.ndarray]]:
    """The ends of each collision capsule in the world, from the link placements of :func:`_sphere_centres`."""
    return [(placements[c.link].act(np.array(c.start, dtype=float)), placements[c.link].act(np.array(c.end, dtype=float)))
            for c in spec.collision_capsules]


def _world_distances(spec: PlannerSpec, centres: np.ndarray, world: World,
                     placements: dict[str, pin.SE3] | None = None) -> list[tuple[float, str, bool]]:
    """Every obstacle sphere's clearance (its centre in ``centres``, :func:`_sphere_centres`) from every obstacle,
    plane and box, and every collision capsule's (its ends from ``placements``), with a label and whether the
    clearance must keep :data:`MARGIN` (planes need not: module docstring)."""
    out = []
    for c, (a, b) in zip(spec.collision_capsules, _capsule_ends(spec, placements or {})):
        for kind in KINDS:
            for j, row in enumerate(world.rows[kind.port]):
                out.append((float(kind.segment_distance(a, b, row)) - c.radius, f"capsule {c.label} - {kind.slot} {j}",
                            not kind.support))
    for i, s in enumerate(spec.collision_spheres):
        if not s.obstacles:
            continue
        c = centres[i]
        for kind in KINDS:
            for j, row in enumerate(world.rows[kind.port]):
                out.append((float(kind.distance(c, row)) - s.radius, f"sphere {s.label} - {kind.slot} {j}",
                            not kind.support))
    return out


def clearance(robot: Robot, spec: PlannerSpec, q: np.ndarray, world: World) -> float:
    """The smallest clearance [m] of the spec's obstacle spheres at ``q`` from the world (inf if it is empty)."""
    centres, placements = _sphere_centres(robot, spec, q)
    d = _world_distances(spec, centres, world, placements)
    return min(v for v, _, _ in d) if d else float("inf")


def pose_violation(robot: Robot, spec: PlannerSpec, q: np.ndarray, goal=None, direction=None,
                   world: World | None = None, margin: float = MARGIN,
                   position_tolerance: float = POSITION_TOLERANCE) -> tuple[float, str]:
    """The largest violation at ``q`` of the goal pose problem's constraints (0 when every one holds, up to
    :data:`CHECK_SLACK`), and which: the joint limits, the goal position and axis (when given), clearances
    of at least ``margin`` from the world and the self-collision pairs; by Pinocchio's FK."""
    q = np.asarray(q, dtype=float)
    worst: tuple[float, str] = (0.0, "clear")

    def take(v: float, what: str) -> None:
        nonlocal worst
        if v > CHECK_SLACK and v > worst[0]:
            worst = (float(v), what)

    low, high = robot.sampling_box()
    for i in np.flatnonzero(robot.limited):
        take(max(low[i] - q[i], q[i] - high[i]), f"joint limit of {robot.joint_names[i]}")
    centres, placements = _sphere_centres(robot, spec, q)
    if goal is not None:
        M = placements[spec.goal.link]
        take(float(np.linalg.norm(M.translation - np.asarray(goal, dtype=float))) - position_tolerance,
             "goal position")
        if direction is not None and spec.goal.orientation is not None:
            a = M.rotation @ np.array(spec.goal.orientation.axis)
            take(np.cos(AXIS_TOLERANCE) - float(a @ np.asarray(direction, dtype=float)), "tool axis")
    for v, what, keeps_margin in _world_distances(spec, centres, world or World(), placements):
        take((margin if keeps_margin else 0.0) - v, what)
    spheres = spec.collision_spheres
    for a_i, b_i in spec.sphere_pairs():
        d = float(np.linalg.norm(centres[a_i] - centres[b_i])) - spheres[a_i].radius - spheres[b_i].radius
        take(-d, f"sphere {spheres[a_i].label} - sphere {spheres[b_i].label}")
    return worst


__all__ = ["AXIS_TOLERANCE", "MARGIN", "POSITION_TOLERANCE", "GoalPoseProblem", "PoseResult", "World",
           "clearance", "clearance_terms", "goal_pose_problem", "link_poses", "pose_violation"]

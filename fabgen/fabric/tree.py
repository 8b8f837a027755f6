"""Assembly of the tree of fabrics into one parameterized CasADi Function.

Data flow (all symbolic, CasADi SX)::

    q, qdot --FK--> task points (sphere centres, end effector, tool-axis tip), each with p, pdot,
                    J and Jdot qdot computed once, stacked, for all leaves on that link
    leaves (joint limits, obstacles x slots, self-collision)  --pull, sum-->  root geometry (M, f, f_le, L)
    + base inertia  (M += max(m_base, M_BASE_FLOOR) I)
    h   = M^-1 f                      (Cholesky)
    forced geometry: M_f = M + pulled attractor metric (2 G), f_f = f + pulled attractor forcing (2 w G grad psi),
                     the attractor on x = p_ee - g(t) with xdot = pdot_ee - gdot, pulled with Jdot qdot - gddot
    h_f = M_f^-1 f_f                  (Cholesky)
    qdot_ref = J^+ gdot               (damped least squares, zero for a goal at rest)
    speed control on qdot - qdot_ref -> qddot, braked on a mobile base (fabgen.fabric.braking), capped at the
    spec's max_acceleration (scaled, direction kept)

With ``conventions: reference`` (the spec's; the reference implementation's conventions) the speed control's
switch ``s_beta`` reads ``|p_ee|`` instead of the goal error, ``qdot_ref = M_f^-1 J_ee^T gdot``, the output is
the speed-controlled acceleration uncapped, and the moving obstacles' leaves enter ``alpha_le`` with their
obstacle's motion (:mod:`fabgen.fabric.leaves.distance`).

The resulting Function has the inputs and outputs of :func:`fabgen.layout.planner_layout`, in order.

On a mobile base (the spec's ``base`` section) the root's base inertia is ``diag(m_base_x, m_base_y, m_rot,
m_base, ..., m_base)`` (:func:`base_metric`; the parameter table grows by the three weights) and the caps are
per entry (:func:`acceleration_limits`). A differential drive plans in its actuated velocities
``u = (v, omega, qdot_arm)`` (:mod:`fabgen.fabric.nonholonomic`): the velocity input is ``u``, the joint
velocities ``qdot = J_nh(q) u`` feed the kinematics and the leaves (all in ``q``, as above), the speed control's
coefficients are those of the fabric in ``q``, and the output is the forced fabric solved in ``u``::

    udot = (J_nh^T M_f J_nh)^-1 J_nh^T (-f_f - M_f Jdot_nh u) - (a_ex + beta) (u - u_ref),
    u_ref = (J_ee J_nh)^+ gdot                 (damped least squares)

capped per entry (``vdot``, ``omegadot`` by the base's linear and angular bounds).

It is built as the composition of three stages (:class:`Stages`), which the generated C library runs one after
the other: the kinematics of the task points; the obstacle leaves of each collision sphere reduced over the world
slots (:mod:`fabgen.fabric.leaves.obstacles`; in C a loop over the slots in use); the root, everything above
the sums, built on symbols of the task points and of the sums. The Function evaluates the root on the kinematics
and on the sums over every slot, inlined: the same expression as building the tree in one piece.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass, field
from typing import Any

import casadi as ca
import numpy as np

from ..bases import base_type
from ..layout import GOAL_MOTION_SIZE, OBSTACLE_STRIDE, Layout, WorldInputs, planner_layout
from ..params import M_BASE_FLOOR, N_PARAMS, index, parameter_table
from ..robot import Robot
from ..spec import PlannerSpec, load_robot_for, load_spec, velocity_bounds
from ..world import KINDS
from .algebra import ALPHA_EPS, WeightedSpec
from .braking import braked
from .context import TaskPoint, TreeContext, World
from .leaves.attractor import attractor
from .leaves.family import X_FLOOR, LeafFamily
from .leaves.limits import JointLimitLeaves
from .leaves.obstacles import CAPSULE_SUM_SIZE, SUM_FIELDS, ObstacleLeaves, fields_size, sum_offsets
from .leaves.self_collision import SelfCollisionLeaves
from .linalg import cholesky_solve
from .moving_goal import (POSTURE_SPEED, R_TRACK, REFERENCE_DAMPING, goal_motion_scale, posture_velocity,
                          reference_acceleration, reference_velocity)
from .nonholonomic import solve_in_u
from .speed_control import speed_control
from .velocity_limits import VELOCITY_HORIZON, velocity_limited

LEAF_CLASSES: tuple[type[LeafFamily], ...] = (JointLimitLeaves, ObstacleLeaves, SelfCollisionLeaves)


@dataclass
class PlannerTree:
    """The compiled-to-be planner: a CasADi Function plus what code generation needs to know."""

    spec: PlannerSpec
    robot: Robot
    layout: Layout
    function: ca.Function
    inputs: list[ca.SX]
    terms: dict[str, ca.SX]
    timings: dict[str, float] = field(default_factory=dict)
    #: leaf Functions the tree calls (not inlined), for instruction counts
    sub_functions: list[ca.Function] = field(default_factory=list)
    #: what bounds the outputs (documented in the header): the cap of |qddot_i| (None: no cap), the distance
    #: floor, the floor of m_base and, per leaf family, its largest metric and geometry at the floor
    #: (:meth:`LeafFamily.bounds_at_floor`); ``conventions`` where the spec's is not the default
    output_bound: dict[str, Any] = field(default_factory=dict)
    #: the stages the generated C library runs (:class:`Stages`)
    stages: "Stages | None" = None

    def args(self, q, qdot, goal, obstacles=None, params=None, *, world: WorldInputs | None = None) -> list:
        """The positional inputs of :attr:`function` for one state: ``obstacles`` as ``(k, 4)`` rows at rest or
        ``(k, 10)`` rows, or a :class:`~fabgen.layout.WorldInputs` ``world`` (not both); unused slots disabled;
        ``params`` None for the manual values."""
        if world is None:
            world = WorldInputs(obstacles=np.zeros((0, OBSTACLE_STRIDE)) if obstacles is None
                                else np.asarray(obstacles, dtype=float).reshape(-1, np.shape(obstacles)[-1]))
        elif obstacles is not None:
            raise ValueError("pass obstacles or world, not both")
        packed = world.packed(self.layout)
        p = self.layout.table.manual_vector() if params is None else np.asarray(params, dtype=float)
        return [np.asarray(q, dtype=float), np.asarray(qdot, dtype=float), np.asarray(goal, dtype=float),
                packed["goal_velocity"], packed["goal_acceleration"], *(packed[k.port] for k in self.layout.kinds), p]

    def terms_function(self, *names: str) -> ca.Function:
        """A Function of the planner inputs returning intermediate terms by name (for tests, analysis)."""
        unknown = [n for n in names if n not in self.terms]
        if unknown:
            raise KeyError(f"unknown term(s) {unknown}; available: {', '.join(self.terms)}")
        return ca.Function("terms", self.inputs, [self.terms[n] for n in names],
                           [p.name for p in self.layout.inputs], list(names))

    def goal_function(self, name: str) -> ca.Function:
        """``q -> goal``: the goal input at which configuration ``q`` has zero attractor error."""
        return ca.Function(name, [self.inputs[0]], [self.terms["goal_at_q"]], ["q"], ["goal"])

    @property
    def n_instructions(self) -> int:
        """SX instructions of the tree plus those of each leaf Function it calls (counted once)."""
        return self.function.n_instructions() + sum(f.n_instructions() for f in self.sub_functions)


@dataclass
class TaskPoints:
    """The task points of a spec, in the order of the ``points`` port: the collision spheres (spec order), the end
    effector, the tool-axis tip (with an orientation goal), then each collision capsule's two ends."""

    spheres: list[TaskPoint]
    ee: TaskPoint
    tip: TaskPoint | None
    ends: list[tuple[TaskPoint, TaskPoint]]

    def all(self) -> list[TaskPoint]:
        return [*self.spheres, self.ee, *([self.tip] if self.tip is not None else []),
                *(pt for pair in self.ends for pt in pair)]

    @staticmethod
    def split(pts: list[TaskPoint], n_spheres: int, has_tip: bool) -> "TaskPoints":
        """``pts`` (:meth:`all`'s order) as spheres, end effector, tip and capsule ends."""
        k = n_spheres + 1 + has_tip
        return TaskPoints(pts[:n_spheres], pts[n_spheres], pts[n_spheres + 1] if has_tip else None,
                          [(pts[i], pts[i + 1]) for i in range(k, len(pts), 2)])


def _task_points(robot: Robot, spec: PlannerSpec, q: ca.SX, qdot: ca.SX) -> TaskPoints:
    poses = robot.joint_poses(q)
    frame_cache: dict[str, tuple[ca.SX, ca.SX]] = {}

    def frame(link: str):
        if link not in frame_cache:
            frame_cache[link] = robot.frame_pose(q, link, poses)
        return frame_cache[link]

    def at(link: str, offset) -> ca.SX:
        R, p = frame(link)
        return p + R @ ca.DM(offset) if any(offset) else p

    positions = [at(s.link, s.offset) for s in spec.collision_spheres]
    R_ee, p_ee = frame(spec.goal.link)
    positions.append(p_ee)
    if spec.goal.orientation:
        o = spec.goal.orientation
        positions.append(R_ee @ ca.DM(np.asarray(o.axis) * o.length))
    for c in spec.collision_capsules:
        positions += [at(c.link, c.start), at(c.link, c.end)]
    P = ca.vertcat(*positions)
    J = ca.jacobian(P, q)
    Pdot = J @ qdot
    Jdq = ca.jtimes(Pdot, q, qdot)
    pts = [TaskPoint(P[3 * k:3 * k + 3], Pdot[3 * k:3 * k + 3], J[3 * k:3 * k + 3, :], Jdq[3 * k:3 * k + 3])
           for k in range(len(positions))]
    return TaskPoints.split(pts, len(spec.collision_spheres), spec.goal.orientation is not None)


def capped(qddot: ca.SX, limit: float | list[float]) -> ca.SX:
    """``qddot`` scaled down, direction kept, so that every ``|qddot_i| <= limit`` (one number) or
    ``|qddot_i| <= limit_i`` (one per entry, e.g. a base's linear and angular bounds beside the arm's):
    ``qddot * min(1, limit / max_i |qddot_i|)``, resp. ``qddot / max(1, max_i |qddot_i| / limit_i)``. Below
    the limits it is ``qddot`` exactly; a non-finite ``qddot`` stays non-finite (the C wrapper reports it).

    The product rounds: a scaled entry is clamped to its limit, and an entry at the peak is its limit exactly
    (with the sign of ``qddot_i``), so the bound holds exactly and the largest entry equals it."""
    limits = ca.DM(np.broadcast_to(np.asarray(limit, dtype=float), qddot.shape[:1]))
    if np.ndim(limit) == 0:
        share = ca.fabs(qddot)
        peak = ca.mmax(share)
        over, factor = peak > limit, limit / peak
    else:
        share = ca.fabs(qddot) / limits
        peak = ca.mmax(share)
        over, factor = peak > 1, 1 / peak
    scaled = qddot * factor
    # comparisons, not fmin/fmax: a NaN entry stays NaN (fmax(NaN, x) is x); an infinite peak is no peak
    scaled = ca.if_else(scaled > limits, limits, ca.if_else(scaled < -limits, -limits, scaled))
    at_peak = ca.logic_and(share == peak, peak < ca.inf)
    return ca.if_else(over, ca.if_else(at_peak, ca.if_else(qddot >= 0, limits, -limits), scaled), qddot)


def acceleration_limits(spec: PlannerSpec, n_u: int) -> float | list[float] | None:
    """The cap of each entry of the planner's output: the spec's ``max_acceleration`` for a fixed base (None:
    no cap, ``conventions: reference``); with a base its ``max_acceleration.linear`` on ``vdot`` (differential
    drive) or ``xddot, yddot`` (holonomic) and ``.angular`` on the yaw's, then the spec's number on the arm's
    joints."""
    if spec.base is None:
        return spec.max_acceleration
    base = spec.base.type.acceleration_bounds(spec.base)
    return base + [spec.max_acceleration] * (n_u - len(base))


def base_metric(params: ca.SX, n: int, mobile: bool) -> ca.SX:
    """The root's base inertia: ``max(m_base, floor) I`` for a fixed base; on a mobile base
    ``diag(m_base_x, m_base_y, m_rot, m_base, ..., m_base)`` (the reference's ``m_base_x, m_base_y, m_rot`` and
    ``m_arm``), each clamped below at :data:`~fabgen.params.M_BASE_FLOOR`."""
    m_base = ca.fmax(params[index("m_base")], M_BASE_FLOOR)
    if not mobile:
        return m_base * ca.SX.eye(n)
    weights = [ca.fmax(params[index(name)], M_BASE_FLOOR) for name in ("m_base_x", "m_base_y", "m_rot")]
    return ca.diag(ca.vertcat(*weights, *([m_base] * (n - 3))))


#: the inputs of the root stage, in order (the layout's inputs with the world replaced by the task points and
#: the obstacle sums); a spec with collision capsules adds :data:`CAPSULE_ROOT_INPUT` last
ROOT_INPUTS = ("q", "qdot", "goal", "goal_velocity", "goal_acceleration", "points", "jacobians", "obstacle_sums",
               "params")
CAPSULE_ROOT_INPUT = "capsule_sums"
#: rows of one task point in the ``points`` port (position, velocity)
POINT_ROWS = 6


def root_inputs(spec: PlannerSpec) -> tuple[str, ...]:
    """The root stage's inputs for ``spec``: :data:`ROOT_INPUTS`, and the capsules' sums where it has capsules."""
    return ROOT_INPUTS + ((CAPSULE_ROOT_INPUT,) if spec.collision_capsules else ())


def jacobian_rows(dof: int) -> int:
    """Rows of one task point in the ``jacobians`` port: ``J`` (3 x dof, column-major), then ``Jdot qdot``."""
    return 3 * dof + 3


@dataclass
class Stages:
    """The planner as the generated C library runs it, in three stages (module docstring):

    * ``kinematics``: ``(q, qdot) -> (points, jacobians)``, every task point (:class:`TaskPoints`: the collision
      spheres in spec order, the end effector, the tool-axis tip, the ends of each collision capsule) with
      ``[p; pdot]`` (:data:`POINT_ROWS` rows) and ``[vec J; Jdot qdot]`` (:func:`jacobian_rows`) per column;
    * ``leaves``: per world kind with slots, ``(port, leaf, gate)``: the leaf function
      ``(p, pdot, slot, r, params) -> LEAF_OUTPUTS``, which the C library evaluates for every obstacle sphere
      against every slot in use and reduces into the sphere's column of ``obstacle_sums``
      (:data:`fabgen.fabric.leaves.obstacles.SUM_FIELDS`), and its gate ``(p, pdot, slot, r) -> (approach,
      contact, x)`` or None (:meth:`~fabgen.fabric.leaves.obstacles.ObstacleLeaves.slot_functions`): where the
      gate says a leaf is receding, the C library adds its contact and distance and skips the leaf, whose other
      outputs are exact zeros; ``capsule_leaves`` likewise for the collision capsules
      (``(a, adot, b, bdot, slot, r, params)``, reduced into ``capsule_sums``,
      :data:`~fabgen.fabric.leaves.obstacles.CAPSULE_SUM_FIELDS`);
    * ``root``: :func:`root_inputs` ``->`` the layout's outputs.

    :attr:`PlannerTree.function` is the composition with the sums over every slot; the C library's result
    equals it (tested to 1e-9, the loop adds kind by kind in the same order).
    """

    kinematics: ca.Function
    leaves: list[tuple[str, ca.Function, ca.Function | None]]
    root: ca.Function
    #: (task point index, radius) of each collision sphere that checks obstacles: the columns of obstacle_sums
    obstacle_spheres: list[tuple[int, float]]
    n_points: int
    #: for a base with a velocity map, ``(q, qdot) -> velocity``: the first three rows of ``J(q) u``, the base's
    #: world velocity (the C library's ``<name>_base_world_velocity``); None otherwise
    base_velocity: ca.Function | None = None
    capsule_leaves: list[tuple[str, ca.Function, ca.Function | None]] = field(default_factory=list)
    #: (task point of the first end, of the second, radius) of each collision capsule: the columns of
    #: capsule_sums
    obstacle_capsules: list[tuple[int, int, float]] = field(default_factory=list)
    #: the fields of an obstacle sphere's column of obstacle_sums (:func:`~fabgen.fabric.leaves.obstacles.
    #: sum_fields`)
    sum_fields: tuple[tuple[str, int, str], ...] = SUM_FIELDS
    #: each obstacle sphere's braking budget [m/s^2], the leaves' last input (:mod:`fabgen.fabric.braking`);
    #: empty where no sphere brakes (the leaves have no such input)
    budgets: list[float] = field(default_factory=list)


def _point_columns(points: list[TaskPoint]) -> tuple[ca.SX, ca.SX]:
    """The ``points`` and ``jacobians`` ports of task points (:class:`Stages`)."""
    return (ca.horzcat(*(ca.vertcat(pt.p, pt.pdot) for pt in points)),
            ca.horzcat(*(ca.vertcat(ca.reshape(pt.J, -1, 1), pt.Jdq) for pt in points)))


def _task_points_of(points: ca.SX, jacobians: ca.SX, dof: int) -> list[TaskPoint]:
    """The task points held by ``points`` and ``jacobians`` columns (:class:`Stages`)."""
    return [TaskPoint(points[0:3, k], points[3:6, k], ca.reshape(jacobians[0:3 * dof, k], 3, dof),
                      jacobians[3 * dof:, k]) for k in range(points.shape[1])]


@dataclass
class _Inputs:
    """The planner's symbolic inputs (the layout's ports) and what the stages derive from them directly."""

    q: ca.SX
    #: the velocity port: the joint velocities, or a base's actuated velocities u
    u: ca.SX
    #: the joint velocities (``J_u u`` for a base with a velocity map)
    qdot: ca.SX
    #: the base's velocity map ``qdot = J_u(q) u``, or None
    J_u: ca.SX | None
    goal: ca.SX
    goal_velocity: ca.SX
    goal_acceleration: ca.SX
    world_inputs: list[ca.SX]
    params: ca.SX
    world: World

    def ports(self) -> list[ca.SX]:
        return [self.q, self.u, self.goal, self.goal_velocity, self.goal_acceleration, *self.world_inputs,
                self.params]


def _inputs(spec: PlannerSpec, layout: Layout, n: int, n_params: int) -> _Inputs:
    """The symbols of the layout's input ports."""
    drive = spec.base.type if spec.base is not None else base_type("fixed")
    q = ca.SX.sym("q", n)
    # the velocity input: the joint velocities, or for a base with a velocity map (a differential drive's
    # u = (v, omega, qdot_arm)) the actuated u, from which the joint velocities are qdot = J(q) u
    u = ca.SX.sym("qdot", layout.n_velocity)
    J_u = drive.velocity_map(q, spec.base.reference_offset if spec.base is not None else 0.0)
    goal = ca.SX.sym("goal", spec.goal.size)
    goal_vel, goal_acc = ca.SX.sym("goal_velocity", GOAL_MOTION_SIZE), ca.SX.sym("goal_acceleration", GOAL_MOTION_SIZE)
    # one flat input per world kind of the layout, seen by the leaves as one column per slot
    world_inputs = [ca.SX.sym(k.port, k.stride * layout.slots(k.port)) for k in layout.kinds]
    params = ca.SX.sym("params", n_params)
    world = World([(k, ca.reshape(x, k.stride, layout.slots(k.port))) for k, x in zip(layout.kinds, world_inputs)])
    return _Inputs(q, u, u if J_u is None else J_u @ u, J_u, goal, goal_vel, goal_acc, world_inputs, params, world)


def _kinematics_stage(robot: Robot, spec: PlannerSpec, inp: _Inputs) -> tuple[ca.Function, TaskPoints, ca.SX,
                                                                                ca.SX]:
    """Stage 1: the kinematics of every task point, in q with qdot given (Jdq = Jdot qdot at that qdot; for a
    differential drive the base's curvature term Jdot_nh u enters at the root, where the fabric is solved in u).
    Returns the stage's Function, the task points and the ``points`` and ``jacobians`` columns."""
    n = robot.dof
    qdot_q = inp.qdot if inp.J_u is None else ca.SX.sym("qdot_q", n)
    pts = _task_points(robot, spec, inp.q, qdot_q)
    points, jacobians = _point_columns(pts.all())
    # dense: the C wrapper reads every entry (a Jacobian column of a joint after the link is a structural zero)
    kin_out = [ca.densify(points), ca.densify(jacobians)]
    if inp.J_u is not None:
        kin_out = ca.Function("kinematics_q", [inp.q, qdot_q], kin_out).call([inp.q, inp.qdot], True, False)
        points, jacobians = kin_out
        pts = TaskPoints.split(_task_points_of(points, jacobians, n), len(pts.spheres), pts.tip is not None)
    kinematics = ca.Function(f"{spec.name}_kinematics", [inp.q, inp.u], kin_out, ["q", "qdot"],
                             ["points", "jacobians"])
    return kinematics, pts, points, jacobians


def _root_outputs(spec: PlannerSpec, layout: Layout, families: dict[str, LeafFamily], ctx: TreeContext,
                  inp: _Inputs, pts: TaskPoints, subs: list[ca.Function]) -> tuple[dict[str, ca.SX], dict]:
    """Stage 3: everything above the sums, on the task points and sums of ``ctx`` (module docstring); returns the
    terms by name (the layout's outputs among them) and the bounds of each leaf family at its floor. ``subs``
    gains the leaf Functions the families call."""
    q, qdot, u, params, J_u, n = inp.q, inp.qdot, inp.u, inp.params, inp.J_u, ctx.robot.dof
    mobile = spec.base is not None
    M_base = base_metric(params, n, mobile)
    if mobile:
        base_energy = ca.dot(qdot, M_base @ qdot)
    else:   # m_base qdot^T qdot, as the expression always was (bit for bit)
        base_energy = M_base[0, 0] * ca.dot(qdot, qdot)
    root = WeightedSpec(M_base, ca.SX.zeros(n, 1), ca.SX.zeros(n, 1), 0.5 * base_energy)
    contact, distances, bounds = ca.SX(0), [], {}
    # the root's energy terms [qdot^T M qdot, qdot^T (f - f_le)], base first (its f = f_le = 0)
    energy = ca.vertcat(base_energy, 0)
    for family, fam in families.items():
        c = fam.contribute(ctx)
        root = root + c.spec
        energy = energy + c.energy_terms(qdot)
        contact = contact + c.contact
        distances += c.distances
        subs += c.functions
        bounds[family] = fam.bounds_at_floor()
    # alpha of the root geometry with its own Lagrangian (algebra.energization_alpha with M h = f, f_e = f_le)
    alpha_le = -energy[1] / (energy[0] + ALPHA_EPS)

    h = cholesky_solve(root.M, root.f, M_BASE_FLOOR)
    # the dynamic attractor: x = p - g(t), xdot = pdot - gdot, pulled with Jdot qdot - gddot
    ee, tip, goal = pts.ee, pts.tip, inp.goal
    att = attractor(ee.p - goal[:3], ee.pdot - inp.goal_velocity, ee.J, ee.Jdq - inp.goal_acceleration,
                    params[index("w_goal_position")])
    forced = root + att.spec
    goal_terms = {"goal_error": att.error_norm, "potential": att.potential, "goal_at_q": ee.p}
    if tip is not None:
        o = spec.goal.orientation
        direction = goal[3:6] / ca.fmax(ca.norm_2(goal[3:6]), 1e-9)   # any length; normalized here
        att_o = attractor(tip.p - direction * o.length, tip.pdot, tip.J, tip.Jdq,
                          params[index("w_goal_orientation")])
        forced = forced + att_o.spec
        goal_terms["orientation_error"] = att_o.error_norm
        goal_terms["goal_at_q"] = ca.vertcat(ee.p, tip.p / o.length)
        goal_terms["potential"] = goal_terms["potential"] + att_o.potential
    moving = spec.conventions != "reference" and spec.base is None   # the moving goal's terms (fabric.moving_goal)
    s_v = goal_motion_scale(inp.goal_velocity)
    if moving:
        # the base inertia's rest acceleration: the one that carries the sub-goals with the goal
        sub_jacobians = [ee.J] + ([tip.J] if tip is not None else [])
        targets = [inp.goal_acceleration - ee.Jdq] + ([-tip.Jdq] if tip is not None else [])
        near = ca.exp(-(att.error_norm / R_TRACK) ** 2)
        qddot_ref = reference_acceleration(sub_jacobians, targets, s_v * near)
        forced = WeightedSpec(forced.M, forced.f - M_base @ qddot_ref, forced.f_le, forced.L)
        goal_terms["qddot_ref"] = qddot_ref
    h_f = cholesky_solve(forced.M, forced.f, M_BASE_FLOOR)
    ref_jacobians = [ee.J] if tip is None else [ee.J, tip.J / spec.goal.orientation.length]
    actuated = None
    if J_u is not None:
        # the forced fabric solved in u (least squares in M_f's norm), the reference velocity in u
        drive = spec.base.type
        ref_jacobians = [Jk @ J_u for Jk in ref_jacobians]
        actuated = (u, solve_in_u(forced.M, forced.f, J_u, drive.jdot_u(q, u, spec.base.reference_offset),
                                  M_BASE_FLOOR))
    if spec.conventions == "reference":
        # the reference's dynamic attractor: its damping switch reads the forward map |p_ee| and it damps
        # qdot - M_f^-1 J_ee^T gdot (zero for a goal at rest)
        qdot_ref = cholesky_solve(forced.M, ee.J.T @ inp.goal_velocity, M_BASE_FLOOR)
        damping_error = ca.norm_2(ee.p)
    else:
        robot = ctx.robot
        posture = posture_velocity(q, robot.q_min, robot.q_max, robot.limited) if moving else None
        qdot_ref = reference_velocity(ref_jacobians,
                                      [inp.goal_velocity] + ([ca.SX.zeros(3)] if tip is not None else []),
                                      posture, s_v)
        damping_error = att.error_norm
    sc = speed_control(qdot, h, h_f, alpha_le, damping_error, params, qdot_ref, actuated)
    braked_acc = _braked(sc.qddot, forced.M, ctx, inp, families.get(ObstacleLeaves.family))
    limits = acceleration_limits(spec, layout.n_velocity)
    capped_acc = braked_acc if limits is None else capped(braked_acc, limits)
    # the velocity limits last, where the clip after the planner acted (within the cap)
    qddot = capped_acc if spec.conventions == "reference" else velocity_limited(
        capped_acc, u, [v for _, v, _ in velocity_bounds(spec, ctx.robot)], limits)

    contact_flag = ca.if_else(contact > 0, 1, 0)
    min_dist = ca.mmin(ca.vertcat(*distances)) if distances else ca.SX(1e6)
    outputs = {"qddot": qddot, "contact": contact_flag, "min_distance": min_dist, "alpha_ex": sc.alpha_ex,
               "alpha_le": sc.alpha_le, "beta": sc.beta}
    terms = {"M": root.M, "f": root.f, "f_le": root.f_le, "L": root.L, "h": h, "M_f": forced.M, "f_f": forced.f,
             "h_f": h_f, "qdot_ref": qdot_ref, "alpha_ex0": sc.alpha_ex0, "alpha_expsi": sc.alpha_expsi,
             "qddot_fabric": sc.qddot, "qddot_braked": braked_acc,
             "qddot_capped": capped_acc, **goal_terms, **outputs}
    return terms, bounds


def _braked(acc: ca.SX, M_f: ca.SX, ctx: TreeContext, inp: _Inputs, obstacles: LeafFamily | None) -> ca.SX:
    """The speed-controlled ``acc`` combined with the braking terms of the braking spheres' sums
    (:func:`fabgen.fabric.braking.braked`: in q with the metric ``M_f``, or in a base's actuated velocities u
    with ``J_u^T M_f J_u``); ``acc`` where no sphere brakes."""
    if not isinstance(obstacles, ObstacleLeaves) or not obstacles.braking or ctx.obstacle_sums is None:
        return acc
    at = sum_offsets(obstacles.fields)
    spheres = [k for k, s in enumerate(ctx.spec.collision_spheres) if s.obstacles]
    J_u = inp.J_u
    drift_u = None if J_u is None else \
        ctx.spec.base.type.jdot_u(inp.q, inp.u, ctx.spec.base.reference_offset)
    terms = []
    for col, (k, budget) in enumerate(zip(spheres, obstacles.budgets)):
        if budget <= 0:
            continue
        s, pt = ctx.obstacle_sums[:, col], ctx.points[k]
        Mb, b = ca.reshape(s[at["Mb3"]:at["Mb3"] + 9], 3, 3), s[at["b3"]:at["b3"] + 3]
        if J_u is None:
            terms.append((Mb, b, pt.J, pt.Jdq))
        else:
            terms.append((Mb, b, pt.J @ J_u, pt.Jdq + pt.J @ drift_u))
    W = M_f if J_u is None else J_u.T @ M_f @ J_u
    return braked(acc, W, terms, M_BASE_FLOOR)


def build_tree(spec: PlannerSpec | str, max_obstacles: int | None = None) -> PlannerTree:
    """Build the symbolic tree of fabrics of a spec (a PlannerSpec, a YAML path or a shipped name).

    ``max_obstacles`` overrides the spec's number of obstacle slots (benchmarks use it).
    """
    t0 = time.perf_counter()
    if not isinstance(spec, PlannerSpec):
        spec = load_spec(spec)
    if max_obstacles is not None:
        if max_obstacles < 0:
            raise ValueError(f"max_obstacles must be >= 0, got {max_obstacles}")
        spec = dataclasses.replace(spec, max_obstacles=int(max_obstacles))
    robot = load_robot_for(spec)
    slots = spec.slot_counts()   # every kind 0 when the obstacle leaves are off
    drive = spec.base.type if spec.base is not None else base_type("fixed")
    table = parameter_table(spec.base is not None)
    layout = planner_layout(robot.dof, slots["obstacles"], spec.goal.size, slots["planes"], slots["boxes"],
                            table=table, base=drive.name, slots={k.port: slots[k.port] for k in KINDS
                                                            if not k.always_compiled and slots[k.port]},
                            capsules=bool(spec.collision_capsules))
    n = robot.dof
    inp = _inputs(spec, layout, n, table.n)
    leaf_params = inp.params[:N_PARAMS]   # the leaves use Table 1 (the prefix every table shares)

    kinematics, pts, points, jacobians = _kinematics_stage(robot, spec, inp)

    # stage 2: the obstacle leaves of each sphere and capsule, summed over the slots
    families = {cls.family: cls.from_spec(spec) for cls in LEAF_CLASSES if spec.leaves[cls.family]}
    obstacle_family = families.get(ObstacleLeaves.family)
    leaves = obstacle_family.slot_functions(inp.world) if obstacle_family is not None else []
    capsule_leaves = obstacle_family.capsule_functions(inp.world) if leaves and spec.collision_capsules else []
    obstacle_spheres = [(k, s.radius) for k, s in enumerate(spec.collision_spheres) if s.obstacles] if leaves else []
    n_before_ends = len(pts.all()) - 2 * len(pts.ends)
    obstacle_capsules = [(n_before_ends + 2 * i, n_before_ends + 2 * i + 1, c.radius)
                         for i, c in enumerate(spec.collision_capsules)] if capsule_leaves else []
    full_ctx = TreeContext(robot, spec, inp.q, inp.qdot, leaf_params, inp.world, pts.spheres)
    fields = obstacle_family.fields if obstacle_family is not None else SUM_FIELDS
    sum_size = fields_size(fields)
    sums = obstacle_family.sphere_sums(pts.spheres, full_ctx, leaves) if leaves else ca.SX(sum_size, 0)
    capsule_sums = obstacle_family.capsule_sums(pts.ends, full_ctx, capsule_leaves) if capsule_leaves else None

    # stage 3: the root, on symbols of the task points and of the sums
    n_points = len(pts.all())
    P = ca.SX.sym("points", POINT_ROWS, n_points)
    JJ = ca.SX.sym("jacobians", jacobian_rows(n), n_points)
    sym = TaskPoints.split(_task_points_of(P, JJ, n), len(pts.spheres), pts.tip is not None)
    S = ca.SX.sym("obstacle_sums", sum_size, len(obstacle_spheres))
    S_cap = ca.SX.sym(CAPSULE_ROOT_INPUT, CAPSULE_SUM_SIZE, len(obstacle_capsules))
    ctx = TreeContext(robot, spec, inp.q, inp.qdot, leaf_params, inp.world, sym.spheres, S,
                      sym.ends if capsule_leaves else [], S_cap)
    subs = [fn for _, fn, _ in leaves + capsule_leaves]
    terms, bounds = _root_outputs(spec, layout, families, ctx, inp, sym, subs)
    base = [inp.q, inp.u, inp.goal, inp.goal_velocity, inp.goal_acceleration]
    capsule_in = [S_cap] if spec.collision_capsules else []
    root_in = [*base, P, JJ, S, inp.params, *capsule_in]
    out_names = [p.name for p in layout.outputs]
    t1 = time.perf_counter()
    root_fn = ca.Function(f"{spec.name}_root", root_in, [ca.densify(terms[k]) for k in out_names],
                          list(root_inputs(spec)), out_names)
    # the whole planner: the root evaluated on the kinematics and the sums over every slot (inlined)
    term_names = list(terms)
    with_terms = ca.Function("root_terms", root_in, [terms[k] for k in term_names])
    cap_values = [capsule_sums if capsule_sums is not None else ca.SX(CAPSULE_SUM_SIZE, 0)] if capsule_in else []
    full_terms = dict(zip(term_names, with_terms.call([*base, points, jacobians, sums, inp.params, *cap_values])))
    inputs = inp.ports()
    fn = ca.Function(f"{spec.name}_tree", inputs, [full_terms[k] for k in out_names],
                     [p.name for p in layout.inputs], out_names)
    t2 = time.perf_counter()
    base_velocity = None if inp.J_u is None else ca.Function(
        f"{spec.name}_base_velocity", [inp.q, inp.u], [ca.densify((inp.J_u @ inp.u)[:3])], ["q", "qdot"],
        ["velocity"])
    budgets = obstacle_family.budgets if leaves and obstacle_family.braking else []
    stages = Stages(kinematics, leaves, root_fn, obstacle_spheres, n_points, base_velocity, capsule_leaves,
                    obstacle_capsules, fields, budgets)
    bound = {"max_acceleration": acceleration_limits(spec, layout.n_velocity), "x_floor": X_FLOOR,
             "m_base_floor": M_BASE_FLOOR, "reference_damping": REFERENCE_DAMPING, "leaf_terms": bounds}
    if spec.conventions != "fabgen":   # only then: the manifest of a default spec is unchanged
        bound["conventions"] = spec.conventions
    else:   # the velocity limits and the moving goal's posture term (the header states them)
        bound["velocity_horizon"] = VELOCITY_HORIZON
        if spec.base is None:   # a fixed base's posture term (fabgen.fabric.moving_goal)
            bound["posture_speed"] = POSTURE_SPEED
    return PlannerTree(spec, robot, layout, fn, inputs, full_terms,
                       {"symbolic": t1 - t0, "function": t2 - t1, "total": t2 - t0}, subs, bound, stages)

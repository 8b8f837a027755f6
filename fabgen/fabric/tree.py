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
    speed control on qdot - qdot_ref -> qddot, capped at the spec's max_acceleration (scaled, direction kept)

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
from ..spec import PlannerSpec, load_robot_for, load_spec
from ..world import KINDS
from .algebra import ALPHA_EPS, WeightedSpec
from .context import TaskPoint, TreeContext, World
from .leaves.attractor import attractor
from .leaves.base import X_FLOOR, LeafFamily
from .leaves.limits import JointLimitLeaves
from .leaves.obstacles import SUM_SIZE, ObstacleLeaves
from .leaves.self_collision import SelfCollisionLeaves
from .linalg import cholesky_solve
from .nonholonomic import solve_in_u
from .speed_control import speed_control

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
    #: what bounds the outputs (documented in the header): the cap of |qddot_i|, the distance floor, the floor
    #: of m_base and, per leaf family, its largest metric and geometry at the floor
    #: (:meth:`LeafFamily.bounds_at_floor`)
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


def _task_points(robot: Robot, spec: PlannerSpec, q: ca.SX, qdot: ca.SX) -> tuple[list[TaskPoint], TaskPoint,
                                                                                   TaskPoint | None]:
    poses = robot.joint_poses(q)
    frame_cache: dict[str, tuple[ca.SX, ca.SX]] = {}

    def frame(link: str):
        if link not in frame_cache:
            frame_cache[link] = robot.frame_pose(q, link, poses)
        return frame_cache[link]

    positions = []
    for s in spec.collision_spheres:
        R, p = frame(s.link)
        positions.append(p + R @ ca.DM(s.offset) if any(s.offset) else p)
    R_ee, p_ee = frame(spec.goal.link)
    positions.append(p_ee)
    if spec.goal.orientation:
        o = spec.goal.orientation
        positions.append(R_ee @ ca.DM(np.asarray(o.axis) * o.length))
    P = ca.vertcat(*positions)
    J = ca.jacobian(P, q)
    Pdot = J @ qdot
    Jdq = ca.jtimes(Pdot, q, qdot)
    pts = [TaskPoint(P[3 * k:3 * k + 3], Pdot[3 * k:3 * k + 3], J[3 * k:3 * k + 3, :], Jdq[3 * k:3 * k + 3])
           for k in range(len(positions))]
    n_s = len(spec.collision_spheres)
    return pts[:n_s], pts[n_s], (pts[n_s + 1] if spec.goal.orientation else None)


#: damping of the least-squares reference velocity [m/s per m/s]: (J J^T + REFERENCE_DAMPING^2 I) is solved
REFERENCE_DAMPING = 3e-3


def reference_velocity(jacobians: list[ca.SX], velocities: list[ca.SX]) -> ca.SX:
    """The joint velocity that moves the goal points with the goal: ``qdot_ref = J^T (J J^T + lambda^2 I)^-1 v``.

    ``J`` stacks the Jacobians of the sub-goals (the end effector's position, and the tool axis, i.e. the tip
    Jacobian divided by the lever length, whose target is at rest) and ``v`` their target velocities (the goal
    velocity, and zero); ``lambda`` = :data:`REFERENCE_DAMPING`
    (damped least squares: bounded near singular configurations, ``J qdot_ref = v`` up to ``lambda^2 / sigma^2``
    elsewhere). The speed control damps ``qdot - qdot_ref``, the velocity relative to the moving goal, so that a
    goal moving at constant speed is followed without a steady lag; a goal at rest gives ``qdot_ref = 0``
    exactly (the static planner, bit for bit).
    """
    J = ca.vertcat(*jacobians)
    v = ca.vertcat(*velocities)
    lam2 = REFERENCE_DAMPING ** 2
    A = J @ J.T + lam2 * ca.SX.eye(J.shape[0])
    return J.T @ cholesky_solve(A, v, lam2)


def capped(qddot: ca.SX, limit: float | list[float]) -> ca.SX:
    """``qddot`` scaled down, direction kept, so that every ``|qddot_i| <= limit`` (one number) or
    ``|qddot_i| <= limit_i`` (one per entry, e.g. a base's linear and angular bounds beside the arm's):
    ``qddot * min(1, limit / max_i |qddot_i|)``, resp. ``qddot / max(1, max_i |qddot_i| / limit_i)``. Below
    the limits it is ``qddot`` exactly; a non-finite ``qddot`` stays non-finite (the C wrapper reports it)."""
    if np.ndim(limit) == 0:
        peak = ca.mmax(ca.fabs(qddot))
        return qddot * ca.if_else(peak > limit, limit / peak, 1.0)
    ratio = ca.mmax(ca.fabs(qddot) / ca.DM(np.asarray(limit, dtype=float)))
    return qddot * ca.if_else(ratio > 1, 1 / ratio, 1.0)


def acceleration_limits(spec: PlannerSpec, n_u: int) -> float | list[float]:
    """The cap of each entry of the planner's output: the spec's ``max_acceleration`` for a fixed base; with
    a base its ``max_acceleration.linear`` on ``vdot`` (differential drive) or ``xddot, yddot`` (holonomic)
    and ``.angular`` on the yaw's, then the spec's number on the arm's joints."""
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
#: the obstacle sums)
ROOT_INPUTS = ("q", "qdot", "goal", "goal_velocity", "goal_acceleration", "points", "jacobians", "obstacle_sums",
               "params")
#: rows of one task point in the ``points`` port (position, velocity)
POINT_ROWS = 6


def jacobian_rows(dof: int) -> int:
    """Rows of one task point in the ``jacobians`` port: ``J`` (3 x dof, column-major), then ``Jdot qdot``."""
    return 3 * dof + 3


@dataclass
class Stages:
    """The planner as the generated C library runs it, in three stages (module docstring):

    * ``kinematics``: ``(q, qdot) -> (points, jacobians)``, every task point (the collision spheres in spec order,
      the end effector, the tool-axis tip) with ``[p; pdot]`` (:data:`POINT_ROWS` rows) and ``[vec J; Jdot qdot]``
      (:func:`jacobian_rows`) per column;
    * ``leaves``: per world kind with slots, ``(port, leaf, gate)``: the leaf function
      ``(p, pdot, slot, r, params) -> LEAF_OUTPUTS``, which the C library evaluates for every obstacle sphere
      against every slot in use and reduces into the sphere's column of ``obstacle_sums``
      (:data:`fabgen.fabric.leaves.obstacles.SUM_FIELDS`), and its gate ``(p, pdot, slot, r) -> (approach,
      contact, x)`` or None (:meth:`~fabgen.fabric.leaves.obstacles.ObstacleLeaves.slot_functions`): where the
      gate says a leaf is receding, the C library adds its contact and distance and skips the leaf, whose other
      outputs are exact zeros;
    * ``root``: :data:`ROOT_INPUTS` ``->`` the layout's outputs.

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


def _point_columns(points: list[TaskPoint]) -> tuple[ca.SX, ca.SX]:
    """The ``points`` and ``jacobians`` ports of task points (:class:`Stages`)."""
    return (ca.horzcat(*(ca.vertcat(pt.p, pt.pdot) for pt in points)),
            ca.horzcat(*(ca.vertcat(ca.reshape(pt.J, -1, 1), pt.Jdq) for pt in points)))


def _task_points_of(points: ca.SX, jacobians: ca.SX, dof: int, n_spheres: int,
                    has_tip: bool) -> tuple[list[TaskPoint], TaskPoint, TaskPoint | None]:
    """The task points held by ``points`` and ``jacobians`` columns (:class:`Stages`), split as
    :func:`_task_points` returns them."""
    pts = [TaskPoint(points[0:3, k], points[3:6, k], ca.reshape(jacobians[0:3 * dof, k], 3, dof),
                     jacobians[3 * dof:, k]) for k in range(points.shape[1])]
    return pts[:n_spheres], pts[n_spheres], (pts[n_spheres + 1] if has_tip else None)


def _symbolic_points(n_points: int, dof: int) -> tuple[ca.SX, ca.SX, list[TaskPoint]]:
    """Symbols of the ``points`` and ``jacobians`` ports and the task points they hold."""
    P = ca.SX.sym("points", POINT_ROWS, n_points)
    JJ = ca.SX.sym("jacobians", jacobian_rows(dof), n_points)
    spheres, last, tip = _task_points_of(P, JJ, dof, n_points - 1, False)
    return P, JJ, spheres + [last]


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
    mobile = spec.base is not None
    drive = spec.base.type if mobile else base_type("fixed")
    offset = spec.base.reference_offset if mobile else 0.0
    table = parameter_table(mobile)
    layout = planner_layout(robot.dof, slots["obstacles"], spec.goal.size, slots["planes"], slots["boxes"],
                            table=table, base=drive.name, slots={k.port: slots[k.port] for k in KINDS
                                                            if not k.always_compiled and slots[k.port]})
    n = robot.dof
    q = ca.SX.sym("q", n)
    # the velocity input: the joint velocities, or for a base with a velocity map (a differential drive's
    # u = (v, omega, qdot_arm)) the actuated u, from which the joint velocities are qdot = J(q) u
    u = ca.SX.sym("qdot", layout.n_velocity)
    J_u = drive.velocity_map(q, offset)
    qdot = u if J_u is None else J_u @ u
    goal = ca.SX.sym("goal", spec.goal.size)
    goal_vel, goal_acc = ca.SX.sym("goal_velocity", GOAL_MOTION_SIZE), ca.SX.sym("goal_acceleration", GOAL_MOTION_SIZE)
    # one flat input per world kind of the layout, seen by the leaves as one column per slot
    world_inputs = [ca.SX.sym(k.port, k.stride * layout.slots(k.port)) for k in layout.kinds]
    params = ca.SX.sym("params", table.n)
    leaf_params = params[:N_PARAMS]   # the leaves use Table 1 (the prefix every table shares)
    world = World([(k, ca.reshape(x, k.stride, layout.slots(k.port))) for k, x in zip(layout.kinds, world_inputs)])

    # stage 1: the kinematics of every task point, in q with qdot given (Jdq = Jdot qdot at that qdot; for a
    # differential drive the base's curvature term Jdot_nh u enters at the root, where the fabric is solved in u)
    qdot_q = qdot if J_u is None else ca.SX.sym("qdot_q", n)
    spheres, ee, tip = _task_points(robot, spec, q, qdot_q)
    task_points = spheres + [ee] + ([tip] if tip is not None else [])
    points, jacobians = _point_columns(task_points)
    # dense: the C wrapper reads every entry (a Jacobian column of a joint after the link is a structural zero)
    kin_out = [ca.densify(points), ca.densify(jacobians)]
    if J_u is not None:
        kin_out = ca.Function("kinematics_q", [q, qdot_q], kin_out).call([q, qdot], True, False)
        points, jacobians = kin_out
        spheres, ee, tip = _task_points_of(points, jacobians, n, len(spheres), tip is not None)
    kinematics = ca.Function(f"{spec.name}_kinematics", [q, u], kin_out, ["q", "qdot"], ["points", "jacobians"])

    # stage 2: the obstacle leaves of each sphere, summed over the slots
    families = {cls.family: cls(spec.formulas.get(cls.family)) for cls in LEAF_CLASSES if spec.leaves[cls.family]}
    obstacle_family = families.get(ObstacleLeaves.family)
    leaves = obstacle_family.slot_functions(world) if obstacle_family is not None else []
    obstacle_spheres = [(k, s.radius) for k, s in enumerate(spec.collision_spheres) if s.obstacles] if leaves else []
    full_ctx = TreeContext(robot, spec, q, qdot, leaf_params, world, spheres)
    sums = obstacle_family.sphere_sums(spheres, full_ctx, leaves) if leaves else ca.SX(SUM_SIZE, 0)

    # stage 3: the root, on symbols of the task points and of the sums
    P, JJ, sym_points = _symbolic_points(len(task_points), n)
    S = ca.SX.sym("obstacle_sums", SUM_SIZE, len(obstacle_spheres))
    n_s = len(spheres)
    ctx = TreeContext(robot, spec, q, qdot, leaf_params, world, sym_points[:n_s], S)
    ee_s = sym_points[n_s]
    tip_s = sym_points[n_s + 1] if tip is not None else None

    M_base = base_metric(params, n, mobile)
    if mobile:
        base_energy = ca.dot(qdot, M_base @ qdot)
    else:   # m_base qdot^T qdot, as the expression always was (bit for bit)
        base_energy = M_base[0, 0] * ca.dot(qdot, qdot)
    root = WeightedSpec(M_base, ca.SX.zeros(n, 1), ca.SX.zeros(n, 1), 0.5 * base_energy)
    contact, distances, subs, bounds = ca.SX(0), [], [fn for _, fn, _ in leaves], {}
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
    att = attractor(ee_s.p - goal[:3], ee_s.pdot - goal_vel, ee_s.J, ee_s.Jdq - goal_acc,
                    params[index("w_goal_position")])
    forced = root + att.spec
    goal_terms = {"goal_error": att.error_norm, "potential": att.potential, "goal_at_q": ee_s.p}
    if tip_s is not None:
        o = spec.goal.orientation
        direction = goal[3:6] / ca.fmax(ca.norm_2(goal[3:6]), 1e-9)   # any length; normalized here
        att_o = attractor(tip_s.p - direction * o.length, tip_s.pdot, tip_s.J, tip_s.Jdq,
                          params[index("w_goal_orientation")])
        forced = forced + att_o.spec
        goal_terms["orientation_error"] = att_o.error_norm
        goal_terms["goal_at_q"] = ca.vertcat(ee_s.p, tip_s.p / o.length)
        goal_terms["potential"] = goal_terms["potential"] + att_o.potential
    h_f = cholesky_solve(forced.M, forced.f, M_BASE_FLOOR)
    ref_jacobians = [ee_s.J] if tip_s is None else [ee_s.J, tip_s.J / spec.goal.orientation.length]
    actuated = None
    if J_u is not None:
        # the forced fabric solved in u (least squares in M_f's norm), the reference velocity in u
        ref_jacobians = [Jk @ J_u for Jk in ref_jacobians]
        actuated = (u, solve_in_u(forced.M, forced.f, J_u, drive.jdot_u(q, u, offset), M_BASE_FLOOR))
    qdot_ref = reference_velocity(ref_jacobians, [goal_vel] + ([ca.SX.zeros(3)] if tip_s is not None else []))
    sc = speed_control(qdot, h, h_f, alpha_le, att.error_norm, params, qdot_ref, actuated)
    qddot = capped(sc.qddot, acceleration_limits(spec, layout.n_velocity))

    contact_flag = ca.if_else(contact > 0, 1, 0)
    min_dist = ca.mmin(ca.vertcat(*distances)) if distances else ca.SX(1e6)
    outputs = {"qddot": qddot, "contact": contact_flag, "min_distance": min_dist, "alpha_ex": sc.alpha_ex,
               "alpha_le": sc.alpha_le, "beta": sc.beta}
    terms = {"M": root.M, "f": root.f, "f_le": root.f_le, "L": root.L, "h": h, "M_f": forced.M, "f_f": forced.f,
             "h_f": h_f, "qdot_ref": qdot_ref, "alpha_ex0": sc.alpha_ex0, "alpha_expsi": sc.alpha_expsi,
             "qddot_fabric": sc.qddot, **goal_terms, **outputs}
    root_inputs = [q, u, goal, goal_vel, goal_acc, P, JJ, S, params]
    out_names = [p.name for p in layout.outputs]
    t1 = time.perf_counter()
    root_fn = ca.Function(f"{spec.name}_root", root_inputs, [ca.densify(outputs[k]) for k in out_names],
                          list(ROOT_INPUTS), out_names)
    # the whole planner: the root evaluated on the kinematics and the sums over every slot (inlined)
    term_names = list(terms)
    with_terms = ca.Function("root_terms", root_inputs, [terms[k] for k in term_names])
    full_terms = dict(zip(term_names, with_terms.call([q, u, goal, goal_vel, goal_acc, points, jacobians, sums,
                                                       params])))
    inputs = [q, u, goal, goal_vel, goal_acc, *world_inputs, params]
    fn = ca.Function(f"{spec.name}_tree", inputs, [full_terms[k] for k in out_names],
                     [p.name for p in layout.inputs], out_names)
    t2 = time.perf_counter()
    base_velocity = None if J_u is None else ca.Function(f"{spec.name}_base_velocity", [q, u],
                                                          [ca.densify((J_u @ u)[:3])], ["q", "qdot"], ["velocity"])
    stages = Stages(kinematics, leaves, root_fn, obstacle_spheres, len(task_points), base_velocity)
    return PlannerTree(spec, robot, layout, fn, inputs, full_terms,
                       {"symbolic": t1 - t0, "function": t2 - t1, "total": t2 - t0}, subs,
                       {"max_acceleration": acceleration_limits(spec, layout.n_velocity), "x_floor": X_FLOOR,
                        "m_base_floor": M_BASE_FLOOR,
                        "reference_damping": REFERENCE_DAMPING, "leaf_terms": bounds}, stages)

"""A way around for an arm: when the reactive planner stalls, a sampling planner finds a collision-free joint
path and the planner follows it.

A fabric is reactive: a goal behind a wall between the arm and the goal, or inside a U open away from the arm,
holds the hand at a saddle of the attractor and the obstacle barriers, before the wall, without contact.
:class:`ArmRoutePolicy` wraps the planner:

**The stall detector** (:class:`StallDetector`): the goal, at rest, is farther than :data:`STALL_DISTANCE` from
the hand, and the goal distance has not come down by :data:`STALL_PROGRESS` within the last :data:`STALL_TIME`
seconds (a goal that moves is tracked, not stalled at: the detector waits while it moves).

**The sampling planner** (:func:`plan_joint_path`): OMPL's AORRTC (asymptotically optimal RRT-Connect, the
``ompl`` package's Python bindings) in joint space, shortest path length in joint space as its objective, for
:data:`PLAN_TIME` seconds, within the joint limits less :data:`LIMIT_MARGIN`; from the stalled pose to a
collision-free goal pose (the goal pose search of :mod:`fabgen.scenarios.feasibility`, nearest the stalled
pose). A state is valid where the spec's obstacle spheres and capsules clear the world the planner sees (at
rest where it is) by :data:`PATH_CLEARANCE` (less near the path's ends where those have less: a stalled pose
held at the barrier), the support planes and the self-collision pairs by 0; a motion where its states every
:data:`CHECK_RESOLUTION` of the space's extent are. The path is shortened (OMPL's simplifier, for
:data:`SIMPLIFY_TIME` seconds) and interpolated every :data:`PATH_SPACING` rad. OMPL runs in a child process
(``python -m fabgen.sim.arm_route``: its bindings print reference-count warnings when the interpreter that
imported them exits), given the spec file, the world's rows, the two poses and a seed; it answers with the
joint path, or none.

**Following it** (:class:`JointPath`): the goal the planner gets is a carrot at rest on the hand's path (the
goal link's positions along the joint path), :data:`LEAD` ahead of the hand's projection onto it (its progress
never goes back), with the tool axis of the path's configuration there, so that the arm turns its wrist as the
path does; at the path's end the goal itself. Where the progress stalls on the path (by the detector's numbers)
the sampling planner is asked again from where the arm is, at most :data:`MAX_PLANS` times an episode. A path
is for the world it was planned in: when a row of the world (:func:`fabgen.sim.route.world_moved`) changes by
more than :data:`REPLAN_TOLERANCE` the path is dropped (the reactive planner handles what moves) and the
detector starts over.

A carrot at rest, not a goal moving along the path with its velocity and acceleration: on ``arm_trap`` the timed
moving goal let the hand or a finger touch a wall or the table (docs/scenarios.md, *An arm's way around*).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ..layout import WorldInputs
from ..spec import PlannerSpec
from ..world import KINDS
from .route import world_moved, world_rows

if TYPE_CHECKING:
    from ..scenarios.feasibility import World

#: the stall detector: the progress [m] the goal distance must make within the time [s], beyond the distance [m]
STALL_PROGRESS = 0.01
STALL_TIME = 1.5
STALL_DISTANCE = 0.05
#: the sampling planner: the clearance [m] the path's states keep, never less than MIN_CLEARANCE [m] and near its
#: ends their clearance less MIN_CLEARANCE growing by END_SLOPE [m per rad of joint distance] from them
PATH_CLEARANCE = 0.02
MIN_CLEARANCE = 0.002
END_SLOPE = 0.1
#: the distance [rad, or m of a prismatic joint] the path keeps from the joint limits
LIMIT_MARGIN = 0.05
#: the motion check's resolution (a share of the joint space's extent), the planner's and the simplifier's time
#: [s], the interpolated path's spacing [rad] and the most plans an episode
CHECK_RESOLUTION = 0.005
PLAN_TIME = 3.0
SIMPLIFY_TIME = 1.0
PATH_SPACING = 0.05
MAX_PLANS = 3
#: following: the carrot's lead [m] along the hand's path, and how far ahead [m] the projection looks
LEAD = 0.08
PROJECTION_WINDOW = 0.2
#: a world row moved by more than this [m] drops the path
REPLAN_TOLERANCE = 0.05


class StallDetector:
    """``update(t, d)`` per control step with the goal distance ``d``: True once the distance has not come down by
    :data:`STALL_PROGRESS` over the last :data:`STALL_TIME` seconds while beyond :data:`STALL_DISTANCE`."""

    def __init__(self) -> None:
        self.history: list[tuple[float, float]] = []

    def reset(self) -> None:
        self.history = []

    def update(self, t: float, distance: float) -> bool:
        self.history.append((t, distance))
        while self.history and self.history[0][0] < t - STALL_TIME - 1e-9:
            self.history.pop(0)
        if distance <= STALL_DISTANCE or t - self.history[0][0] < STALL_TIME - 1e-9:
            return False
        return self.history[0][1] - min(d for _, d in self.history) < STALL_PROGRESS


@dataclass(frozen=True)
class JointPath:
    """A joint path and the goal link along it: ``joints`` ``(n, dof)``, the goal link's positions ``points``
    ``(n, 3)``, its tool axes ``axes`` ``(n, 3)`` (None without an orientation goal) and the positions' arc
    length ``s`` ``(n,)``."""

    joints: np.ndarray
    points: np.ndarray
    axes: np.ndarray | None
    s: np.ndarray

    @property
    def length(self) -> float:
        """The hand path's length [m]."""
        return float(self.s[-1])

    def at(self, s: float | np.ndarray) -> np.ndarray:
        """The hand path's point at arc length ``s`` (linear between the positions), ``(..., 3)``."""
        return np.stack([np.interp(s, self.s, self.points[:, i]) for i in range(3)], axis=-1)

    def axis_at(self, s: float) -> np.ndarray | None:
        """The tool axis of the path's configuration nearest arc length ``s``."""
        return None if self.axes is None else self.axes[int(np.argmin(np.abs(self.s - s)))]

    def project(self, p: np.ndarray, start: float, window: float) -> float:
        """The arc length in ``[start, start + window]`` of the hand path's point nearest ``p``."""
        ss = np.linspace(start, min(self.length, start + window), 41)
        return float(ss[int(np.argmin(np.linalg.norm(self.at(ss) - p, axis=1)))])


def _rows(world: "WorldInputs | World") -> dict[str, list[list[float]]]:
    """The world's rows at rest where they are (each kind's static values), for the child process."""
    out = {}
    for k in KINDS:
        rows = np.asarray(getattr(world, k.port), dtype=float)
        if rows.size:
            out[k.port] = rows.reshape(len(rows), -1)[:, :k.static_stride or k.stride].tolist()
    return out


def plan_joint_path(spec: PlannerSpec, world: "WorldInputs | World", q_start: np.ndarray, q_goal: np.ndarray,
                    seed: int = 0, timeout: float = PLAN_TIME) -> np.ndarray | None:
    """A collision-free joint path ``(n, dof)`` from ``q_start`` to ``q_goal`` (module docstring) in ``world`` (the
    planner's inputs, or a :class:`~fabgen.scenarios.feasibility.World`: rows by port), or None where the sampling
    planner finds none in ``timeout`` seconds."""
    if spec.source is None:
        raise ValueError(f"spec {spec.name!r} has no file; the sampling planner's process loads the spec from one")
    request = {"spec": str(spec.source), "world": _rows(world), "start": np.asarray(q_start, float).tolist(),
               "goal": np.asarray(q_goal, float).tolist(), "seed": int(seed), "time": float(timeout)}
    env = dict(os.environ, PYTHONWARNINGS="ignore")
    try:
        p = subprocess.run([sys.executable, "-m", "fabgen.sim.arm_route"], input=json.dumps(request),
                           capture_output=True, text=True, timeout=timeout + SIMPLIFY_TIME + 120, env=env)
    except subprocess.TimeoutExpired:
        return None
    try:
        answer = json.loads(p.stdout.strip().splitlines()[-1])
    except (IndexError, json.JSONDecodeError):
        last = p.stderr.strip().splitlines()[-1:] or [p.stdout[-300:]]
        raise RuntimeError(f"the sampling planner's process failed (exit {p.returncode}): {last[0]}") from None
    return None if answer["path"] is None else np.array(answer["path"], dtype=float)


class Clearance:
    """The clearances of a joint state, as one CasADi function (the sampling planner checks thousands of states a
    second): ``check(q) -> (keep, rest)``: the smallest clearance [m] of the spec's obstacle spheres and capsules
    from the world's slots that keep a margin, and the smallest of the support slots (planes, which need only be
    clear) and the self-collision pairs (``inf`` where there is none): the goal pose problem's terms
    (:func:`fabgen.scenarios.feasibility.clearance_terms`; each kind's smooth distance, within 1e-6 m of the exact
    one), the forward kinematics of :mod:`fabgen.robot`."""

    def __init__(self, robot, spec: PlannerSpec, world) -> None:
        import casadi as ca

        from ..scenarios.feasibility import clearance_terms, link_poses

        q = ca.SX.sym("q", robot.dof)
        slots = [(k, [ca.DM(row) for row in np.asarray(world.rows[k.port], dtype=float)]) for k in KINDS]
        world_terms, pair_terms = clearance_terms(spec, link_poses(robot, q), slots)
        keep = [d - r for _, kind, r, d in world_terms if not kind.support]
        rest = [d - r for _, kind, r, d in world_terms if kind.support] + [d - r for _, r, d in pair_terms]
        least = [ca.mmin(ca.vertcat(*v)) if v else ca.SX(np.inf) for v in (keep, rest)]
        self.function = ca.Function("clearance", [q], least, ["q"], ["keep", "rest"])

    def __call__(self, q: np.ndarray) -> tuple[float, float]:
        keep, rest = self.function(np.asarray(q, dtype=float))
        return float(keep), float(rest)


def _plan(request: dict) -> dict:
    """The child process: AORRTC in joint space (module docstring)."""
    from ompl import base as ob
    from ompl import geometric as og
    from ompl import util as ou

    from ..scenarios.feasibility import World
    from ..spec import load_robot_for, load_spec

    ou.setLogLevel(ou.LogLevel.LOG_NONE)
    ou.RNG.setSeed(int(request["seed"]) + 1)
    spec = load_spec(request["spec"])
    robot = load_robot_for(spec)
    world = World(**request["world"])
    n = robot.dof
    lo, hi = robot.q_min.copy(), robot.q_max.copy()
    lim = robot.limited
    lo[lim] += LIMIT_MARGIN
    hi[lim] -= LIMIT_MARGIN
    lo[~lim], hi[~lim] = -np.pi, np.pi
    space = ob.RealVectorStateSpace(n)
    bounds = ob.RealVectorBounds(n)
    for i in range(n):
        bounds.setLow(i, float(lo[i]))
        bounds.setHigh(i, float(hi[i]))
    space.setBounds(bounds)
    ss = og.SimpleSetup(space)
    check = Clearance(robot, spec, world)
    ends = [(e, check(e)[0]) for e in (np.clip(np.array(request[k], dtype=float), lo, hi) for k in ("start", "goal"))]

    def valid(state) -> bool:
        q = np.array([state[i] for i in range(n)])
        need = min([PATH_CLEARANCE] + [max(MIN_CLEARANCE, c - MIN_CLEARANCE) + END_SLOPE * np.linalg.norm(q - e)
                                       for e, c in ends])
        keep, rest = check(q)
        return bool(keep >= need and rest >= 0.0)

    ss.setStateValidityChecker(valid)
    info = ss.getSpaceInformation()
    info.setStateValidityCheckingResolution(CHECK_RESOLUTION)
    start, goal = space.allocState(), space.allocState()
    for i in range(n):
        start[i], goal[i] = float(ends[0][0][i]), float(ends[1][0][i])
    ss.setStartAndGoalStates(start, goal)
    ss.setOptimizationObjective(ob.PathLengthOptimizationObjective(info))
    ss.setPlanner(og.AORRTC(info))
    if not ss.solve(float(request["time"])) or not ss.haveExactSolutionPath():
        return {"path": None}
    ss.simplifySolution(SIMPLIFY_TIME)
    path = ss.getSolutionPath()
    way = np.array([[path.getState(k)[i] for i in range(n)] for k in range(path.getStateCount())])
    out = [way[0]]
    for a, b in zip(way[:-1], way[1:]):   # each segment in steps of at most PATH_SPACING
        m = max(1, int(np.ceil(np.linalg.norm(b - a) / PATH_SPACING)))
        out += [a + (b - a) * (k / m) for k in range(1, m + 1)]
    return {"path": np.array(out).tolist()}


class ArmRoutePolicy:
    """A fixed-base arm's planner (a :class:`~fabgen.sim.policy.PlannerPolicy` or any policy with its ``step``)
    that asks the sampling planner for a way when it stalls and follows it (module docstring). Its episodes run
    in Python; ``dt`` is the control period [s] its steps come at."""

    def __init__(self, inner, dt: float = 0.05, seed: int = 0) -> None:
        from ..spec import load_robot_for

        self.inner = inner
        self.spec: PlannerSpec = inner.spec
        if self.spec.base is not None:
            raise ValueError(f"planner {self.spec.name} is on a mobile base: its way around is a route on the floor "
                             "(fabgen.sim.route.RoutePolicy)")
        for name in ("dof", "n_velocity", "goal_size", "max_obstacles", "max_planes", "max_boxes", "slots"):
            setattr(self, name, getattr(inner, name))
        self.planner = getattr(inner, "planner", None)
        self.robot = load_robot_for(self.spec)
        self._fk = self.robot.fk_function([self.spec.goal.link])
        self.dt, self.seed = dt, seed
        self.stall = StallDetector()
        self.reset()

    def reset(self) -> None:
        """Forget the path (a new episode)."""
        self.stall.reset()
        self.t = 0.0
        self.path: JointPath | None = None
        self._planned_rows: list[np.ndarray] | None = None
        #: the sampling planner's calls this episode, the paths it found, and why its process failed (or None)
        self.plans = 0
        self.found = 0
        self.error: str | None = None

    def hand(self, q) -> tuple[np.ndarray, np.ndarray | None]:
        """The goal link's position and tool axis (None without an orientation goal) at ``q``."""
        R, p = (np.array(v, dtype=float) for v in self._fk(np.asarray(q, dtype=float)))
        o = self.spec.goal.orientation
        return p.ravel(), None if o is None else R @ np.array(o.axis, dtype=float)

    def _replan(self, q: np.ndarray, goal: np.ndarray, world: WorldInputs) -> None:
        from ..scenarios.feasibility import World, goal_pose_problem

        self.plans += 1
        self.path = None
        self.stall.reset()
        rest = World(**_rows(world))
        direction = goal[3:6] if self.goal_size > 3 else None
        target = goal_pose_problem(self.robot, self.spec, rest, orientation=direction is not None).solve(
            goal[:3], direction, rest, [q], q_ref=q, rng=np.random.default_rng([self.seed, self.plans]),
            nearest=True)
        if not target.feasible:
            return
        try:
            joints = plan_joint_path(self.spec, world, q, target.q, seed=self.seed * 97 + self.plans)
        except RuntimeError as e:   # the episode goes on, reactive: its steps so far are not lost
            self.error = str(e)
            return
        if joints is None:
            return
        hands = [self.hand(qk) for qk in joints]
        points = np.array([p for p, _ in hands])
        axes = None if hands[0][1] is None else np.array([a for _, a in hands])
        s = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(points, axis=0), axis=1))]
        self.path, self.found = JointPath(joints, points, axes, s), self.found + 1
        self._progress, self._best, self._best_t = 0.0, 0.0, self.t
        self._planned_rows = world_rows(world)

    def _carrot(self, q: np.ndarray, goal: np.ndarray, world: WorldInputs) -> np.ndarray | None:
        """The carrot on the path (module docstring), or None where the path is over (the goal itself)."""
        path = self.path
        if world_moved(self._planned_rows, world, REPLAN_TOLERANCE):
            self.path = None
            return None
        hand, _ = self.hand(q)
        self._progress = max(self._progress, path.project(hand, self._progress, PROJECTION_WINDOW))
        if self._progress > self._best + STALL_PROGRESS:
            self._best, self._best_t = self._progress, self.t
        if self.t - self._best_t > STALL_TIME:   # stalled on the path: again from here, or the goal itself
            if self.plans < MAX_PLANS:
                self._replan(q, goal, world)
                return None if self.path is None else self._carrot(q, goal, world)
            self.path = None
            return None
        s = min(path.length, self._progress + LEAD)
        if s >= path.length:
            self.path = None
            return None
        carrot = goal.copy()
        carrot[:3] = path.at(s)
        if path.axes is not None and len(carrot) > 3:
            carrot[3:6] = path.axis_at(s)
        return carrot

    def step(self, q, qdot, goal, world: WorldInputs, params):
        q, goal = np.asarray(q, dtype=float), np.asarray(goal, dtype=float)
        self.t += self.dt
        if self.path is not None:
            carrot = self._carrot(q, goal, world)
            if carrot is not None:
                return self.inner.step(q, qdot, carrot, world, params)
        at_rest = not (np.any(np.asarray(world.goal_velocity)) or np.any(np.asarray(world.goal_acceleration)))
        if not at_rest:
            self.stall.reset()
        elif self.stall.update(self.t, float(np.linalg.norm(self.hand(q)[0] - goal[:3]))) and self.plans < MAX_PLANS:
            self._replan(q, goal, world)
            if self.path is not None:
                carrot = self._carrot(q, goal, world)
                if carrot is not None:
                    return self.inner.step(q, qdot, carrot, world, params)
        return self.inner.step(q, qdot, goal, world, params)


def main() -> None:
    answer = _plan(json.loads(sys.stdin.read()))
    sys.stdout.write(json.dumps(answer) + "\n")
    sys.stdout.flush()
    os._exit(0)   # the bindings' exit-time warnings are not this process's output


if __name__ == "__main__":
    main()

"""Episode metrics: the paper's objective terms, their weighted sum, and what MuJoCo measured.

Notation: ``x_i`` is the goal link's origin at control step ``i = 0..T``, ``g_i`` the goal position at that
step (constant for a goal at rest), ``d_i = |x_i - g_i|`` and ``d_0`` the initial distance (floored at 1 mm so
that a start at the goal does not divide by zero). ``D_i`` is the clearance at step ``i``: the smallest surface
distance between the planner's collision spheres (centres ``p_s``, radii ``r_s``, the spec's spheres that
avoid obstacles) and every obstacle at that step, the paper's ``o_i^j`` (signed distances of
each world kind's, :mod:`fabgen.world`, negative inside)::

    D_i = min_s ( min_j dist(p_s,i, obstacle_j at step i) ) - r_s        (+inf without obstacles)

over the sphere obstacles (at their positions of step ``i``: moving obstacles count where they are), the planes
(the table's top among them when the planner sees it) and the boxes (a table the planner does not see counts as
its box); the spec's collision capsules count with the distance of their segments minus their radii.

* Distance (paper: ``sum_i d_i / d_0``): ``c_dist = (1 / (T + 1)) sum_{i=0}^{T} d_i / d_0``. The paper's
  sum grows with the number of steps (a 600-step episode that never moves scores 601), so its weight 0.7
  would outweigh the other terms by two orders of magnitude and costs of different durations or control
  periods could not be compared. We divide by the number of samples: ``c_dist`` is the mean normalized
  distance, 1 for a robot that never approaches the goal, near 0 for one that reaches it at once.
* Path length (paper): ``c_path = sum_{i=1}^{T} |x_i - x_{i-1}| / d_0``; 1 for a straight path that ends
  at the goal.
* Clearance: ``c_clear = 1 - min_i D_i / max(D_0, 0.01 m)``, 0 without obstacles. The paper's term, the
  average end-effector distance to the closest obstacle centre, is a *cost* that a minimizer lowers by
  moving close to obstacles, the opposite of its intent. We follow the public reference harness, which uses
  ``1 - min_t d_t / d_0``: the closest approach over the episode relative to the start, so the term is 0
  for a motion that never gets closer to any obstacle than at its start, approaches 1 as the robot grazes
  an obstacle and exceeds 1 when a sphere penetrates one. We measure the distance from every collision sphere
  of the robot (not only the end effector) to the obstacle surfaces, since an elbow that hits the ring is as
  bad as a hand that does. ``D_0`` is floored at 1 cm so that a start next to an obstacle stays finite.
* ``cost = 0.7 c_dist + 0.1 c_path + 0.2 c_clear`` (the paper's weights). A failure ends the episode and sets
  ``cost = FAILURE_COST``, far above the cost of any completed episode; the terms are then those of the partial
  trajectory. A failure is a planner failure (non-zero status, non-finite acceleration) or a robot in contact
  for more than ``CONTACT_FAILURE_FRACTION`` of the episode's physics steps (a planner pressing into the world,
  whatever its velocities: the episode ends as soon as its contact steps pass that share of the whole
  episode's, so it fails the same wherever the contacts fall).

Reported alongside: ``success`` (no failure and final ``d_T <= tolerance``), ``time_to_goal`` (the first
time after which ``d_i`` stays within the tolerance), ``min_clearance = min_i D_i``, MuJoCo's contacts
(``contact_steps``: physics steps with at least one robot contact with an obstacle, a plane, a box or the table;
``max_penetration``: the deepest of them; ``contact_pairs``: for every robot link and what it touched, ``obstacle
i``, ``plane i``, ``box i``, ``table`` or another link, the physics steps in which the two touched, most steps
first), the final tool-axis error, the planner's step time and, for a
moving goal, the tracking lag: the mean goal distance once the transient is over, over the last half of the
steps, ``(1 / (T - h + 1)) sum_{i=h}^{T} d_i`` with ``h = ceil(T / 2)``, and for a differential drive the largest
lateral slip of its axle (``max_slip``, :mod:`fabgen.sim.mobile`).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from ..world import by_port

#: the paper's weights of the objective terms
W_DIST, W_PATH, W_CLEAR = 0.7, 0.1, 0.2
#: cost of an episode whose planner failed
FAILURE_COST = 10.0
#: share of an episode's physics steps in contact past which the episode fails (module docstring)
CONTACT_FAILURE_FRACTION = 0.25
#: goal tolerance of ``success`` and ``time_to_goal`` [m]: the ``epsilon`` of the reference's goal definitions
#: (mpscenes sub-goals in the fabrics Panda examples)
DEFAULT_TOLERANCE = 0.05
_D0_FLOOR = 1e-3
_CLEARANCE_FLOOR = 0.01


@dataclass(frozen=True)
class ContactPair:
    """A robot link and what it touched in an episode.

    Attributes:
        link: the robot's URDF link.
        other: ``obstacle i``, ``plane i``, ``box i`` (scenario order), ``table``, or another robot link.
        steps: physics steps in which the two were in contact (at least one MuJoCo contact between their geoms).
    """

    link: str
    other: str
    steps: int


@dataclass(frozen=True)
class EpisodeMetrics:
    """The metrics of one episode (see the module docstring for the definitions).

    Attributes:
        cost: weighted objective, or ``FAILURE_COST`` after a failure.
        c_dist, c_path, c_clear: the objective terms.
        success: the planner did not fail and the final goal distance is within ``tolerance``.
        failed: the episode failed: the planner, or by its time in contact (``failure`` says how, ``steps``
            when).
        final_distance: ``d_T`` [m].
        time_to_goal: [s], ``None`` when the goal was not reached and kept.
        min_clearance: ``min_i D_i`` [m], ``inf`` without obstacles.
        contact_steps: physics steps in contact; ``max_penetration`` [m] the deepest contact.
        contact_pairs: the contacts per robot link and what it touched, most steps first (then by name).
        final_axis_error: angle [rad] between the tool axis and the desired one at the end (``None`` without).
        planner_time_mean, planner_time_max: wall time of one planner call [s].
        steps: control steps run; ``tolerance`` the goal tolerance [m].
        tracking_lag: mean goal distance over the last half of the steps [m] for a moving goal, else ``None``.
        max_slip: the largest lateral slip [m/s] of a differential drive's axle over the episode's physics steps
            (:func:`fabgen.bases.diff_drive.lateral_slip`), else ``None``.
    """

    cost: float
    c_dist: float
    c_path: float
    c_clear: float
    success: bool
    failed: bool
    failure: str | None
    final_distance: float
    time_to_goal: float | None
    min_clearance: float
    contact_steps: int
    max_penetration: float
    final_axis_error: float | None
    planner_time_mean: float
    planner_time_max: float
    steps: int
    tolerance: float
    tracking_lag: float | None = None
    max_slip: float | None = None
    contact_pairs: tuple[ContactPair, ...] = ()

    def to_dict(self) -> dict:
        """Plain JSON-ready values (non-finite floats become ``None``; ``contact_pairs`` a list of ``{"link",
        "other", "steps"}``)."""
        out = {k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in asdict(self).items()}
        out["contact_pairs"] = list(out["contact_pairs"])
        return out


def clearance(spheres: np.ndarray, radii: np.ndarray, obstacles: np.ndarray, planes: np.ndarray | None = None,
              boxes: np.ndarray | None = None, plane_spheres: np.ndarray | None = None,
              world: dict[str, np.ndarray] | None = None, capsules: np.ndarray | None = None,
              capsule_radii: np.ndarray | None = None, props: tuple = ()) -> np.ndarray:
    """``D_i`` for every step, (T,); +inf without obstacles.

    Args:
        spheres: (T, S, 3) collision-sphere centres; ``radii`` (S,) their radii.
        obstacles: sphere obstacles: (n, 4) centres and radii for all steps, or (T, n, 4) per step.
        planes: (k, 4) plane rows; ``boxes``: (k, 7) box rows (the layout's, :mod:`fabgen.layout`).
        world: rows of the other world kinds at rest by port (``{"capsules": (k, 13)}``), measured with each
            kind's signed distance (:meth:`fabgen.world.WorldKind.distance`).
        plane_spheres: (k, S) booleans, the spheres measured against each plane [all]; the simulator leaves out
            a mobile base's spheres against a horizontal plane (the floor), from which they keep a constant
            height.
        capsules: (T, C, 2, 3) the ends of the collision capsules, ``capsule_radii`` (C,) their radii, measured
            with each kind's segment distance (:meth:`fabgen.world.WorldKind.segment_distance`) [none].
        props: convex objects (:class:`fabgen.mesh.Prop`), measured with their exact distance from the collision
            spheres (not from the collision capsules) [none].
    """
    spheres = np.asarray(spheres, dtype=float)
    obstacles = np.asarray(obstacles, dtype=float)
    others = dict(world or {})
    if boxes is not None:
        others["boxes"] = boxes

    def at_spheres(kind, row, shift):
        return kind.distance(spheres if shift is None else spheres - shift, row)

    out = _primitive_clearance(at_spheres, len(spheres), radii, obstacles, planes, plane_spheres, others)
    for prop in props:
        out = np.minimum(out, (prop.distance(spheres) - np.asarray(radii)).min(axis=-1))
    if capsules is not None and np.size(capsules):
        ends = np.asarray(capsules, dtype=float)
        a, b = ends[:, :, 0], ends[:, :, 1]

        def at_capsules(kind, row, shift):
            o = 0.0 if shift is None else shift
            return kind.segment_distance(a - o, b - o, row)

        out = np.minimum(out, _primitive_clearance(at_capsules, len(ends), np.asarray(capsule_radii), obstacles,
                                                   planes, None, others))
    return out


def _primitive_clearance(measure, n_steps: int, radii: np.ndarray, obstacles: np.ndarray, planes: np.ndarray | None,
                         plane_mask: np.ndarray | None, others: dict[str, np.ndarray]) -> np.ndarray:
    """(T,) the smallest clearance of one kind of the robot's primitives (spheres or capsules, ``radii`` (P,))
    from the world of :func:`clearance`. ``measure(kind, row, shift)`` gives the (T, P) signed distances of the
    primitives, moved by ``-shift`` (``None``: not moved), from the slot ``row``; ``plane_mask`` (k, P) the
    primitives measured against each plane [all]."""
    gaps = []
    sphere, plane = by_port("obstacles"), by_port("planes")
    if obstacles.size and len(radii):
        per_step = obstacles if obstacles.ndim == 3 else np.broadcast_to(obstacles, (n_steps,) + obstacles.shape)
        for j in range(per_step.shape[1]):   # in obstacle j's frame at each step: a sphere at the origin
            gaps.append(measure(sphere, (0.0, 0.0, 0.0, per_step[0, j, 3]), per_step[:, j, None, :3]))
    if planes is not None and len(radii):
        planes = np.asarray(planes, dtype=float).reshape(-1, plane.stride)
        mask = np.ones((len(planes), len(radii)), dtype=bool) if plane_mask is None else plane_mask
        gaps += [np.where(m, measure(plane, row, None), np.inf) for row, m in zip(planes, mask)]
    for port, rows in others.items():
        kind = by_port(port)
        if len(radii):
            gaps += [measure(kind, row, None) for row in kind.rows(rows)]
    if not gaps:
        return np.full(n_steps, np.inf)
    return (np.min(gaps, axis=0) - radii[None, :]).min(axis=1)


def tracking_lag(distance: np.ndarray) -> float:
    """Mean of the goal distances ``d_i`` over the last half of the steps (``i >= ceil(T / 2)``)."""
    steps = len(distance) - 1
    return float(np.mean(distance[(steps + 1) // 2:]))


def weighted_cost(c_dist: float, c_path: float, c_clear: float, *, failed: bool = False,
                  weights: tuple[float, float, float] = (W_DIST, W_PATH, W_CLEAR)) -> float:
    """``w_dist c_dist + w_path c_path + w_clear c_clear`` (the paper's weights by default), or
    ``FAILURE_COST`` after a failure."""
    if failed:
        return FAILURE_COST
    w_dist, w_path, w_clear = weights
    return float(w_dist * c_dist + w_path * c_path + w_clear * c_clear)


def distance_cost(distance: np.ndarray) -> float:
    """``c_dist``: the mean of ``d_i / d_0`` over the samples."""
    return float(np.mean(distance) / max(distance[0], _D0_FLOOR))


def path_cost(ee: np.ndarray, d0: float) -> float:
    """``c_path``: path length of the end effector over ``d_0``."""
    return float(np.linalg.norm(np.diff(ee, axis=0), axis=1).sum() / max(d0, _D0_FLOOR))


def clearance_cost(clear: np.ndarray) -> float:
    """``c_clear = 1 - min_i D_i / max(D_0, 1 cm)``; 0 without obstacles."""
    if not np.isfinite(clear[0]):
        return 0.0
    return float(1.0 - clear.min() / max(clear[0], _CLEARANCE_FLOOR))


def time_to_goal(distance: np.ndarray, dt: float, tolerance: float) -> float | None:
    """First time after which the goal distance stays within ``tolerance``; ``None`` if it ends outside."""
    outside = np.flatnonzero(distance > tolerance)
    if len(outside) == 0:
        return 0.0
    if outside[-1] == len(distance) - 1:
        return None
    return float((outside[-1] + 1) * dt)


def episode_metrics(ee: np.ndarray, goal: np.ndarray, clear: np.ndarray, *, dt: float, failure: str | None = None,
                    contact_steps: int = 0, max_penetration: float = 0.0, axis_error: float | None = None,
                    planner_times: np.ndarray | None = None,
                    tolerance: float = DEFAULT_TOLERANCE, max_slip: float | None = None,
                    contact_pairs: dict[tuple[str, str], int] | None = None) -> EpisodeMetrics:
    """Metrics of a trajectory.

    Args:
        ee: (T + 1, 3) goal-link positions at the control steps.
        goal: goal position (3,), or (T + 1, 3) per step for a moving goal (then ``tracking_lag`` is set).
        clear: (T + 1,) clearances ``D_i`` (see :func:`clearance`).
        dt: control period [s].
        failure: why the planner failed, ``None`` if it did not.
        contact_steps, max_penetration: from MuJoCo's contacts.
        axis_error: final tool-axis angle error [rad], ``None`` without an orientation goal.
        planner_times: (T,) wall times of the planner calls [s].
        tolerance: goal tolerance [m].
        max_slip: a differential drive's largest lateral slip [m/s], ``None`` for other bases.
        contact_pairs: ``{(link, other): physics steps in contact}`` (:class:`ContactPair`).
    """
    goal = np.asarray(goal, dtype=float)
    moving = goal.ndim == 2
    distance = np.linalg.norm(ee - (goal[:, :3] if moving else goal[None, :3]), axis=1)
    c_dist = distance_cost(distance)
    c_path = path_cost(ee, distance[0])
    c_clear = clearance_cost(clear)
    failed = failure is not None
    cost = weighted_cost(c_dist, c_path, c_clear, failed=failed)
    times = np.zeros(1) if planner_times is None or len(planner_times) == 0 else np.asarray(planner_times)
    return EpisodeMetrics(
        cost=float(cost), c_dist=c_dist, c_path=c_path, c_clear=c_clear,
        success=bool(not failed and distance[-1] <= tolerance), failed=failed, failure=failure,
        final_distance=float(distance[-1]), time_to_goal=None if failed else time_to_goal(distance, dt, tolerance),
        min_clearance=float(clear.min()), contact_steps=int(contact_steps), max_penetration=float(max_penetration),
        final_axis_error=None if axis_error is None else float(axis_error),
        planner_time_mean=float(times.mean()), planner_time_max=float(times.max()), steps=len(ee) - 1,
        tolerance=float(tolerance), tracking_lag=tracking_lag(distance) if moving else None,
        max_slip=None if max_slip is None else float(max_slip),
        contact_pairs=tuple(ContactPair(link, other, int(n)) for (link, other), n
                            in sorted((contact_pairs or {}).items(), key=lambda item: (-item[1], item[0]))))

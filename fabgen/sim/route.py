"""A global layer for a mobile base: a route on the floor around what the planner knows, which the reactive planner
follows as a moving goal (:class:`RoutePolicy`), so that it finds its way around what it would stall at (a wall
across its way, the fabric's saddle point before a sphere).

**The map.** The floor under the base, the goal and a margin about them (:data:`ROUTE_PAD`) in cells of
:data:`ROUTE_RESOLUTION`; a cell is blocked where the world (every slot of every scene kind the policy observes,
but planes within :data:`LEVEL` of horizontal: floors do not block) comes nearer than the base's clearance
radius ``R`` to the cell's column, sampled at :data:`COLUMN_HEIGHTS`; ``R`` is the footprint's (the base's collision
spheres about its planned point, :func:`footprint_radius`) plus :data:`ROUTE_MARGIN`. Each kind's exact distance
(:meth:`fabgen.world.WorldKind.distance`) makes the map; cells are weighted ``1 + COST_NEAR`` within
:data:`NEAR` of a blocked one, so that the route keeps off what it passes.

**The route.** A* on the 8-connected grid (the ``pyastar2d`` package) from the base's cell to the free cell
nearest the goal (as near the goal as the base's clearance lets it), its cells' centres the route, and on from
there to the goal itself (the hand's last stretch, which the base need not drive).
It is planned at the first step and again when the world moves (any row changed by more than
:data:`REPLAN_TOLERANCE`) or every :data:`REPLAN_PERIOD` seconds of steps; where a plan finds none, the last
route stays.

**Following.** Each step the base's planned point is projected onto the route (its progress never goes back) and
the goal the planner gets is the route's point :data:`LOOKAHEAD` ahead of it at the goal's height, the
goal's tool axis kept, at rest (a carrot beyond the arm's reach: the attractor pulls the hand, and the base must
follow it); once the route left is shorter than :data:`HANDOVER` the planner gets the real goal and its motion
for the rest of the episode (a base parked at the goal stands in what the map blocks, from where a new route
would lead away), and so it does at any step without a route. A base nearer the world than its clearance (a map cell blocked under it) leaves from
the nearest free cell.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass

import numpy as np

from ..layout import WorldInputs
from ..spec import PlannerSpec
from ..world import SCENE_KINDS, smallest_distance

#: the map's cell [m], and its margin about the base and the goal [m]
ROUTE_RESOLUTION = 0.05
ROUTE_PAD = 2.5
#: the heights [m] at which a cell's column is checked (the base and the arm in its travel pose)
COLUMN_HEIGHTS = (0.05, 0.2, 0.4, 0.6, 0.9, 1.2)
#: a plane within this angle [rad] of horizontal is a floor or a ceiling: it does not block
LEVEL = 0.2
#: the clearance [m] the route keeps beyond the footprint's radius
ROUTE_MARGIN = 0.3
#: within this distance [m] of a blocked cell a cell costs 1 + COST_NEAR
NEAR = 0.5
COST_NEAR = 4.0
#: how far ahead [m] of the base's progress the carrot is, and the route left [m] below which the real goal is
LOOKAHEAD = 1.5
HANDOVER = 1.5
#: a world row changed by more than this [m] is a moved world; the longest time [s] between two plans
REPLAN_TOLERANCE = 0.05
REPLAN_PERIOD = 2.0


def footprint_radius(spec: PlannerSpec) -> float:
    """The radius [m] about the base's planned point (``q[:2]``) that holds its link's collision spheres."""
    if spec.base is None:
        raise ValueError(f"spec {spec.name}: a route is for a robot on a mobile base")
    link = spec.base.description.link
    planned = np.array([spec.base.reference_offset, 0.0])
    spheres = [s for s in spec.collision_spheres if s.link == link]
    if not spheres:
        raise ValueError(f"spec {spec.name}: no collision sphere on the base's link {link}; a route needs the "
                         "base's footprint (base.footprint_spheres: true)")
    return max(float(np.linalg.norm(np.asarray(s.offset[:2], dtype=float) - planned)) + s.radius for s in spheres)


@dataclass
class Route:
    """A planned route: its points (n, 2) [m] and their arclength (n,) [m]."""

    points: np.ndarray
    arclength: np.ndarray

    @property
    def length(self) -> float:
        return float(self.arclength[-1])

    def project(self, p: np.ndarray, after: float = 0.0, window: float = np.inf) -> float:
        """The arclength of the route point nearest ``p`` among those from ``after`` to ``after + window``."""
        keep = (self.arclength >= after - 1e-9) & (self.arclength <= after + window)
        d = np.linalg.norm(self.points[keep] - p, axis=1)
        return float(self.arclength[keep][int(np.argmin(d))])

    def at(self, s: float) -> np.ndarray:
        """The route's point at arclength ``s`` (clamped to its ends)."""
        s = float(np.clip(s, 0.0, self.length))
        return np.array([np.interp(s, self.arclength, self.points[:, k]) for k in range(2)])


def _blocking(world: WorldInputs) -> dict[str, np.ndarray]:
    """The rows of the world's scene kinds by port that can block the base: every slot but a level plane's."""
    rows = {k.port: k.rows(getattr(world, k.port)) for k in SCENE_KINDS}
    n = rows["planes"][:, :3]
    rows["planes"] = rows["planes"][np.abs(n[:, 2]) < np.linalg.norm(n, axis=1) * np.cos(LEVEL)]
    return rows


def plan_route(world: WorldInputs, start: np.ndarray, goal: np.ndarray, radius: float) -> Route | None:
    """The route (module docstring) from the base's planned point ``start`` (x, y) towards ``goal`` (x, y) for
    a base of clearance radius ``radius``; None where no cell is free or none connects the two."""
    import pyastar2d

    start, goal = np.asarray(start, dtype=float)[:2], np.asarray(goal, dtype=float)[:2]
    low = np.minimum(start, goal) - ROUTE_PAD
    high = np.maximum(start, goal) + ROUTE_PAD
    shape = tuple(int(n) for n in np.ceil((high - low) / ROUTE_RESOLUTION) + 1)
    xs, ys = (low[k] + ROUTE_RESOLUTION * np.arange(shape[k]) for k in range(2))
    X, Y = np.meshgrid(xs, ys, indexing="ij")
    columns = np.stack([np.broadcast_to(X[..., None], shape + (len(COLUMN_HEIGHTS),)),
                        np.broadcast_to(Y[..., None], shape + (len(COLUMN_HEIGHTS),)),
                        np.broadcast_to(np.array(COLUMN_HEIGHTS), shape + (len(COLUMN_HEIGHTS),))], axis=-1)
    clearance = smallest_distance(columns, _blocking(world)).min(axis=-1)
    blocked = clearance < radius + ROUTE_MARGIN
    near = clearance < radius + ROUTE_MARGIN + NEAR
    weights = np.where(near, 1.0 + COST_NEAR, 1.0).astype(np.float32)
    weights[blocked] = np.inf

    def cell(p: np.ndarray) -> tuple[int, int]:
        i, j = np.round((p - low) / ROUTE_RESOLUTION).astype(int)
        return int(np.clip(i, 0, shape[0] - 1)), int(np.clip(j, 0, shape[1] - 1))

    free = np.argwhere(~blocked)
    if not len(free):
        return None
    centres = low + ROUTE_RESOLUTION * free

    def nearest_free(p: np.ndarray) -> tuple[int, int]:
        return tuple(int(v) for v in free[int(np.argmin(np.linalg.norm(centres - p, axis=1)))])

    s = cell(start)
    if blocked[s]:   # the base nearer the world than its clearance: the route leaves from the nearest free cell
        s = nearest_free(start)
    g = nearest_free(goal)
    path = pyastar2d.astar_path(weights, s, g, allow_diagonal=True)
    if path is None:
        return None
    points = np.vstack([low + ROUTE_RESOLUTION * path.astype(float), goal])   # on to the goal itself
    points[0] = start
    steps = np.linalg.norm(np.diff(points, axis=0), axis=1)
    return Route(points, np.r_[0.0, np.cumsum(steps)])


def world_rows(world: WorldInputs) -> list[np.ndarray]:
    """Each scene kind's rows as the planner gets them: what a plan was made for (:func:`world_moved`)."""
    return [np.array(getattr(world, k.port), dtype=float) for k in SCENE_KINDS]


def world_moved(planned: list[np.ndarray], world: WorldInputs, tolerance: float) -> bool:
    """Whether ``world`` differs from the rows a plan was made for (:func:`world_rows`) by more than
    ``tolerance`` in any value, or in its counts."""
    return any(a.shape != b.shape or (a.size and np.max(np.abs(a - b)) > tolerance)
               for a, b in zip(world_rows(world), planned))


class RoutePolicy:
    """A planner on a mobile base (a :class:`~fabgen.sim.policy.PlannerPolicy` or any policy with its ``step``)
    following a route (module docstring): the planner's goal is the route's carrot until the goal is near.
    Its episodes run in Python."""

    def __init__(self, inner, dt: float = 0.05) -> None:
        self.inner = inner
        self.spec: PlannerSpec = inner.spec
        self.radius = footprint_radius(self.spec)
        for name in ("dof", "n_velocity", "goal_size", "max_obstacles", "max_planes", "max_boxes", "slots"):
            setattr(self, name, getattr(inner, name))
        self.planner = getattr(inner, "planner", None)
        self.dt = dt
        self.reset()

    def reset(self) -> None:
        """Forget the route (a new episode)."""
        self.route: Route | None = None
        self.progress = 0.0
        self._planned_rows: list[np.ndarray] | None = None
        self._since = 0.0
        #: the routes planned this episode, and whether the goal was handed to the planner (for good)
        self.plans = 0
        self.handed_over = False

    def _replan(self, world: WorldInputs, base: np.ndarray, goal: np.ndarray) -> None:
        route = plan_route(world, base, goal, self.radius)
        self._since, self.plans, self._planned_rows = 0.0, self.plans + 1, world_rows(world)
        if route is not None:   # none found from here: the last route stays (the planner brakes for what moved)
            self.route, self.progress = route, 0.0

    def step(self, q, qdot, goal, world: WorldInputs, params):
        q, goal = np.asarray(q, dtype=float), np.asarray(goal, dtype=float)
        if self.handed_over:
            return self.inner.step(q, qdot, goal, world, params)
        base = q[:2]
        if (self._planned_rows is None or self._since >= REPLAN_PERIOD
                or world_moved(self._planned_rows, world, REPLAN_TOLERANCE)):
            self._replan(world, base, goal[:2])
        self._since += self.dt
        route = self.route
        if route is not None:
            self.progress = max(self.progress, route.project(base, self.progress, 2 * LOOKAHEAD))
            if route.length - self.progress > HANDOVER:
                carrot = goal.copy()
                carrot[:2] = route.at(self.progress + LOOKAHEAD)
                still = copy.copy(world)   # the rows shared; the carrot at rest
                still.goal_velocity, still.goal_acceleration = np.zeros(3), np.zeros(3)
                return self.inner.step(q, qdot, carrot, still, params)
            self.handed_over = True
        return self.inner.step(q, qdot, goal, world, params)

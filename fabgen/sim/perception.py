"""Planning against what is perceived: a planner with a distance field (``distance_field: true``,
:mod:`fabgen.world.field`) as a policy whose world is a :class:`~fabgen.field.DistanceField` built each control
period by a field source, not the primitives the scenario holds.

* :class:`CloudField`: the field of a sensor's point cloud (a depth camera's, :mod:`fabgen.sim.camera`: the
  episode's ``observe="camera"``), rebuilt per cloud;
* :class:`WorldField`: the field of the primitives the policy observes (spheres, planes, boxes, capsules: the
  exact signed distance of each, :meth:`DistanceField.from_world`), rebuilt only when they move; the reference
  of a camera-built field, and what a user with a mapper of exact geometry would give;
* :class:`FieldPolicy`: each step, the source's field sampled at the collision spheres
  (:meth:`fabgen.runtime.Planner.field_samples`) is the planner's world, besides the goal's motion.

The grid covers a box about the robot (:func:`workspace_box`: its reach about the base, a mobile base's
workspace), at the source's resolution; outside it the field is unknown and does not act.
"""

from __future__ import annotations

from pathlib import Path
from typing import Protocol

import numpy as np

from ..field import DistanceField
from ..layout import WorldInputs
from ..spec import PlannerSpec
from ..world import SCENE_KINDS, by_port
from .policy import PlannerPolicy

#: default grid spacing [m] of a field source
DEFAULT_RESOLUTION = 0.02


class FieldSource(Protocol):
    """What builds a policy's field from one step's observed world."""

    #: whether it builds from a sensor's points (``WorldInputs.points``: the episode's ``observe="camera"``)
    sees_points: bool

    def field(self, world: WorldInputs) -> DistanceField | None:
        """The field of the step (it may be the previous step's object when nothing changed), or None: nothing
        known yet."""
        ...


def workspace_box(reach: float = 1.0, floor: float = -0.2, height: float = 1.4) -> tuple[np.ndarray, np.ndarray]:
    """``(lower, upper)`` [m]: a box about a fixed base, ``reach`` around it horizontally, ``floor`` to
    ``height`` vertically (the Panda's reach is 0.855 m)."""
    return np.array([-reach, -reach, floor]), np.array([reach, reach, height])


class CloudField:
    """The field of a sensor's point cloud (``WorldInputs.points``, :meth:`DistanceField.from_points`) on the grid
    covering ``[lower, upper]`` at ``resolution``: built when a new cloud arrives (the camera's rate), None
    before the first one or for a cloud with no point in the grid's box.

    With ``rates`` it keeps the previous cloud's field too (:attr:`previous`, with both capture times), from
    which :class:`FieldPolicy` estimates the field's rate at each sphere: the change of the two fields' distances
    at the sphere's centre over the time between the captures (a moving surface seen approaching)."""

    sees_points = True

    def __init__(self, lower=None, upper=None, resolution: float = DEFAULT_RESOLUTION, rates: bool = True) -> None:
        if lower is None or upper is None:
            lower, upper = workspace_box()
        self.origin, self.dims = DistanceField.box(lower, upper, resolution)
        self.resolution, self.rates = resolution, rates
        self._points: np.ndarray | None = None
        self._field: DistanceField | None = None
        self._time: float | None = None
        #: the field before the current one and the times of both captures ``(field, time, current time)``, or None
        self.previous: tuple[DistanceField, float, float] | None = None
        #: fields built so far (one per delivered cloud)
        self.builds = 0

    def field(self, world: WorldInputs) -> DistanceField | None:
        points = world.points
        if points is None:
            return None
        if points is not self._points:
            upper = self.origin + self.resolution * (np.array(self.dims) - 1)
            inside = np.all((points >= self.origin - 0.5 * self.resolution)
                            & (points <= upper + 0.5 * self.resolution), axis=1)
            field = (DistanceField.from_points(points[inside], self.origin, self.dims, self.resolution)
                     if inside.any() else None)
            t = world.points_time
            ok = self.rates and None not in (field, self._field, t, self._time) and t > self._time
            self.previous = (self._field, self._time, t) if ok else None
            self._points, self._field, self._time = points, field, t
            self.builds += 1
        return self._field


class WorldField:
    """The exact field of the observed primitives (module docstring) on the grid covering ``[lower, upper]`` at
    ``resolution``; rebuilt when the rows in use change, so that a static world costs one build per episode."""

    sees_points = False

    def __init__(self, lower=None, upper=None, resolution: float = DEFAULT_RESOLUTION) -> None:
        if lower is None or upper is None:
            lower, upper = workspace_box()
        self.origin, self.dims = DistanceField.box(lower, upper, resolution)
        self.resolution = resolution
        self._key: bytes | None = None
        self._field: DistanceField | None = None
        #: fields built so far (a static world: one)
        self.builds = 0

    def field(self, world: WorldInputs) -> DistanceField:
        rows = {k.port: getattr(world, k.port)[k.in_use(getattr(world, k.port))] for k in SCENE_KINDS}
        rows = {port: r for port, r in rows.items() if len(r)}
        key = b"".join(port.encode() + np.ascontiguousarray(r[:, :_at_rest(port)]).tobytes()
                       for port, r in rows.items())
        if self._field is None or key != self._key:
            self._field = DistanceField.from_world(rows, self.origin, self.dims, self.resolution)
            self._key = key
            self.builds += 1
        return self._field


def _at_rest(port: str) -> int:
    """The values of a row that place the primitive now (a moving row's motion does not change its field)."""
    kind = by_port(port)
    return kind.static_stride or kind.stride


class FieldPolicy:
    """A field planner (a planner with ``distance_field``, a build folder or :class:`~fabgen.runtime.Planner`)
    planning against the field of ``source`` sampled at its collision spheres each step: the observed primitives
    reach it only through that field, so it takes any number of them (each kind's slot limit). ValueError for a
    planner without a distance field. Its episodes run in Python (the C episode runner plans against
    primitives)."""

    def __init__(self, planner, source: FieldSource, spec: PlannerSpec | None = None) -> None:
        self.inner = PlannerPolicy(planner, spec)
        self.planner = self.inner.planner
        if self.planner.field_port is None:
            raise ValueError(f"planner {self.planner.name} has no distance field; rebuild it with "
                             "distance_field: true in the spec")
        self.spec = self.inner.spec
        self.dof, self.n_velocity, self.goal_size = self.inner.dof, self.inner.n_velocity, self.inner.goal_size
        self.max_obstacles, self.max_planes, self.max_boxes = (by_port(p).limit for p in ("obstacles", "planes",
                                                                                           "boxes"))
        self.source = source
        #: whether it plans against a sensor's points (the episode's ``observe="camera"`` gives them)
        self.sees_points = bool(getattr(source, "sees_points", False))
        self._port = self.planner.field_port

    def slots(self, port: str) -> int:
        """Any kind's primitives up to its limit: they enter the field."""
        return by_port(port).limit

    def step(self, q, qdot, goal, world: WorldInputs, params) -> tuple[int, np.ndarray]:
        field = self.source.field(world)
        rows = {}
        if field is not None:
            samples = self.planner.field_samples(q, field)
            previous = getattr(self.source, "previous", None)
            if previous is not None:   # the rate: the two latest fields at the same centres (CloudField)
                before = self.planner.field_samples(q, previous[0])
                both = (samples[:, 11] > 0) & (before[:, 11] > 0)
                samples[both, 4] = (samples[both, 0] - before[both, 0]) / (previous[2] - previous[1])
            rows = {self._port: samples}
        return self.inner.step(q, qdot, goal, WorldInputs(world.goal_velocity, world.goal_acceleration, **rows),
                               params)


def field_policy(planner_dir: str | Path, resolution: float = DEFAULT_RESOLUTION) -> FieldPolicy:
    """The :class:`FieldPolicy` of a build folder with a :class:`WorldField` of the default workspace box."""
    return FieldPolicy(Path(planner_dir), WorldField(resolution=resolution))

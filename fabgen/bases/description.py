"""Base descriptions: the bases fabgen ships (``fabgen/bases/<name>.yaml``), a spec's base section as parsed, and
their validation. The base *types* (fixed, holonomic, differential drive) are strategies beside this module.

A planner with a base has the configuration ``q = (x, y, yaw, q_arm)``: three planar coordinates in front of
the arm's joints, the joints :data:`BASE_JOINTS` of the robot model (``robot.py`` composes it):

* ``base_x``, ``base_y``: prismatic along the world x and y axes, ``base_yaw``: revolute about the world z
  axis, all three unbounded (no position limits, ``Robot.limited`` is False for them);
* they place the base's *reference frame*: for a holonomic base the base frame itself, for a differential
  drive the point ``reference_offset`` ahead of the axle on the heading (the point whose velocity the
  planner commands, see :mod:`fabgen.fabric.nonholonomic`); the base body sits ``reference_offset`` behind it;
* the base frame (the body named by the description's ``link``) has its origin at the middle of the drive
  axle on the floor, x forward (the heading), z up; the arm is mounted at ``mount`` in it.

A description file (every key required)::

    name: boxer                       # the file stem
    link: boxer_base_link             # the base body's link name (collision spheres and pairs may name it)
    body: {size: [lx, ly, lz], center: [x, y, z]}     # the box of the body [m], centre in the base frame
    mass: 51.0                        # [kg]; the inertia is the uniform box's
    wheels: {radius: 0.08, separation: 0.4872}        # drive wheels [m] (drawn in the scene)
    mount: {xyz: [x, y, z], rpy: [r, p, y]}           # default pose of the arm's root link in the base frame
    reference_offset: 0.2             # default distance [m] of the reference point ahead of the axle
    max_velocity: {linear: 1.9, angular: 2.0}         # [m/s, rad/s]
    max_acceleration: {linear: 2.0, angular: 2.0}     # [m/s^2, rad/s^2]
    footprint_spheres:                # collision spheres covering the body, in the base frame
      - {radius: 0.19, offset: [x, y, z]}

Every error is a :class:`BaseError` whose message names the file or field and the fix.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .. import validation

BASES_DIR = Path(__file__).parent
#: the base's coordinates, in front of the arm's joints in ``q``
BASE_JOINTS = ("base_x", "base_y", "base_yaw")
#: bounds of the spec's base numbers: (low, high, unit), closed; velocities and accelerations must be > 0
REFERENCE_OFFSET_MAX = 1.0
MOUNT_XYZ_MAX = 2.0
MOUNT_RPY_MAX = 2 * math.pi
LIMIT_BOUNDS = {"max_velocity": {"linear": (5.0, "m/s"), "angular": (10.0, "rad/s")},
                "max_acceleration": {"linear": (20.0, "m/s^2"), "angular": (50.0, "rad/s^2")}}
#: bounds of a description's geometry and mass (generous: a base is a box of a few metres at most)
_MAX_SIZE = 5.0
_MAX_MASS = 10000.0


class BaseError(ValueError):
    """An invalid base description or base section; the message names the field and the fix."""


@dataclass(frozen=True)
class PlanarLimits:
    """Bounds of the base's motion: ``linear`` [m/s or m/s^2] and ``angular`` [rad/s or rad/s^2].

    For a differential drive they bound ``|v|`` and ``|omega|`` of ``u = (v, omega)``; for a holonomic base each
    of ``|xdot|``, ``|ydot|`` and ``|yawdot|``.
    """

    linear: float
    angular: float


@dataclass(frozen=True)
class BaseDescription:
    """A shipped base (see the module docstring for the file's keys)."""

    name: str
    link: str
    body_size: tuple[float, float, float]
    body_center: tuple[float, float, float]
    mass: float
    wheel_radius: float
    wheel_separation: float
    mount_xyz: tuple[float, float, float]
    mount_rpy: tuple[float, float, float]
    reference_offset: float
    max_velocity: PlanarLimits
    max_acceleration: PlanarLimits
    footprint_spheres: tuple[tuple[float, tuple[float, float, float]], ...]   # (radius, centre in the base frame)
    source: Path


@dataclass(frozen=True)
class BaseSpec:
    """The base of a planner, as the spec's ``base`` section gives it (defaults from the description).

    Attributes:
        kind: the base type's name (:mod:`fabgen.bases`; a fixed base is no base: ``PlannerSpec.base`` is
            ``None``).
        model: name of the shipped description (:func:`load_base`).
        mount_xyz, mount_rpy: pose of the arm's root link in the base frame [m, rad] (URDF roll-pitch-yaw).
        reference_offset: distance [m] of the reference point ahead of the axle (0 for a holonomic base).
        max_velocity, max_acceleration: bounds of the base's motion.
        footprint_spheres: whether the description's footprint spheres join the spec's collision spheres.
        braking: whether the collision spheres keep their braking distance (:mod:`fabgen.fabric.braking`).
    """

    kind: str
    model: str
    mount_xyz: tuple[float, float, float]
    mount_rpy: tuple[float, float, float]
    reference_offset: float
    max_velocity: PlanarLimits
    max_acceleration: PlanarLimits
    footprint_spheres: bool = True
    braking: bool = True

    @property
    def description(self) -> BaseDescription:
        return load_base(self.model)

    @property
    def type(self):
        """The base type's strategy (:func:`fabgen.bases.base_type`)."""
        from . import base_type

        return base_type(self.kind)


def available_bases() -> list[str]:
    """The names of the shipped base descriptions."""
    return sorted(p.stem for p in BASES_DIR.glob("*.yaml"))


def _number(v: Any, path: str, low: float, high: float, unit: str, *, open_low: bool = False) -> float:
    """A finite number in ``[low, high]`` (``(low, high]`` with ``open_low``), with an error naming ``path``."""
    x = validation.number(v, path, error=BaseError)
    if x > high or x < low or (open_low and x == low):
        interval = f"{'(' if open_low else '['}{low:g}, {high:g}]"
        raise BaseError(f"{path}: must be in {interval} {unit}, got {x:g}")
    return x


def _vec3(v: Any, path: str, bound: float, unit: str) -> tuple[float, float, float]:
    xs = validation.vector(v, path, 3, error=BaseError)
    for i, x in enumerate(xs):
        if abs(x) > bound:
            raise BaseError(f"{path}[{i}]: must be in [-{bound:g}, {bound:g}] {unit}, got {x:g}")
    return xs  # type: ignore[return-value]


def parse_mount(data: Any, path: str) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
    """``{xyz: [..], rpy: [..]}`` (both optional, zero by default) as (xyz, rpy)."""
    d = validation.mapping(data, path, {"xyz", "rpy"}, error=BaseError)
    return (_vec3(d.get("xyz", [0, 0, 0]), f"{path}.xyz", MOUNT_XYZ_MAX, "m"),
            _vec3(d.get("rpy", [0, 0, 0]), f"{path}.rpy", MOUNT_RPY_MAX, "rad"))


def parse_limits(data: Any, path: str) -> PlanarLimits:
    """``{linear: .., angular: ..}`` (both required) within :data:`LIMIT_BOUNDS` of the field."""
    bounds = LIMIT_BOUNDS[path.rsplit(".", 1)[-1]]
    d = validation.mapping(data, path, set(bounds), set(bounds), error=BaseError)
    return PlanarLimits(*(_number(d[k], f"{path}.{k}", 0.0, high, unit, open_low=True)
                          for k, (high, unit) in bounds.items()))


def parse_reference_offset(v: Any, path: str) -> float:
    return _number(v, path, 0.0, REFERENCE_OFFSET_MAX, "m (the reference point's distance ahead of the axle)")


@functools.lru_cache(maxsize=None)
def load_base(name: str) -> BaseDescription:
    """The shipped base description ``name`` (``fabgen/bases/<name>.yaml``), validated.

    Raises:
        BaseError: an unknown name (listing the shipped ones) or an invalid file (naming the field).
    """
    path = BASES_DIR / f"{name}.yaml"
    if not isinstance(name, str) or name not in available_bases():
        raise BaseError(f"unknown base model {name!r}; shipped bases: {', '.join(available_bases())}")
    data = validation.load_yaml_file(path, "base description", error=BaseError)
    try:
        return parse_description(data, path)
    except BaseError as e:
        raise BaseError(f"{path}: {e}") from None


def parse_description(data: Any, path: Path) -> BaseDescription:
    """A base description given as plain data (as loaded from the YAML file ``path``), validated."""
    keys = {"name", "link", "body", "mass", "wheels", "mount", "reference_offset", "max_velocity",
            "max_acceleration", "footprint_spheres"}
    d = validation.mapping(data, "base description", keys, keys, error=BaseError)
    if d["name"] != path.stem:
        raise BaseError(f"name: {d['name']!r} differs from the file name {path.stem!r}; make them equal")
    link = d["link"]
    if not isinstance(link, str) or not link.isidentifier():
        raise BaseError(f"link: expected a link name (letters, digits, _), got {link!r}")
    body = validation.mapping(d["body"], "body", {"size", "center"}, {"size", "center"}, error=BaseError)
    size = tuple(_number(x, f"body.size[{i}]", 0.0, _MAX_SIZE, "m", open_low=True)
                 for i, x in enumerate(validation.vector(body["size"], "body.size", 3, error=BaseError)))
    wheels = validation.mapping(d["wheels"], "wheels", {"radius", "separation"}, {"radius", "separation"},
                                error=BaseError)
    spheres = d["footprint_spheres"]
    if not isinstance(spheres, list):
        raise BaseError("footprint_spheres: expected a list of {radius, offset}")
    footprint = []
    for i, s in enumerate(spheres):
        s = validation.mapping(s, f"footprint_spheres[{i}]", {"radius", "offset"}, {"radius", "offset"},
                               error=BaseError)
        footprint.append((_number(s["radius"], f"footprint_spheres[{i}].radius", 0.0, _MAX_SIZE, "m", open_low=True),
                          _vec3(s["offset"], f"footprint_spheres[{i}].offset", _MAX_SIZE, "m")))
    mount_xyz, mount_rpy = parse_mount(d["mount"], "mount")
    return BaseDescription(
        name=d["name"], link=link, body_size=size,  # type: ignore[arg-type]
        body_center=_vec3(body["center"], "body.center", _MAX_SIZE, "m"),
        mass=_number(d["mass"], "mass", 0.0, _MAX_MASS, "kg", open_low=True),
        wheel_radius=_number(wheels["radius"], "wheels.radius", 0.0, _MAX_SIZE, "m", open_low=True),
        wheel_separation=_number(wheels["separation"], "wheels.separation", 0.0, _MAX_SIZE, "m", open_low=True),
        mount_xyz=mount_xyz, mount_rpy=mount_rpy,
        reference_offset=parse_reference_offset(d["reference_offset"], "reference_offset"),
        max_velocity=parse_limits(d["max_velocity"], "max_velocity"),
        max_acceleration=parse_limits(d["max_acceleration"], "max_acceleration"),
        footprint_spheres=tuple(footprint), source=path)

"""The planner spec: a YAML file that says what to build, with a validated schema.

Schema (every key but ``robot`` is optional; defaults in brackets)::

    name: panda                  # planner name, a C identifier [file stem]
    robot: panda                 # example-robot-data name, or a URDF or .xacro path (relative to the spec file)
    joints: [panda_joint1, ...]  # actuated joints in kinematic-tree order, at least one [every movable joint]
    locked: {panda_finger_joint1: 0.0}   # values of the other movable joints [0, clipped into limits]
    collision_spheres:           # spheres that stand for the robot's links
      - link: panda_link4        # a link of the robot
        radius: 0.1              # metres, > 0
        offset: [0, 0, 0]        # centre in the link frame [origin]
        obstacles: true          # takes part in obstacle avoidance [true]; false: self-collision only
                                 # (no two spheres with the same link, radius and offset)
    collision_capsules:          # capsules for long links (obstacle avoidance against every world kind)
      - link: panda_link3        # a link of the robot
        radius: 0.06             # metres, > 0
        from: [0, 0, -0.1]       # the axis's end points in the link frame
        to: [0, 0, 0.1]          # (no two capsules alike; at most MAX_CAPSULES, 100) [none]
    self_collision_pairs:        # every sphere of the first link against every sphere of the second
      - [panda_hand, panda_link2]  # two different links; a pair counts both ways, so list it once
    max_obstacles: 10            # sphere obstacle slots of the runtime input, 0 .. MAX_OBSTACLES (10000) [10];
                                 # every slot has position, radius, velocity and acceleration (layout.py)
    max_planes: 1                # half-space slots (a table top, a wall), 0 .. MAX_PLANES (100) [0]
    max_boxes: 4                 # box slots (centre, half extents, yaw; shelves), 0 .. MAX_BOXES (100) [0]
    max_capsules: 2              # slots of any other world kind (fabgen.world: capsules, ...) by its field [0]
    distance_field: true         # a distance field sampled at each collision sphere with obstacles: true (one
                                 # slot per such sphere, fabgen.world.field; not with collision_capsules) [false]
    influence: 1.0               # broad phase: a slot of a bounded kind (sphere, box, capsule) acts on a collision
                                 # sphere or capsule only where the ball holding it is within this clearance [m]
                                 # of it; farther slots are skipped before their leaves run, so a step's cost
                                 # follows the slots near the robot. Unbounded kinds (planes) always act.
                                 # 0 < influence <= MAX_INFLUENCE (100) [none: every slot acts, the paper's]
    max_acceleration: 10000      # cap of every |qddot_i| [rad/s^2 or m/s^2]; larger outputs are scaled down,
                                 # direction kept (see the header's output bound) [1e4]
    conventions: fabgen          # fabgen | reference [fabgen]: reference takes the reference implementation's
                                 # conventions where fabgen departs from them (below)
    goal:
      link: panda_hand           # end-effector link whose origin reaches the goal position
      orientation:               # optional second sub-goal: align a tool axis of the end effector
        axis: [0, 0, 1]          # tool axis in the end-effector frame
        length: 0.1              # lever length [m] of the axis point, scales the term
    leaves:                      # leaf families that are on [all true]
      joint_limits: true
      obstacles: true
      self_collision: true
    formulas:                    # custom leaf formulas (Python arithmetic syntax), per family: geometry h, energy L
      obstacles:                 # symbols: x, xdot, sgn(), and the parameter names of params.py
        geometry: "-k_geo_col / x**beta_geo_col * xdot**2"
        energy: "k_fin_col / x**beta_fin_col * (-0.5 * (sgn(xdot) - 1)) * xdot**2"
    base:                        # a planar base under the arm [none: the arm's root is fixed to the world]
      type: diff_drive           # fixed | holonomic | diff_drive; fixed is the same as no base section
      model: boxer               # a shipped base description (fabgen/bases/<model>.yaml), required
      mount: {xyz: [0.15, 0, 0.32], rpy: [0, 0, 0]}   # the arm's root link in the base frame [the model's]
      reference_offset: 0.2      # diff_drive only: the planned point's distance ahead of the axle, [0, 1] m
                                 # [the model's]
      max_velocity: {linear: 1.0, angular: 1.0}       # [m/s, rad/s], at most the model's [the model's]
      max_acceleration: {linear: 1.0, angular: 1.0}   # [m/s^2, rad/s^2], at most the model's [the model's]
      footprint_spheres: true    # the model's spheres covering the base body join collision_spheres [true]
      braking: true              # the spheres keep their braking distance (fabgen.fabric.braking) [true]
    setup:                       # the built-in scenarios' start pose and goal regions for this robot (each key
                                 # optional) [fabgen's table for the shipped robots, else derived from the
                                 # robot: fabgen.scenarios.setups]
      start: [0, -1, 0, -1.501, 0, 1.8675, 0]          # joint positions, planner order
      ring_goal: {low: [0.5, -0.2, 0.6], high: [0.7, 0.2, 0.7]}   # goal box of ring, dynamic, tracking [m]
      table_goal: {low: [0.4, -0.5], high: [0.8, 0.5]}            # goal x, y box of table [m]
      shelf: {low: [0.45, -0.2, 0.3], high: [0.55, 0.2, 0.45]}    # shelf front-edge x, y and bottom z [m]
      table_goal_z: 0.25                                         # height of table's goals, (0, 3] m

With a base, ``q = (base_x, base_y, base_yaw, joints...)`` (:mod:`fabgen.bases`, :mod:`fabgen.robot`); ``joints``
lists the arm's joints only, and collision spheres and self-collision pairs may name the base's link
(``boxer_base_link``). The base's coordinates are unbounded: no joint-limit leaf acts on them.

Every error is a :class:`SpecError` whose message starts with the field that is wrong.

``conventions: reference`` builds the planner with the reference implementation's (the ``fabrics`` package's)
conventions where fabgen's default departs from them (the README's conventions section): a moving obstacle's
leaf pulls with its full curvature term (no static share) and enters the system energy's coefficient ``alpha_le``
with the obstacle's motion (the leaf in the obstacle's relative coordinates, each leaf with its own obstacle's
motion); the goal attractor's damping switch reads ``|p_ee|`` and the damping acts on
``qdot - M_f^-1 J_ee^T gdot``; the output is not capped (``max_acceleration`` is then refused). It is for
fixed-base planners (a ``base`` section is refused).

A collision capsule is the segment between two points of its link swept by a ball of the radius: it meets every
world kind as one leaf per slot at the point of its axis nearest the slot (:mod:`fabgen.fabric.leaves.distance`),
where a row of spheres would need several leaves and still leave dents. Capsules take part in obstacle
avoidance; self-collision pairs are checked between the links' spheres.

Planes and boxes are obstacle leaves too: they use the ``obstacles`` family's formulas and parameters
(``leaves.obstacles: false`` turns every kind off). ``max_obstacles`` is bounded by :data:`MAX_OBSTACLES`, the
range ``benchmarks/bench_planner.py`` builds and times: the generated C and its work memory do not
grow with the slots, the step's cost grows linearly with the slots in use.
"""

from __future__ import annotations

import hashlib
import json
import math
import re
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Sequence

from . import validation
from .bases import (BASE_JOINTS, BASE_KINDS, BaseError, BaseSpec, PlanarLimits, available_bases, base_type, load_base,
                    parse_limits, parse_mount, parse_reference_offset)
from .robot import RobotError, resolve_urdf
from .world import KINDS, by_port

if TYPE_CHECKING:
    from .robot import Robot

LEAF_FAMILIES = ("joint_limits", "obstacles", "self_collision")
SPECS_DIR = Path(__file__).parent / "specs"
#: the most obstacle slots a planner may have (see the module docstring)
MAX_OBSTACLES = by_port("obstacles").limit
#: the most plane and box slots a planner may have (every kind's limit: fabgen.world)
MAX_PLANES = by_port("planes").limit
MAX_BOXES = by_port("boxes").limit
#: the largest influence distance [m] a spec may give (beyond it, leave the field out: every slot acts)
MAX_INFLUENCE = 100.0
#: the most collision capsules a spec may have
MAX_CAPSULES = 100
#: the world kinds whose slot count is not a field of its own of PlannerSpec (PlannerSpec.world_slots)
_OTHER_KINDS = tuple(k for k in KINDS if not k.always_compiled)
#: default cap of the planner's joint accelerations [rad/s^2 or m/s^2], far above what the fabric asks for away
#: from contact (docs/tuning.md has what it asks for on random Panda states); reached by the barriers near their
#: distance floor
DEFAULT_MAX_ACCELERATION = 1e4
#: the values of the spec's ``conventions`` field, the default first (the module docstring)
CONVENTIONS = ("fabgen", "reference")


class SpecError(ValueError):
    """An invalid planner spec; the message names the field and the fix."""


def check_max_obstacles(value: Any, path: str = "max_obstacles", limit: int = MAX_OBSTACLES) -> int:
    """``value`` as a number of slots of a world family, an integer in ``[0, limit]``."""
    n = validation.integer(value, path, error=SpecError)
    if n > limit:
        field_name = path.rsplit(".", 1)[-1]
        kind = next((k.slot for k in KINDS if k.spec_field == field_name), "obstacle")
        raise SpecError(f"{path}: must be at most {limit} {kind} slots, got {n}; larger worlds are not "
                        "built or measured by this fabgen")
    return n


@dataclass(frozen=True)
class CollisionSphere:
    link: str
    radius: float
    offset: tuple[float, float, float] = (0.0, 0.0, 0.0)
    obstacles: bool = True

    @property
    def label(self) -> str:
        return self.link if self.offset == (0.0, 0.0, 0.0) else f"{self.link}@{','.join(map(str, self.offset))}"


@dataclass(frozen=True)
class CollisionCapsule:
    """A robot capsule: the segment from ``start`` to ``end`` (points in the link frame) swept by a ball of
    ``radius``; it checks obstacles (the ``from`` and ``to`` of the spec file)."""

    link: str
    radius: float
    start: tuple[float, float, float]
    end: tuple[float, float, float]

    @property
    def label(self) -> str:
        return f"{self.link}~capsule"


@dataclass(frozen=True)
class OrientationGoal:
    axis: tuple[float, float, float]
    length: float = 0.1


@dataclass(frozen=True)
class GoalSpec:
    link: str
    orientation: OrientationGoal | None = None

    @property
    def size(self) -> int:
        """Length of the runtime goal input: position (3) plus the desired axis direction (3)."""
        return 6 if self.orientation else 3


@dataclass(frozen=True)
class SetupSpec:
    """The spec's ``setup`` section: the scenarios' start pose and goal boxes ``(low, high)``; ``None``: not
    given (:func:`fabgen.scenarios.setups.robot_setup` uses the robot's own)."""

    start: tuple[float, ...] | None = None
    ring_goal: tuple[tuple[float, ...], tuple[float, ...]] | None = None
    table_goal: tuple[tuple[float, ...], tuple[float, ...]] | None = None
    shelf: tuple[tuple[float, ...], tuple[float, ...]] | None = None
    #: the table scenario's goal height [m]
    table_goal_z: float | None = None

    def to_dict(self) -> dict[str, Any]:
        """The YAML form (what :func:`parse_setup` reads)."""
        d: dict[str, Any] = {} if self.start is None else {"start": list(self.start)}
        for key in SETUP_BOXES:
            box = getattr(self, key)
            if box is not None:
                d[key] = {"low": list(box[0]), "high": list(box[1])}
        if self.table_goal_z is not None:
            d["table_goal_z"] = self.table_goal_z
        return d


#: the goal boxes of a spec's setup section and their dimension
SETUP_BOXES = {"ring_goal": 3, "table_goal": 2, "shelf": 3}
#: the highest table goal height a setup section may give [m]
MAX_TABLE_GOAL_Z = 3.0


@dataclass(frozen=True)
class LeafFormulas:
    geometry: str | None = None
    energy: str | None = None


@dataclass
class PlannerSpec:
    """A validated planner spec (see the module docstring for the YAML schema)."""

    name: str
    robot: str
    joints: list[str] | None
    locked: dict[str, float]
    collision_spheres: list[CollisionSphere]
    self_collision_pairs: list[tuple[str, str]]
    max_obstacles: int
    goal: GoalSpec
    leaves: dict[str, bool]
    formulas: dict[str, LeafFormulas] = field(default_factory=dict)
    #: the output cap; None: no cap (``conventions: reference``, and only then)
    max_acceleration: float | None = DEFAULT_MAX_ACCELERATION
    max_planes: int = 0
    max_boxes: int = 0
    base: BaseSpec | None = None
    setup: SetupSpec | None = None
    source: Path | None = None
    #: slots of the world kinds without a field of their own, by the kind's spec field (``max_capsules``);
    #: only kinds with slots
    world_slots: dict[str, int] = field(default_factory=dict)
    collision_capsules: list[CollisionCapsule] = field(default_factory=list)
    #: one of :data:`CONVENTIONS`
    conventions: str = CONVENTIONS[0]
    #: the broad phase's influence distance [m] (module docstring); None: every slot acts
    influence: float | None = None

    def __post_init__(self) -> None:
        # also checks the copies that override the number of slots (dataclasses.replace)
        check_max_obstacles(self.max_obstacles)
        check_max_obstacles(self.max_planes, "max_planes", MAX_PLANES)
        check_max_obstacles(self.max_boxes, "max_boxes", MAX_BOXES)
        fields = {k.spec_field: k for k in _OTHER_KINDS}
        for key, n in self.world_slots.items():
            if key not in fields:
                raise SpecError(f"{key}: no world kind has this field; the other kinds' are "
                                f"{', '.join(fields) or 'none'}")
            fields[key].slots_of(n, key, sum(s.obstacles for s in self.collision_spheres), SpecError)
            if fields[key].per_sphere and n and self.collision_capsules:
                raise SpecError(f"{key}: a {fields[key].name} acts on collision spheres only, and this spec has "
                                "collision_capsules; cover those links with collision_spheres (fabgen spheres), or "
                                f"leave {key} out")
        if self.influence is not None and not 0 < self.influence <= MAX_INFLUENCE:
            raise SpecError(f"influence: must be > 0 and at most {MAX_INFLUENCE:g} m, got {self.influence:g}; leave "
                            "it out for every slot to act")
        if self.conventions not in CONVENTIONS:
            raise SpecError(f"conventions: expected one of {', '.join(CONVENTIONS)}, got {self.conventions!r}")
        if (self.max_acceleration is None) != (self.conventions == "reference"):
            raise SpecError("max_acceleration: None (no output cap) with conventions: reference, and only with it; "
                            f"got {self.max_acceleration!r} with conventions: {self.conventions}")

    def slots(self, port: str) -> int:
        """Slots of a world kind by its port (``obstacles``, ``planes``, ``capsules``, ...)."""
        kind = by_port(port)
        if kind.always_compiled:
            return getattr(self, kind.spec_field)
        return self.world_slots.get(kind.spec_field, 0)

    def slot_counts(self) -> dict[str, int]:
        """Slots by port of every world kind; all 0 when the obstacle leaves are off."""
        on = self.leaves["obstacles"]
        return {k.port: self.slots(k.port) if on else 0 for k in KINDS}

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d.pop("source")
        if self.base is None:   # a fixed base: the dict (and hash) of a spec without a base section
            d.pop("base")
        elif self.base.braking:   # the default: the dict (and hash) of a spec before the option
            d["base"].pop("braking")
        if self.setup is None:  # likewise without a setup section
            d.pop("setup")
        else:
            d["setup"] = self.setup.to_dict()
        d.update(d.pop("world_slots"))   # as in the file; none: the dict (and hash) of a spec before them
        if not self.collision_capsules:  # likewise without capsules
            d.pop("collision_capsules")
        else:                            # as in the file
            d["collision_capsules"] = [{"link": c.link, "radius": c.radius, "from": list(c.start), "to": list(c.end)}
                                       for c in self.collision_capsules]
        d["self_collision_pairs"] = [list(p) for p in self.self_collision_pairs]
        if self.conventions == CONVENTIONS[0]:   # the default: the dict (and hash) of a spec without the field
            d.pop("conventions")
        if self.influence is None:               # likewise
            d.pop("influence")
        if self.max_acceleration is None:        # no cap (conventions: reference), as in the file
            d.pop("max_acceleration")
        return d

    def hash(self) -> str:
        """SHA-256 of the canonical spec content (robot file and base description included), the cache key of
        builds."""
        d = self.to_dict()
        urdf = resolve_urdf(self.robot)   # the file only: no need to load the model again
        d["_urdf_sha"] = hashlib.sha256(urdf.read_bytes()).hexdigest()
        if self.base is not None:
            d["_base_sha"] = hashlib.sha256(self.base.description.source.read_bytes()).hexdigest()
        return hashlib.sha256(json.dumps(d, sort_keys=True).encode()).hexdigest()

    def obstacle_spheres(self) -> list[CollisionSphere]:
        return [s for s in self.collision_spheres if s.obstacles]

    def sphere_pairs(self) -> list[tuple[int, int]]:
        """Self-collision pairs as indices into :attr:`collision_spheres`."""
        out = []
        for a, b in self.self_collision_pairs:
            for i, si in enumerate(self.collision_spheres):
                for j, sj in enumerate(self.collision_spheres):
                    if si.link == a and sj.link == b:
                        out.append((i, j))
        return out


def _fail(path: str, msg: str) -> SpecError:
    return SpecError(f"{path}: {msg}")


def _number(v: Any, path: str, *, positive: bool = False) -> float:
    return validation.number(v, path, positive=positive, error=SpecError)


def _vec3(v: Any, path: str) -> tuple[float, float, float]:
    return validation.vector(v, path, 3, error=SpecError)  # type: ignore[return-value]


def _keys(d: Any, path: str, allowed: set[str], required: set[str] = frozenset()) -> dict:
    return validation.mapping(d, path, allowed, required, error=SpecError)


def _load(robot: str, joints: list[str] | None, locked: dict[str, float], base: BaseSpec | None) -> Robot:
    """The spec's robot (reduced to its actuated joints, on its base)."""
    from .robot import load_robot   # the model (Pinocchio), when a spec is loaded

    try:
        return load_robot(robot, joints, locked, base)
    except RobotError as e:
        raise SpecError(f"robot: {e}") from None


def start_problem(start: Sequence[float], robot: Robot) -> str | None:
    """What is wrong with ``setup.start`` for ``robot`` (one position per coordinate of the planner, each within
    its joint's limits), or None; the spec and the scenarios (:func:`fabgen.scenarios.setups.robot_setup`)
    refuse the same starts."""
    if len(start) != robot.dof:
        return (f"expected {robot.dof} positions (one per coordinate, planner order: {', '.join(robot.joint_names)}), "
                f"got {len(start)}")
    for name, q, low, high in zip(robot.joint_names, start, robot.q_min, robot.q_max):
        if not low - 1e-9 <= q <= high + 1e-9:
            return f"{name} = {q:g} is outside its limits [{low:g}, {high:g}]; give a position within them"
    return None


_BASE_KEYS = {"type", "model", "mount", "reference_offset", "max_velocity", "max_acceleration", "footprint_spheres",
              "braking"}


def _limits_within(limits: PlanarLimits, model: PlanarLimits, path: str, name: str, units: tuple[str, str]) -> None:
    """Refuse a base limit above the base model's own."""
    for key, unit in zip(("linear", "angular"), units):
        value, most = getattr(limits, key), getattr(model, key)
        if value > most:
            raise _fail(f"{path}.{key}", f"{value:g} {unit} is above the {name} base's {most:g} {unit}; give at most "
                        f"{most:g}, or leave {path} out for the model's")


def parse_base(raw: Any) -> BaseSpec | None:
    """The spec's ``base`` section (see the module docstring); ``None`` for a fixed base."""
    d = _keys(raw, "base", _BASE_KEYS, {"type"})
    kind = d["type"]
    if not isinstance(kind, str) or kind not in BASE_KINDS:
        raise _fail("base.type", f"expected one of {', '.join(BASE_KINDS)}, got {kind!r}")
    bt = base_type(kind)
    if not bt.mobile:
        extra = sorted(set(d) - {"type"})
        if extra:
            mobile = " or ".join(k for k in BASE_KINDS if base_type(k).mobile)
            raise _fail(f"base.{extra[0]}", f"a {kind} base has no base model, mount or limits; remove it, or set "
                        f"base.type to {mobile}")
        return None
    if "model" not in d:
        raise _fail("base.model", f"missing; name a shipped base model: {', '.join(available_bases())}")
    if not bt.reference_point and "reference_offset" in d:
        planners = ", ".join(k for k in BASE_KINDS if base_type(k).reference_point)
        raise _fail("base.reference_offset", f"only a {planners} base plans a point ahead of its axle; remove it for "
                    f"a {kind} base")
    footprint = d.get("footprint_spheres", True)
    if not isinstance(footprint, bool):
        raise _fail("base.footprint_spheres", f"expected true or false, got {footprint!r}")
    braking = d.get("braking", True)
    if not isinstance(braking, bool):
        raise _fail("base.braking", f"expected true or false, got {braking!r}")
    if not isinstance(d["model"], str):
        raise _fail("base.model", f"expected a base model name, got {d['model']!r}; shipped base models: "
                    f"{', '.join(available_bases())}")
    try:
        desc = load_base(d["model"])
    except BaseError as e:
        raise _fail("base.model", str(e)) from None
    try:
        xyz, rpy = parse_mount(d["mount"], "base.mount") if "mount" in d else (desc.mount_xyz, desc.mount_rpy)
        offset = 0.0
        if bt.reference_point:
            offset = parse_reference_offset(d.get("reference_offset", desc.reference_offset), "base.reference_offset")
        v_max = parse_limits(d["max_velocity"], "base.max_velocity") if "max_velocity" in d else desc.max_velocity
        a_max = (parse_limits(d["max_acceleration"], "base.max_acceleration") if "max_acceleration" in d
                 else desc.max_acceleration)
    except BaseError as e:
        raise SpecError(str(e)) from None
    _limits_within(v_max, desc.max_velocity, "base.max_velocity", desc.name, ("m/s", "rad/s"))
    _limits_within(a_max, desc.max_acceleration, "base.max_acceleration", desc.name, ("m/s^2", "rad/s^2"))
    return BaseSpec(kind=kind, model=desc.name, mount_xyz=xyz, mount_rpy=rpy, reference_offset=offset,
                    max_velocity=v_max, max_acceleration=a_max, footprint_spheres=footprint, braking=braking)


def parse_setup(raw: Any, dof: int | None) -> SetupSpec:
    """The ``setup`` section; ``dof`` (the actuated joints, when the spec names them) checks ``start``'s length.
    Each box's low corner must lie below its high corner."""
    d = _keys(raw, "setup", {"start", *SETUP_BOXES, "table_goal_z"})
    start = d.get("start")
    if start is not None:
        if not isinstance(start, list) or not start or (dof is not None and len(start) != dof):
            want = f"{dof} joint positions (one per actuated joint, planner order)" if dof else "joint positions"
            raise _fail("setup.start", f"expected a list of {want}, got {start!r}")
        start = validation.vector(start, "setup.start", len(start), error=SpecError)
    boxes = {}
    for key, n in SETUP_BOXES.items():
        if d.get(key) is None:
            continue
        b = _keys(d[key], f"setup.{key}", {"low", "high"}, {"low", "high"})
        low = validation.vector(b["low"], f"setup.{key}.low", n, error=SpecError)
        high = validation.vector(b["high"], f"setup.{key}.high", n, error=SpecError)
        if any(lo > hi for lo, hi in zip(low, high)):
            raise _fail(f"setup.{key}", f"low {list(low)} must not exceed high {list(high)} in any coordinate")
        boxes[key] = (low, high)
    z = d.get("table_goal_z")
    if z is not None:
        z = validation.number(z, "setup.table_goal_z", positive=True, error=SpecError)
        if not 0.0 < z <= MAX_TABLE_GOAL_Z:
            raise _fail("setup.table_goal_z", f"{z:g} m is not in (0, {MAX_TABLE_GOAL_Z:g}] m")
    return SetupSpec(start, **boxes, table_goal_z=z)


def _link(name: Any, path: str, links: list[str]) -> str:
    """``name`` as a link of the robot; an unknown one lists the valid links."""
    if not isinstance(name, str):
        raise _fail(path, f"expected a link name, got {name!r}")
    if name not in links:
        raise _fail(path, f"unknown link {name!r}; valid links: {', '.join(links)}")
    return name


def _capsules(raw: Any, links: list[str]) -> list[CollisionCapsule]:
    """The ``collision_capsules`` list."""
    if not isinstance(raw, list):
        raise _fail("collision_capsules", "expected a list of {link, radius, from, to}")
    if len(raw) > MAX_CAPSULES:
        raise _fail("collision_capsules", f"at most {MAX_CAPSULES} capsules, got {len(raw)}")
    out: list[CollisionCapsule] = []
    for i, c in enumerate(raw):
        p = f"collision_capsules[{i}]"
        c = _keys(c, p, {"link", "radius", "from", "to"}, {"link", "radius", "from", "to"})
        capsule = CollisionCapsule(_link(c["link"], f"{p}.link", links),
                                   _number(c["radius"], f"{p}.radius", positive=True),
                                   _vec3(c["from"], f"{p}.from"), _vec3(c["to"], f"{p}.to"))
        if capsule in out:
            raise _fail(p, f"duplicate of collision_capsules[{out.index(capsule)}] (same link, radius and ends); "
                        "remove one")
        out.append(capsule)
    return out


def parse_spec(data: Any, *, source: Path | None = None, default_name: str = "planner") -> PlannerSpec:
    """Validate a spec given as plain data (as loaded from YAML)."""
    top = {"name", "robot", "joints", "locked", "collision_spheres", "collision_capsules", "self_collision_pairs",
           "max_obstacles",
           "goal", "leaves", "formulas", "max_acceleration", "max_planes", "max_boxes", "base", "setup",
           "conventions", "influence", *(k.spec_field for k in _OTHER_KINDS)}
    d = _keys(data, "spec", top, {"robot", "goal"})
    name = d.get("name", default_name)
    if not isinstance(name, str) or not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", name):
        raise _fail("name", f"must be a C identifier (letters, digits, _), got {name!r}")
    robot = d["robot"]
    if not isinstance(robot, str):
        raise _fail("robot", f"expected a robot name or URDF path, got {robot!r}")
    if robot.endswith((".urdf", ".xacro")) and source is not None and not Path(robot).is_absolute():
        robot = str((source.parent / robot).resolve())
    joints = d.get("joints")
    if joints is not None and (not isinstance(joints, list) or not all(isinstance(j, str) for j in joints)):
        raise _fail("joints", "expected a list of joint names")
    if joints == []:
        raise _fail("joints", "the list is empty; name at least one joint to actuate, or leave joints out to "
                    "actuate every movable joint")
    locked = d.get("locked") or {}
    if not isinstance(locked, dict):
        raise _fail("locked", "expected a mapping joint -> value")
    locked = {str(k): _number(v, f"locked.{k}") for k, v in locked.items()}
    base = parse_base(d["base"]) if d.get("base") is not None else None
    loaded = _load(robot, joints, locked, base)
    links = loaded.link_names

    spheres = []
    seen_spheres: dict[tuple, int] = {}
    raw_spheres = d.get("collision_spheres", [])
    if not isinstance(raw_spheres, list):
        raise _fail("collision_spheres", "expected a list")
    for i, s in enumerate(raw_spheres):
        p = f"collision_spheres[{i}]"
        s = _keys(s, p, {"link", "radius", "offset", "obstacles"}, {"link", "radius"})
        _link(s["link"], f"{p}.link", links)
        obst = s.get("obstacles", True)
        if not isinstance(obst, bool):
            raise _fail(f"{p}.obstacles", f"expected true or false, got {obst!r}")
        sphere = CollisionSphere(s["link"], _number(s["radius"], f"{p}.radius", positive=True),
                                 _vec3(s.get("offset", [0, 0, 0]), f"{p}.offset"), obst)
        key = (sphere.link, sphere.radius, sphere.offset)
        if key in seen_spheres:
            raise _fail(p, f"duplicate of collision_spheres[{seen_spheres[key]}] (same link, radius and offset); "
                        "remove one")
        seen_spheres[key] = i
        spheres.append(sphere)
    if base is not None and base.footprint_spheres:
        desc = base.description
        for radius, offset in desc.footprint_spheres:
            key = (desc.link, radius, offset)
            if key in seen_spheres:
                raise _fail(f"collision_spheres[{seen_spheres[key]}]", f"duplicate of a footprint sphere of the "
                            f"{desc.name} base (base.footprint_spheres adds them); remove it, or set "
                            "base.footprint_spheres: false")
            spheres.append(CollisionSphere(desc.link, radius, offset))

    capsules = _capsules(d.get("collision_capsules", []), links)

    pairs = []
    seen_pairs: dict[frozenset, int] = {}
    raw_pairs = d.get("self_collision_pairs", [])
    if not isinstance(raw_pairs, list):
        raise _fail("self_collision_pairs", "expected a list of [link_a, link_b]")
    sphere_links = {s.link for s in spheres}
    for i, pr in enumerate(raw_pairs):
        p = f"self_collision_pairs[{i}]"
        if not (isinstance(pr, list) and len(pr) == 2 and all(isinstance(x, str) for x in pr)):
            raise _fail(p, f"expected [link_a, link_b], got {pr!r}")
        if pr[0] == pr[1]:
            raise _fail(p, f"[{pr[0]}, {pr[1]}]: a link cannot collide with itself; pair two different links")
        for x in pr:
            _link(x, p, links)
            if x not in sphere_links:
                raise _fail(p, f"link {x!r} has no collision sphere; add one to collision_spheres "
                            "(obstacles: false for a self-collision-only sphere)")
        key = frozenset(pr)
        if key in seen_pairs:
            j = seen_pairs[key]
            how = "a duplicate" if tuple(pr) == pairs[j] else "the reverse"
            raise _fail(p, f"[{pr[0]}, {pr[1]}] is {how} of self_collision_pairs[{j}]; a pair counts both ways, "
                        "list it once")
        seen_pairs[key] = i
        pairs.append((pr[0], pr[1]))

    max_obst = check_max_obstacles(d.get("max_obstacles", 10))
    max_planes = check_max_obstacles(d.get("max_planes", 0), "max_planes", MAX_PLANES)
    max_boxes = check_max_obstacles(d.get("max_boxes", 0), "max_boxes", MAX_BOXES)
    world_slots = {k.spec_field: k.slots_of(d[k.spec_field], k.spec_field, sum(s.obstacles for s in spheres),
                                            SpecError)
                   for k in _OTHER_KINDS if d.get(k.spec_field) is not None}
    world_slots = {key: n for key, n in world_slots.items() if n}

    g = _keys(d["goal"], "goal", {"link", "orientation"}, {"link"})
    _link(g["link"], "goal.link", links)
    orient = None
    if g.get("orientation") is not None:
        o = _keys(g["orientation"], "goal.orientation", {"axis", "length"}, {"axis"})
        axis = _vec3(o["axis"], "goal.orientation.axis")
        n = sum(a * a for a in axis) ** 0.5
        if n < 1e-9:
            raise _fail("goal.orientation.axis", "must be a non-zero vector")
        orient = OrientationGoal(tuple(a / n for a in axis), _number(o.get("length", 0.1),
                                                                     "goal.orientation.length", positive=True))

    leaves = {f: True for f in LEAF_FAMILIES}
    raw_leaves = _keys(d.get("leaves", {}) or {}, "leaves", set(LEAF_FAMILIES))
    for k, v in raw_leaves.items():
        if not isinstance(v, bool):
            raise _fail(f"leaves.{k}", f"expected true or false, got {v!r}")
        leaves[k] = v
    if leaves["obstacles"] and max_obst + max_planes + max_boxes + sum(world_slots.values()) > 0 and \
            not any(s.obstacles for s in spheres) and not capsules:
        raise _fail("collision_spheres", "obstacle avoidance is on but no sphere has obstacles: true and there "
                    "is no collision capsule")

    formulas = {}
    raw_f = _keys(d.get("formulas", {}) or {}, "formulas", set(LEAF_FAMILIES))
    for fam, fd in raw_f.items():
        fd = _keys(fd, f"formulas.{fam}", {"geometry", "energy"})
        for k, v in fd.items():
            if not isinstance(v, str):
                raise _fail(f"formulas.{fam}.{k}", f"expected a formula string, got {v!r}")
        formulas[fam] = LeafFormulas(fd.get("geometry"), fd.get("energy"))

    conventions = d.get("conventions", CONVENTIONS[0])   # its value is checked by PlannerSpec
    if conventions == "reference" and "max_acceleration" in d:
        raise _fail("max_acceleration", "conventions: reference has no output cap (as the reference "
                    "implementation); remove max_acceleration, or use conventions: fabgen")
    max_acc = None if conventions == "reference" else _number(d.get("max_acceleration", DEFAULT_MAX_ACCELERATION),
                                                              "max_acceleration", positive=True)
    if conventions == "reference" and base is not None:
        raise _fail("conventions", "reference is for fixed-base planners; remove the base section, or use "
                    "conventions: fabgen")

    influence = None if d.get("influence") is None else _number(d["influence"], "influence")

    spec = PlannerSpec(name=name, robot=robot, joints=joints, locked=locked, collision_spheres=spheres,
                       self_collision_pairs=pairs, max_obstacles=max_obst, goal=GoalSpec(g["link"], orient),
                       leaves=leaves, formulas=formulas, max_acceleration=max_acc, max_planes=max_planes,
                       max_boxes=max_boxes, base=base, source=source, world_slots=world_slots,
                       collision_capsules=capsules, conventions=conventions, influence=influence,
                       setup=None if d.get("setup") is None else parse_setup(
                           d["setup"], None if joints is None else len(joints) + (3 if base is not None else 0)))
    if spec.setup is not None and spec.setup.start is not None:
        problem = start_problem(spec.setup.start, loaded)
        if problem is not None:
            raise _fail("setup.start", problem)
    return spec


def velocity_bounds(spec: PlannerSpec, robot: Robot) -> list[tuple[str, float | None, str | None]]:
    """``(name, limit, source)`` of each entry of the planner's velocity (``qdot``; ``u`` of a differential
    drive), in order: a differential drive's ``v`` and ``omega`` bounded by ``base.max_velocity.linear`` and
    ``.angular``, a holonomic base's ``base_x``, ``base_y`` (world velocities) by ``.linear`` and ``base_yaw`` by
    ``.angular``; an arm joint by the velocity limit of the robot model (the URDF's ``<limit velocity=...>``, as
    Pinocchio reads it into ``velocityLimit``), ``None`` where the model has none (0, negative or infinite). The
    bounds ``<name>_velocity_command`` clips to and the planner's output keeps (:mod:`fabgen.fabric.velocity_limits`).
    """
    arm = list(robot.joint_names)
    entries: list[tuple[str, float | None, str | None]] = []
    if spec.base is not None:
        entries += [(n, float(v), s) for n, v, s in spec.base.type.velocity_bounds(spec.base, arm)]
        arm = arm[len(BASE_JOINTS):]
    model = robot.model
    for joint in arm:
        limit = float(model.velocityLimit[model.joints[model.getJointId(joint)].idx_v])
        ok = math.isfinite(limit) and limit > 0
        entries.append((joint, limit if ok else None, "urdf" if ok else None))
    return entries


def load_robot_for(spec: PlannerSpec) -> Robot:
    """The robot of a spec, reduced to its actuated joints, on the spec's base."""
    from .robot import load_robot

    try:
        return load_robot(spec.robot, spec.joints, spec.locked, spec.base)
    except RobotError as e:
        raise SpecError(f"robot: {e}") from None


def load_spec(path_or_name: str | Path) -> PlannerSpec:
    """Load and validate a spec from a YAML file, or a shipped spec by name (``panda``, ``ur5``, ``xarm7``,
    ``iiwa7``, ``boxer_panda``)."""
    p = Path(path_or_name)
    if not p.is_file():
        shipped = SPECS_DIR / f"{path_or_name}.yaml"
        if shipped.is_file() and not str(path_or_name).endswith((".yaml", ".yml")):
            p = shipped
        else:
            names = ", ".join(sorted(f.stem for f in SPECS_DIR.glob("*.yaml")))
            where = "is a folder" if p.is_dir() else "does not exist"
            raise SpecError(f"spec file {str(path_or_name)!r} {where}; give a YAML path or a shipped spec: "
                            f"{names}")
    data = validation.load_yaml_file(p, "spec file", error=SpecError)
    if data is None:
        raise SpecError(f"{p}: the file is empty; a spec needs at least robot and goal")
    try:
        return parse_spec(data, source=p.resolve(), default_name=re.sub(r"\W", "_", p.stem))
    except SpecError as e:
        raise SpecError(f"{p}: {e}") from None

"""The contract of a world kind: everything about one kind of obstacle the planner sees, in one object.

A world kind (a sphere, a half-space, a box, a capsule) enters the planner as fixed-size slots of one input
port, flat and slot-major, ``stride`` doubles per slot. Its module (one per kind, beside this one) owns:

* the layout: port name, count argument, slot word, stride, the row of an unused slot, the slot's fields and
  their documentation (what the manifest, the header and the wrapper print);
* the spec: the field giving its slot count and the most slots a spec may ask for;
* the math: its leaf map in CasADi (:meth:`WorldKind.leaf_map`: the distance ``x`` of a collision sphere in
  units of the leaf's length scale, its gradient, its curvature term, and the motion of the frame it lives in),
  where a robot capsule's axis is nearest to a slot (:meth:`WorldKind.segment_parameter`), a smooth signed
  distance for the goal-pose search (:meth:`WorldKind.smooth_distance`), and the exact signed distance in numpy
  (:meth:`WorldKind.distance`, :meth:`WorldKind.segment_distance`, for metrics and feasibility);
* the simulator: its MuJoCo geom (:meth:`WorldKind.add_geom`);
* the scenario file: the schema of one entry (:meth:`WorldKind.parse_entry`, :meth:`WorldKind.entry`);
* ROS markers (``fabgen ros``): the ``visualization_msgs/Marker`` shape a slot is read from, covering the marker's
  shape (:meth:`WorldKind.from_marker`), and the marker of a slot (:meth:`WorldKind.marker`, read back as the same
  slot).

Kinds with ``always_compiled`` (spheres, planes, boxes) are part of every planner's layout, compiled out with
zero slots, so that the C API of a planner stays what it was before a kind was added; any other kind is part of
a layout only where its spec asks for slots.

Signed distances here are of a *point* ``p`` to the obstacle's surface (negative inside); a collision sphere of
radius ``r`` at ``p`` clears the obstacle by ``distance(p) - r``.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import Any, NamedTuple

import numpy as np

from .. import validation


class LeafMap(NamedTuple):
    """One collision sphere against one slot, the terms a point leaf pulls (:mod:`fabgen.fabric.leaves`).

    Attributes:
        active: 1 where the slot is in use.
        x_raw: the leaf's task variable (zero at contact, negative inside).
        x: the variable the leaf is evaluated at (``x_raw`` floored at the leaf family's floor).
        g: (3,) ``dx/dp`` at the collision sphere's centre.
        xdot: ``g . (pdot - v_frame)``: the rate of ``x`` (the frame's velocity is the slot's motion).
        curvature: ``v^T (d^2 x / dp^2) v`` with ``v`` the relative velocity (0 for an affine map).
        a_ref: (3,) acceleration of the frame the map lives in, or None for geometry at rest by construction.
        curvature_share: the factor a moving kind's leaf takes its curvature term with by fabgen's convention
            (the static share of :mod:`fabgen.world.sphere`, 1 at rest), or None for geometry at rest by
            construction; the reference's conventions take the curvature in full.
    """

    active: Any
    x_raw: Any
    x: Any
    g: Any
    xdot: Any
    curvature: Any
    a_ref: Any = None
    curvature_share: Any = None


class WorldKind(ABC):
    """One world kind (module docstring). Subclasses set the class attributes and implement the methods."""

    #: position in the layout (the order of the input ports and of the counts)
    order: int
    #: the kind in one word: the leaf function's suffix (``obstacles_<name>_leaf``) and docs
    name: str
    #: the input port (``<name>_world`` field, manifest key) and the scenario file's key
    port: str
    #: the count argument (``<name>_world`` field, counts of compute_packed and compute_batch)
    count: str
    #: one slot in words: the C macro ``<NAME>_<SLOT>_STRIDE`` and the scene's labels (``box 2``)
    slot: str
    #: the spec field holding the number of slots, and the most slots a spec may ask for
    spec_field: str
    limit: int
    #: doubles per slot, their names, the values of an unused slot
    stride: int
    fields: tuple[str, ...]
    unused: tuple[float, ...]
    #: rows of this width are taken as the slot at rest (motion zero-padded); None: only full rows
    static_stride: int | None = None
    #: part of every layout (with zero slots: compiled out); else only where the spec asks for slots
    always_compiled: bool = False
    #: one slot per collision sphere that checks obstacles (slot i acts on sphere i only, a sample of the world
    #: at that sphere: :mod:`.field`), not obstacles that act on every sphere; such a kind has no geometry of its
    #: own (no scene geom, outline, distance, scenario entry or marker: it is not in :data:`SCENE_KINDS`) and acts
    #: on no collision capsule
    per_sphere: bool = False
    #: the C++ struct of one slot (cpp_runtime's fabgen/world.hpp, generated from the kinds) and its doc line
    cpp_type: str
    cpp_doc: str
    #: the name of the slot's symbol in the leaf Function (CasADi input name)
    symbol: str = "slot"
    #: the port's documentation (manifest, header, wrapper)
    doc: str
    #: a surface a link may rest on (a table top): a goal pose need not keep a margin from it
    support: bool = False
    #: RGBA of the kind's geoms in the simulator
    rgba: tuple[float, float, float, float] = (0.6, 0.6, 0.6, 1.0)
    #: C statements of the generated fuzzer (``templates/fuzz_planner.c.j2``): write a slot in use inside the
    #: documented ranges into ``double *slot`` (about 10 % of them disabled), and disable a slot whose values are
    #: otherwise anything finite; they may use ``int i``, ``uniform(lo, hi)``, ``chance(p)``, ``below(n)``,
    #: ``any_finite()`` and the disabling sizes ``k_disabled_size[below(N_DISABLED)]`` (zeros, negatives)
    c_random_slot: str
    c_disabled_slot: str
    #: the fuzzer's penetration case: C statements writing a slot in contact with the robot into ``slot`` (zeroed
    #: before), which may use ``at_q`` (the goal link's origin), ``base`` (the base's x, y), ``GOAL_LINK_SPHERE``
    #: (1 when a collision sphere sits at the goal link's origin), the helpers above, and set ``must = 1`` where the
    #: contact is certain for any robot; ``contact_case`` says what it is
    c_contact_slot: str
    contact_case: str

    # ---- layout -----------------------------------------------------------------------------------------
    def slots_of(self, value: Any, path: str, obstacle_spheres: int, error: type[Exception]) -> int:
        """The slots the spec's ``spec_field`` value asks for (``path`` names it; ``obstacle_spheres``: the spec's
        collision spheres that check obstacles): an integer in ``[0, limit]``; ``error`` names the field."""
        n = validation.integer(value, path, error=error)
        if n > self.limit:
            raise error(f"{path}: must be at most {self.limit} {self.slot} slots, got {n}; larger worlds are not "
                        "built or measured by this fabgen")
        return n

    def rows(self, x: Any) -> np.ndarray:
        """``x`` as ``(k, stride)`` rows: ``(k, stride)``, ``(k, static_stride)`` (padded with zero motion) or
        a flat array of ``stride * k`` values (not for a kind with a static width: ambiguous). ValueError names
        the port and the shapes it accepts."""
        a = np.asarray(x, dtype=float)
        if a.ndim == 1 and a.size == 0:
            return np.zeros((0, self.stride))
        widths = (self.stride,) if self.static_stride is None else (self.stride, self.static_stride)
        if a.ndim == 1 and self.static_stride is None and a.size % self.stride == 0:
            a = a.reshape(-1, self.stride)
        elif a.ndim == 1:
            a = a.reshape(1, -1)
        if a.ndim != 2 or a.shape[1] not in widths:
            rest = f" (or {self.static_stride} for {self.port} at rest)" if self.static_stride else ""
            raise ValueError(f"{self.port} has shape {a.shape}; expected (k, {self.stride}) rows{rest}")
        if a.shape[1] != self.stride:
            a = np.hstack([a, np.zeros((a.shape[0], self.stride - a.shape[1]))])
        return a

    def in_use(self, rows: np.ndarray) -> np.ndarray:
        """(k,) booleans: the rows (any form :meth:`rows` takes, rows at rest included) that are not disabled
        slots."""
        return np.asarray(self.active_mask(self.rows(rows)), dtype=bool)

    @abstractmethod
    def active_mask(self, rows: np.ndarray) -> np.ndarray:
        """(k,) booleans of ``(k, stride)`` rows: where the planner's slot is in use."""

    # ---- math -------------------------------------------------------------------------------------------
    @abstractmethod
    def leaf_map(self, p, pdot, slot, r, x_floor: float) -> LeafMap:
        """CasADi: the map of a collision sphere of radius ``r`` at ``p`` (velocity ``pdot``) against the slot
        ``slot`` (``stride`` symbols), evaluated at ``x_floor`` near and inside contact."""

    @abstractmethod
    def segment_parameter(self, a, b, slot):
        """CasADi: ``t in [0, 1]`` of the point ``a + t (b - a)`` of the segment ``a b`` (a robot capsule's axis)
        nearest to the slot's surface, exact for a segment clear of the obstacle (helpers in :mod:`.segment`);
        a robot capsule's leaf is the point map :meth:`leaf_map` at that point."""

    def segment_distance(self, a: np.ndarray, b: np.ndarray, row) -> np.ndarray:
        """numpy: the signed distance of the segments ``a b`` (``(..., 3)`` each) from the surface of the slot
        ``row``: :meth:`distance` at the point :meth:`segment_parameter` names (evaluated with CasADi)."""
        a, b = np.broadcast_arrays(np.asarray(a, dtype=float), np.asarray(b, dtype=float))
        row = self.rows(row)[0]
        fn = _segment_functions.get(self.port)
        if fn is None:
            import casadi as ca

            sa, sb, slot = ca.SX.sym("a", 3), ca.SX.sym("b", 3), ca.SX.sym("slot", self.stride)
            fn = _segment_functions[self.port] = ca.Function(f"{self.name}_segment_parameter", [sa, sb, slot],
                                                             [self.segment_parameter(sa, sb, slot)])
        flat_a, flat_b = a.reshape(-1, 3), b.reshape(-1, 3)
        if flat_a.shape[0] == 0:
            return np.zeros(a.shape[:-1])
        t = np.asarray(fn.map(flat_a.shape[0])(flat_a.T, flat_b.T, row)).reshape(-1)
        return self.distance(flat_a + t[:, None] * (flat_b - flat_a), row).reshape(a.shape[:-1])

    @abstractmethod
    def smooth_distance(self, p, row):
        """CasADi: a smooth signed distance of ``p`` from the slot ``row`` (at rest), within 1e-6 m of
        :meth:`distance`, with derivatives everywhere (IPOPT's constraints)."""

    @abstractmethod
    def distance(self, p: np.ndarray, row) -> np.ndarray:
        """numpy: the signed distance of points ``p`` (..., 3) from the surface of the slot ``row`` (at its
        current position); ValueError for a disabled slot."""

    # ---- broad phase ------------------------------------------------------------------------------------
    #: C statements writing a ball that holds a slot's obstacle (where it is now) from ``const double *slot``:
    #: its ``centre[3]`` and ``reach`` [m], the same ball as :meth:`bound`; None for an unbounded kind (a
    #: half-space), whose slots the broad phase never skips (the generated C's ``sum_obstacle_leaves``)
    c_bound: str | None = None

    def bound(self, slot) -> tuple[Any, Any] | None:
        """CasADi (or numpy): ``(centre (3,), reach)`` of the ball of :attr:`c_bound`, or None for an unbounded
        kind. A collision sphere of radius ``r`` at ``p`` clears the slot by at least ``|p - centre| - reach - r``:
        the broad phase skips the slot where that bound exceeds the spec's ``influence``."""
        return None

    # ---- simulator --------------------------------------------------------------------------------------
    @abstractmethod
    def add_geom(self, parent, name: str, row, *, at_origin: bool = False, **attrs):
        """Add the MuJoCo geom of ``row`` (its position at the start) to ``parent`` (an MjSpec body) with the
        collision attributes ``attrs``; ``at_origin``: the body carries the slot's position (a mocap body)."""

    @abstractmethod
    def outline(self, row, i: int, j: int, through: np.ndarray) -> list[np.ndarray]:
        """The slot drawn in the view of the coordinates ``i`` and ``j`` (a plot's side or top view): polylines
        ``(n, 2)``, its projected outline; ``through`` is a point of the view plane (a plane's trace passes
        there)."""

    def position(self, row) -> np.ndarray:
        """The slot's reference point (a moving slot's mocap body sits there)."""
        return np.asarray(row[:3], dtype=float)

    # ---- scenario file ----------------------------------------------------------------------------------
    @abstractmethod
    def parse_entry(self, entry: Any, path: str, error: type[Exception]) -> tuple[float, ...]:
        """One entry of the scenario file's list (``path``: ``<port>[i]``) as the slot row at rest; ``error``
        names the field and the fix."""

    @abstractmethod
    def entry(self, row) -> dict[str, Any]:
        """The scenario file's entry of ``row`` (:meth:`parse_entry`'s inverse)."""

    # ---- ROS markers --------------------------------------------------------------------------------------
    #: the ``visualization_msgs/Marker`` type a slot is read from (:data:`MARKER_CUBE`, ...); None: none
    marker_type: int | None = None
    #: read from a marker of ``marker_type`` only where the marker's ``ns`` is the kind's name (a plane's marker
    #: is a CUBE, as a box's is)
    marker_by_namespace: bool = False

    def from_marker(self, position: np.ndarray, rotation: np.ndarray, scale: np.ndarray) -> tuple[float, ...]:
        """The slot at rest that covers a marker's shape: its pose's ``position`` (3,) and ``rotation`` (3, 3)
        and its ``scale`` (3,), the shape's extents [m] (a SPHERE's diameters, a CUBE's sides, a CYLINDER's
        diameters and height). ValueError says what does not fit."""
        raise ValueError(f"{self.name} slots have no marker")

    def marker(self, row) -> tuple[int, np.ndarray, np.ndarray, np.ndarray]:
        """The marker of the slot ``row`` at rest, ``(type, position, rotation (3, 3), scale)``, which
        :meth:`from_marker` reads back as the same slot."""
        raise ValueError(f"{self.name} slots have no marker")

    def __repr__(self) -> str:
        return f"<world kind {self.name}: {self.port}, {self.stride} per slot>"


#: ``visualization_msgs/Marker`` shape types (the message's constants)
MARKER_CUBE, MARKER_SPHERE, MARKER_CYLINDER = 1, 2, 3


def finite_scale(scale: np.ndarray) -> np.ndarray:
    """A marker's scale as (3,) finite numbers > 0, else ValueError."""
    s = np.asarray(scale, dtype=float).reshape(3)
    if not np.all(np.isfinite(s)) or np.any(s <= 0):
        raise ValueError(f"scale {s.tolist()}: every entry must be a finite number > 0")
    return s


def rotation_about_z(yaw: float) -> np.ndarray:
    """The rotation (3, 3) by ``yaw`` about the z axis."""
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def rotation_to(axis: np.ndarray) -> np.ndarray:
    """A rotation (3, 3) whose z column is the unit vector along ``axis`` (non-zero)."""
    z = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    x = np.cross([0.0, 1.0, 0.0] if abs(z[0]) > 0.9 else [1.0, 0.0, 0.0], z)
    x /= np.linalg.norm(x)
    return np.c_[x, np.cross(z, x), z]


#: the CasADi Function of each kind's segment parameter, by port (built on first use)
_segment_functions: dict[str, Any] = {}


# ---- helpers of the kinds' schemas -------------------------------------------------------------------------
def fields_of(entry: Any, path: str, allowed: set[str], required: set[str], error: type[Exception]) -> dict:
    return validation.mapping(entry, path, allowed, required, error=error)


def vec(v: Any, path: str, error: type[Exception], n: int = 3) -> tuple[float, ...]:
    return validation.vector(v, path, n, error=error)


def num(v: Any, path: str, error: type[Exception], positive: bool = False) -> float:
    return validation.number(v, path, positive=positive, error=error)


def circle(centre: np.ndarray, radius: float, n: int = 48) -> np.ndarray:
    """``(n + 1, 2)``: a closed polyline of the circle."""
    t = np.linspace(0.0, 2.0 * np.pi, n + 1)
    return np.asarray(centre, dtype=float) + radius * np.c_[np.cos(t), np.sin(t)]


def yaw_matrix(yaw: float) -> np.ndarray:
    """Rotation about z by ``yaw``: a slot's axes in the base frame (columns)."""
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])

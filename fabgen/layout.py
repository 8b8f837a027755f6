"""The runtime input/output layout of a planner, defined once.

The symbolic tree, the generated C, the manifest, the ctypes wrapper and the simulator all take their argument
order, sizes and documentation from :func:`planner_layout`. The world enters as fixed-size slot arrays, one input
port per world kind (:mod:`fabgen.world`: spheres, planes, boxes, capsules, ...), each flat and slot-major with
the kind's stride; the slot counts come from the spec (``max_obstacles``, ``max_planes``, ``max_boxes``,
``max_capsules``, ...; zero compiles a kind out). The kinds marked ``always_compiled`` (spheres, planes, boxes)
are ports of every layout, the others only of layouts that have slots for them; the ports follow the kinds'
order, before ``params``.

The goal moves with ``goal_velocity`` and ``goal_acceleration`` (of the goal position, 3 values each; zero: a
goal at rest, exactly the static attractor).

:class:`WorldInputs` carries one step's world as rows (``(k, stride)`` arrays per kind) between the simulator,
the policies and the runtime; :func:`pack_slots` writes rows into the fixed slots of the flat layout.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np

from .bases import base_type
from .params import ARM_TABLE, ParameterTable
from .world import KINDS, WorldKind, by_port, compiled_kinds
from .world.box import KIND as _BOX
from .world.plane import KIND as _PLANE
from .world.sphere import KIND as _SPHERE

# the three original kinds' strides and unused slots by their historical names (callers of the layout use them)
OBSTACLE_STRIDE = _SPHERE.stride
OBSTACLE_STATIC_STRIDE = _SPHERE.static_stride
PLANE_STRIDE = _PLANE.stride
BOX_STRIDE = _BOX.stride
UNUSED_OBSTACLE, UNUSED_PLANE, UNUSED_BOX = _SPHERE.unused, _PLANE.unused, _BOX.unused
#: length of goal_velocity and goal_acceleration (of the goal position)
GOAL_MOTION_SIZE = 3

@dataclass(frozen=True)
class Port:
    name: str
    size: int
    doc: str


@dataclass(frozen=True)
class Layout:
    dof: int
    max_obstacles: int
    goal_size: int
    inputs: tuple[Port, ...]
    outputs: tuple[Port, ...]
    max_planes: int = 0
    max_boxes: int = 0
    #: the planner's parameter table (:func:`fabgen.params.parameter_table`)
    table: ParameterTable = ARM_TABLE
    #: the spec's base type's name (:func:`fabgen.bases.base_type`)
    base: str = "fixed"
    #: slots of the world kinds that are not always compiled, by port (only those with slots)
    extra_slots: tuple[tuple[str, int], ...] = ()

    @property
    def n_params(self) -> int:
        return self.table.n

    @property
    def n_velocity(self) -> int:
        """Entries of the velocity input ``qdot`` and of the output ``qddot``: ``dof``, or ``dof - 1`` for a
        differential drive, whose velocities are the actuated ``u = (v, omega, qdot_arm)``."""
        return self.input("qdot").size

    def input(self, name: str) -> Port:
        return next(p for p in self.inputs if p.name == name)

    def output(self, name: str) -> Port:
        return next(p for p in self.outputs if p.name == name)

    @property
    def kinds(self) -> tuple[WorldKind, ...]:
        """The world kinds that are input ports of this layout, in order."""
        return compiled_kinds(self.slot_counts())

    def slot_counts(self) -> dict[str, int]:
        """Compiled slots by port, for every world kind (0 for a kind that is not compiled)."""
        counts = {k.port: 0 for k in KINDS}
        counts.update(obstacles=self.max_obstacles, planes=self.max_planes, boxes=self.max_boxes)
        counts.update(dict(self.extra_slots))
        return counts

    def slots(self, family: str) -> int:
        """Compiled slots of a world kind's port (``obstacles``, ``planes``, ``boxes``, ...; 0 when not compiled)."""
        by_port(family)
        return self.slot_counts()[family]

    def to_dict(self) -> dict:
        def ports(ps):
            out, off = [], 0
            for p in ps:
                out.append({"name": p.name, "size": p.size, "offset": off, "doc": p.doc})
                off += p.size
            return out
        d: dict[str, Any] = {"dof": self.dof, "goal_size": self.goal_size}
        for k in self.kinds:
            d[k.spec_field] = self.slots(k.port)
            d[f"{k.slot}_stride"] = k.stride
        d.update({"goal_motion_size": GOAL_MOTION_SIZE, "n_params": self.n_params,
                  "param_names": list(self.table.names), "base": self.base, "n_velocity": self.n_velocity,
                  "inputs": ports(self.inputs), "outputs": ports(self.outputs)})
        return d


def planner_layout(dof: int, max_obstacles: int, goal_size: int, max_planes: int = 0,
                   max_boxes: int = 0, *, table: ParameterTable = ARM_TABLE, base: str = "fixed",
                   slots: Mapping[str, int] | None = None, capsules: bool = False) -> Layout:
    """Inputs and outputs of the planner function, in argument order.

    ``slots`` gives the slots of the other world kinds by port (``{"capsules": 2}``); a kind that is not
    ``always_compiled`` is an input port only with at least one slot. ``base`` names the spec's base type
    (:mod:`fabgen.bases`): for a type with a velocity map (a differential drive) the velocity input ``qdot`` and
    the output ``qddot`` hold the actuated velocities ``u`` (``u = (v, omega, qdot_arm)``) and their rates;
    otherwise the joint velocities and accelerations (``dof``). The type words the ports' documentation, and
    ``capsules`` (the spec has collision capsules) the diagnostics'.
    """
    bt = base_type(base)
    extra = dict(slots or {})
    for port, n in extra.items():
        if by_port(port).always_compiled:
            raise ValueError(f"slots: {port} has its own argument of planner_layout")
        if int(n) < 0:
            raise ValueError(f"slots: {port} must be >= 0, got {n}")
    counts = {"obstacles": max_obstacles, "planes": max_planes, "boxes": max_boxes, **extra}
    n_u = bt.n_velocity(dof)
    goal_doc = ("goal position x, y, z [m] in the robot base frame" if goal_size == 3 else
                "goal position x, y, z [m] in the robot base frame, then the desired direction of the tool "
                "axis (any non-zero length; the planner normalizes it)")
    kinds = compiled_kinds(counts)
    inputs = (
        Port("q", dof, bt.q_doc),
        Port("qdot", n_u, bt.velocity_doc),
        Port("goal", goal_size, goal_doc),
        Port("goal_velocity", GOAL_MOTION_SIZE, "velocity of the goal position [m/s] (0: a goal at rest)"),
        Port("goal_acceleration", GOAL_MOTION_SIZE, "acceleration of the goal position [m/s^2]"),
        *(Port(k.port, k.stride * counts.get(k.port, 0), k.doc) for k in kinds),
        Port("params", table.n, "runtime parameter vector, order of the parameter table"),
    )
    words = ", ".join(f"{'an' if k.slot[0] in 'aeiou' else 'a'} {k.slot}" for k in kinds)
    leaves = ", ".join(k.name for k in kinds)
    at_capsules = "; a collision capsule's: the map at the point of its axis nearest the slot" if capsules else ""
    outputs = (
        Port("qddot", n_u, bt.acceleration_doc),
        Port("contact", 1, f"1 if a collision sphere or capsule penetrates {words}, or two spheres of a "
                           "self-collision pair overlap, else 0" if capsules else
                           f"1 if a collision sphere penetrates {words} or another sphere, else 0"),
        Port("min_distance", 1, "smallest leaf distance x over obstacle, plane, box and self-collision leaves "
                                "(spheres: x = |p - o| / (r_o + r_i) - 1, planes and boxes: x = d / r_i - 1 with "
                                "d the distance of the sphere centre; 1e6 with none)"
             if leaves == "sphere, plane, box" and not capsules else
             f"smallest leaf distance x over the {leaves} and self-collision leaves (spheres: "
             "x = |p - o| / (r_o + r_i) - 1, planes and boxes: x = d / r_i - 1 with d the distance of the sphere "
             f"centre, each kind's in its module of fabgen/world{at_capsules}; 1e6 with none)"),
        Port("alpha_ex", 1, "speed-control energization coefficient (reference sign convention)"),
        Port("alpha_le", 1, "energization coefficient of the system Lagrangian"),
        Port("beta", 1, "damping coefficient"),
    )
    return Layout(dof, max_obstacles, goal_size, inputs, outputs, max_planes, max_boxes, table, base,
                  tuple((k.port, int(counts[k.port])) for k in kinds if not k.always_compiled))


class WorldInputs:
    """One step's world as the planner sees it: the goal motion and rows of each world kind.

    ``WorldInputs(goal_velocity, goal_acceleration, obstacles=..., planes=..., boxes=..., capsules=...)``: a
    keyword per kind's port (:data:`fabgen.world.KINDS`), ``(k, stride)`` rows (a kind with a static width also
    takes rows at rest, ``(k, 4)`` spheres, ``(k, 7)`` capsules); an absent kind has no rows. Each port is an
    attribute (``world.boxes``), checked again when the world is packed.

    Attributes:
        goal_velocity, goal_acceleration: (3,) of the goal position.
        points: (n, 3) points a sensor sees of the world [m] (a depth camera's cloud, :mod:`fabgen.sim.camera`),
            or None: what a planner with a distance field builds its field from (:mod:`fabgen.sim.perception`);
            ``points_time`` the time [s] they were captured (None: unknown).
    """

    def __init__(self, goal_velocity: Any = None, goal_acceleration: Any = None, *, points: Any = None,
                 **rows: Any) -> None:
        unknown = sorted(set(rows) - {k.port for k in KINDS})
        if unknown:
            raise TypeError(f"WorldInputs got {', '.join(unknown)}; the world kinds are "
                            f"{', '.join(k.port for k in KINDS)}")
        self.goal_velocity = np.zeros(GOAL_MOTION_SIZE) if goal_velocity is None else goal_velocity
        self.goal_acceleration = np.zeros(GOAL_MOTION_SIZE) if goal_acceleration is None else goal_acceleration
        self._rows: dict[str, np.ndarray] = {}
        for k in KINDS:
            self._rows[k.port] = rows.get(k.port, ())
        self.points = points
        self.points_time: float | None = None
        self._check()

    def seeing(self, points: np.ndarray | None, time: float | None = None) -> "WorldInputs":
        """This world (its rows and goal motion shared, not copied) with the sensor's ``points``, captured at
        ``time`` [s]."""
        out = copy.copy(self)
        out.points, out.points_time = points, time
        return out

    def _check(self) -> None:
        self.goal_velocity = np.asarray(self.goal_velocity, dtype=float).reshape(GOAL_MOTION_SIZE)
        self.goal_acceleration = np.asarray(self.goal_acceleration, dtype=float).reshape(GOAL_MOTION_SIZE)
        for k in KINDS:
            self._rows[k.port] = k.rows(self._rows[k.port])

    def packed(self, layout: Layout) -> dict[str, np.ndarray]:
        """The flat world inputs of ``layout`` by port name (unused slots disabled); ValueError when a
        kind has more rows than the layout has slots (or rows of a kind the layout has no port for). The rows
        are checked again (they may have been replaced since construction)."""
        self._check()
        out = {"goal_velocity": self.goal_velocity.copy(), "goal_acceleration": self.goal_acceleration.copy()}
        ports = {k.port for k in layout.kinds}
        for k in KINDS:
            if k.port in ports:
                out[k.port] = pack_slots(self._rows[k.port], layout.slots(k.port), k.stride, k.unused, k.port)
            elif len(self._rows[k.port]):
                raise ValueError(f"{len(self._rows[k.port])} {k.port} given but the planner has no {k.port} slots; "
                                 f"rebuild it with {k.spec_field} in the spec")
        return out

    def __repr__(self) -> str:
        rows = ", ".join(f"{p}={len(r)}" for p, r in self._rows.items() if len(r))
        return f"WorldInputs({rows or 'empty'})"


def _port_property(port: str) -> property:
    def get(self: WorldInputs) -> np.ndarray:
        return self._rows[port]

    def put(self: WorldInputs, value: Any) -> None:
        self._rows[port] = value

    return property(get, put, doc=f"(k, stride) rows of {port}")


for _kind in KINDS:
    setattr(WorldInputs, _kind.port, _port_property(_kind.port))


def pack_slots(rows: np.ndarray, n_slots: int, stride: int, unused: tuple[float, ...], name: str) -> np.ndarray:
    """``rows`` (k, stride) written into ``n_slots`` slots of a flat array, the others set to ``unused``."""
    rows = np.asarray(rows, dtype=float).reshape(-1, stride)
    if rows.shape[0] > n_slots:
        raise ValueError(f"{rows.shape[0]} {name} given but the planner has {n_slots} {name} slots; rebuild it with "
                         f"a larger max_{name} in the spec")
    flat = np.tile(np.asarray(unused, dtype=float), n_slots)
    flat[:rows.size] = rows.ravel()
    return flat

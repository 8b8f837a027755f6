"""The contract of a base type: everything about how one kind of base moves, in one object.

A base type (fixed, holonomic, differential drive) is a strategy: one module beside this one (``KIND``, found
by :mod:`fabgen.bases`) owns

* its coordinates: whether the arm sits on the planar coordinates ``base_x, base_y, base_yaw``
  (:data:`~fabgen.bases.description.BASE_JOINTS`, first in ``q``; :attr:`BaseType.mobile`) and whether it plans
  a point ahead of its axle (:attr:`BaseType.reference_point`, the spec's ``base.reference_offset``);
* its velocities: the planner's velocity input ``u`` and the joint velocities ``qdot = J(q) u``
  (:meth:`BaseType.velocity_map`; ``None``: ``u = qdot``), with the curvature term ``Jdot u``
  (:meth:`BaseType.jdot_u`); the fabric is then solved in ``u`` (:func:`fabgen.fabric.nonholonomic.solve_in_u`)
  and the generated C's ``<name>_base_world_velocity`` is the first three rows of the same CasADi ``J(q) u``;
* its limits: the bounds of ``u``'s base entries (:meth:`BaseType.velocity_bounds`, what
  ``<name>_velocity_command`` clips to) and of their rates (:meth:`BaseType.acceleration_bounds`);
* the layout's words for ``q``, ``qdot`` and ``qddot``;
* how the simulator drives it: the planar joints' velocity for a command ``u`` (:meth:`BaseType.joint_velocity`)
  and ``u`` from the joints' measured state (:meth:`BaseType.measured_velocity`).

No other module compares base-type names: they ask the strategy.
"""

from __future__ import annotations

from abc import ABC
from typing import Any

import numpy as np


class BaseType(ABC):
    """One base type (module docstring). Subclasses set the class attributes and override what differs."""

    #: the spec's ``base.type`` and the manifest's ``layout.base``
    name: str
    #: position among the base types (the order in messages)
    order: int
    #: the arm sits on the planar coordinates ``base_x, base_y, base_yaw``, first in ``q``
    mobile: bool = True
    #: plans the point ``reference_offset`` ahead of its axle (the spec's ``base.reference_offset``)
    reference_point: bool = False
    #: names of ``u``'s base entries where ``u`` is not the joint velocities (a velocity map); None: the joints'
    actuated: tuple[str, ...] | None = None
    #: the simulator measures how far the base leaves its constraint (:meth:`slip`)
    measures_slip: bool = False
    #: the layout's documentation of q, qdot and qddot
    q_doc: str = ("base x, y [m] (of the planned reference point) and yaw [rad] in the world, then the arm's joint "
                  "positions [rad or m] in manifest order")
    velocity_doc: str = "joint velocities (base xdot, ydot, yawdot first)"
    acceleration_doc: str = "joint accelerations of the planner"

    @property
    def mapped(self) -> bool:
        """Whether ``u`` is not the joint velocities: ``qdot = J(q) u`` (:meth:`velocity_map`)."""
        return self.actuated is not None

    #: the generated header's text about the base (jinja snippets rendered with the build's manifest, by key:
    #: the planner's summary, the "Mobile base" paragraphs, the size macros' comments, the limits' words, notes on
    #: qdot and qddot, the world velocity's documentation); a type without a base leaves the base's keys empty
    doc: dict[str, str] = dict.fromkeys(
        ("summary", "base", "limits", "command", "dof", "n_velocity", "linear_velocity", "angular_velocity",
         "linear_acceleration", "angular_acceleration", "qdot_note", "qddot_note", "clip_note", "command_note",
         "world_velocity"), "")

    #: C statements of the generated fuzzer for a mapped type: ``want[0..2]``, the first three rows of ``J(q) u``
    #: from ``q`` and ``u`` by the type's own formula (independent of the CasADi map the library runs)
    c_world_velocity: str = ""

    #: C bodies of the simulator's episode in C (:mod:`fabgen.sim.c_runner`) for a mobile type, the arithmetic of
    #: :meth:`joint_velocity`, :meth:`measured_velocity` and :meth:`slip` operation for operation (the episodes of
    #: the two agree to the bit): ``joint_velocity`` writes ``out[0..2]``, the planar joints' velocity, from the
    #: clipped base command ``u``, the heading ``yaw``, ``offset`` and the physics step ``h``;
    #: ``measured_velocity`` writes ``u``'s base entries ``out`` from the planar joints' velocity ``qvel[0..2]``
    #: after a step that ended at heading ``yaw``; ``slip`` returns the slip over a step that started at heading
    #: ``yaw`` (empty: the type measures none, as :meth:`slip` returns None). A type without them (``{}``, the
    #: default: C cannot be assumed to match a type's Python) runs its episodes in Python.
    c_episode: dict[str, str] = {}

    def n_velocity(self, dof: int) -> int:
        """Entries of ``u`` (and of the planner's output) for ``dof`` coordinates."""
        return dof if self.actuated is None else dof - 3 + len(self.actuated)

    # ---- velocities ---------------------------------------------------------------------------------------
    def velocity_map(self, q, offset: float):
        """``J(q)`` (``dof x n_velocity``) of ``qdot = J(q) u``, CasADi SX for a CasADi ``q`` and numpy
        otherwise; ``None`` where ``u`` is ``qdot``. Its columns must keep ``J^T J >= I`` (the root's Cholesky
        solve in ``u`` floors its pivots at the metric's bound, :func:`fabgen.fabric.nonholonomic.solve_in_u`)."""
        return None

    def jdot_u(self, q, u, offset: float):
        """The curvature term ``Jdot(q, qdot) u`` (``dof``) of :meth:`velocity_map`."""
        raise NotImplementedError(f"the {self.name} base has no velocity map")

    # ---- limits -------------------------------------------------------------------------------------------
    def velocity_bounds(self, base: Any, joints: list[str]) -> list[tuple[str, float, str]]:
        """``(name, limit, source)`` of each base entry of ``u`` (``base`` a :class:`~.description.BaseSpec`,
        ``joints`` the coordinates' names): what ``<name>_velocity_command`` clips to. Empty without a base."""
        return []

    def acceleration_bounds(self, base: Any) -> list[float]:
        """The caps of the rates of ``u``'s base entries (the planner's output bound), in order."""
        return []

    # ---- the simulator ------------------------------------------------------------------------------------
    def joint_velocity(self, yaw: float, u_base: np.ndarray, offset: float, dt: float) -> np.ndarray:
        """The planar joints' velocity ``(xdot, ydot, yawdot)`` that carries out the command ``u_base`` (clipped)
        over a physics step of ``dt`` from heading ``yaw``."""
        return np.asarray(u_base, dtype=float)

    def measured_velocity(self, yaw_after: float, qvel: np.ndarray, offset: float, dt: float) -> np.ndarray:
        """``u``'s base entries from the planar joints' velocity ``qvel`` after a physics step of ``dt`` that
        ended at heading ``yaw_after``."""
        return np.asarray(qvel, dtype=float)

    def slip(self, yaw_before: float, qvel: np.ndarray, offset: float, dt: float) -> float | None:
        """A measure of how far the simulated base left the type's constraint over a step (None: it has none)."""
        return None

    # ---- a robot's odometry (fabgen ros) --------------------------------------------------------------------
    def from_odometry(self, pose: np.ndarray, twist: np.ndarray, offset: float) -> tuple[np.ndarray, np.ndarray]:
        """The base's coordinates ``q[:3]`` and ``u``'s base entries from a robot's odometry: ``pose`` (x, y, yaw)
        of the base frame in the world, ``twist`` (vx, vy, wz) its velocity in its own frame (``nav_msgs/Odometry``
        conventions). Here: the pose itself and the world velocity ``(R(yaw) (vx, vy), wz)``."""
        x, y, yaw = (float(v) for v in pose)
        c, s = np.cos(yaw), np.sin(yaw)
        vx, vy, wz = (float(v) for v in twist)
        return np.array([x, y, yaw]), np.array([c * vx - s * vy, s * vx + c * vy, wz])

    def odometry(self, q_base: np.ndarray, u_base: np.ndarray, offset: float) -> tuple[np.ndarray, np.ndarray]:
        """The odometry ``(pose, twist)`` a robot at ``q_base`` moving with ``u_base`` reports: :meth:`from_odometry`'s
        inverse (a simulated robot's)."""
        return np.asarray(q_base, dtype=float).copy(), self.twist(q_base, u_base, offset)

    def twist(self, q_base: np.ndarray, u_base: np.ndarray, offset: float) -> np.ndarray:
        """The command ``u_base`` as the base frame's velocity (vx, vy, wz) in its own frame (a
        ``geometry_msgs/Twist``): :meth:`from_odometry`'s inverse."""
        yaw = float(q_base[2])
        c, s = np.cos(yaw), np.sin(yaw)
        return np.array([c * u_base[0] + s * u_base[1], -s * u_base[0] + c * u_base[1], u_base[2]])

    def __repr__(self) -> str:
        return f"<base type {self.name}>"

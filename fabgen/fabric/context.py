"""Shared types of the tree and its leaves: task points and the context a leaf family contributes from.

Both :mod:`fabgen.fabric.tree` and the leaf families (:mod:`fabgen.fabric.leaves`) import this module; it
imports neither, so the import graph stays one-way (tree -> leaves -> context).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca

from ..robot import Robot
from ..spec import PlannerSpec
from ..world import WorldKind
from .algebra import WeightedSpec


@dataclass
class TaskPoint:
    """A point on the robot with its kinematics: position, velocity, Jacobian, ``Jdot qdot``."""

    p: ca.SX
    pdot: ca.SX
    J: ca.SX
    Jdq: ca.SX

    def __sub__(self, other: "TaskPoint") -> "TaskPoint":
        """The relative point ``self - other`` (its kinematics are the differences)."""
        return TaskPoint(self.p - other.p, self.pdot - other.pdot, self.J - other.J, self.Jdq - other.Jdq)


@dataclass
class World:
    """The symbolic world inputs: per world kind of the layout (:mod:`fabgen.world`, in layout order), its slots
    as a ``stride x slots`` matrix (one column per slot)."""

    kinds: list[tuple[WorldKind, ca.SX]]

    def slots(self, port: str) -> ca.SX:
        return next(m for k, m in self.kinds if k.port == port)


@dataclass
class TreeContext:
    """Everything a leaf family needs to contribute to the tree."""

    robot: Robot
    spec: PlannerSpec
    q: ca.SX
    qdot: ca.SX
    params: ca.SX
    world: World
    points: list[TaskPoint]   # one per collision sphere, in spec order
    #: per collision sphere that checks obstacles (spec order), its obstacle leaves summed over every slot in
    #: its 3-D space (:data:`fabgen.fabric.leaves.obstacles.SUM_FIELDS` rows, one column per sphere); None
    #: before the sums exist
    obstacle_sums: ca.SX | None = None
    #: per collision capsule (spec order), its two ends
    capsule_ends: list[tuple[TaskPoint, TaskPoint]] = field(default_factory=list)
    #: per collision capsule, its obstacle leaves summed over every slot in the 6-D space of its ends
    #: (:data:`fabgen.fabric.leaves.obstacles.CAPSULE_SUM_FIELDS` rows, one column per capsule); None before
    capsule_sums: ca.SX | None = None

    def zero_spec(self) -> WeightedSpec:
        return WeightedSpec.zeros(self.robot.dof)

    def pull_point(self, pt: TaskPoint, M: ca.SX, f: ca.SX, f_le: ca.SX, L: ca.SX) -> WeightedSpec:
        """A spec in the 3-D space of ``pt``, pulled into configuration space."""
        return WeightedSpec(M, f, f_le, L).pull(pt.J, pt.Jdq)

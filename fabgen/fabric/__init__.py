"""The tree of fabrics: spec algebra, leaves, speed control and assembly into a CasADi Function."""

from .tree import PlannerTree, build_tree

__all__ = ["PlannerTree", "build_tree"]

"""The tree of fabrics: spec algebra, leaves, speed control and assembly into a CasADi Function."""

from typing import TYPE_CHECKING

from .._lazy import lazy_exports

# imported when first used (fabgen._lazy): fabric.errors, for one, needs neither sympy nor CasADi
__getattr__, __dir__ = lazy_exports(__name__, globals(), {"PlannerTree": "tree", "build_tree": "tree"})

if TYPE_CHECKING:
    from .tree import PlannerTree, build_tree

__all__ = ["PlannerTree", "build_tree"]

"""fabgen: a code-generating compiler for optimization-fabric motion planners.

Pipeline: planner spec (YAML) -> robot (Pinocchio, symbolic FK) -> tree of fabrics (CasADi) ->
generated C library -> ctypes :class:`Planner` -> MuJoCo episodes -> Optuna tuning.
"""

from __future__ import annotations

__version__ = "0.1.0"

from .fabric import PlannerTree, build_tree
from .params import PARAMETERS, manual_vector, vector_from
from .robot import Robot, available_robots, load_robot
from .spec import PlannerSpec, SpecError, load_spec

__all__ = ["PARAMETERS", "PlannerSpec", "PlannerTree", "Robot", "SpecError", "__version__", "available_robots",
           "build_tree", "load_robot", "load_spec", "manual_vector", "vector_from"]

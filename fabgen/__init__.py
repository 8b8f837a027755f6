"""fabgen: a code-generating compiler for optimization-fabric motion planners.

Pipeline: planner spec (YAML) -> robot (Pinocchio, symbolic FK) -> tree of fabrics (CasADi) ->
generated C library -> ctypes :class:`Planner` -> MuJoCo episodes -> Optuna tuning.
"""

from __future__ import annotations

__version__ = "0.1.0"

from .codegen import BuildResult, build_planner
from .fabric import PlannerTree, build_tree
from .layout import WorldInputs
from .params import PARAMETERS, manual_vector, vector_from
from .params_file import load_params_file, save_params_file
from .robot import Robot, available_robots, load_robot
from .runtime import Planner, PlannerError, PlannerLoadError, Status
from .spec import PlannerSpec, SpecError, load_spec

# The simulation and tuning stages (fabgen.sim, fabgen.tune) import MuJoCo and Optuna; they are not
# re-exported here so that `import fabgen` stays light for users who only build and run planners.
__all__ = ["PARAMETERS", "BuildResult", "Planner", "PlannerError", "PlannerLoadError", "PlannerSpec", "PlannerTree",
           "Robot", "SpecError", "Status", "WorldInputs", "__version__", "available_robots", "build_planner", "build_tree",
           "load_params_file", "load_robot", "load_spec", "manual_vector", "save_params_file", "vector_from"]

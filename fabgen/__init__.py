"""fabgen: a code-generating compiler for optimization-fabric motion planners.

Pipeline: planner spec (YAML) -> robot (Pinocchio, symbolic FK) -> tree of fabrics (CasADi) ->
generated C library -> ctypes :class:`Planner` -> MuJoCo episodes -> Optuna tuning.

The public names are imported when first used (:mod:`fabgen._lazy`): ``import fabgen`` imports nothing heavy,
``fabgen.Planner`` the runtime only (numpy and ctypes), and the code generator (sympy, CasADi) comes with
``build_planner`` or ``build_tree``. The simulation and tuning stages (:mod:`fabgen.sim`, :mod:`fabgen.tune`:
MuJoCo, Optuna) are not re-exported.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from ._lazy import lazy_exports

__version__ = "0.1.0"

__getattr__, __dir__ = lazy_exports(__name__, globals(), {
    "BuildResult": "codegen", "build_planner": "codegen",
    "PlannerTree": "fabric", "build_tree": "fabric",
    "WorldInputs": "layout",
    "DistanceField": "field", "FieldError": "field",
    "PARAMETERS": "params", "manual_vector": "params", "vector_from": "params",
    "load_params_file": "params_file", "save_params_file": "params_file",
    "Robot": "robot", "available_robots": "robot", "load_robot": "robot",
    "Planner": "runtime", "PlannerError": "runtime", "PlannerLoadError": "runtime", "Status": "runtime",
    "PlannerSpec": "spec", "SpecError": "spec", "load_spec": "spec",
})

__all__ = ["PARAMETERS", "BuildResult", "DistanceField", "FieldError", "Planner", "PlannerError", "PlannerLoadError", "PlannerSpec", "PlannerTree",
           "Robot", "SpecError", "Status", "WorldInputs", "__version__", "available_robots", "build_planner", "build_tree",
           "load_params_file", "load_robot", "load_spec", "manual_vector", "save_params_file", "vector_from"]

if TYPE_CHECKING:   # the names for type checkers and IDEs
    from .codegen import BuildResult, build_planner
    from .fabric import PlannerTree, build_tree
    from .field import DistanceField, FieldError
    from .layout import WorldInputs
    from .params import PARAMETERS, manual_vector, vector_from
    from .params_file import load_params_file, save_params_file
    from .robot import Robot, available_robots, load_robot
    from .runtime import Planner, PlannerError, PlannerLoadError, Status
    from .spec import PlannerSpec, SpecError, load_spec

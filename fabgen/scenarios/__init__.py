"""Scenario generation: the worlds an episode runs in, apart from the simulator that runs them.

Modules, each importing only those before it: :mod:`.names` and :mod:`.durations` (the built-in scenarios'
names, episode lengths and :class:`~.durations.ScenarioError`, for the command line: no generator's imports),
:mod:`.motions` (scripted motions of obstacles and goals),
:mod:`.feasibility` (is a world feasible for a planner's spheres: the goal-pose search), :mod:`.setups`
(per-robot start poses and goal regions: the spec's, fabgen's table, or derived), :mod:`.model` (the
:class:`~.model.Scenario`, its :class:`~.model.Table` and its checks), :mod:`.arm` (a fixed-base arm's built-in
scenarios: ring, table, dynamic, shelf, tracking), :mod:`.mobile` (a mobile manipulator's: mobile_reach,
mobile_picking), :mod:`.files` (the YAML form of a scenario) and :mod:`.scenario` (a scenario by name or file:
:func:`~.scenario.make_scenario`). The YAML files beside them are example scenario files.

Nothing here imports the simulator (:mod:`fabgen.sim`), which builds its scene from a scenario.
"""

from typing import TYPE_CHECKING

from .._lazy import lazy_exports

# imported when first used (fabgen._lazy): .names, for one, needs none of the generators' imports
__getattr__, __dir__ = lazy_exports(__name__, globals(), {
    "load_scenario_file": "files", "save_scenario_file": "files", "scenario_from_dict": "files",
    "Scenario": "model", "Table": "model", "make_scenario": "scenario", "ScenarioError": "durations",
})

if TYPE_CHECKING:
    from .files import load_scenario_file, save_scenario_file, scenario_from_dict
    from .model import Scenario, Table
    from .scenario import make_scenario
    from .durations import ScenarioError

__all__ = ["Scenario", "ScenarioError", "Table", "load_scenario_file", "make_scenario", "save_scenario_file",
           "scenario_from_dict"]

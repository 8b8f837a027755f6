"""Scenario generation: the worlds an episode runs in, apart from the simulator that runs them.

Modules: :mod:`.motions` (scripted motions of obstacles and goals), :mod:`.feasibility` (is a world feasible
for a planner's spheres: the goal-pose search), :mod:`.setups` (per-robot start poses and goal regions: the
spec's, fabgen's table, or derived), :mod:`.scenario` (the :class:`~.scenario.Scenario` and its table, the
built-in generators ring, table, dynamic, shelf, tracking and the mobile ones, scenario files). The YAML files
beside them are example scenario files.

Nothing here imports the simulator (:mod:`fabgen.sim`), which builds its scene from a scenario.
"""

from .scenario import (Scenario, Table, load_scenario_file, make_scenario, save_scenario_file,
                       scenario_from_dict)
from .setups import ScenarioError

__all__ = ["Scenario", "ScenarioError", "Table", "load_scenario_file", "make_scenario", "save_scenario_file",
           "scenario_from_dict"]

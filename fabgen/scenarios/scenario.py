"""A scenario by name or file (:func:`make_scenario`): the built-in scenarios (:data:`BUILTIN`; a fixed-base
arm's in :mod:`.arm`, a mobile manipulator's in :mod:`.mobile`) or a YAML file (:mod:`.files`), checked for the
planner's spec.

The names importers use from here are re-exported: the scenario and its checks (:mod:`.model`), the scenario
files (:mod:`.files`) and the per-robot setups (:mod:`.setups`).
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np

from ..robot import Robot
from ..spec import PlannerSpec
from .arm import arm_trap_scenario, circle_scenario, dynamic_scenario, perceived_scenario, ring_scenario, shelf_scenario, table_scenario, tracking_scenario
from .files import load_scenario_file, save_scenario_file, scenario_from_dict
from .mobile import mobile_blocked_scenario, mobile_picking_scenario, mobile_reach_scenario
from .model import Scenario, Table, check_duration, check_scenario, spec_to_check
from .names import BUILTIN_NAMES, MOBILE_SCENARIOS
from .setups import (PANDA_REACH, ROBOT_SETUPS, TABLE_GOAL_Z, TABLE_OBSTACLE_HIGH, TABLE_OBSTACLE_LOW,
                     TABLE_RADIUS_RANGE, TABLE_TOP, MobileGoal, RobotSetup, ScenarioError, robot_setup)

__all__ = ["BUILTIN", "MOBILE_SCENARIOS", "PANDA_REACH", "ROBOT_SETUPS", "TABLE_GOAL_Z", "TABLE_OBSTACLE_HIGH",
           "TABLE_OBSTACLE_LOW", "TABLE_RADIUS_RANGE", "TABLE_TOP", "MobileGoal", "RobotSetup", "Scenario",
           "ScenarioError", "Table", "check_scenario", "load_scenario_file", "make_scenario", "robot_setup",
           "save_scenario_file", "scenario_from_dict"]

_GENERATORS = {"ring": ring_scenario, "table": table_scenario, "dynamic": dynamic_scenario, "shelf": shelf_scenario,
               "tracking": tracking_scenario, "circle": circle_scenario, "arm_trap": arm_trap_scenario, "perceived": perceived_scenario, "mobile_reach": mobile_reach_scenario,
               "mobile_blocked": mobile_blocked_scenario,
               "mobile_picking": mobile_picking_scenario}
#: the built-in scenarios by name (:data:`fabgen.scenarios.names.BUILTIN_NAMES`, in that order), each
#: ``(robot, seed, duration=..., spec=None) -> Scenario``
BUILTIN = {name: _GENERATORS[name] for name in BUILTIN_NAMES}


def make_scenario(name_or_file: str | Path, robot: Robot, seed: int = 0, duration: float | None = None, *,
                  spec: PlannerSpec | None = None, strict: bool = True) -> Scenario:
    """A built-in scenario (:data:`BUILTIN`) with ``seed``, or a YAML file; ``duration`` overrides the
    scenario's. ``spec`` is the planner's spec [the shipped spec of the robot's name, when there is one]: its
    setup section and collision spheres decide the start pose, goal regions and feasibility.

    A built-in scenario is drawn until it is feasible for the spec (:func:`check_scenario`; ``draws`` records
    how many draws it took). A file's scenario is checked once: when it is infeasible, ``strict`` raises, else
    the reason is kept in ``unreachable`` (``fabgen sim`` warns and runs it).

    Raises:
        ScenarioError: an unknown scenario, an invalid file, a duration outside ``(0, MAX_DURATION]`` s, a
            built-in scenario with no feasible draw, or (``strict``) an infeasible file.
    """
    key = str(name_or_file)
    length = {} if duration is None else {"duration": check_duration(duration)}
    if key in BUILTIN:
        return BUILTIN[key](robot, seed, spec=spec, **length)
    if not (key.endswith((".yaml", ".yml")) or Path(key).is_file()):
        raise ScenarioError(f"unknown scenario {key!r}; use one of {', '.join(BUILTIN)} or a YAML file")
    sc = replace(load_scenario_file(key, robot, spec), **length)
    checked = spec_to_check(robot, spec)
    if checked is not None and robot.base is None:
        reason = check_scenario(sc, robot, checked, np.random.default_rng(0))
        if reason is not None and strict:
            raise ScenarioError(f"{key}: infeasible for spec {checked.name}'s collision spheres: {reason}; move the "
                                "goal or the obstacles (fabgen sim runs it anyway and shows the episode)")
        sc = replace(sc, unreachable=reason)
    return sc

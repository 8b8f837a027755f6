"""MuJoCo harness: the planner's robot in simulation, the paper's scenarios, metrics and the episode runner.

Modules, in data-flow order: :mod:`.motions` (scripted motions of obstacles and goals), :mod:`.scene` (MjSpec
scene from the robot model: static and mocap obstacles, planes, boxes, a table), :mod:`.scenarios` (ring, table,
dynamic, shelf, tracking, YAML files), :mod:`.control` (low-level velocity servos), :mod:`.policy` (planner
protocol and adapters), :mod:`.episode` (runner: the world each control period, true or position-only),
:mod:`.metrics`, :mod:`.plot`, :mod:`.render`, :mod:`.cli` (``fabgen sim``).
"""

import os

# Offscreen rendering (fabgen sim --render) needs a headless GL backend, chosen when mujoco is first
# imported; EGL works with Mesa or NVIDIA drivers. A user's MUJOCO_GL wins.
os.environ.setdefault("MUJOCO_GL", "egl")

from .control import ControlConfig  # noqa: E402
from .episode import EpisodeResult, Simulator, run_episode, simulator_for  # noqa: E402
from .metrics import FAILURE_COST, EpisodeMetrics  # noqa: E402
from ..params_file import ParamsFileError, load_params_file, save_params_file  # noqa: E402
from .policy import PlannerPolicy, Policy, TreePolicy  # noqa: E402
from .scenarios import Scenario, ScenarioError, load_scenario_file, make_scenario  # noqa: E402
from .scene import Scene, Table, build_scene  # noqa: E402

__all__ = ["FAILURE_COST", "ControlConfig", "EpisodeMetrics", "EpisodeResult", "ParamsFileError", "PlannerPolicy",
           "Policy", "Scenario", "ScenarioError", "Scene", "Simulator", "Table", "TreePolicy", "build_scene",
           "load_params_file", "load_scenario_file", "make_scenario", "run_episode", "save_params_file",
           "simulator_for"]

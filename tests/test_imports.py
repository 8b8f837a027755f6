"""The import graph by need: ``import fabgen`` and the runtime pull in neither the code generator (sympy, CasADi)
nor the simulator or the tuner; the command line's parser (``fabgen --help``) none of those and no robot model;
the simulation and tuning stages no code generator and no CasADi. Each case runs in a fresh interpreter. The lazy
re-exports (:mod:`fabgen._lazy`) give the objects of the modules that define them."""

from __future__ import annotations

import importlib
import json
import subprocess
import sys

import pytest

HEAVY = ("sympy", "casadi", "pinocchio", "mujoco", "optuna", "fabgen.codegen.build", "fabgen.codegen.generate",
         "fabgen.fabric.tree", "fabgen.fabric.formulas", "matplotlib", "rclpy", "sqlalchemy")


def _loaded_after(code: str) -> set[str]:
    """The modules of HEAVY that a fresh interpreter has loaded after running ``code``."""
    probe = f"{code}\nimport json, sys\nprint(json.dumps([m for m in {list(HEAVY)!r} if m in sys.modules]))"
    p = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr
    return set(json.loads(p.stdout.splitlines()[-1]))


@pytest.mark.parametrize("code, allowed", [
    ("import fabgen", set()),
    ("import fabgen\nfabgen.Planner, fabgen.PlannerError, fabgen.load_params_file, fabgen.PARAMETERS", set()),
    ("import fabgen.runtime, fabgen.spec, fabgen.layout", set()),
    ("from fabgen.cli import _parser\n_parser()", set()),
    # the bridge's logic and parameters without ROS (only fabgen.ros.node and fabgen.ros.sim import rclpy)
    ("import fabgen.ros.core, fabgen.ros.parameters, fabgen.ros.cli", set()),
    # the stages that run episodes and studies of a built planner: the robot model and MuJoCo, no generator and
    # no CasADi (only a scenario draw's goal pose search imports it), matplotlib only when a plot is drawn and
    # SQLAlchemy only for a database storage (a journal needs none)
    ("import fabgen.sim.episode, fabgen.sim.policy, fabgen.sim.cli, fabgen.tune.cli, fabgen.tune.study, "
     "fabgen.tune.workflow, fabgen.tune.evaluate, fabgen.scenarios.scenario", {"pinocchio", "mujoco", "optuna"}),
], ids=["fabgen", "runtime-names", "runtime-spec", "parser", "ros-core", "sim-tune"])
def test_imports_by_need(code, allowed):
    loaded = _loaded_after(code)
    assert loaded <= allowed, f"{code!r} loads {sorted(loaded - allowed)}"


def test_the_help_names_every_command_without_a_heavy_import():
    p = subprocess.run([sys.executable, "-m", "fabgen.cli", "--help"], capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr
    for command in ("robots", "check", "build", "spheres", "sim", "tune", "evaluate", "experiments", "ros", "ros-sim"):
        assert command in p.stdout


@pytest.mark.parametrize("package", ["fabgen", "fabgen.codegen", "fabgen.fabric", "fabgen.robot", "fabgen.spheres",
                                     "fabgen.sim", "fabgen.scenarios"])
def test_lazy_names_are_the_defining_modules_objects(package):
    """Every lazily exported name resolves to the object of the module named for it, is listed by ``dir`` and
    is bound once resolved; an unknown name is an AttributeError naming the package."""
    pkg = importlib.import_module(package)
    for name, module in pkg.__getattr__.exports.items():
        assert name in dir(pkg)
        value = getattr(pkg, name)
        assert value is getattr(importlib.import_module(f".{module}", package), name)
        assert vars(pkg)[name] is value
    with pytest.raises(AttributeError, match=rf"module '{package}' has no attribute 'no_such_name'"):
        getattr(pkg, "no_such_name")


def test_the_public_api_is_complete():
    import fabgen

    assert all(hasattr(fabgen, name) for name in fabgen.__all__)
    from fabgen import Planner, build_planner   # the documented import style
    from fabgen.runtime import Planner as runtime_planner
    from fabgen.codegen.build import build_planner as codegen_build_planner

    assert Planner is runtime_planner and build_planner is codegen_build_planner

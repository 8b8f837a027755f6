"""Shared fixtures: the Panda tree, build, planner and a goal, each made once per test session; and the run's own
cache folder (``FABGEN_CACHE_DIR``, shared by the run's worker processes and the commands they start, removed at
its end), so that what a test draws or builds does not depend on a cache an earlier run or the user left (unless
``FABGEN_CACHE_DIR`` is set for the run: then that folder is used). ``fabgen.sim`` is imported first, so that a
test module importing MuJoCo itself gets the offscreen backend ``fabgen.sim`` chooses."""

from __future__ import annotations

import importlib
import os
import shutil
import tempfile

import numpy as np
import pytest

from fabgen.fabric import build_tree
from fabgen.scenarios.scenario import ROBOT_SETUPS
from fabgen.spec import load_spec


# before any test module imports MuJoCo: fabgen.sim sets MUJOCO_GL=egl, the headless renderer (unless it is set)
importlib.import_module("fabgen.sim")


def pytest_configure(config: pytest.Config) -> None:
    # the controller (or a run without workers) makes the folder before any worker starts; workers inherit it
    if "FABGEN_CACHE_DIR" not in os.environ:
        os.environ["FABGEN_CACHE_DIR"] = config._fabgen_cache = tempfile.mkdtemp(prefix="fabgen-test-cache-")


def pytest_unconfigure(config: pytest.Config) -> None:
    made = getattr(config, "_fabgen_cache", None)
    if made is not None:
        shutil.rmtree(made, ignore_errors=True)
        del os.environ["FABGEN_CACHE_DIR"]


#: the paper's Panda start pose, as the scenarios define it
PANDA_Q0 = np.array(ROBOT_SETUPS["panda"].start)


def sphere_centres(tree):
    """``q -> [centre of each obstacle sphere of tree.spec]`` from Pinocchio's forward kinematics (a
    computation independent of the tree's CasADi kinematics)."""
    import pinocchio as pin

    robot, spec = tree.robot, tree.spec
    data = robot.model.createData()

    def centres(q):
        pin.framesForwardKinematics(robot.model, data, robot.pinocchio_q(q))
        out = []
        for s in spec.obstacle_spheres():
            M = data.oMf[robot.model.getFrameId(s.link)]
            out.append(M.translation + M.rotation @ np.array(s.offset))
        return out
    return centres


@pytest.fixture(scope="session")
def panda_build():
    """The Panda planner of tests/_build.py (3 obstacle slots), built once per session."""
    import _build

    return _build.build("panda")


@pytest.fixture(scope="session")
def planner(panda_build):
    """The loaded Panda planner (tests that change its parameters make their own)."""
    from fabgen.runtime import Planner

    return Planner(panda_build.dir)


@pytest.fixture(scope="session")
def goal(planner):
    """A reachable goal near the paper's start pose."""
    return planner.forward_kinematics(PANDA_Q0 + 0.2)


@pytest.fixture(scope="session")
def panda_tree():
    """Panda planner tree with 3 obstacle slots."""
    return build_tree(load_spec("panda"), max_obstacles=3)

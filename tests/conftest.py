"""Shared fixtures: symbolic trees are built once per test session."""

from __future__ import annotations

import numpy as np
import pytest

from fabgen.fabric import build_tree
from fabgen.sim.scenarios import ROBOT_SETUPS
from fabgen.spec import load_spec

#: the paper's Panda start pose, as the scenarios define it
PANDA_Q0 = np.array(ROBOT_SETUPS["panda"].start)


@pytest.fixture(scope="session")
def panda_tree():
    """Panda planner tree with 3 obstacle slots."""
    return build_tree(load_spec("panda"), max_obstacles=3)

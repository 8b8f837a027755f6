"""Shared fixtures: symbolic trees are built once per test session."""

from __future__ import annotations

import numpy as np
import pytest

from fabgen.fabric import build_tree
from fabgen.sim.scenarios import RING_RADIUS, RING_SPHERE_RADIUS, RING_SPHERES, ROBOT_SETUPS
from fabgen.spec import load_spec

#: the paper's Panda start pose, as the scenarios define it
PANDA_Q0 = np.array(ROBOT_SETUPS["panda"].start)


@pytest.fixture(scope="session")
def panda_tree():
    """Panda planner tree with 3 obstacle slots."""
    return build_tree(load_spec("panda"), max_obstacles=3)


def ring_obstacles(goal: np.ndarray, radius: float = RING_RADIUS, n: int = RING_SPHERES,
                   r: float = RING_SPHERE_RADIUS) -> np.ndarray:
    """A ring of ``n`` spheres of radius ``r`` around ``goal`` in the plane x = goal_x (flat, slot-major)."""
    out = []
    for k in range(n):
        a = 2 * np.pi * k / n
        out += [goal[0], goal[1] + radius * np.cos(a), goal[2] + radius * np.sin(a), r]
    return np.array(out)

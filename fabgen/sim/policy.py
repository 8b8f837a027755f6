"""The policy protocol of the episode runner and its adapters for fabgen's planners.

A policy maps the measured state and the scenario's inputs to joint accelerations, with the input layout of
:func:`fabgen.layout.planner_layout`::

    status, qddot = policy.step(q, qdot, goal, obstacles, params)

``status == 0`` means success; any other value is a failure of the policy (its own code), which ends the
episode (so does a non-finite ``qddot``). The arrays passed in may be views into the simulator's state:
a policy must not keep references to them.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import casadi as ca
import numpy as np

from ..spec import PlannerSpec

STATUS_OK = 0
#: status of :class:`TreePolicy` when CasADi raised during the evaluation
STATUS_EVALUATION_ERROR = 1


@runtime_checkable
class Policy(Protocol):
    """What the episode runner needs of a planner."""

    spec: PlannerSpec        # the spec the planner was built from (robot, collision spheres, goal link)
    dof: int
    max_obstacles: int
    goal_size: int

    def step(self, q: np.ndarray, qdot: np.ndarray, goal: np.ndarray, obstacles: np.ndarray,
             params: np.ndarray) -> tuple[int, np.ndarray]:
        """Joint accelerations for the state; ``(status, qddot)`` with ``status == 0`` on success."""
        ...


class TreePolicy:
    """The symbolic planner (``fabgen.fabric.build_tree``) evaluated through CasADi (about 50 us a call)."""

    def __init__(self, tree) -> None:
        self.spec: PlannerSpec = tree.spec
        self.dof = tree.layout.dof
        self.max_obstacles = tree.layout.max_obstacles
        self.goal_size = tree.layout.goal_size
        self._function: ca.Function = tree.function

    def step(self, q, qdot, goal, obstacles, params) -> tuple[int, np.ndarray]:
        try:
            out = self._function.call([ca.DM(q), ca.DM(qdot), ca.DM(goal), ca.DM(obstacles), ca.DM(params)])
        except RuntimeError:
            return STATUS_EVALUATION_ERROR, np.full(self.dof, np.nan)
        return STATUS_OK, out[0].full().reshape(self.dof)

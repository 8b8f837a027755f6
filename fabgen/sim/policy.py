"""The policy protocol of the episode runner and its adapters for fabgen's planners.

A policy maps the measured state and the scenario's inputs to joint accelerations, with the input layout of
:func:`fabgen.layout.planner_layout`::

    status, qddot = policy.step(q, qdot, goal, obstacles, params)

``status == 0`` means success; any other value is a failure of the policy (its own code), which ends the
episode (so does a non-finite ``qddot``). The arrays passed in may be views into the simulator's state:
a policy must not keep references to them.
"""

from __future__ import annotations

from pathlib import Path
from typing import Protocol, runtime_checkable

import casadi as ca
import numpy as np

from ..layout import OBSTACLE_STRIDE
from ..spec import PlannerSpec, load_spec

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


class PlannerPolicy:
    """The compiled planner (:class:`fabgen.runtime.Planner`, about 10 us a call) as a policy.

    The build folder's ``spec.yaml`` is the spec the simulator builds its scene from. The library's
    ``ERR_CONTACT`` status (a collision sphere penetrates an obstacle in the planner's model) is passed on as
    success: its ``qddot`` is finite and valid, and contact is what the simulation measures (MuJoCo
    contacts, clearance) rather than a reason to stop the robot. Every other non-zero status is a failure.

    Args:
        planner: a :class:`~fabgen.runtime.Planner` or the folder written by ``fabgen build``.
    """

    def __init__(self, planner) -> None:
        from ..runtime import Planner, Status

        if not isinstance(planner, Planner):
            planner = Planner(Path(planner))
        self.planner = planner
        self.spec: PlannerSpec = load_spec(Path(planner.path) / "spec.yaml")
        self.dof = planner.dof
        self.max_obstacles = planner.max_obstacles
        self.goal_size = planner.goal_size
        self._contact = int(Status.CONTACT)
        self._out = np.zeros(self.dof)

    def step(self, q, qdot, goal, obstacles, params) -> tuple[int, np.ndarray]:
        # (k, 4) rows take the runtime's fast path; the flat layout vector is a view of them
        status, qddot = self.planner.try_compute(q, qdot, goal, obstacles.reshape(-1, OBSTACLE_STRIDE), params,
                                                 out=self._out)
        return (STATUS_OK if status == self._contact else status), qddot

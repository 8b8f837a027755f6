"""The policy protocol of the episode runner and its adapters for fabgen's planners.

A policy maps the measured state, the goal and the world of one control period to joint accelerations, with
the input layout of :func:`fabgen.layout.planner_layout`::

    status, qddot = policy.step(q, qdot, goal, world, params)

``q`` holds the ``dof`` joint positions; ``qdot`` and ``qddot`` the planner's ``n_velocity`` velocities and their
rates: the joint velocities and accelerations, except on a differential drive, whose planner takes the actuated
``u = (v, omega, qdot_arm)`` and returns ``udot`` (``dof - 1`` entries). A policy without an ``n_velocity``
attribute plans in joint velocities (``n_velocity = dof``).

``goal`` is the goal input (position, and the desired tool axis for an orientation goal) at the step's time,
``world`` a :class:`fabgen.layout.WorldInputs` (goal velocity and acceleration, obstacle, plane and box rows as
the policy observes them). ``status == 0`` means success; any other value is a failure of the policy (its
own code), which ends the episode (so does a non-finite ``qddot``). The arrays passed in may be views into
the simulator's state and the world is shared between steps and episodes: a policy must neither keep
references to them nor change them.

A policy with state across steps (a route, :mod:`fabgen.sim.route`) has a ``reset()``, which the runner calls
before each episode.

A policy also says how many slots of each world kind it has (``slots(port)``, and ``max_obstacles``,
``max_planes``, ``max_boxes``); the runner refuses a scenario with more objects of a kind than that
(:meth:`fabgen.scenarios.model.Scenario.check_slots`).
"""

from __future__ import annotations

from pathlib import Path
from typing import Protocol, runtime_checkable

import numpy as np

from ..layout import WorldInputs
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

    def step(self, q: np.ndarray, qdot: np.ndarray, goal: np.ndarray, world: WorldInputs,
             params: np.ndarray) -> tuple[int, np.ndarray]:
        """Joint accelerations for the state; ``(status, qddot)`` with ``status == 0`` on success."""
        ...


class TreePolicy:
    """The symbolic planner (``fabgen.fabric.build_tree``) evaluated through CasADi, slower than the compiled
    planner (docs/tuning.md, *Measurements behind the planner's constants and the policies*, has both calls'
    times)."""

    def __init__(self, tree) -> None:
        self.spec: PlannerSpec = tree.spec
        self.tree = tree
        self.dof = tree.layout.dof
        self.n_velocity = tree.layout.n_velocity
        self.max_obstacles = tree.layout.max_obstacles
        self.max_planes = tree.layout.max_planes
        self.max_boxes = tree.layout.max_boxes
        self.slots = tree.layout.slots
        self.goal_size = tree.layout.goal_size
        self._function = tree.function   # a casadi.Function (CasADi is imported by the tree, not here)

    def step(self, q, qdot, goal, world: WorldInputs, params) -> tuple[int, np.ndarray]:
        import casadi as ca

        try:
            out = self._function.call([ca.DM(x) for x in self.tree.args(q, qdot, goal, params=params, world=world)])
        except RuntimeError:
            return STATUS_EVALUATION_ERROR, np.full(self.n_velocity, np.nan)
        return STATUS_OK, out[0].full().reshape(self.n_velocity)


class PlannerPolicy:
    """The compiled planner (:class:`fabgen.runtime.Planner`) as a policy.

    The build folder's ``spec.yaml`` is the spec the simulator builds its scene from. The library's
    ``ERR_CONTACT`` status (a collision sphere penetrates an obstacle in the planner's model) is passed on as
    success: its ``qddot`` is finite and valid, and contact is what the simulation measures (MuJoCo
    contacts, clearance) rather than a reason to stop the robot. Every other non-zero status is a failure.

    Args:
        planner: a :class:`~fabgen.runtime.Planner` or the folder written by ``fabgen build``.
        spec: the spec the planner was built from, when the caller has it [the build folder's ``spec.yaml``];
            a spec of other content (spec hash) than the planner's manifest records is refused.
    """

    def __init__(self, planner, spec: PlannerSpec | None = None) -> None:
        from ..runtime import Planner, Status

        if not isinstance(planner, Planner):
            planner = Planner(Path(planner))
        self.planner = planner
        if spec is None:
            spec = load_spec(Path(planner.path) / "spec.yaml")
        elif spec.hash() != planner.spec_hash:
            raise ValueError(f"spec {spec.name!r} is not the spec planner {planner.name!r} was built from (its spec "
                             f"hash differs from the manifest's); pass the spec of the build, or none")
        self.spec: PlannerSpec = spec
        self.dof = planner.dof
        self.n_velocity = planner.n_velocity
        self.max_obstacles = planner.max_obstacles
        self.max_planes = planner.max_planes
        self.max_boxes = planner.max_boxes
        self.slots = planner.slots
        self.goal_size = planner.goal_size
        self._contact = int(Status.CONTACT)
        self._out = np.zeros(self.n_velocity)

    def step(self, q, qdot, goal, world: WorldInputs, params) -> tuple[int, np.ndarray]:
        status, qddot = self.planner.step_world(q, qdot, goal, world, params, out=self._out)
        return (STATUS_OK if status == self._contact else status), qddot

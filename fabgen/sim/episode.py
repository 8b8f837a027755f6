"""The episode runner: a policy drives the simulated robot through a scenario; metrics and trajectory out.

One episode of ``T = round(duration / dt)`` control steps (600 for the paper's 30 s at 0.05 s)::

    reset: q = start, qdot = 0
    for k in 0..T-1:
        qddot_k = policy(q_k, qdot_k, goal, obstacles, params)       (measured MuJoCo state)
        ctrl = qdot_k + dt qddot_k                                    (fabgen.sim.control)
        substeps x mj_step                                            (contacts checked every physics step)

A failing policy (non-zero status, non-finite ``qddot``) ends the episode early with ``metrics.failed``
and the failure cost; nothing is raised. :class:`Simulator` compiles the scene once and reuses its
``MjData`` and buffers for every episode (the tuner runs hundreds of episodes of one scenario);
:func:`run_episode` keeps a small cache of simulators, so repeated calls with the same spec, scenario
and control settings build nothing.
"""

from __future__ import annotations

import json
import time
from collections import OrderedDict
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from .. import validation
from ..params import PARAM_NAMES, vector_from
from ..robot import Robot
from ..spec import PlannerSpec, load_robot_for
from .control import ControlConfig, velocity_command
from .metrics import DEFAULT_TOLERANCE, EpisodeMetrics, clearance, episode_metrics
from .policy import STATUS_OK, Policy
from .scenarios import Scenario, ScenarioError, make_scenario
from .scene import Scene, build_scene

_CACHE_SIZE = 8


@dataclass
class EpisodeResult:
    """Metrics and trajectory of one episode; arrays hold the ``K + 1`` states of the ``K`` steps run.

    Attributes:
        metrics: the episode's metrics.
        scenario: the scenario run; ``params`` the parameter vector; ``dt`` the control period [s].
        t: (K + 1,) times [s]; ``q``, ``qdot``: (K + 1, dof) measured joint states.
        qddot: (K, dof) planner accelerations.
        ee: (K + 1, 3) goal-link positions; ``spheres``: (K + 1, S, 3) collision-sphere centres.
        distance: (K + 1,) goal distance [m]; ``clearance``: (K + 1,) sphere-obstacle clearance [m].
        penetration: (K,) deepest MuJoCo contact during each control period [m] (0 without contact).
        planner_time: (K,) wall time of each planner call [s]; ``wall_time`` of the whole episode [s].
        status: the policy's status of its last call.
    """

    metrics: EpisodeMetrics
    scenario: Scenario
    params: np.ndarray
    dt: float
    t: np.ndarray
    q: np.ndarray
    qdot: np.ndarray
    qddot: np.ndarray
    ee: np.ndarray
    spheres: np.ndarray
    distance: np.ndarray
    clearance: np.ndarray
    penetration: np.ndarray
    planner_time: np.ndarray
    wall_time: float
    status: int

    def save_npz(self, path: str | Path) -> None:
        """Trajectory arrays plus ``metrics``, ``scenario`` (JSON strings) and the named parameters."""
        np.savez_compressed(
            path, t=self.t, q=self.q, qdot=self.qdot, qddot=self.qddot, ee=self.ee, spheres=self.spheres,
            distance=self.distance, clearance=self.clearance, penetration=self.penetration,
            planner_time=self.planner_time, params=self.params, param_names=np.array(PARAM_NAMES),
            goal=np.array(self.scenario.goal), obstacles=self.scenario.obstacle_array(),
            metrics=json.dumps(self.metrics.to_dict()), scenario=json.dumps(self.scenario.to_dict()))


class Simulator:
    """A scenario's compiled MuJoCo scene with reusable data and buffers.

    Args:
        spec: the planner spec (robot, collision spheres, goal link).
        scenario: the world; its obstacles and table are compiled into the model.
        control: control period, physics step and servo gains.
        robot: the spec's robot, if already loaded.
    """

    def __init__(self, spec: PlannerSpec, scenario: Scenario, control: ControlConfig = ControlConfig(),
                 robot: Robot | None = None) -> None:
        self.spec = spec
        self.robot = robot or load_robot_for(spec)
        self.scenario = scenario
        self.control = control
        if len(scenario.start) != self.robot.dof:
            raise ValueError(f"scenario {scenario.name} starts with {len(scenario.start)} joint values, robot "
                             f"{self.robot.name} has {self.robot.dof} joints")
        self.scene: Scene = build_scene(self.robot, spec, obstacles=scenario.obstacle_array(), table=scenario.table,
                                        control=control)
        self.model = self.scene.model
        self.data = mujoco.MjData(self.model)
        self.steps = max(1, round(scenario.duration / control.dt))
        n, dof, s = self.steps, self.scene.dof, len(self.scene.sphere_sites)
        self._q = np.zeros((n + 1, dof))
        self._qdot = np.zeros((n + 1, dof))
        self._qddot = np.zeros((n, dof))
        self._ee = np.zeros((n + 1, 3))
        self._spheres = np.zeros((n + 1, s, 3))
        self._pen = np.zeros(n)
        self._times = np.zeros(n)

    def reset(self) -> None:
        """Start state: ``q = scenario.start``, at rest, kinematics up to date."""
        mujoco.mj_resetData(self.model, self.data)
        self.data.qpos[:self.scene.dof] = self.scenario.start
        mujoco.mj_forward(self.model, self.data)

    def _check(self, policy: Policy) -> None:
        if policy.dof != self.scene.dof:
            raise ValueError(f"policy has {policy.dof} joints, the scene's robot {self.scene.dof}")
        if policy.spec is not self.spec and policy.spec.to_dict() != self.spec.to_dict():
            raise ValueError(f"policy was built from spec {policy.spec.name!r}, the simulator from "
                             f"{self.spec.name!r} with different content")

    def run(self, policy: Policy, params=None, *, tolerance: float = DEFAULT_TOLERANCE) -> EpisodeResult:
        """Run one episode from the start state (see the module docstring).

        Args:
            policy: the planner (see :mod:`fabgen.sim.policy`).
            params: parameter vector or ``{name: value}`` (``fabgen.params.vector_from``); ``None``: manual.
            tolerance: goal tolerance of ``success`` [m], a finite number > 0.

        Raises:
            ScenarioError: a tolerance that is not a finite positive number.
            ValueError: a policy of another robot or spec.
        """
        tolerance = validation.number(tolerance, "tolerance", positive=True, error=ScenarioError)
        self._check(policy)
        params = vector_from(params)
        goal = self.scenario.goal_vector(policy.goal_size)
        obstacles = self.scenario.obstacle_vector(policy.max_obstacles)
        m, d, sc = self.model, self.data, self.scene
        dof, dt, nsub = sc.dof, self.control.dt, self.control.substeps
        sites, gb = sc.sphere_sites, sc.goal_body
        Q, QD, QDD, EE, SP, PEN, TIMES = (self._q, self._qdot, self._qddot, self._ee, self._spheres, self._pen,
                                          self._times)
        step, kinematics, clock, isfinite = mujoco.mj_step, mujoco.mj_kinematics, time.perf_counter, np.isfinite
        start = clock()
        self.reset()
        q, qdot, ctrl = d.qpos[:dof], d.qvel[:dof], d.ctrl
        failure, status, contact_steps, k = None, STATUS_OK, 0, 0
        PEN[:] = 0.0
        for k in range(self.steps):
            Q[k] = q
            QD[k] = qdot
            EE[k] = d.xpos[gb]
            SP[k] = d.site_xpos[sites]
            t0 = clock()
            status, qddot = policy.step(q, qdot, goal, obstacles, params)
            TIMES[k] = clock() - t0
            if status != STATUS_OK:
                failure = f"planner status {status} at step {k}"
                break
            if not isfinite(qddot).all():
                failure = f"non-finite planner output at step {k}"
                break
            QDD[k] = qddot
            velocity_command(qdot, qddot, dt, ctrl)
            for _ in range(nsub):
                step(m, d)
                if d.ncon:
                    contact_steps += 1
                    PEN[k] = max(PEN[k], -float(d.contact.dist.min()))
            kinematics(m, d)  # xpos, site_xpos of the new qpos (mj_step leaves those of the previous one)
        else:
            k = self.steps
            Q[k] = q
            QD[k] = qdot
            EE[k] = d.xpos[gb]
            SP[k] = d.site_xpos[sites]
        wall = clock() - start
        n_steps = k  # control steps completed; states 0..k are recorded
        axis_error = None
        if sc.tool_axis is not None and self.scenario.direction is not None and failure is None:
            axis = d.xmat[gb].reshape(3, 3) @ sc.tool_axis
            axis_error = float(np.arccos(np.clip(axis @ np.array(self.scenario.direction), -1.0, 1.0)))
        ee = EE[:n_steps + 1].copy()
        spheres = SP[:n_steps + 1].copy()
        clear = clearance(spheres, sc.sphere_radii, sc.obstacles)
        # a failed call still took time: include it in the step-time statistics
        times = TIMES[:n_steps + (failure is not None)].copy()
        metrics = episode_metrics(ee, np.array(self.scenario.goal), clear, dt=dt, failure=failure,
                                  contact_steps=contact_steps, max_penetration=float(PEN[:n_steps].max(initial=0.0)),
                                  axis_error=axis_error, planner_times=times, tolerance=tolerance)
        return EpisodeResult(
            metrics=metrics, scenario=self.scenario, params=params, dt=dt, t=dt * np.arange(n_steps + 1),
            q=Q[:n_steps + 1].copy(), qdot=QD[:n_steps + 1].copy(), qddot=QDD[:n_steps].copy(), ee=ee,
            spheres=spheres, distance=np.linalg.norm(ee - np.array(self.scenario.goal), axis=1), clearance=clear,
            penetration=PEN[:n_steps].copy(), planner_time=times, wall_time=wall, status=int(status))


_SIMULATORS: OrderedDict[tuple, Simulator] = OrderedDict()
_ROBOTS: dict[str, Robot] = {}


def _spec_key(spec: PlannerSpec) -> str:
    return json.dumps(spec.to_dict(), sort_keys=True, default=str)


def _robot(spec: PlannerSpec, key: str) -> Robot:
    """The spec's robot, loaded once per spec content."""
    robot = _ROBOTS.get(key)
    if robot is None:
        robot = _ROBOTS[key] = load_robot_for(spec)
    return robot


def simulator_for(spec: PlannerSpec, scenario: Scenario, control: ControlConfig = ControlConfig()) -> Simulator:
    """A cached :class:`Simulator` for (spec content, scenario, control); built on first use."""
    spec_key = _spec_key(spec)
    key = (spec_key, scenario, control)
    sim = _SIMULATORS.get(key)
    if sim is None:
        sim = Simulator(spec, scenario, control, robot=_robot(spec, spec_key))
        _SIMULATORS[key] = sim
        while len(_SIMULATORS) > _CACHE_SIZE:
            _SIMULATORS.popitem(last=False)
    else:
        _SIMULATORS.move_to_end(key)
    return sim


def run_episode(policy: Policy, scenario: Scenario | str, params=None, *, seed: int = 0,
                control: ControlConfig = ControlConfig(), tolerance: float = DEFAULT_TOLERANCE) -> EpisodeResult:
    """Run one episode of ``policy`` in ``scenario`` with ``params``.

    The scene of (policy.spec, scenario, control) is compiled on the first call and reused afterwards
    (a cache of the last 8), so calling this in a loop costs one episode per call.

    Args:
        policy: the planner (:class:`~fabgen.sim.policy.PlannerPolicy`, :class:`~fabgen.sim.policy.TreePolicy`).
        scenario: a :class:`Scenario`, or ``ring``, ``table`` (generated with ``seed``) or a YAML path.
        params: parameter vector or ``{name: value}``; ``None``: the manual values.
        seed: seed of a generated scenario.
        control: control period, physics step and servo gains.
        tolerance: goal tolerance of ``success`` [m].
    """
    if not isinstance(scenario, Scenario):
        scenario = make_scenario(scenario, _robot(policy.spec, _spec_key(policy.spec)), seed)
    return simulator_for(policy.spec, scenario, control).run(policy, params, tolerance=tolerance)

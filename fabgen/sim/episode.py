"""The episode runner: a policy drives the simulated robot through a scenario; metrics and trajectory out.

One episode of ``T = round(duration / dt)`` control steps (600 for the paper's 30 s at 0.05 s), at the times
``t_k = k dt``::

    reset: q = start, qdot = 0, moving obstacles at their start
    for k in 0..T-1:
        qddot_k = policy(q_k, qdot_k, goal(t_k), world_k, params)   (measured MuJoCo state)
        ctrl = qdot_k + dt qddot_k                                    (fabgen.sim.control)
        substeps x (moving obstacles to o(t), mj_step)                (contacts checked every physics step)

A robot on a mobile base (``Scene.base``, :mod:`fabgen.sim.mobile`) is driven the same way in the planner's
velocities ``u`` (``n_velocity`` entries; :mod:`fabgen.fabric.nonholonomic`)::

    u_k = (v, omega, qdot_arm)     differential drive: omega the yaw joint's velocity, v the reference point's
                                   velocity along the heading, recovered exactly from the simulated joint
                                   velocities (MobileBase.velocity)
    u_k = qdot_k                   holonomic base: the joints' velocities, base first
    udot_k = policy(q_k, u_k, ...)
    u_cmd = u_k + dt udot_k        arm entries to the arm's velocity servos (ctrl), as for a fixed base;
                                   base entries (v, omega) or (xdot, ydot, yawdot) through
                                   MobileBase.command before every physics step (clipped to the base's
                                   max_velocity, the differential drive's world velocity the chord of its arc)

and the differential drive's lateral slip (the axle's sideways velocity, :func:`fabgen.bases.diff_drive.lateral_slip`)
is measured after every physics step: per control period in ``EpisodeResult.slip``, its maximum in
``metrics.max_slip``; the base's path is ``EpisodeResult.base_pose`` (``q[:, :3]``). A fixed-base episode runs
exactly the loop above (bit for bit the same trajectory).

With the hardware controller (``ControlConfig(controller="hardware")``, :mod:`fabgen.sim.control`) the policy
sees the measured state and its command arrives ``L`` periods late::

    q~_k = q_k + e_q[k],  qdot~_k = qdot_k + e_qdot[k]     (e: HardwareModel.noise(scenario seed), q first)
    qddot_k = policy(q~_k, qdot~_k, ...)
    c_k = qdot~_k + dt qddot_k;  ctrl = c_{k-L} (0 for k < L) to the PI controller's two actuators per joint

the recorded trajectory and the metrics being the true state's. Every physics step with contacts
(``MjData.ncon`` > 0, MuJoCo's own list) counts once for each (robot link, what it touched) among them (``metrics.contact_pairs``). The names
(``Scene.geom_labels``) of a step's geom pairs are looked up once per simulator for each distinct list of contact
geoms (the bytes of ``MjData.contact.geom``, the same over many consecutive steps), so a step in contact costs a
dictionary look-up and one count per touching pair (``benchmarks/bench_scene.py`` times it).
``Simulator.run``'s ``progress`` callback gets
the metrics of the episode cut at every ``progress_every``-th step (the intermediate costs of a pruned study);
the clearance of each state is computed once, when first needed.

``world_k`` (a :class:`fabgen.layout.WorldInputs`) holds the goal's velocity and acceleration and the obstacle,
plane and box rows at ``t_k`` as the policy observes them (``observe``):

* ``"state"`` (default): the true position, velocity and acceleration of every obstacle and of the goal, from
  their motions (:mod:`fabgen.scenarios.motions`);
* ``"position"``: positions only, as a camera gives them; velocity and acceleration are the backward
  differences of the observed positions (:func:`position_estimates`), zero until there are two (three)
  positions;
* ``"static"``: positions only, with zero velocity and acceleration for the obstacles and the goal: the planner
  re-plans on each period's positions as a static-world planner would (a moving leaf at zero velocity is the
  static leaf, exactly), the baseline that shows what the dynamic leaves buy;
* ``"camera"``: the rows of ``"state"`` plus ``world_k.points``, the cloud of a depth camera
  (:class:`~fabgen.sim.camera.DepthCamera`, ``camera``: its :class:`~fabgen.sim.camera.CameraConfig`) captured
  every ``1 / rate`` seconds of the episode and delivered ``latency`` captures later (None before the first);
  for a policy that plans against it (``sees_points``: :class:`~fabgen.sim.perception.FieldPolicy` with a
  :class:`~fabgen.sim.perception.CloudField`).

Moving obstacles are MuJoCo mocap bodies, moved to their scripted position before every physics step (and at the
end of each control period, so that the recorded state of step ``k`` sees them at ``t_k``). The trajectories of
the scripted world do not depend on the robot, so they are computed once per simulator, at the physics-step
times, and reused by every episode.

A failing policy (non-zero status, non-finite ``qddot``) ends the episode early with ``metrics.failed``
and the failure cost; nothing is raised. So does a robot in contact with the world for more than
``CONTACT_FAILURE_FRACTION`` of the episode's physics steps (:mod:`fabgen.sim.metrics`): the episode ends at the
control period whose physics steps pass that count. :class:`Simulator` compiles the scene once and reuses its
``MjData`` and buffers for every episode (the tuner runs hundreds of episodes of one scenario);
:func:`run_episode` keeps a small cache of simulators, so repeated calls with the same spec, scenario
and control settings build nothing.
"""

from __future__ import annotations

import json
import time
import warnings
from collections import OrderedDict, deque
from typing import Callable

import mujoco
import numpy as np

from .. import validation
from ..bases import BASE_JOINTS
from ..layout import BOX_STRIDE, PLANE_STRIDE, WorldInputs
from ..world import by_port
from ..params import parameter_table
from ..robot import Robot
from ..spec import PlannerSpec, load_robot_for
from .camera import CameraConfig, DepthCamera
from .control import ControlConfig, velocity_command
from .observation import OBSERVE_MODES, position_estimates
from .metrics import CONTACT_FAILURE_FRACTION, DEFAULT_TOLERANCE, EpisodeMetrics, clearance, episode_metrics
from . import c_episode, c_runner
from .c_episode import ContactLabels, PackedWorld
from .policy import STATUS_OK, PlannerPolicy, Policy
from .result import EpisodeResult
from ..scenarios.scenario import Scenario, ScenarioError, make_scenario
from .mobile import MobileBase
from .scene import Scene, build_scene

_CACHE_SIZE = 8
#: the loops that run an episode (Simulator.run's engine)
ENGINES = ("auto", "c", "python")
_WARNED_NO_RUNNER = False
#: distinct lists of contact geoms a simulator remembers the names of (Simulator._contact_set)
_CONTACT_SETS = 4096


def _policy_slots(policy: Policy, port: str) -> int:
    """A policy's slots of a world kind: its attribute named as the kind's spec field (``max_planes``), else its
    ``slots(port)``, else none."""
    n = getattr(policy, by_port(port).spec_field, None)
    if n is None:
        n = policy.slots(port) if hasattr(policy, "slots") else 0
    return n


class Simulator:
    """A scenario's compiled MuJoCo scene with reusable data, buffers and scripted-world trajectories.

    Attributes:
        mocap_trajectory: positions of the moving obstacles' mocap bodies (in mocap order) at the physics-step
            times ``j * timestep``, ``(steps * substeps + 1, n_moving, 3)``; ``None`` when nothing moves.

    Args:
        spec: the planner spec (robot, collision spheres, goal link).
        scenario: the world; its obstacles, planes, boxes and table are compiled into the model.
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
        moving = [m is not None for m in scenario.motions] if scenario.motions else None
        self.scene: Scene = build_scene(self.robot, spec, obstacles=scenario.obstacle_array(), table=scenario.table,
                                        control=control, moving=moving, planes=np.array(scenario.planes),
                                        boxes=scenario.scene_box_rows(), world=scenario.other_rows(),
                                        props=scenario.props)
        self.model = self.scene.model
        self.data = mujoco.MjData(self.model)
        self.steps = max(1, round(scenario.duration / control.dt))
        n, dof, s = self.steps, self.scene.dof, len(self.scene.sphere_sites)
        self.base: MobileBase | None = self.scene.base
        self.table = parameter_table(self.base is not None)
        base_kind = self.base.type if self.base is not None else None
        #: entries of the planner's velocity input and output (module docstring)
        self.n_velocity = dof if base_kind is None else base_kind.n_velocity(dof)
        self._q = np.zeros((n + 1, dof))
        self._qdot = np.zeros((n + 1, dof))
        self._qddot = np.zeros((n, self.n_velocity))
        if self.base is not None:
            self._u = np.zeros((n + 1, self.n_velocity))
            self._slip = np.zeros(n) if base_kind.measures_slip else None
            arm = self.scene.joint_names[len(BASE_JOINTS):]
            self._arm_ctrl = np.array([self.model.actuator(f"servo_{name}").id for name in arm], dtype=int)
        self._ee = np.zeros((n + 1, 3))
        self._spheres = np.zeros((n + 1, s, 3))
        self._capsules = np.zeros((n + 1, len(self.scene.capsule_sites), 2, 3))
        self._pen = np.zeros(n)
        self._times = np.zeros(n)
        self._clear = np.zeros(n + 1)
        self._cleared = 0   # states of this episode whose clearance is in _clear
        # the scripted world at the control steps, and the mocap positions at the physics steps
        times = control.dt * np.arange(n + 1)
        self._obstacle_rows = scenario.obstacle_states(times)                    # (n + 1, obstacles, 10)
        self._goal_p, self._goal_v, self._goal_a = scenario.goal_states(times)
        mocap = self.scene.obstacle_mocap
        order = np.argsort(mocap[mocap >= 0])
        self.mocap_trajectory = (np.ascontiguousarray(
            scenario.obstacle_states(control.timestep * np.arange(n * control.substeps + 1))
            [:, np.flatnonzero(mocap >= 0)[order], :3]) if np.any(mocap >= 0) else None)
        #: the hardware controller's integrator states (MjData.act entries, in joint order), None for the ideal one
        self._integrators = (np.array([self.model.actuator_actadr[self.model.actuator(f"integral_{name}").id]
                                       for name in self.scene.joint_names], dtype=int)
                             if control.is_hardware else None)
        self._worlds: dict[tuple[str, bool], list[WorldInputs]] = {}
        self._cameras: dict[CameraConfig, DepthCamera] = {}
        #: the bytes of a step's MjData.contact.geom -> its distinct (robot link, what it touched), as they occur
        self._contact_sets: dict[bytes, tuple[tuple[str, str], ...]] = {}
        self._goals: dict[int, np.ndarray] = {}
        #: the episode in C's: packed planner worlds by (observe, planner world, planner layout), contact labels,
        #: sites
        self._packed: dict[tuple, PackedWorld] = {}
        self._labels: ContactLabels | None = None
        self._sites: tuple[np.ndarray, np.ndarray] | None = None
        clear_boxes = scenario.scene_box_rows()
        table = scenario.table
        if table is not None and not table.plane:   # the table the planner does not see counts as its box
            lx, ly, th = table.size
            clear_boxes = np.vstack([clear_boxes, [table.center[0], table.center[1], table.top - th / 2, lx / 2,
                                                   ly / 2, th / 2, 0.0]])
        planes = scenario.plane_rows()
        plane_spheres = np.ones((len(planes), s), dtype=bool)
        if self.base is not None:   # the base's spheres keep their height above a horizontal plane: left out
            on_base = np.array([sp.link == self.robot.base.description.link for sp in spec.obstacle_spheres()],
                               dtype=bool)
            horizontal = np.linalg.norm(planes[:, :2], axis=1) <= 1e-12 * np.linalg.norm(planes[:, :3], axis=1)
            plane_spheres[np.ix_(horizontal, on_base)] = False
        self._clearance_world = (planes, clear_boxes, plane_spheres, scenario.other_rows())

    def reset(self) -> None:
        """Start state: ``q = scenario.start``, at rest, moving obstacles at their start, kinematics up to date."""
        mujoco.mj_resetData(self.model, self.data)
        self._cleared = 0
        self.data.qpos[:self.scene.dof] = self.scenario.start
        if self._integrators is not None:   # the hardware controller's q_ref starts at the start pose
            self.data.act[self._integrators] = self.scenario.start
        if self.mocap_trajectory is not None:
            self.data.mocap_pos[:] = self.mocap_trajectory[0]
        mujoco.mj_forward(self.model, self.data)

    def worlds(self, observe: str = "state", planner_world: bool = True) -> list[WorldInputs]:
        """The policy's :class:`~fabgen.layout.WorldInputs` of every control step (built once per mode).

        Args:
            observe: ``"state"``, ``"position"`` or ``"static"`` (module docstring).
            planner_world: False: an empty world (goal motion only), for a planner without obstacle leaves.
        """
        observe = "state" if observe == "camera" else observe   # the camera's cloud is added per step
        key = (observe, planner_world)
        if key not in self._worlds:
            sc, dt = self.scenario, self.control.dt
            rows = self._obstacle_rows.copy()
            gv, ga = self._goal_v, self._goal_a
            if observe == "position":
                rows[:, :, 4:7], rows[:, :, 7:10] = position_estimates(rows[:, :, :3], dt)
                gv, ga = position_estimates(self._goal_p, dt)
            elif observe == "static":
                rows[:, :, 4:] = 0.0
                gv, ga = np.zeros_like(gv), np.zeros_like(ga)
            if not planner_world:
                rows = rows[:, :0]
            planes = sc.plane_rows() if planner_world else np.zeros((0, PLANE_STRIDE))
            boxes = sc.box_rows() if planner_world else np.zeros((0, BOX_STRIDE))
            others = sc.other_rows() if planner_world else {}

            def world(k: int) -> WorldInputs:
                return WorldInputs(gv[k], ga[k], obstacles=rows[k], planes=planes, boxes=boxes, **others)

            # nothing moves: one world for every step
            self._worlds[key] = [world(k) for k in range(len(rows))] if sc.moving else [world(0)] * len(rows)
        return self._worlds[key]

    def goal_inputs(self, goal_size: int) -> np.ndarray:
        """The goal input of every control step, ``(T + 1, goal_size)``."""
        if goal_size not in self._goals:
            self._goals[goal_size] = np.array([self.scenario.goal_vector(goal_size, p) for p in self._goal_p])
        return self._goals[goal_size]

    def _contact_set(self, geoms: np.ndarray) -> tuple[tuple[str, str], ...]:
        """The distinct (robot link, what it touched) of a step's contact geoms ``(ncon, 2)``: the robot's geom
        first, two links in name order (``Scene.geom_labels``); remembered by the geoms' bytes."""
        names, robot = self.scene.geom_labels, self.scene.robot_geoms
        pairs = set()
        for g1, g2 in geoms.tolist():
            a, b = names[g1], names[g2]
            pairs.add((b, a) if (robot[g2] and not robot[g1]) or (robot[g1] and robot[g2] and b < a) else (a, b))
        if len(self._contact_sets) >= _CONTACT_SETS:   # bounded: a long study meets many lists of contacts
            self._contact_sets.clear()
        self._contact_sets[geoms.tobytes()] = out = tuple(sorted(pairs))
        return out

    def contact_labels(self) -> ContactLabels:
        """The scene's contact labels as the episode in C counts them (built once)."""
        if self._labels is None:
            self._labels = ContactLabels.of(self.scene.geom_labels, self.scene.robot_geoms)
        return self._labels

    def c_sites(self) -> tuple[np.ndarray, np.ndarray]:
        """The sphere sites and the capsules' end sites as C ints (built once)."""
        if self._sites is None:
            self._sites = (np.ascontiguousarray(self.scene.sphere_sites, dtype=np.intc),
                           np.ascontiguousarray(self.scene.capsule_sites.reshape(-1), dtype=np.intc))
        return self._sites

    def _c_path(self, policy: Policy, engine: str, observe: str, planner_world: bool,
                worlds: list[WorldInputs]) -> tuple[c_runner.Runner, PackedWorld] | None:
        """The runner and the planner's packed world for an episode of ``policy`` in C, or None for the Python
        episode: ``engine`` ``"python"``, a policy that is not a compiled planner, or (``"auto"``) a runner that
        cannot be built here (a RunnerError for ``"c"``)."""
        planner = policy.planner if isinstance(policy, PlannerPolicy) else None
        if engine == "python" or planner is None:
            if engine == "c":
                raise ScenarioError(f"episode engine 'c' runs compiled planners; {type(policy).__name__} runs in "
                                    "Python (engine 'python' or 'auto')")
            return None
        fast = c_runner.runner() if engine == "c" else c_runner.runner_or_none()
        if fast is None:
            global _WARNED_NO_RUNNER
            if not _WARNED_NO_RUNNER:   # the same episodes, slower: said once per process
                _WARNED_NO_RUNNER = True
                warnings.warn(f"{c_runner.unavailable_reason()}; episodes of compiled planners run in Python "
                              "(the same results, slower)", RuntimeWarning, stacklevel=3)
            return None
        if self.base is not None and self.base.type.name not in fast.bases:
            if engine == "c":
                raise c_runner.RunnerError(f"the episode runner has no C for base type {self.base.type.name!r} "
                                           "(registered after it was built); run it with engine 'python' or 'auto'")
            return None
        key = (observe, planner_world, planner.name, planner.spec_hash, planner._n_in)
        packed = self._packed.get(key)
        if packed is None:
            try:
                packed = PackedWorld.of(planner, self.goal_inputs(policy.goal_size), worlds)
            except ValueError:   # a world the packing cannot take ahead: the Python loop packs each step itself
                if engine == "c":
                    raise
                return None
            self._packed[key] = packed
        return fast, packed

    def _check(self, policy: Policy) -> bool:
        """Check that ``policy`` fits the scene; whether it models the world (has obstacle leaves)."""
        if policy.dof != self.scene.dof:
            raise ValueError(f"policy has {policy.dof} joints, the scene's robot {self.scene.dof}")
        if policy.spec is not self.spec and policy.spec.to_dict() != self.spec.to_dict():
            raise ValueError(f"policy was built from spec {policy.spec.name!r}, the simulator from "
                             f"{self.spec.name!r} with different content")
        n_velocity = getattr(policy, "n_velocity", policy.dof)   # a policy without it plans in joint velocities
        if n_velocity != self.n_velocity:
            raise ValueError(f"policy takes {n_velocity} velocities, the scene's robot {self.n_velocity} (a "
                             "differential drive's planner takes u = (v, omega, qdot_arm))")
        if not policy.spec.leaves["obstacles"]:
            return False   # the planner models no world: every object exists in the simulation only
        counts = self.scenario.counts()
        self.scenario.check_slots({family: _policy_slots(policy, family) for family, n in counts.items() if n},
                                  f"planner {policy.spec.name!r} has")
        return True

    def run(self, policy: Policy, params=None, *, tolerance: float = DEFAULT_TOLERANCE,
            observe: str = "state", progress: Callable[[int, EpisodeMetrics], None] | None = None,
            progress_every: int = 0, engine: str = "auto", camera: CameraConfig | None = None) -> EpisodeResult:
        """Run one episode from the start state (see the module docstring).

        The episode is a sequence of stages (:class:`_Episode`): prepare its state; from the reset start state,
        every control period ``k`` records state ``k``, reports progress at a checkpoint, observes, plans,
        commands and steps the physics to ``t_{k+1}``; a failed plan ends the loop, otherwise the last state is
        recorded; the metrics and the trajectory are then finished into the result.

        Args:
            policy: the planner (see :mod:`fabgen.sim.policy`).
            params: parameter vector or ``{name: value}`` of the planner's table (:attr:`table`,
                :meth:`fabgen.params.ParameterTable.vector_from`); ``None``: the manual values.
            tolerance: goal tolerance of ``success`` [m], a finite number > 0.
            observe: what the policy sees of the moving world, ``"state"``, ``"position"`` or ``"static"``.
            progress: called as ``progress(k, metrics)`` after control steps ``k = progress_every, 2
                progress_every, ...`` before the last one, with the metrics of the states ``0..k`` (the episode
                cut at ``t_k``: its weighted cost, terms, contacts so far; no axis error); an exception it raises
                ends the episode and propagates (a pruner's stop).
            progress_every: control steps between two ``progress`` calls (>= 1 with ``progress``).
            camera: the depth camera of ``observe="camera"`` [:class:`~fabgen.sim.camera.CameraConfig`'s
                defaults]; a ScenarioError with another ``observe``.
            engine: which loop runs the episode (:data:`ENGINES`): ``"c"`` the runner library
                (:mod:`fabgen.sim.c_episode`; compiled planners only), ``"python"`` the stages of :class:`_Episode`
                one by one, ``"auto"`` C for a compiled planner where the runner can be built, else Python. Both
                give the same trajectory and metrics to the bit, except the planner call times (the C runner's
                time the C call alone).

        Raises:
            ScenarioError: a tolerance that is not a finite positive number, an unknown ``observe``, a scenario
                with more objects of a kind than the policy has slots, ``progress`` without a ``progress_every``
                >= 1.
            ValueError: a policy of another robot or spec.
            fabgen.sim.c_runner.RunnerError: engine ``"c"`` where the runner cannot be built or loaded.
        """
        tolerance = validation.number(tolerance, "tolerance", positive=True, error=ScenarioError)
        if observe not in OBSERVE_MODES:
            raise ScenarioError(f"observe: expected one of {', '.join(OBSERVE_MODES)}, got {observe!r}")
        if progress is not None and (isinstance(progress_every, bool) or not isinstance(progress_every, int)
                                     or progress_every < 1):
            raise ScenarioError(f"progress_every: control steps between two progress calls, an integer >= 1, got "
                                f"{progress_every!r}")
        if engine not in ENGINES:
            raise ScenarioError(f"engine: expected one of {', '.join(ENGINES)}, got {engine!r}")
        if camera is not None and observe != "camera":
            raise ScenarioError(f"camera: given with observe {observe!r}; a camera is what observe 'camera' sees")
        if observe == "camera" and not getattr(policy, "sees_points", False):
            raise ScenarioError(f"observe camera: {type(policy).__name__} does not plan against a camera's points; "
                                "build the planner with distance_field: true and run it as a FieldPolicy with a "
                                "CloudField (fabgen sim --observe camera does)")
        planner_world = self._check(policy)
        worlds = self.worlds(observe, planner_world)
        episode = _Episode(self, policy, worlds, self.table.vector_from(params), tolerance, observe)
        if observe == "camera":
            episode.watch(self.depth_camera(camera or CameraConfig()))
        fast = self._c_path(policy, engine, observe, planner_world, worlds)
        start = time.perf_counter()
        self.reset()
        if callable(getattr(policy, "reset", None)):   # a policy's state across steps (fabgen.sim.policy)
            policy.reset()
        if fast is not None:
            k = c_episode.run(*fast, self, episode, progress, progress_every)
            return episode.finish(k, time.perf_counter() - start, "c")
        checkpoint = progress_every if progress is not None else self.steps
        for k in range(self.steps):
            episode.record(k)
            if k == checkpoint:
                checkpoint += progress_every
                progress(k, episode.metrics_so_far(k))
            qddot = episode.plan(k, *episode.observe(k))
            if qddot is None:
                break
            episode.command(k, qddot)
            episode.physics(k)
            if episode.contact_failure(k):
                k += 1
                episode.record(k)
                break
        else:
            k = self.steps
            episode.record(k)
        return episode.finish(k, time.perf_counter() - start)

    def depth_camera(self, config: CameraConfig) -> DepthCamera:
        """The scene's depth camera of ``config`` (its renderers made once per simulator and configuration), its
        noise seeded by the scenario's seed."""
        cameras = self._cameras
        if config not in cameras:
            cameras[config] = DepthCamera(self.scene, config, seed=self.scenario.seed)
        camera = cameras[config]
        camera.reseed(self.scenario.seed)
        return camera

    def _metrics(self, n_steps: int, failure: str | None, contact_steps: int, axis_error: float | None,
                 times: np.ndarray, tolerance: float, max_slip: float | None = None,
                 touching: dict[tuple[str, str], int] | None = None) -> EpisodeMetrics:
        """The metrics of the recorded states ``0..n_steps`` (:func:`fabgen.sim.metrics.episode_metrics`;
        ``touching``: the contact steps per pair so far); the clearance of each state is computed once per episode,
        into ``_clear``, as the states are reached."""
        done = self._cleared
        if n_steps + 1 > done:   # the clearance of the states not measured yet
            self._clear[done:n_steps + 1] = clearance(self._spheres[done:n_steps + 1], self.scene.sphere_radii,
                                                      self._obstacle_rows[done:n_steps + 1, :, :4],
                                                      *self._clearance_world,
                                                      capsules=self._capsules[done:n_steps + 1],
                                                      capsule_radii=self.scene.capsule_radii,
                                                      props=self.scenario.props)
        self._cleared = n_steps + 1
        goal = self._goal_p[:n_steps + 1] if self.scenario.goal_path is not None else self._goal_p[0]
        return episode_metrics(self._ee[:n_steps + 1], goal, self._clear[:n_steps + 1], dt=self.control.dt,
                               failure=failure, contact_steps=contact_steps,
                               max_penetration=float(self._pen[:n_steps].max(initial=0.0)), axis_error=axis_error,
                               planner_times=times, tolerance=tolerance, max_slip=max_slip, contact_pairs=touching)


class _Episode:
    """One episode of a :class:`Simulator`: its state, and the stages :meth:`Simulator.run` calls in order.

    Construction prepares the episode (the policy's inputs, the base's velocity buffers, the hardware
    controller's noise and command queue; the contact counts and penetrations zeroed); the MuJoCo state is the
    simulator's (:meth:`Simulator.reset`). Control period ``k`` is then :meth:`record` (state ``k``),
    :meth:`observe` (what the policy is given), :meth:`plan` (the policy's output, or the failure that ends the
    episode), :meth:`command` (the actuators' ``ctrl``) and :meth:`physics` (the sub-steps to ``t_{k+1}``);
    :meth:`finish` makes the result. The trajectory is written into the simulator's buffers, reused by its next
    episode; only :meth:`finish` copies it out.
    """

    def __init__(self, sim: Simulator, policy: Policy, worlds: list[WorldInputs], params: np.ndarray,
                 tolerance: float, observe: str) -> None:
        self.sim, self.policy, self.worlds, self.params = sim, policy, worlds, params
        self.tolerance, self.observe_mode = tolerance, observe
        self.camera: DepthCamera | None = None   # observe "camera": :meth:`watch`
        self.goals = sim.goal_inputs(policy.goal_size)
        d, dof = sim.data, sim.scene.dof
        #: views of the simulated joint state and of the actuator commands (MjData's buffers are fixed)
        self.q, self.qdot, self.ctrl = d.qpos[:dof], d.qvel[:dof], d.ctrl
        #: the planner's velocity input: ``qdot``, or the buffer ``u`` on a mobile base (module docstring)
        self.velocity = self.qdot
        self.failure: str | None = None
        self.failed_plan = False   # the failure is a plan's (its call's time counts in the planner times)
        self.status = STATUS_OK
        self.contact_steps = 0
        #: contact steps past which the episode fails (CONTACT_FAILURE_FRACTION of its physics steps)
        self.total_physics_steps = sim.steps * sim.control.substeps
        self.contact_limit = int(CONTACT_FAILURE_FRACTION * self.total_physics_steps)
        self.touching: dict[tuple[str, str], int] = {}   # physics steps in contact per (robot link, what it touched)
        sim._pen[:] = 0.0
        self.base = sim.base
        if self.base is not None:   # the planner's velocity u and the command u_cmd = u + dt udot
            self.n_base = sim.n_velocity - len(sim._arm_ctrl)   # 2: (v, omega); 3: (xdot, ydot, yawdot)
            self.u, self.u_cmd = np.zeros(sim.n_velocity), np.zeros(sim.n_velocity)
            self.velocity = self.u
            self.u_base, self.yaw_adr = self.u_cmd[:self.n_base], self.base.qpos[2]   # the command's base entries
            if sim._slip is not None:
                sim._slip[:] = 0.0
        self.hardware = sim.control.hardware if sim.control.is_hardware else None
        if self.hardware is not None:   # measured state, and the commands of the last L + 1 periods (latency L)
            noise = self.hardware.noise(sim.scenario.seed)
            self.e_q = self.hardware.q_noise * noise.standard_normal((sim.steps, dof))
            self.e_qdot = self.hardware.qdot_noise * noise.standard_normal((sim.steps, dof))
            self.latency = self.hardware.latency
            self.commands = np.zeros((self.latency + 1, dof))   # row k % (L + 1): the command computed at step k
            self.q_meas, self.qdot_meas = np.zeros(dof), np.zeros(dof)

    def watch(self, camera: DepthCamera) -> None:
        """Observe through ``camera`` (``observe="camera"``): a capture at the first control period at or after
        each of the camera's times ``i / rate`` (every period where the camera is faster than the control loop),
        each delivered ``latency`` captures later (module docstring)."""
        self.camera = camera
        ticks = np.floor(np.arange(self.sim.steps + 1) * self.sim.control.dt * camera.config.rate + 1e-9)
        self.capture_at = np.r_[True, ticks[1:] != ticks[:-1]]
        self.captures: deque[tuple[np.ndarray, float]] = deque(maxlen=camera.config.latency + 1)
        self.seen: tuple[np.ndarray, float] | None = None   # the delivered capture: its points and time

    def record(self, k: int) -> None:
        """Record the true state ``k`` (``q``, ``qdot``, the goal link's position, the sphere centres, whose
        kinematics are up to date) into the trajectory; on a mobile base also the planner's velocity ``u_k``,
        recovered from the simulated joint velocities (:meth:`MobileBase.velocity`), into the buffer the policy
        is given."""
        sim, d = self.sim, self.sim.data
        sim._q[k] = self.q
        sim._qdot[k] = self.qdot
        sim._ee[k] = d.xpos[sim.scene.goal_body]
        sim._spheres[k] = d.site_xpos[sim.scene.sphere_sites]
        if sim._capsules.shape[1]:
            sim._capsules[k] = d.site_xpos[sim.scene.capsule_sites]
        if self.base is not None:
            u = self.u
            self.base.velocity(d, u)
            u[self.n_base:] = self.qdot[len(BASE_JOINTS):]
            sim._u[k] = u

    def metrics_so_far(self, k: int) -> EpisodeMetrics:
        """The metrics of the recorded states ``0..k``, the episode cut at ``t_k`` (no failure, no axis error)."""
        return self.sim._metrics(k, None, self.contact_steps, None, self.sim._times[:k], self.tolerance,
                                 touching=self.touching)

    def observe(self, k: int) -> tuple[np.ndarray, np.ndarray]:
        """The joint positions and velocity input the policy is given at step ``k`` (after :meth:`record`): the
        true ones, or with the hardware controller the measured ones, ``q_k + e_q[k]`` and ``qdot_k + e_qdot[k]``
        (module docstring). The arrays are buffers, overwritten at the next step."""
        if self.hardware is None:
            return self.q, self.velocity
        np.add(self.q, self.e_q[k], out=self.q_meas)
        np.add(self.qdot, self.e_qdot[k], out=self.qdot_meas)
        return self.q_meas, self.qdot_meas

    def plan(self, k: int, q: np.ndarray, velocity: np.ndarray) -> np.ndarray | None:
        """The policy's output ``qddot_k`` (``udot_k`` on a differential drive) for the observed state, recorded
        with the call's wall time; ``None`` when the policy failed (a non-zero status or a non-finite output),
        which is then this episode's ``failure`` and ends it."""
        sim = self.sim
        world = self.worlds[k]
        if self.camera is not None:   # the scene at t_k, as the camera delivers it
            if self.capture_at[k]:
                self.captures.append((self.camera.capture(sim.data), k * sim.control.dt))
                if len(self.captures) == self.captures.maxlen:
                    self.seen = self.captures[0]
            world = world.seeing(*self.seen) if self.seen is not None else world
        t0 = time.perf_counter()
        self.status, qddot = self.policy.step(q, velocity, self.goals[k], world, self.params)
        sim._times[k] = time.perf_counter() - t0
        if self.status != STATUS_OK:
            self.plan_failed(k, self.status)
            return None
        if not np.isfinite(qddot).all():
            self.plan_failed(k)
            return None
        sim._qddot[k] = qddot
        return qddot

    def plan_failed(self, k: int, status: int | None = None) -> None:
        """The plan of step ``k`` failed: a non-zero ``status``, else a non-finite output; the episode's failure
        (its call's time counts in the planner times)."""
        self.failure = (f"planner status {status} at step {k}" if status is not None
                        else f"non-finite planner output at step {k}")
        self.failed_plan = True

    def command(self, k: int, qddot: np.ndarray) -> None:
        """The actuators' commands of control period ``k`` from the plan: ``ctrl = qdot_k + dt qddot_k`` to the
        velocity servos; with the hardware controller the command computed from the measured state ``L`` periods
        ago (0 for ``k < L``) to both actuators of each joint; on a mobile base ``u_cmd = u_k + dt udot_k``, whose
        arm entries go to the arm's servos and whose base entries :meth:`physics` gives the base every sub-step."""
        dt, ctrl = self.sim.control.dt, self.ctrl
        if self.hardware is not None:   # computed from the measured state; applied L periods later
            latency, commands = self.latency, self.commands
            velocity_command(self.qdot_meas, qddot, dt, commands[k % (latency + 1)])
            applied = commands[(k - latency) % (latency + 1)] if k >= latency else commands[latency]
            dof = len(self.q)
            ctrl[:dof] = applied
            ctrl[dof:] = applied
        elif self.base is None:
            velocity_command(self.qdot, qddot, dt, ctrl)
        else:
            velocity_command(self.u, qddot, dt, self.u_cmd)
            ctrl[self.sim._arm_ctrl] = self.u_cmd[self.n_base:]

    def physics(self, k: int) -> None:
        """The physics sub-steps of control period ``k``, from ``t_k`` to ``t_{k+1}``: before each, the moving
        obstacles to their scripted position (and a mobile base's command, :meth:`MobileBase.command`); after
        each, a differential drive's slip into the period's maximum, and MuJoCo's contacts counted (contact
        steps, per touching pair, the deepest penetration). Ends with the obstacles at ``t_{k+1}`` and the
        kinematics of the new state up to date, ready for :meth:`record`."""
        sim = self.sim
        m, d, nsub, mocap = sim.model, sim.data, sim.control.substeps, sim.mocap_trajectory
        step, base, mocap_pos, qpos = mujoco.mj_step, self.base, d.mocap_pos, d.qpos
        slips, pen, touching = sim._slip if base is not None else None, sim._pen, self.touching
        contact_sets, contact_set = sim._contact_sets, sim._contact_set
        for j in range(nsub):
            if mocap is not None:
                mocap_pos[:] = mocap[k * nsub + j]
            if base is None:
                step(m, d)
            else:   # the base's command of the physics step, and its slip over it
                base.command(d, self.u_base)
                yaw_before = float(qpos[self.yaw_adr])
                step(m, d)
                if slips is not None:
                    slips[k] = max(slips[k], abs(base.slip(yaw_before, d)))
            if d.ncon:
                contact = d.contact
                self.contact_steps += 1
                pen[k] = max(pen[k], -float(contact.dist.min()))
                geoms = contact.geom
                pairs = contact_sets.get(geoms.tobytes()) or contact_set(geoms)
                for pair in pairs:
                    touching[pair] = touching.get(pair, 0) + 1
        if mocap is not None:
            mocap_pos[:] = mocap[(k + 1) * nsub]
        mujoco.mj_kinematics(m, d)  # xpos, site_xpos of the new qpos (mj_step leaves those of the previous one)

    def contact_failure(self, k: int) -> bool:
        """After :meth:`physics` of period ``k``: whether the robot has now been in contact for more than
        ``CONTACT_FAILURE_FRACTION`` of the episode's physics steps, which is then this episode's ``failure``
        (state ``k + 1`` is the last one recorded)."""
        if self.contact_steps <= self.contact_limit:
            return False
        self.failure = (f"in contact for {self.contact_steps} of the episode's {self.total_physics_steps} physics "
                        f"steps by step {k + 1} (more than {CONTACT_FAILURE_FRACTION:.0%})")
        return True

    def finish(self, n_steps: int, wall: float, engine: str = "python") -> EpisodeResult:
        """The result of the ``n_steps`` control steps completed (states ``0..n_steps`` recorded; a failed plan's
        step counts in the planner times, not in the steps): the final tool-axis error (not after a failure),
        the metrics and copies of the trajectory; ``wall`` the episode's wall time [s]."""
        sim, failure = self.sim, self.failure
        sc, dt = sim.scene, sim.control.dt
        axis_error = None
        if sc.tool_axis is not None and sim.scenario.direction is not None and failure is None:
            axis = sim.data.xmat[sc.goal_body].reshape(3, 3) @ sc.tool_axis
            axis_error = float(np.arccos(np.clip(axis @ np.array(sim.scenario.direction), -1.0, 1.0)))
        # a failed call still took time: include it in the step-time statistics
        times = sim._times[:n_steps + self.failed_plan].copy()
        slip = None if self.base is None or sim._slip is None else sim._slip[:n_steps].copy()
        metrics = sim._metrics(n_steps, failure, self.contact_steps, axis_error, times, self.tolerance,
                               None if slip is None else float(slip.max(initial=0.0)), self.touching)
        goal = sim._goal_p[:n_steps + 1].copy()
        ee = sim._ee[:n_steps + 1].copy()
        return EpisodeResult(
            metrics=metrics, scenario=sim.scenario, params=self.params, dt=dt, t=dt * np.arange(n_steps + 1),
            q=sim._q[:n_steps + 1].copy(), qdot=sim._qdot[:n_steps + 1].copy(), qddot=sim._qddot[:n_steps].copy(),
            ee=ee, spheres=sim._spheres[:n_steps + 1].copy(), goal=goal,
            obstacles=sim._obstacle_rows[:n_steps + 1, :, :4].copy(), distance=np.linalg.norm(ee - goal, axis=1),
            clearance=sim._clear[:n_steps + 1].copy(), penetration=sim._pen[:n_steps].copy(), planner_time=times,
            wall_time=wall, status=int(self.status), observe=self.observe_mode, param_names=sim.table.names,
            u=None if self.base is None else sim._u[:n_steps + 1].copy(), slip=slip,
            capsules=sim._capsules[:n_steps + 1].copy() if len(sim.scene.capsule_sites) else None,
            capsule_radii=sim.scene.capsule_radii.copy() if len(sim.scene.capsule_sites) else None, engine=engine)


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
                control: ControlConfig = ControlConfig(), tolerance: float = DEFAULT_TOLERANCE,
                observe: str = "state", engine: str = "auto", camera: CameraConfig | None = None) -> EpisodeResult:
    """Run one episode of ``policy`` in ``scenario`` with ``params``.

    The scene of (policy.spec, scenario, control) is compiled on the first call and reused afterwards
    (a cache of the last 8), so calling this in a loop costs one episode per call.

    Args:
        policy: the planner (:class:`~fabgen.sim.policy.PlannerPolicy`, :class:`~fabgen.sim.policy.TreePolicy`).
        scenario: a :class:`Scenario`, a built-in scenario's name (generated with ``seed``) or a YAML path.
        params: parameter vector or ``{name: value}``; ``None``: the manual values.
        seed: seed of a generated scenario.
        control: control period, physics step and servo gains.
        tolerance: goal tolerance of ``success`` [m].
        observe: what the policy sees of the moving world, ``"state"``, ``"position"`` or ``"static"`` (module
            docstring).
        engine: ``"auto"``, ``"c"`` or ``"python"`` (:meth:`Simulator.run`).
        camera: the depth camera of ``observe="camera"`` (:meth:`Simulator.run`).
    """
    if not isinstance(scenario, Scenario):
        scenario = make_scenario(scenario, _robot(policy.spec, _spec_key(policy.spec)), seed, spec=policy.spec)
    return simulator_for(policy.spec, scenario, control).run(policy, params, tolerance=tolerance, observe=observe,
                                                             engine=engine, camera=camera)

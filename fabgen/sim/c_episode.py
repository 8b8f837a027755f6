"""One episode of :class:`fabgen.sim.episode.Simulator` run by the runner library in C (:mod:`fabgen.sim.c_runner`).

What it takes over is the loop of :meth:`~fabgen.sim.episode.Simulator.run`, from the first control period to
the last: recording, observing, planning, commanding and the physics sub-steps. What stays in Python is what
happens once per episode: the step's packed planner inputs (:meth:`fabgen.runtime.Planner.pack_steps`, packed
once per simulator, observation mode and planner layout; only the span of inputs that changes between steps is
copied per step), the hardware controller's noise (drawn by :class:`~fabgen.sim.episode._Episode` as for the
Python episode), the metrics (from the same trajectory buffers) and the failure messages. A progress callback
runs between chunks of periods: the runner stops at each checkpoint, Python records its state and calls it.

Which policies it runs: a compiled planner (:class:`~fabgen.sim.policy.PlannerPolicy`, whose library function it
calls). A symbolic policy (:class:`~fabgen.sim.policy.TreePolicy`) or any other Python policy runs the Python
episode. So does anything that needs Python between control periods (a global guidance layer, a camera, the
ROS bridge): those do not go through :meth:`Simulator.run`'s C path.

Exactness: the same arithmetic in the same order as the Python episode (the runner's C mirrors it; the base types'
formulas are written in scalars in both), so trajectories, costs and metrics agree to the bit except the planner
call times, which the C runner measures around the C call alone (``tests/test_c_episode.py``).
"""

from __future__ import annotations

import ctypes
from dataclasses import dataclass
from typing import TYPE_CHECKING, Callable

import mujoco
import numpy as np

from ..runtime.errors import Status
from .c_runner import FAILURES, EpisodeStruct, Runner

if TYPE_CHECKING:
    from .episode import Simulator, _Episode
    from .metrics import EpisodeMetrics

_INTC = np.intc


def _ptr(a: np.ndarray | None) -> int | None:
    return None if a is None else a.ctypes.data


@dataclass(frozen=True)
class PackedWorld:
    """A planner's packed inputs over an episode (:meth:`fabgen.runtime.Planner.pack_steps`): the vector of step 0
    (``base``), the span ``[offset, offset + block.shape[1])`` of entries that change between steps and its rows
    (one per state; ``block`` has one row when nothing changes), and the world kinds' counts."""

    base: np.ndarray
    offset: int
    block: np.ndarray
    counts: np.ndarray

    @classmethod
    def of(cls, planner, goals: np.ndarray, worlds: list) -> PackedWorld:
        rows, counts = planner.pack_steps(goals, worlds)
        changing = np.flatnonzero(np.any(rows != rows[:1], axis=0))
        if len(changing) == 0:
            return cls(rows[0].copy(), 0, np.zeros((1, 0)), counts)
        lo, hi = int(changing[0]), int(changing[-1]) + 1
        if hi > planner.input_offset("params") or lo < planner.input_offset("goal"):
            raise ValueError("the packed world of an episode changes outside the goal and world inputs")
        return cls(rows[0].copy(), lo, np.ascontiguousarray(rows[:, lo:hi]), counts)


@dataclass(frozen=True)
class ContactLabels:
    """The scene's contact labels as the runner counts them: the label index of each geom (robot labels first,
    in name order, so that comparing two robot labels' indices compares their names), which geoms are the
    robot's, and the names."""

    geom_label: np.ndarray
    geom_robot: np.ndarray
    names: tuple[str, ...]
    n_robot: int

    @classmethod
    def of(cls, labels: tuple[str, ...], robot: np.ndarray) -> ContactLabels:
        robot_names = sorted({name for name, r in zip(labels, robot) if r})
        others = sorted({name for name, r in zip(labels, robot) if not r} - set(robot_names))
        names = tuple(robot_names + others)
        index = {name: i for i, name in enumerate(names)}
        return cls(np.array([index[name] for name in labels], dtype=_INTC), np.asarray(robot, dtype=np.uint8),
                   names, len(robot_names))

    def touching(self, pair_steps: np.ndarray) -> dict[tuple[str, str], int]:
        """``{(robot link, what it touched): physics steps}`` from the runner's counts."""
        n = len(self.names)
        return {(self.names[i // n], self.names[i % n]): int(pair_steps.flat[i]) for i in np.flatnonzero(pair_steps)}


def _ints(a) -> np.ndarray:
    return np.ascontiguousarray(np.asarray(a).reshape(-1), dtype=_INTC)


def run(runner: Runner, packed: PackedWorld, sim: Simulator, episode: _Episode,
        progress: Callable[[int, EpisodeMetrics], None] | None, progress_every: int) -> int:
    """Run ``episode`` (prepared, the simulator reset) to its end in C; returns the index of its last recorded
    state, with the episode's failure, status, contact steps and touching pairs set as the Python loop sets
    them. Raises what the Python episode raises: a progress callback's exception, ``mujoco.FatalError``."""
    planner = episode.policy.planner
    scene, control = sim.scene, sim.control
    labels = sim.contact_labels()
    e = EpisodeStruct()
    keep: list[np.ndarray] = []   # every array the struct points to, alive until the episode ends

    def arr(a: np.ndarray | None) -> int | None:
        if a is not None:
            if not a.flags.c_contiguous:   # the C reads rows of the shape; a strided view would be misread
                raise ValueError(f"the episode in C got a strided array of shape {a.shape}")
            keep.append(a)
        return _ptr(a)

    inputs = packed.base.copy()
    off = planner.input_offset("params")
    inputs[off:off + len(episode.params)] = episode.params
    outputs = np.zeros(planner._n_out)
    e.model, e.data = sim.model._address, sim.data._address
    e.planner = ctypes.cast(planner._c_compute_packed, ctypes.c_void_p).value
    e.steps, e.substeps, e.dt = sim.steps, control.substeps, control.dt
    e.dof, e.n_velocity = scene.dof, sim.n_velocity
    e.inputs, e.counts, e.outputs = arr(inputs), arr(packed.counts), arr(outputs)
    e.q_offset, e.velocity_offset = planner.input_offset("q"), planner.input_offset("qdot")
    e.world, e.world_offset = arr(packed.block), packed.offset
    e.world_size, e.world_rows = packed.block.shape[1], len(packed.block)
    e.status_contact = int(Status.CONTACT)
    e.rec_q, e.rec_qdot, e.rec_qddot = arr(sim._q), arr(sim._qdot), arr(sim._qddot)
    e.rec_ee, e.rec_spheres, e.rec_capsules = arr(sim._ee), arr(sim._spheres), arr(sim._capsules)
    e.rec_pen, e.rec_times = arr(sim._pen), arr(sim._times)
    e.goal_body = int(scene.goal_body)
    sites, capsule_sites = sim.c_sites()
    e.sphere_sites, e.n_spheres = arr(sites), len(sites)
    e.capsule_sites, e.n_capsule_sites = arr(capsule_sites), len(capsule_sites)
    if sim.mocap_trajectory is not None:
        e.mocap, e.n_mocap = arr(sim.mocap_trajectory), sim.mocap_trajectory.shape[1]
    if episode.hardware is not None:
        e.hardware, e.latency = 1, episode.latency
        e.e_q, e.e_qdot, e.commands = arr(episode.e_q), arr(episode.e_qdot), arr(episode.commands)
        e.q_meas, e.qdot_meas = arr(episode.q_meas), arr(episode.qdot_meas)
    base = sim.base
    if base is not None:
        e.base_type = runner.bases.index(base.type.name) + 1
        e.n_base = episode.n_base
        e.base_qpos, e.base_dofs, e.base_actuators = arr(_ints(base.qpos)), arr(_ints(base.dofs)), \
            arr(_ints(base.actuators))
        e.arm_ctrl = arr(_ints(sim._arm_ctrl))
        e.base_offset, e.timestep = float(base.offset), float(base.timestep)
        e.base_bound = arr(np.ascontiguousarray(base.bound, dtype=float))
        e.u, e.u_cmd, e.rec_u = arr(episode.u), arr(episode.u_cmd), arr(sim._u)
        e.rec_slip = arr(sim._slip)
    pair_steps = np.zeros((labels.n_robot, len(labels.names)), dtype=_INTC)
    pair_stamp = np.zeros_like(pair_steps)
    e.geom_label, e.geom_robot = arr(labels.geom_label), arr(labels.geom_robot)
    e.n_robot_labels, e.n_labels = labels.n_robot, len(labels.names)
    e.pair_steps, e.pair_stamp = arr(pair_steps), arr(pair_stamp)
    e.contact_limit = episode.contact_limit

    checkpoint = progress_every if progress is not None else sim.steps
    k = 0
    while True:
        k = runner.run(e, k, min(checkpoint, sim.steps))
        if e.done:
            break
        # a progress checkpoint (k < steps): state k recorded, the metrics so far reported
        runner.record(e, k)
        episode.contact_steps, episode.touching = e.contact_steps, labels.touching(pair_steps)
        progress(k, episode.metrics_so_far(k))
        checkpoint += progress_every
    episode.status, episode.contact_steps = e.status, e.contact_steps
    episode.touching = labels.touching(pair_steps)
    n_steps, failure = e.n_steps, e.failure
    if failure == FAILURES["PLANNER_STATUS"]:
        episode.plan_failed(n_steps, e.status)
    elif failure == FAILURES["NONFINITE_OUTPUT"]:
        episode.plan_failed(n_steps)
    elif failure == FAILURES["CONTACT"]:
        episode.contact_failure(n_steps - 1)
    elif failure == FAILURES["MUJOCO_ERROR"]:
        raise mujoco.FatalError(e.error.decode(errors="replace"))
    elif failure:
        raise RuntimeError(f"the episode in C stopped at step {n_steps}: {e.error.decode(errors='replace')}")
    return n_steps

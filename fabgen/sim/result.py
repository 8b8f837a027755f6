"""What one episode leaves (:class:`EpisodeResult`): its metrics and its trajectory, the states of the steps run
and what the policy saw and returned at each, written to a compressed ``.npz`` by :meth:`EpisodeResult.save_npz`.

:class:`fabgen.sim.episode.Simulator` makes them; the tuner, :mod:`fabgen.sim.plot` and :mod:`fabgen.sim.render`
read them.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..params import parameter_table
from ..scenarios.scenario import Scenario
from .metrics import EpisodeMetrics


@dataclass
class EpisodeResult:
    """Metrics and trajectory of one episode; arrays hold the ``K + 1`` states of the ``K`` steps run.

    Attributes:
        metrics: the episode's metrics.
        scenario: the scenario run; ``params`` the parameter vector; ``dt`` the control period [s].
        t: (K + 1,) times [s]; ``q``, ``qdot``: (K + 1, dof) measured joint states.
        qddot: (K, n_velocity) planner outputs (joint accelerations; ``udot`` for a differential drive).
        ee: (K + 1, 3) goal-link positions; ``spheres``: (K + 1, S, 3) collision-sphere centres; ``capsules``:
            (K + 1, C, 2, 3) the ends of the collision capsules, ``capsule_radii`` (C,) their radii (both ``None``
            without capsules).
        goal: (K + 1, 3) goal positions; ``obstacles``: (K + 1, n, 4) obstacle centres and radii, at each step.
        distance: (K + 1,) goal distance [m]; ``clearance``: (K + 1,) clearance to every obstacle kind [m].
        penetration: (K,) deepest MuJoCo contact during each control period [m] (0 without contact).
        planner_time: (K,) wall time of each planner call [s]; ``wall_time`` of the whole episode [s].
        status: the policy's status of its last call.
        observe: what the policy observed (:data:`fabgen.sim.episode.OBSERVE_MODES`).
        param_names: the names of ``params``' entries (the planner's parameter table).
        u: (K + 1, n_velocity) the planner's velocity input at each state of a robot on a mobile base: the joint
            velocities of a holonomic one, ``u = (v, omega, qdot_arm)`` of a differential drive (whose ``qddot``
            holds ``udot``); ``None`` for a fixed base (its input is ``qdot``).
        slip: (K,) the largest lateral slip [m/s] of a differential drive's axle over each control period
            (:func:`fabgen.bases.diff_drive.lateral_slip`, absolute value), ``None`` for other bases.
        engine: the loop that ran the episode, ``"c"`` or ``"python"`` (:meth:`fabgen.sim.episode.Simulator.run`).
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
    goal: np.ndarray
    obstacles: np.ndarray
    distance: np.ndarray
    clearance: np.ndarray
    penetration: np.ndarray
    planner_time: np.ndarray
    wall_time: float
    status: int
    observe: str = "state"
    param_names: tuple[str, ...] = parameter_table(False).names
    u: np.ndarray | None = None
    slip: np.ndarray | None = None
    capsules: np.ndarray | None = None
    capsule_radii: np.ndarray | None = None
    engine: str = "python"

    @property
    def base_pose(self) -> np.ndarray | None:
        """(K + 1, 3) the base's planar pose ``(x, y, yaw)`` at each state (its reference point for a differential
        drive), ``None`` without a base."""
        return None if self.u is None else self.q[:, :3]

    def save_npz(self, path: str | Path) -> None:
        """Trajectory arrays plus ``metrics``, ``scenario`` (JSON strings) and the named parameters."""
        np.savez_compressed(
            path, t=self.t, q=self.q, qdot=self.qdot, qddot=self.qddot, ee=self.ee, spheres=self.spheres,
            distance=self.distance, clearance=self.clearance, penetration=self.penetration,
            planner_time=self.planner_time, params=self.params, param_names=np.array(self.param_names),
            goal=self.goal, obstacles=self.obstacles, observe=self.observe,
            **({} if self.u is None else {"u": self.u}), **({} if self.slip is None else {"slip": self.slip}),
            **({} if self.capsules is None else {"capsules": self.capsules, "capsule_radii": self.capsule_radii}),
            metrics=json.dumps(self.metrics.to_dict()), scenario=json.dumps(self.scenario.to_dict()))

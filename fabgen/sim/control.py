"""Low-level control: the planner's joint accelerations become velocity commands tracked by MuJoCo.

The scheme follows the paper's setup (acceleration control at a control period ``dt``, the reference harness
integrates the action into a velocity command of a velocity-controlled robot). At control step ``k`` the
planner sees the *measured* MuJoCo state ``(q_k, qdot_k)`` and returns ``qddot_k``; the command held over the
next period is::

    v_cmd = clip(qdot_k + dt * qddot_k, -v_max, v_max)          (v_max: the URDF velocity limits)

One velocity servo per actuated joint tracks it (MuJoCo ``velocity`` actuator)::

    tau = kv * (v_cmd - qdot)

With the ``implicitfast`` integrator the servo's damping ``-kv`` enters the implicit mass matrix
``M + h kv``, so a stiff gain stays stable at a coarse physics step ``h``; each physics step removes the
fraction ``h kv / (M_ii + h kv)`` of the velocity error (at the defaults ``h kv = 5``: 64 % for the Panda's
shoulder, ``M_ii = 2.9 kg m^2``, 53 % for the UR5's, > 99 % for the wrists), so the joint velocity follows
``v_cmd`` within a few milliseconds (measured: at most 0.005 rad/s off at the end of a period) and the
motion over one period is the semi-implicit Euler step of the planner's acceleration
(``q_{k+1} ~= q_k + dt * v_cmd``), as in the reference harness. Gravity is compensated exactly on every
robot body (MuJoCo ``gravcomp = 1``, a passive force outside the effort limits), like the gravity-compensated
torque control of a real arm, so the servo only has to produce the planned accelerations and contact forces.

The servo torque is not clipped to the URDF effort limits: the implicit integrator linearizes the servo as
the damper ``-kv``, and a clipped torque breaks that linearization (the velocity then overshoots every
physics step and oscillates, as measured on the Panda's wrist at its 12 N m limit).
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np


@dataclass(frozen=True)
class ControlConfig:
    """Timing and gains of the simulated low-level control.

    Attributes:
        dt: control period [s]: one planner call per period (the reference harness: 0.05 s).
        timestep: physics time step [s]; ``dt`` must be an integer multiple of it.
        kv: velocity-servo gain [N m s / rad] (or [N s / m] for prismatic joints).
        limit_velocity: clip the command to the URDF velocity limits.
    """

    dt: float = 0.05
    timestep: float = 0.005
    kv: float = 1000.0
    limit_velocity: bool = True

    @property
    def substeps(self) -> int:
        """Physics steps per control period."""
        n = round(self.dt / self.timestep)
        if n < 1 or abs(n * self.timestep - self.dt) > 1e-9 * self.dt:
            raise ValueError(f"control period dt = {self.dt} s is not a multiple of the physics time step "
                             f"{self.timestep} s")
        return n


def configure_physics(mj: mujoco.MjSpec, config: ControlConfig) -> None:
    """Physics options of the scheme: time step and the implicit integrator that makes the servo stable."""
    mj.option.timestep = config.timestep
    mj.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST


def add_velocity_servo(mj: mujoco.MjSpec, joint: str, config: ControlConfig, v_max: float) -> None:
    """One velocity actuator on ``joint``: ``tau = kv (ctrl - qdot)``, ``ctrl`` clipped to ``+-v_max``."""
    act = mj.add_actuator(name=f"servo_{joint}", target=joint, trntype=mujoco.mjtTrn.mjTRN_JOINT)
    act.set_to_velocity(kv=config.kv)
    if config.limit_velocity and np.isfinite(v_max) and v_max > 0:
        act.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
        act.ctrlrange = [-v_max, v_max]


def velocity_command(qdot: np.ndarray, qddot: np.ndarray, dt: float, out: np.ndarray) -> None:
    """``out = qdot + dt * qddot`` in place (``out`` is ``MjData.ctrl``; MuJoCo clips it to ctrlrange)."""
    np.multiply(qddot, dt, out=out)
    out += qdot

"""The simulated mobile base: velocity commands of its planar joints, and the lateral slip of a differential drive.

The scene (:mod:`fabgen.sim.scene`) puts the base on three joints at its reference frame, ``base_x`` (slide
along the world x axis), ``base_y`` (slide along y) and ``base_yaw`` (hinge about z), whose ``qpos`` are the
planner's ``(x, y, theta)``. The base is velocity-controlled, with a controller faster than a physics step:
:meth:`MobileBase.command` sets the base joints' ``qvel`` to the target velocity at the start of each physics
step and gives it to their velocity servos, ``tau = kv (ctrl - qvel)``, which hold it through the step against
the arm's reaction. The servos are far stiffer than the arm's: ``h kv = BASE_SERVO_STIFFNESS * M_ii``
(:func:`base_servo_gains`, ``M_ii`` the joint's diagonal of the joint-space inertia at the scene's reference
configuration, the whole robot's mass for ``x`` and ``y``), so with the ``implicitfast`` integrator the
velocity at the end of a step is the target up to about ``1 / BASE_SERVO_STIFFNESS`` of what the arm's reaction
alone would do to it: per physics step the pose stays within 1e-9 (m, rad) of its target with the arm moving
(the bound ``tests/test_mobile_scene.py::test_diff_drive_follows_the_integral_of_j_nh_u`` checks; docs/mobile.md
has the measured residuals), a base whose wheels never slip, as the planner assumes.

Why the velocity is set and not only tracked: MuJoCo's constraint solver (joint limits, contacts) works with the
explicit accelerations, in which a stiff servo's force ``kv (ctrl - qvel)`` on any tracking error is huge, while
the implicit integrator absorbs it; a stiff servo that had to track a turning base's changing target made the
solver misjudge the arm's joint limits (docs/mobile.md has by how much). With the velocity set, the servo's
explicit force is zero at the start of every step, and an arm joint driven into its limit passes it by as much
on a turning base as on a fixed base (``tests/test_mobile_scene.py::test_arm_joint_limits_hold_on_a_turning_base``
checks it). The base's velocity change is thereby an impulse on the base alone: the arm is carried along and
does not feel the base's acceleration as an inertial load. Contacts do not stop the base either: one that drives
into an obstacle penetrates it, which the episode counts as a collision.

How a base type moves its planar joints for a command, and how its velocity is read back, is the type's
(:mod:`fabgen.bases`: a differential drive's exact arc, its slip and the velocity recovery are in
:mod:`fabgen.bases.diff_drive`; a holonomic base takes its world velocity as it is).
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from ..bases import BASE_JOINTS, BaseSpec, BaseType, PlanarLimits

#: ``h kv / M_ii`` of the base's velocity servos (module docstring)
BASE_SERVO_STIFFNESS = 1e7


def base_servo_gains(inertia_diagonal: np.ndarray, timestep: float) -> np.ndarray:
    """Gains ``kv = BASE_SERVO_STIFFNESS * M_ii / h`` [N s/m, N m s/rad] of the base joints' servos, for their
    diagonal ``M_ii`` of the joint-space inertia and the physics time step ``h``."""
    return BASE_SERVO_STIFFNESS * np.asarray(inertia_diagonal, dtype=float) / timestep


def add_base_servo(mj: mujoco.MjSpec, joint: str, kv: float) -> None:
    """The velocity servo of a base joint, ``tau = kv (ctrl - qvel)``, unclipped (the command is clipped in
    ``(v, omega)``, see :meth:`MobileBase.clip`)."""
    act = mj.add_actuator(name=f"servo_{joint}", target=joint, trntype=mujoco.mjtTrn.mjTRN_JOINT)
    act.set_to_velocity(kv=kv)


@dataclass(frozen=True)
class MobileBase:
    """The base of a compiled scene: where its joints and servos are, and how to command them.

    Attributes:
        type: the base type (:mod:`fabgen.bases`), which says how its joints carry out a command.
        offset: the reference point's distance ahead of the axle [m] (0 for a holonomic base).
        max_velocity: bounds of ``|v|, |omega|`` (differential drive) or of each world velocity (holonomic).
        qpos, dofs, actuators: indices of ``base_x, base_y, base_yaw`` in ``qpos``, ``qvel`` and ``ctrl``.
        timestep: the physics time step [s].
        bound: the bounds of ``u``'s base entries (the type's, from ``max_velocity``).
    """

    type: BaseType
    offset: float
    max_velocity: PlanarLimits
    qpos: np.ndarray
    dofs: np.ndarray
    actuators: np.ndarray
    timestep: float
    bound: np.ndarray

    @classmethod
    def of(cls, model: mujoco.MjModel, base: BaseSpec) -> MobileBase:
        """The base of ``model``, a scene compiled with the base joints and :func:`add_base_servo` servos."""
        joints = [model.joint(name) for name in BASE_JOINTS]
        return cls(type=base.type, offset=base.reference_offset, max_velocity=base.max_velocity,
                   qpos=np.array([int(j.qposadr[0]) for j in joints]),
                   dofs=np.array([int(j.dofadr[0]) for j in joints]),
                   actuators=np.array([model.actuator(f"servo_{name}").id for name in BASE_JOINTS]),
                   timestep=float(model.opt.timestep),
                   bound=np.array([b for _, b, _ in base.type.velocity_bounds(base, list(BASE_JOINTS))]))

    def clip(self, u_base: np.ndarray) -> np.ndarray:
        """``u_base`` clipped to the base type's velocity bounds (``(v, omega)`` of a differential drive,
        ``(xdot, ydot, yawdot)`` of a holonomic base)."""
        return np.clip(np.asarray(u_base, dtype=float), -self.bound, self.bound)

    def command(self, data: mujoco.MjData, u_base: np.ndarray) -> None:
        """Set the base joints' velocity and servo commands for the next physics step from the base velocities
        ``u_base`` (clipped, :meth:`clip`; module docstring), as the base type carries them out from the current
        heading (:meth:`fabgen.bases.BaseType.joint_velocity`; call it before every physics step)."""
        u = self.clip(u_base)
        target = self.type.joint_velocity(float(data.qpos[self.qpos[2]]), u, self.offset, self.timestep)
        data.qvel[self.dofs] = target   # the step starts at the commanded velocity ...
        data.ctrl[self.actuators] = target   # ... and the servo holds it

    def velocity(self, data: mujoco.MjData, out: np.ndarray) -> None:
        """The base's entries of the planner's velocity from the simulated state, into ``out``
        (:meth:`fabgen.bases.BaseType.measured_velocity`)."""
        u = self.type.measured_velocity(float(data.qpos[self.qpos[2]]), data.qvel[self.dofs], self.offset,
                                        self.timestep)
        out[:len(u)] = u

    def slip(self, yaw_before: float, data: mujoco.MjData) -> float | None:
        """The base type's slip over the physics step that started at heading ``yaw_before`` and ended in
        ``data`` (:meth:`fabgen.bases.BaseType.slip`; None for a type without a constraint)."""
        return self.type.slip(yaw_before, data.qvel[self.dofs], self.offset, self.timestep)

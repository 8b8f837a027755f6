"""Low-level control: the planner's joint accelerations become velocity commands, tracked by MuJoCo.

The scheme follows the paper's setup (acceleration control at a control period ``dt``, the reference harness
integrates the action into a velocity command of a velocity-controlled robot). At control step ``k`` the
planner sees the *measured* state ``(q_k, qdot_k)`` and returns ``qddot_k``; the command held over a period is::

    v_cmd = clip(qdot_k + dt * qddot_k, -v_max, v_max)          (v_max: the URDF velocity limits)

Two low-level controllers track it (:attr:`ControlConfig.controller`).

``ideal`` (the default): an ideal servo. One velocity servo per actuated joint (MuJoCo ``velocity`` actuator)::

    tau = kv * (v_cmd - qdot)

With the ``implicitfast`` integrator the servo's damping ``-kv`` enters the implicit mass matrix
``M + h kv``, so a stiff gain stays stable at a coarse physics step ``h``; each physics step removes the
fraction ``h kv / (M_ii + h kv)`` of the velocity error (at the defaults ``h kv = 5``: 64 % for the Panda's
shoulder, ``M_ii = 2.9 kg m^2``, 53 % for the UR5's, > 99 % for the wrists), so the joint velocity follows
``v_cmd`` within a few milliseconds (docs/tuning.md has the error at the end of a period) and the
motion over one period is the semi-implicit Euler step of the planner's acceleration
(``q_{k+1} ~= q_k + dt * v_cmd``), as in the reference harness. Gravity is compensated exactly on every
robot body (MuJoCo ``gravcomp = 1``, a passive force outside the effort limits), like the gravity-compensated
torque control of a real arm, so the servo only has to produce the planned accelerations and contact forces.
The servo torque is not clipped to the URDF effort limits: the implicit integrator linearizes the servo as
the damper ``-kv``, and a clipped torque breaks that linearization (the velocity then overshoots every
physics step and oscillates: docs/tuning.md, "Low-level controllers").

``hardware``: a proxy of a real arm's joint velocity interface (:class:`HardwareModel`), each effect a
field of the model:

* the planner's command reaches the joints ``latency`` control periods late (a command computed from the state
  measured at ``t_k`` is applied over ``[t_{k+L}, t_{k+L+1})``; before the first one arrives the joints are
  commanded to stand still);
* the planner sees ``q + e_q`` and ``qdot + e_qdot``, Gaussian noise of standard deviations ``q_noise`` and
  ``qdot_noise``, drawn from ``numpy.random.default_rng([noise_seed, scenario seed])``: the same episode
  gets the same noise, another scenario seed other noise; the velocity command is integrated from the
  measured (noisy) velocity, as on the robot;
* the controller's own gains: a joint velocity PI controller, which is a joint impedance controller on the
  integrated command ``q_ref`` (``q_ref' = v_cmd``, starting at the start pose)::

      tau = K (q_ref - q) + D (v_cmd - qdot) + g(q)        clipped to +-tau_max (the URDF effort limits)

  with the gravity compensation ``g(q)`` inside the limit, as a real arm's motors produce it (MuJoCo
  ``actuatorgravcomp``); simulated as a MuJoCo ``intvelocity`` actuator (gain ``K``, its activation is
  ``q_ref``) plus a ``velocity`` actuator (gain ``D``, implicit in the integrator, so the damping is stable
  at the 5 ms physics step), their sum clamped per joint (``actfrcrange``). ``q_ref`` stays within the
  joint's range;
* joint friction (MuJoCo ``frictionloss``, a Coulomb friction torque), viscous joint damping (``damping``)
  and the motors' reflected rotor inertia (``armature``).

The values of the Panda (:data:`PANDA_HARDWARE`) and where they come from:

* ``tau_max`` = 87 N m (joints 1-4), 12 N m (joints 5-7): the URDF's effort limits, Franka's data sheet values;
* ``K`` = 600, 600, 600, 600, 250, 150, 50 N m / rad and ``D`` = 50, 50, 50, 50, 30, 25, 15 N m s / rad: the
  joint impedance gains of Franka's joint impedance example controller (libfranka, franka_ros); the gains of
  Franka's own joint velocity controller are not published, so these stand in for them;
* friction 0.27, 0.44, 0.32, 0.64, 0.42, 0.15, 0.28 N m: half the amplitude ``phi_1`` of the sigmoidal friction
  model identified by Gaz et al., "Dynamic Identification of the Franka Emika Panda Robot With Retrieval of
  Feasible Parameters Using Penalty-Based Optimization", RA-L 2019 (its saturated Coulomb level);
* armature 0.61, 0.61, 0.46, 0.46, 0.21, 0.21, 0.21 kg m^2: the reflected rotor inertias Franka gives for the
  FR3 (Drake's ``franka_description``), taken as the Panda's;
* damping 0.1 N m s / rad per joint: a guess (the identified friction model has no viscous term of its own);
* latency 1 control period (50 ms at the paper's 20 Hz), ``q_noise`` 1e-4 rad, ``qdot_noise`` 1e-3 rad/s:
  guesses of the order of a planner running on a separate computer, a joint encoder's noise and a filtered
  finite-difference velocity, not data sheet values.

Another robot gets the same structure with values scaled from the Panda's by each joint's effort limit
``tau_max`` (guesses): ``K = 7 tau_max / rad``, ``D = 0.6 tau_max s / rad``, friction ``0.005 tau_max``,
armature ``tau_max / 150 kg m^2 / (N m)``, damping 0.1 N m s / rad. A mobile base keeps its own servos; the
hardware controller models an arm on a fixed base.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:   # MuJoCo is imported by the functions that build a scene: the options need none of it
    import mujoco

#: the low-level controllers (module docstring)
CONTROLLERS = ("ideal", "hardware")
#: the robot's collision geometry in the simulation (:mod:`fabgen.sim.scene`): the URDF's, or the spec's spheres
COLLISION_MODELS = ("urdf", "spheres")


class ControlError(ValueError):
    """A control setting that cannot be used (the message names the field and the fix)."""


@dataclass(frozen=True)
class JointHardware:
    """The hardware values of one robot's joints, in the planner's joint order (module docstring).

    Attributes:
        stiffness: ``K`` [N m / rad] of the PI controller (the gain of the integrated velocity error).
        damping_gain: ``D`` [N m s / rad] (the gain of the velocity error).
        friction: Coulomb friction torque [N m] (MuJoCo ``frictionloss``).
        damping: viscous joint damping [N m s / rad] (MuJoCo ``damping``).
        armature: reflected rotor inertia [kg m^2] (MuJoCo ``armature``).
    """

    stiffness: tuple[float, ...]
    damping_gain: tuple[float, ...]
    friction: tuple[float, ...]
    damping: tuple[float, ...]
    armature: tuple[float, ...]


#: the Panda's joint values (module docstring for their sources)
PANDA_HARDWARE = JointHardware(
    stiffness=(600.0, 600.0, 600.0, 600.0, 250.0, 150.0, 50.0),
    damping_gain=(50.0, 50.0, 50.0, 50.0, 30.0, 25.0, 15.0),
    friction=(0.27, 0.44, 0.32, 0.64, 0.42, 0.15, 0.28),
    damping=(0.1,) * 7,
    armature=(0.61, 0.61, 0.46, 0.46, 0.21, 0.21, 0.21),
)
#: per N m of effort limit: the scaling rule of another robot's joints (module docstring)
STIFFNESS_PER_EFFORT, DAMPING_GAIN_PER_EFFORT, FRICTION_PER_EFFORT, ARMATURE_PER_EFFORT = 7.0, 0.6, 0.005, 1 / 150
#: viscous damping of every joint of another robot [N m s / rad]
JOINT_DAMPING = 0.1


@dataclass(frozen=True)
class HardwareModel:
    """What the ``hardware`` controller adds to the ideal servo (module docstring).

    Attributes:
        latency: control periods between the state a command is computed from and the period it is applied in
            (an integer >= 0).
        q_noise: standard deviation of the noise on the measured joint positions [rad].
        qdot_noise: standard deviation of the noise on the measured joint velocities [rad/s].
        noise_seed: the first entry of the noise generator's seed (the scenario's seed is the second).
        joints: the joint values; ``None``: :data:`PANDA_HARDWARE` for the Panda, the effort-limit rule for
            another robot.
    """

    latency: int = 1
    q_noise: float = 1e-4
    qdot_noise: float = 1e-3
    noise_seed: int = 0
    joints: JointHardware | None = None

    def __post_init__(self) -> None:
        if isinstance(self.latency, bool) or not isinstance(self.latency, int) or self.latency < 0:
            raise ControlError(f"hardware.latency: control periods of delay, an integer >= 0, got {self.latency!r}")
        for name in ("q_noise", "qdot_noise"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
                raise ControlError(f"hardware.{name}: a standard deviation, a finite number >= 0, got {value!r}")

    def noise(self, scenario_seed: int | None) -> np.random.Generator:
        """The noise generator of an episode of the scenario of ``scenario_seed`` (``None``, a scenario file: 0)."""
        return np.random.default_rng([self.noise_seed, 0 if scenario_seed is None else scenario_seed])

    def resolve(self, robot_name: str, joint_names: list[str], effort: np.ndarray) -> JointHardware:
        """The joint values of a robot whose joints have the effort limits ``effort`` [N m]; a clear error for a
        joint without a finite positive limit, or values of another joint count."""
        effort = np.asarray(effort, dtype=float)
        bad = [name for name, e in zip(joint_names, effort) if not (math.isfinite(e) and e > 0)]
        if bad:
            raise ControlError(f"controller 'hardware' clips each joint's torque to its URDF effort limit, and joints "
                               f"{', '.join(bad)} of {robot_name} have none (<limit effort=...>); add the limits to "
                               f"the URDF, or use the ideal controller")
        joints = self.joints
        if joints is None and robot_name == "panda" and len(effort) == len(PANDA_HARDWARE.stiffness):
            joints = PANDA_HARDWARE
        if joints is None:
            joints = JointHardware(tuple(STIFFNESS_PER_EFFORT * effort), tuple(DAMPING_GAIN_PER_EFFORT * effort),
                                   tuple(FRICTION_PER_EFFORT * effort), (JOINT_DAMPING,) * len(effort),
                                   tuple(ARMATURE_PER_EFFORT * effort))
        for name, values in asdict(joints).items():
            if len(values) != len(effort) or not all(math.isfinite(v) and v >= 0 for v in values):
                raise ControlError(f"hardware.joints.{name}: {len(effort)} finite values >= 0 (one per joint of "
                                   f"{robot_name}), got {values!r}")
        return joints


@dataclass(frozen=True)
class ControlConfig:
    """Timing, gains and the low-level controller of the simulation.

    Attributes:
        dt: control period [s]: one planner call per period (the reference harness: 0.05 s).
        timestep: physics time step [s]; ``dt`` must be an integer multiple of it.
        kv: velocity-servo gain of the ideal controller [N m s / rad] (or [N s / m] for prismatic joints).
        limit_velocity: clip the command to the URDF velocity limits.
        contact_pairs: sphere obstacles and planes collide with the robot through explicit contact pairs (the
            same contacts as MuJoCo's broadphase, found faster; :mod:`fabgen.sim.scene`); False: every pair
            through the broadphase.
        controller: ``"ideal"`` (the velocity servo) or ``"hardware"`` (:class:`HardwareModel`).
        hardware: the hardware controller's model (used when ``controller == "hardware"``).
        collision: the robot's collision geometry (:data:`COLLISION_MODELS`): ``"urdf"``, the URDF's
            ``<collision>`` elements (the spec's spheres where a mesh is missing or unreadable), or ``"spheres"``,
            the spec's collision spheres on every link, the planner's own model of the robot
            (:mod:`fabgen.sim.scene`).
    """

    dt: float = 0.05
    timestep: float = 0.005
    kv: float = 1000.0
    limit_velocity: bool = True
    contact_pairs: bool = True
    controller: str = "ideal"
    hardware: HardwareModel = field(default_factory=HardwareModel)
    collision: str = "urdf"

    def __post_init__(self) -> None:
        if self.controller not in CONTROLLERS:
            raise ControlError(f"controller: expected one of {', '.join(CONTROLLERS)}, got {self.controller!r}")
        if self.collision not in COLLISION_MODELS:
            raise ControlError(f"collision: expected one of {', '.join(COLLISION_MODELS)}, got {self.collision!r}")

    @property
    def substeps(self) -> int:
        """Physics steps per control period."""
        n = round(self.dt / self.timestep)
        if n < 1 or abs(n * self.timestep - self.dt) > 1e-9 * self.dt:
            raise ValueError(f"control period dt = {self.dt} s is not a multiple of the physics time step "
                             f"{self.timestep} s")
        return n

    @property
    def is_hardware(self) -> bool:
        """Whether the hardware controller is used."""
        return self.controller == "hardware"

    def describe(self) -> dict:
        """The controller as plain data: its name, and the hardware model's fields for ``hardware``."""
        if not self.is_hardware:
            return {"controller": self.controller}
        return {"controller": self.controller, **asdict(self.hardware)}


def configure_physics(mj: mujoco.MjSpec, config: ControlConfig) -> None:
    """Physics options of the scheme: time step and the implicit integrator that makes the servo stable."""
    import mujoco

    mj.option.timestep = config.timestep
    mj.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST


def add_velocity_servo(mj: mujoco.MjSpec, joint: str, config: ControlConfig, v_max: float) -> None:
    """One velocity actuator on ``joint``: ``tau = kv (ctrl - qdot)``, ``ctrl`` clipped to ``+-v_max``."""
    import mujoco

    act = mj.add_actuator(name=f"servo_{joint}", target=joint, trntype=mujoco.mjtTrn.mjTRN_JOINT)
    act.set_to_velocity(kv=config.kv)
    if config.limit_velocity and np.isfinite(v_max) and v_max > 0:
        act.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
        act.ctrlrange = [-v_max, v_max]


def add_hardware_joint(mj: mujoco.MjSpec, joint, joints: JointHardware, i: int, effort: float,
                       config: ControlConfig, v_max: float) -> None:
    """The hardware controller of joint ``joint`` (an ``MjsJoint``, the ``i``-th of the planner's): its
    friction, damping, armature and torque limit (gravity compensation inside it), and the PI controller's
    damping actuator ``servo_NAME`` (``D (ctrl - qdot)``); :func:`add_hardware_integrators` adds the
    integrators after every servo, so that ``ctrl[:dof]`` are the servos as for the ideal controller."""
    import mujoco

    joint.frictionloss = joints.friction[i]
    joint.damping = [joints.damping[i], 0.0, 0.0]   # the linear (viscous) coefficient
    joint.armature = joints.armature[i]
    joint.actfrclimited = mujoco.mjtLimited.mjLIMITED_TRUE
    joint.actfrcrange = [-effort, effort]
    joint.actgravcomp = True
    act = mj.add_actuator(name=f"servo_{joint.name}", target=joint.name, trntype=mujoco.mjtTrn.mjTRN_JOINT)
    act.set_to_velocity(kv=joints.damping_gain[i])
    if config.limit_velocity and np.isfinite(v_max) and v_max > 0:
        act.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
        act.ctrlrange = [-v_max, v_max]


def add_hardware_integrators(mj: mujoco.MjSpec, names: list[str], joints: JointHardware,
                             ranges: list[tuple[float, float] | None], config: ControlConfig,
                             v_max: list[float]) -> None:
    """The PI controller's integral part of every joint: an ``intvelocity`` actuator ``integral_NAME``, force
    ``K (act - q)`` with ``act' = ctrl`` (``act`` is ``q_ref``, kept within the joint's range when it has one)."""
    import mujoco

    for i, name in enumerate(names):
        act = mj.add_actuator(name=f"integral_{name}", target=name, trntype=mujoco.mjtTrn.mjTRN_JOINT)
        act.set_to_intvelocity(kp=joints.stiffness[i], kv=0.0)
        if ranges[i] is not None:
            act.actlimited = mujoco.mjtLimited.mjLIMITED_TRUE
            act.actrange = list(ranges[i])
        if config.limit_velocity and np.isfinite(v_max[i]) and v_max[i] > 0:
            act.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
            act.ctrlrange = [-v_max[i], v_max[i]]


def velocity_command(qdot: np.ndarray, qddot: np.ndarray, dt: float, out: np.ndarray) -> None:
    """``out = qdot + dt * qddot`` in place (``out`` is ``MjData.ctrl``; MuJoCo clips it to ctrlrange)."""
    np.multiply(qddot, dt, out=out)
    out += qdot

"""The MuJoCo scene: the planner's robot model, obstacles, an optional table and the servos.

The body tree is built with ``mujoco.MjSpec`` directly from the Pinocchio model that fabgen's forward
kinematics walks (``Robot.full_model``), so simulated and planned kinematics agree to rounding:

* one MuJoCo body per Pinocchio joint, placed at the joint placement relative to its parent's body and named
  after its child link; an actuated joint becomes a hinge (revolute, continuous) or slide (prismatic) joint
  on the joint axis, with the URDF limits; a locked joint (the Panda's fingers) becomes a welded body at its
  locked value, so ``qpos`` holds exactly the actuated joints, in the planner's order;
* every other URDF link (fixed joints: ``panda_link8``, ``panda_hand``, ...) becomes a joint-less child
  body at its frame placement, so every link of the planner exists as a body (``MjData.xpos``, ``xmat``);
* inertias are Pinocchio's (fixed links already merged into their joint's body); every robot body has
  ``gravcomp = 1`` (gravity is compensated, see :mod:`fabgen.sim.control`). A massless body that moves (the
  virtual links of a planar or omnidirectional base: one prismatic/revolute joint per massless link) gets the
  minimal inertia :data:`MIN_BODY_MASS`, :data:`MIN_BODY_INERTIA` in the scene only (MuJoCo refuses a moving
  body whose mass or inertia is below ``mjMINVAL`` = 1e-15; the planner never sees inertias);
* collision geometry (:attr:`fabgen.sim.control.ControlConfig.collision`): ``"urdf"`` (the default) is the URDF's
  ``<collision>`` elements as Pinocchio's geometry model loads them (boxes, spheres, cylinders, capsules, and meshes
  in any format coal reads; how the meshes are found, read and handed to MuJoCo: :mod:`fabgen.sim.collision_meshes`).
  A mesh whose file is missing, or that coal cannot read (or that has no triangles), leaves its link to the spec's
  collision spheres (every ``collision_spheres`` entry of the link, ``obstacles: false`` ones included) as sphere
  geoms, with one :class:`SceneWarning` that names the links and the files and the links left without any
  collision geometry (no sphere on them). ``"spheres"``: the spec's collision spheres are the robot's only
  collision geometry (no URDF geometry, no mobile base box), the planner's own model of the robot. Visual meshes
  are not loaded; the collision geometry is drawn;
* the planner's collision spheres are sites (``sphere_sites``, the spheres that avoid obstacles), used by the
  clearance metrics, and every collision sphere is also a translucent drawn geom (``drawn_spheres``, geom group
  :data:`SPHERE_GROUP`, which MuJoCo's viewer hides by default and :func:`fabgen.sim.render.render_episode`
  shows; no contact, no mass);
* every geom that can touch has a contact label (``Scene.geom_labels``): a robot geom its URDF link (the
  geometry's own link, also where Pinocchio merged a fixed link into its joint's body), obstacles ``obstacle i``,
  planes ``plane i``, boxes ``box i`` and ``table`` (the episode's per-pair contact counts use them);
* obstacles are sphere geoms: static ones on the world body, moving ones on mocap bodies (``mocap="true"``,
  one per moving obstacle) whose position the episode runner sets before every physics step from the
  obstacle's motion; planes are plane geoms (infinite half-spaces for contacts, drawn 3 m wide), boxes and the
  table static box geoms, so contacts are real MuJoCo contacts. Robot geoms collide with obstacles, planes,
  boxes and the table only; the robot's self-collision is left to the planner's self-collision leaves and not
  simulated. The robot's base link is fixed to the world body, as the table, planes, boxes and static
  obstacles are, and MuJoCo never collides two geoms that are both fixed to the world (or mocap bodies): a base
  resting on the table (the ``table`` scenario's, top at the base height) is no contact;
* which pairs MuJoCo tests (:attr:`fabgen.sim.control.ControlConfig.contact_pairs`, default on): the sphere
  obstacles and the planes collide with the robot through explicit contact pairs, one per robot collision geom
  and obstacle (``<contact><pair>``), minus the pairs of two geoms fixed to the world, which are exactly the
  pairs MuJoCo's broadphase would test; boxes and the table keep the broadphase (``contype``/``conaffinity``
  bits: robot geoms ``contype`` 1, obstacles ``conaffinity`` 1), and a world without them turns it off (robot
  geoms ``contype`` 0). An explicit pair has the contact parameters of two default geoms (MuJoCo's defaults
  for both), so the contacts, and the episodes, are bit for bit those of the broadphase
  (``tests/test_fast_trials.py``); docs/tuning.md ("Faster trials") says what it saves. Off: every pair through
  the broadphase.

A robot on a mobile base (``Robot.base``) has its base joints ``base_x``, ``base_y`` (slides along the world x
and y axes) and ``base_yaw`` (a hinge about z) first, unlimited, each with the stiff velocity servo of
:mod:`fabgen.sim.mobile` that receives the world velocity of the base's command (``Scene.base``); the base body
carries the description's mass and inertia (on ``base_yaw``, Pinocchio's) and a box geom of its footprint that
collides with obstacles like the arm's geoms; its drive wheels are drawn (no collision: the planar joints carry
the base). The world z = 0 is the floor, drawn 20 m x 20 m and never colliding (a scenario gives it to the
planner and to the contacts as a plane).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field

import mujoco
import numpy as np
import pinocchio as pin

from ..bases import BASE_JOINTS
from ..robot import Robot, package_dirs_for
from ..scenarios.scenario import Table
from ..spec import PlannerSpec
from ..world import by_port
from .collision_meshes import MESH_LOADER, UnusableMesh, add_mesh, usable_collision_urdf
from .control import (ControlConfig, ControlError, add_hardware_integrators, add_hardware_joint, add_velocity_servo,
                      configure_physics)
from .mobile import MobileBase, add_base_servo, base_servo_gains

#: collision bits: robot geoms touch obstacle geoms, nothing else touches anything
ROBOT_CONTYPE, ROBOT_CONAFFINITY = 1, 0
OBSTACLE_CONTYPE, OBSTACLE_CONAFFINITY = 0, 1
#: geom groups (MuJoCo's viewer shows groups 0-2 by default): the drawn collision spheres are in SPHERE_GROUP
ROBOT_GROUP, OBSTACLE_GROUP, SPHERE_GROUP = 1, 2, 4
#: mass [kg] and principal moments of inertia [kg m^2] (at the joint origin) of a massless moving body: far
#: above MuJoCo's floor ``mjMINVAL`` (1e-15), so the joint-space inertia stays well conditioned, and well below
#: a robot's bodies (the lightest body of the shipped Panda, UR5 and xArm7 scenes is a Panda finger, 0.015 kg;
#: their arm links weigh 0.17 kg and more), so the simulated dynamics do not change noticeably
MIN_BODY_MASS = 1e-3
MIN_BODY_INERTIA = 1e-6


class SceneError(ValueError):
    """A robot model that cannot be turned into a MuJoCo scene."""


class SceneWarning(UserWarning):
    """Collision geometry of the URDF that the scene replaced by the spec's spheres (module docstring)."""


@dataclass
class Scene:
    """A compiled MuJoCo model and the indices that tie it to the planner.

    Attributes:
        model: the compiled model.
        joint_names: actuated joints, in the planner's order; ``qpos[:dof]`` and ``qvel[:dof]`` are theirs.
        link_bodies: link name -> body id, for every link of the robot.
        goal_body: body id of the spec's goal link.
        tool_axis: tool axis in the goal link's frame (``None`` without an orientation goal).
        sphere_sites: site ids of the spec's collision spheres that take part in obstacle avoidance.
        sphere_radii: their radii [m].
        obstacle_geoms: geom ids of the obstacles, in scenario order.
        obstacles: (n, 4) obstacle centres (at the start) and radii.
        obstacle_mocap: (n,) mocap index (``MjData.mocap_pos`` row) of each obstacle, -1 for a static one.
        plane_geoms, box_geoms: geom ids of the planes and boxes, in scenario order (the table is ``table``).
        other_geoms: geom ids of the other world kinds' objects by port (``capsules``), in scenario order.
        robot_geoms: boolean mask over geoms: True for the robot's collision geoms.
        geom_labels: the contact label of each geom, by geom id (module docstring; ``""`` for a geom that never
            touches anything: the floor, drawn spheres, wheels).
        drawn_spheres: geom ids of the drawn collision spheres, in ``spec.collision_spheres`` order.
        unusable_meshes: the URDF's collision meshes that the scene could not use (their links have the spec's
            spheres instead).
        base: the mobile base's joints, servos and commands (``None`` for a fixed base).
        capsule_sites: (C, 2) site ids of the ends of the spec's collision capsules; ``capsule_radii`` (C,).
    """

    model: mujoco.MjModel
    joint_names: list[str]
    link_bodies: dict[str, int]
    goal_body: int
    tool_axis: np.ndarray | None
    sphere_sites: np.ndarray
    sphere_radii: np.ndarray
    obstacle_geoms: np.ndarray
    obstacles: np.ndarray
    robot_geoms: np.ndarray
    obstacle_mocap: np.ndarray
    plane_geoms: np.ndarray
    box_geoms: np.ndarray
    geom_labels: tuple[str, ...]
    drawn_spheres: np.ndarray
    unusable_meshes: tuple[UnusableMesh, ...]
    base: MobileBase | None = None
    other_geoms: dict[str, np.ndarray] = field(default_factory=dict)
    capsule_sites: np.ndarray = field(default_factory=lambda: np.zeros((0, 2), dtype=int))
    capsule_radii: np.ndarray = field(default_factory=lambda: np.zeros(0))

    @property
    def dof(self) -> int:
        return len(self.joint_names)


def _quat(R: np.ndarray) -> np.ndarray:
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(R, dtype=float).reshape(9))
    return q


def _place(element, M: pin.SE3) -> None:
    element.pos = np.array(M.translation, dtype=float)
    element.quat = _quat(np.array(M.rotation))


def _full_configuration(robot: Robot) -> np.ndarray:
    """Configuration of the full Pinocchio model with the locked joints at their values (others neutral)."""
    full = robot.full_model
    q = pin.neutral(full)
    for name, value in robot.locked.items():
        jm = full.joints[full.getJointId(name)]
        if jm.nq == 2:
            q[jm.idx_q:jm.idx_q + 2] = [np.cos(value), np.sin(value)]
        else:
            q[jm.idx_q] = value
    return q


def _joint_axis(jm) -> tuple[str, np.ndarray]:
    """('hinge' | 'slide', unit axis in the joint frame) of a 1-DoF Pinocchio joint."""
    jd = jm.createData()
    q = np.zeros(jm.nq)
    if jm.nq == 2:
        q[0] = 1.0
    jm.calc(jd, q)
    S = np.array(jd.S).reshape(6)
    lin, ang = S[:3], S[3:]
    if np.linalg.norm(ang) > 1e-12:
        return "hinge", ang / np.linalg.norm(ang)
    if np.linalg.norm(lin) > 1e-12:
        return "slide", lin / np.linalg.norm(lin)
    raise SceneError(f"joint {jm.shortname()} has no motion axis")


def _collision_model(robot: Robot) -> tuple[pin.GeometryModel, list[UnusableMesh]]:
    """The URDF's collision geometry, placed relative to the joints of ``robot.full_model``, and the collision
    meshes left out of it (missing, unreadable or without triangles).

    Pinocchio reads the URDF's text with every mesh at the file :func:`fabgen.robot.resolve_mesh` finds and the
    missing ones left out (:func:`fabgen.sim.collision_meshes.usable_collision_urdf`); when it cannot (a mesh it
    cannot read), the meshes are read one by one and the geometry is read without the unusable ones.

    Raises:
        SceneError: geometry that cannot be loaded even so, naming the URDF and the fix.
    """
    dirs = package_dirs_for(robot.urdf)
    text, unusable = usable_collision_urdf(robot.urdf, dirs)
    try:
        geometry = pin.buildGeomFromUrdfString(robot.full_model, text, pin.COLLISION, mesh_loader=MESH_LOADER)
    except (ValueError, RuntimeError):
        text, unusable = usable_collision_urdf(robot.urdf, dirs, read=True)
        try:
            geometry = pin.buildGeomFromUrdfString(robot.full_model, text, pin.COLLISION, mesh_loader=MESH_LOADER)
        except (ValueError, RuntimeError) as e:
            raise SceneError(f"URDF {robot.urdf}: its collision geometry cannot be loaded ({str(e).strip()}); fix "
                             "its <collision> elements (or replace them with primitive shapes), or simulate the "
                             "spec's spheres for every link (--collision spheres)") from None
    frames = robot.full_model.frames
    for i in reversed(range(len(geometry.geometryObjects))):   # a mesh coal read without a triangle
        obj = geometry.geometryObjects[i]
        if obj.meshPath and getattr(obj.geometry, "num_tris", 1) == 0:
            unusable.append(UnusableMesh(frames[obj.parentFrame].name, obj.meshPath, "has no triangles"))
            geometry.removeGeometryObject(obj.name)
    return geometry, unusable


def _add_geometry(mj: mujoco.MjSpec, body, obj, meshes: dict[str, str]) -> None:
    """One Pinocchio geometry object as a MuJoCo collision geom of ``body`` (module docstring)."""
    g = obj.geometry
    kind = type(g).__name__
    geom = body.add_geom(name=obj.name, contype=ROBOT_CONTYPE, conaffinity=ROBOT_CONAFFINITY,
                         group=ROBOT_GROUP, rgba=[0.85, 0.85, 0.9, 1.0])
    _place(geom, obj.placement)
    if kind == "Box":
        geom.type = mujoco.mjtGeom.mjGEOM_BOX
        geom.size = np.array(g.halfSide, dtype=float)
    elif kind == "Sphere":
        geom.type = mujoco.mjtGeom.mjGEOM_SPHERE
        geom.size = [g.radius, 0, 0]
    elif kind in ("Cylinder", "Capsule"):
        geom.type = mujoco.mjtGeom.mjGEOM_CYLINDER if kind == "Cylinder" else mujoco.mjtGeom.mjGEOM_CAPSULE
        geom.size = [g.radius, g.halfLength, 0]
    elif obj.meshPath:
        geom.type = mujoco.mjtGeom.mjGEOM_MESH
        geom.meshname = add_mesh(mj, obj, meshes)
    else:
        raise SceneError(f"collision geometry {obj.name} of type {kind} is not supported "
                         "(meshes, boxes, spheres, cylinders and capsules are)")


def _sphere_geom(body, name: str, sphere, *, collides: bool) -> None:
    """A spec collision sphere on its link's body: a collision geom of the robot, or drawn only (translucent, in
    :data:`SPHERE_GROUP`); massless either way (the inertias are Pinocchio's)."""
    body.add_geom(name=name, type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[sphere.radius, 0, 0], pos=list(sphere.offset),
                  contype=ROBOT_CONTYPE if collides else 0, conaffinity=ROBOT_CONAFFINITY if collides else 0,
                  group=ROBOT_GROUP if collides else SPHERE_GROUP, density=0.0,
                  rgba=[0.85, 0.85, 0.9, 1.0] if collides else [0.2, 0.6, 1.0, 0.3])


def _capsule_geom(body, name: str, capsule, *, collides: bool) -> None:
    """A spec collision capsule on its link's body, as :func:`_sphere_geom` makes a sphere."""
    body.add_geom(name=name, type=mujoco.mjtGeom.mjGEOM_CAPSULE, size=[capsule.radius, 0, 0],
                  fromto=[*capsule.start, *capsule.end],
                  contype=ROBOT_CONTYPE if collides else 0, conaffinity=ROBOT_CONAFFINITY if collides else 0,
                  group=ROBOT_GROUP if collides else SPHERE_GROUP, density=0.0,
                  rgba=[0.85, 0.85, 0.9, 1.0] if collides else [0.2, 0.6, 1.0, 0.3])


def _unusable_warning(robot: Robot, unusable: list[UnusableMesh], covered: set[str]) -> str:
    """The one warning about the meshes a scene could not use (:class:`SceneWarning`)."""
    links = list(dict.fromkeys(u.link for u in unusable))
    what = "; ".join(f"{u.link}: {u.file} {u.reason}" for u in unusable)
    stand_in = [link for link in links if link in covered]
    bare = [link for link in links if link not in covered]
    text = f"robot {robot.name}: the collision meshes of {', '.join(links)} cannot be used in the simulation ({what})"
    if stand_in:
        text += f"; the spec's collision spheres stand in for {', '.join(stand_in)}"
    if bare:
        text += (f"; {', '.join(bare)} {'has' if len(bare) == 1 else 'have'} no sphere in the spec and so no "
                 "collision geometry in the simulation")
    return text + "; fix the mesh files, or simulate the spec's spheres for every link (--collision spheres)"


def _add_collision_geometry(mj: mujoco.MjSpec, robot: Robot, spec: PlannerSpec, config: ControlConfig,
                            joint_bodies: dict[int, object], links: dict[str, object]) -> tuple[dict[str, str],
                                                                                                list[UnusableMesh]]:
    """The robot's collision geoms (module docstring); returns geom name -> link, and the meshes not used."""
    labels: dict[str, str] = {}
    unusable: list[UnusableMesh] = []
    stand_in: set[str] = {s.link for s in spec.collision_spheres} | {c.link for c in spec.collision_capsules}
    if config.collision == "urdf":
        geometry, unusable = _collision_model(robot)
        frames = robot.full_model.frames
        meshes: dict[str, str] = {}
        for obj in geometry.geometryObjects:
            _add_geometry(mj, joint_bodies[obj.parentJoint], obj, meshes)
            labels[obj.name] = frames[obj.parentFrame].name
        if robot.base is not None:
            labels[_add_base_geometry(links[robot.base.description.link], robot)] = robot.base.description.link
        if unusable:
            warnings.warn(_unusable_warning(robot, unusable, stand_in), SceneWarning, stacklevel=3)
        stand_in &= {u.link for u in unusable}
    for i, s in enumerate(spec.collision_spheres):
        if s.link in stand_in:
            name = f"collision_sphere{i}_{s.link}"
            _sphere_geom(links[s.link], name, s, collides=True)
            labels[name] = s.link
    for i, c in enumerate(spec.collision_capsules):
        if c.link in stand_in:
            name = f"collision_capsule{i}_{c.link}"
            _capsule_geom(links[c.link], name, c, collides=True)
            labels[name] = c.link
    return labels, unusable


def _add_robot(mj: mujoco.MjSpec, robot: Robot, config: ControlConfig) -> tuple[dict[str, object], dict[int, object]]:
    """The robot's bodies, joints and servos; returns link name -> MjsBody and Pinocchio joint id -> MjsBody."""
    full = robot.full_model
    data = full.createData()
    q_full = _full_configuration(robot)
    pin.forwardKinematics(full, data, q_full)  # data.liMi: locked joints at their value
    if robot.base is not None:   # the base joints' servo gains from their inertia (the base's dofs come first)
        joint_inertia = np.diag(pin.crba(full, full.createData(), q_full))[:len(BASE_JOINTS)]
        gains = dict(zip(BASE_JOINTS, base_servo_gains(joint_inertia, config.timestep)))
    hardware = None
    if config.is_hardware:   # the joint values of the hardware controller (fabgen.sim.control)
        if robot.base is not None:
            raise SceneError(f"controller 'hardware' models an arm's joint interface on a fixed base; {robot.name} is "
                             "on a mobile base: use the ideal controller")
        effort = np.array([full.effortLimit[full.joints[full.getJointId(n)].idx_v] for n in robot.joint_names])
        try:
            hardware = config.hardware.resolve(robot.name, list(robot.joint_names), effort)
        except ControlError as e:
            raise SceneError(str(e)) from None
        limits: list[tuple[float, float] | None] = []
    frames = full.frames
    joint_link: dict[int, str] = {}  # joint id -> link whose frame is the joint frame
    for f in frames:
        parent = frames[f.parentFrame]
        if (f.type == pin.FrameType.BODY and parent.type == pin.FrameType.JOINT
                and f.placement.isIdentity(1e-12)):
            joint_link[f.parentJoint] = f.name
    joint_body = {0: mj.worldbody}
    links: dict[str, object] = {}
    for j in range(1, full.njoints):
        name = full.names[j]
        body = joint_body[int(full.parents[j])].add_body(name=joint_link.get(j, f"{name}_body"), gravcomp=1.0)
        joint_body[j] = body
        if name in robot.joint_names:
            _place(body, full.jointPlacements[j])
            kind, axis = _joint_axis(full.joints[j])
            jnt = body.add_joint(name=name, axis=axis, type=(mujoco.mjtJoint.mjJNT_HINGE if kind == "hinge"
                                                             else mujoco.mjtJoint.mjJNT_SLIDE))
            jm = full.joints[j]
            if robot.base is not None and name in BASE_JOINTS:   # unbounded, driven by the base's servo
                add_base_servo(mj, name, float(gains[name]))
                jnt.limited = mujoco.mjtLimited.mjLIMITED_FALSE
            else:
                if jm.nq == 1:  # continuous joints (nq = 2) stay unlimited
                    jnt.limited = mujoco.mjtLimited.mjLIMITED_TRUE
                    jnt.range = [full.lowerPositionLimit[jm.idx_q], full.upperPositionLimit[jm.idx_q]]
                v_max = float(full.velocityLimit[jm.idx_v])
                if hardware is None:
                    add_velocity_servo(mj, name, config, v_max)
                else:
                    i = robot.joint_names.index(name)
                    add_hardware_joint(mj, jnt, hardware, i, float(effort[i]), config, v_max)
                    limits.append(tuple(jnt.range) if jm.nq == 1 else None)
        else:  # locked: welded at its value
            _place(body, data.liMi[j])
        inertia = full.inertias[j]
        if inertia.mass > 0:
            I = np.array(inertia.inertia)
            body.explicitinertial = True
            body.mass = float(inertia.mass)
            body.ipos = np.array(inertia.lever, dtype=float)
            body.fullinertia = [I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2]]
        elif name in robot.joint_names:   # a massless moving body: the scene's minimal inertia
            body.explicitinertial = True
            body.mass = MIN_BODY_MASS
            body.ipos = np.zeros(3)
            body.inertia = [MIN_BODY_INERTIA] * 3
        if j in joint_link:
            links[joint_link[j]] = body
    for f in frames:  # links on fixed joints
        if f.type == pin.FrameType.BODY and f.name not in links:
            if f.name == "world" and f.parentJoint == 0 and f.placement.isIdentity(1e-12):
                links[f.name] = mj.worldbody  # a URDF link named after (and placed at) the world frame
                continue
            body = joint_body[f.parentJoint].add_body(name=f.name, gravcomp=1.0)
            _place(body, f.placement)
            links[f.name] = body
    if hardware is not None:   # the integrators after every servo: ctrl[:dof] are the servos
        add_hardware_integrators(mj, list(robot.joint_names), hardware, limits, config,
                                 [float(full.velocityLimit[full.joints[full.getJointId(n)].idx_v])
                                  for n in robot.joint_names])
    return links, joint_body


def _add_base_geometry(body, robot: Robot) -> str:
    """The base body's box (a collision geom of the robot, whose name is returned) and its two drive wheels (drawn
    only), in the base frame (the middle of the axle on the floor)."""
    desc = robot.base.description
    body.add_geom(name=f"{desc.link}_box", type=mujoco.mjtGeom.mjGEOM_BOX, size=0.5 * np.array(desc.body_size),
                  pos=list(desc.body_center), contype=ROBOT_CONTYPE, conaffinity=ROBOT_CONAFFINITY, group=ROBOT_GROUP,
                  rgba=[0.85, 0.45, 0.1, 1.0], density=0.0)   # the mass is the body's (Pinocchio's)
    axis_y = [np.sqrt(0.5), -np.sqrt(0.5), 0.0, 0.0]   # a cylinder's z axis turned onto y
    for side, y in (("left", 0.5 * desc.wheel_separation), ("right", -0.5 * desc.wheel_separation)):
        body.add_geom(name=f"{desc.link}_wheel_{side}", type=mujoco.mjtGeom.mjGEOM_CYLINDER,
                      size=[desc.wheel_radius, 0.02, 0.0], pos=[0.0, y, desc.wheel_radius], quat=axis_y, contype=0,
                      conaffinity=0, group=ROBOT_GROUP, rgba=[0.1, 0.1, 0.1, 1.0], density=0.0)
    return f"{desc.link}_box"


def _world_geom(parent, port: str, i: int, row, at_origin: bool = False) -> str:
    """The geom of object ``i`` of a world kind (:meth:`fabgen.world.WorldKind.add_geom`), named ``<slot><i>``,
    colliding with the robot's geoms; its name."""
    kind = by_port(port)
    name = f"{kind.slot}{i}"
    try:
        kind.add_geom(parent, name, row, at_origin=at_origin, contype=OBSTACLE_CONTYPE,
                      conaffinity=OBSTACLE_CONAFFINITY, group=OBSTACLE_GROUP)
    except ValueError as e:
        raise SceneError(f"{kind.slot} {i}: {e}") from None
    return name


def _fixed_bodies(body, fixed: bool = True) -> set[str]:
    """Names of ``body`` (a fixed one when ``fixed``) and its descendants that have no joint between them and
    the world: the world body, bodies welded to it, mocap bodies (MuJoCo collides no two geoms of these)."""
    fixed = fixed and not body.joints
    names = {body.name} if fixed else set()
    for child in body.bodies:
        names |= _fixed_bodies(child, fixed)
    return names


def _explicit_pairs(mj: mujoco.MjSpec, robot_geoms: list[str], obstacles: list[str]) -> None:
    """Contact pairs of every robot geom and every geom named in ``obstacles`` (sphere obstacles, planes), except
    pairs of two geoms fixed to the world; those obstacles leave the broadphase (``conaffinity`` 0), and the robot
    geoms too (``contype`` 0) when no obstacle geom is left in it (module docstring)."""
    fixed = _fixed_bodies(mj.worldbody)
    body_of = {g.name: body.name for body in [mj.worldbody, *mj.worldbody.find_all(mujoco.mjtObj.mjOBJ_BODY)]
               for g in body.geoms}
    wanted, robot = set(obstacles), set(robot_geoms)
    pairing = [g for g in mj.geoms if g.name in wanted]
    for name in robot_geoms:
        for g in pairing:
            if body_of[name] not in fixed or body_of[g.name] not in fixed:
                mj.add_pair(geomname1=name, geomname2=g.name)
    for g in pairing:
        g.conaffinity = 0
    if not any(g.conaffinity for g in mj.geoms):   # nothing left for the broadphase to find
        for g in mj.geoms:
            if g.name in robot:
                g.contype = 0


def build_scene(robot: Robot, spec: PlannerSpec, *, obstacles: np.ndarray | None = None, table: Table | None = None,
                control: ControlConfig = ControlConfig(), moving=None, planes: np.ndarray | None = None,
                boxes: np.ndarray | None = None, world: dict[str, np.ndarray] | None = None,
                props: tuple = ()) -> Scene:
    """Compile the MuJoCo scene of ``robot`` (the robot of ``spec``) with its world.

    Args:
        robot: the planner's robot (``load_robot_for(spec)``).
        spec: the planner spec (collision spheres, goal link and tool axis).
        obstacles: (n, 4) array of sphere centres x, y, z (at the start) and radii [m]; radius <= 0 rows are
            skipped.
        table: an optional table.
        control: physics time step, servo gains and the robot's collision geometry (``control.collision``).
        moving: (n,) booleans, True for an obstacle that moves (a mocap body); ``None``: all static.
        planes: (k, 4) half-spaces ``nx, ny, nz, d`` (free side ``n . p >= d``).
        boxes: (k, 7) boxes: centre, half extents, yaw about z.
        world: rows at rest of the other world kinds by port (``{"capsules": (k, 13)}``), static geoms colliding
            through the broadphase.
        props: convex objects (:class:`fabgen.mesh.Prop`), static mesh geoms ``prop<i>`` colliding through the
            broadphase (MuJoCo collides a mesh as its convex hull: these are convex).
    """
    mj = mujoco.MjSpec()
    mj.modelname = f"fabgen_{spec.name}"
    mj.compiler.degree = False
    configure_physics(mj, control)
    mj.visual.global_.offwidth = 1280
    mj.visual.global_.offheight = 960
    links, joint_bodies = _add_robot(mj, robot, control)
    labels, unusable = _add_collision_geometry(mj, robot, spec, control, joint_bodies, links)
    for i, s in enumerate(spec.obstacle_spheres()):
        links[s.link].add_site(name=f"sphere{i}_{s.link}", pos=list(s.offset), size=[s.radius, 0, 0],
                               group=SPHERE_GROUP, rgba=[0.2, 0.6, 1.0, 0.3])
    for i, s in enumerate(spec.collision_spheres):
        _sphere_geom(links[s.link], f"drawn_sphere{i}_{s.link}", s, collides=False)
    for i, c in enumerate(spec.collision_capsules):
        for end, at in (("a", c.start), ("b", c.end)):
            links[c.link].add_site(name=f"capsule{i}{end}_{c.link}", pos=list(at), group=SPHERE_GROUP)
        _capsule_geom(links[c.link], f"drawn_capsule{i}_{c.link}", c, collides=False)
    mj.worldbody.add_light(pos=[0, 0, 3], dir=[0, 0, -1], type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL)
    obst = np.zeros((0, 4)) if obstacles is None else np.asarray(obstacles, dtype=float).reshape(-1, 4)
    moves = np.zeros(len(obst), dtype=bool) if moving is None else np.asarray(moving, dtype=bool).reshape(-1)
    if len(moves) != len(obst):
        raise SceneError(f"moving has {len(moves)} entries for {len(obst)} obstacles")
    keep = by_port("obstacles").in_use(obst)   # a disabled slot (radius <= 0) has no geom
    obst, moves = obst[keep], moves[keep]
    for i, (row, m) in enumerate(zip(obst, moves)):
        if m:   # a mocap body at the start position; the geom at its origin
            body = mj.worldbody.add_body(name=f"obstacle{i}", mocap=True, pos=list(by_port("obstacles").position(row)))
            _world_geom(body, "obstacles", i, row, at_origin=True)
        else:
            _world_geom(mj.worldbody, "obstacles", i, row)
    rows = {"planes": planes, "boxes": boxes, **(world or {})}
    rows = {port: np.zeros((0, by_port(port).stride)) if r is None else by_port(port).rows(r)
            for port, r in rows.items()}
    named = {port: [_world_geom(mj.worldbody, port, i, row) for i, row in enumerate(r)] for port, r in rows.items()}
    for port, names in {"obstacles": [f"obstacle{i}" for i in range(len(obst))], **named}.items():
        labels.update({name: f"{by_port(port).slot} {i}" for i, name in enumerate(names)})
    labels["table"] = "table"
    for i, prop in enumerate(props):
        vertices, faces = prop.mesh()
        mj.add_mesh(name=f"prop{i}_mesh", uservert=vertices.ravel().tolist(), userface=faces.ravel().tolist())
        mj.worldbody.add_geom(name=f"prop{i}", type=mujoco.mjtGeom.mjGEOM_MESH, meshname=f"prop{i}_mesh",
                              contype=OBSTACLE_CONTYPE, conaffinity=OBSTACLE_CONAFFINITY, group=OBSTACLE_GROUP,
                              rgba=[0.35, 0.65, 0.4, 1.0])
        labels[f"prop{i}"] = f"prop {i} ({prop.shape})"
    plane_rows, box_rows = rows["planes"], rows["boxes"]
    if table is not None:
        lx, ly, th = table.size
        mj.worldbody.add_geom(name="table", type=mujoco.mjtGeom.mjGEOM_BOX, size=[lx / 2, ly / 2, th / 2],
                              pos=[table.center[0], table.center[1], table.top - th / 2],
                              contype=OBSTACLE_CONTYPE, conaffinity=OBSTACLE_CONAFFINITY, group=OBSTACLE_GROUP,
                              rgba=[0.6, 0.45, 0.3, 1.0])
    robot_geoms = [g.name for g in mj.geoms if g.contype == ROBOT_CONTYPE and g.group == ROBOT_GROUP]
    if control.contact_pairs:
        _explicit_pairs(mj, robot_geoms, [f"obstacle{i}" for i in range(len(obst))]
                        + [f"plane{i}" for i in range(len(plane_rows))])
    floor = 0.0 if table is None else min(0.0, table.top - table.size[2])
    # drawn only, never collides; a mobile base's floor is at z = 0 and as large as its scenarios
    size, centre = ([2.0, 2.0, 0.1], [0.4, 0.0, floor]) if robot.base is None else ([10.0, 10.0, 0.1], [0.0, 0.0, 0.0])
    mj.worldbody.add_geom(name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=size, pos=centre,
                          contype=0, conaffinity=0, rgba=[0.8, 0.8, 0.8, 1.0])
    try:
        model = mj.compile()
    except ValueError as e:
        raise SceneError(f"MuJoCo could not compile the scene of {robot.name}: {e}") from None
    names = [model.joint(i).name for i in range(model.njnt)]
    if names != list(robot.joint_names):
        raise SceneError(f"MuJoCo joint order {names} differs from the planner's {robot.joint_names}")
    link_bodies = {name: model.body(name).id for name in links}
    orient = spec.goal.orientation
    return Scene(
        model=model,
        joint_names=list(robot.joint_names),
        link_bodies=link_bodies,
        goal_body=link_bodies[spec.goal.link],
        tool_axis=None if orient is None else np.array(orient.axis, dtype=float),
        sphere_sites=np.array([model.site(f"sphere{i}_{s.link}").id for i, s in enumerate(spec.obstacle_spheres())],
                              dtype=int),
        sphere_radii=np.array([s.radius for s in spec.obstacle_spheres()], dtype=float),
        obstacle_geoms=np.array([model.geom(f"obstacle{i}").id for i in range(len(obst))], dtype=int),
        obstacles=obst,
        robot_geoms=np.isin(np.arange(model.ngeom), [model.geom(name).id for name in robot_geoms]),
        obstacle_mocap=np.array([model.body_mocapid[model.body(f"obstacle{i}").id] if m else -1
                                 for i, m in enumerate(moves)], dtype=int),
        plane_geoms=np.array([model.geom(f"plane{i}").id for i in range(len(plane_rows))], dtype=int),
        box_geoms=np.array([model.geom(f"box{i}").id for i in range(len(box_rows))], dtype=int),
        geom_labels=tuple(labels.get(model.geom(i).name, "") for i in range(model.ngeom)),
        drawn_spheres=np.array([model.geom(f"drawn_sphere{i}_{s.link}").id
                                for i, s in enumerate(spec.collision_spheres)], dtype=int),
        unusable_meshes=tuple(unusable),
        base=None if robot.base is None else MobileBase.of(model, robot.base),
        other_geoms={port: np.array([model.geom(n).id for n in names], dtype=int) for port, names in named.items()
                     if port not in ("planes", "boxes")},
        capsule_sites=np.array([[model.site(f"capsule{i}{end}_{c.link}").id for end in "ab"]
                                for i, c in enumerate(spec.collision_capsules)], dtype=int).reshape(-1, 2),
        capsule_radii=np.array([c.radius for c in spec.collision_capsules], dtype=float),
    )

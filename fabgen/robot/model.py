"""The robot model: a robot loaded with Pinocchio (:func:`load_robot`) and its symbolic forward kinematics in
CasADi (:class:`Robot`).

A robot is given by an example-robot-data name (``panda``, ``ur5``, ``xarm7``, ... ; see
:func:`~fabgen.robot.sources.available_robots`) or by a URDF path. The actuated joints are chosen by name;
every other movable joint is locked at a reference value (the Panda's fingers, for instance), with Pinocchio's
``buildReducedModel``. Joint limits come from the model.

Forward kinematics walks Pinocchio's kinematic tree of the reduced model symbolically::

    oMi[j] = oMi[parent(j)] * jointPlacement[j] * X_j(q_j)          (joints)
    oMf    = oMi[parentJoint(f)] * placement(f)                      (frames, incl. fixed links)

with X_j a rotation about the joint axis (revolute, continuous) or a translation along it (prismatic).
The configuration ``q`` has one coordinate per actuated joint (the angle for continuous joints, which
Pinocchio stores as ``(cos, sin)``; :meth:`Robot.pinocchio_q` converts).

A mobile manipulator is the arm mounted on a planar base (:mod:`fabgen.bases`, the spec's ``base``
section): one Pinocchio model whose first three joints are ``base_x`` (prismatic along the world x axis),
``base_y`` (prismatic along y) and ``base_yaw`` (revolute about z), unbounded, that place the base's reference
frame; the base body (the description's ``link``, its box mass and inertia) hangs on ``base_yaw``,
``reference_offset`` behind the reference frame, and the arm's root link is attached to it at the mount pose
(Pinocchio's ``appendModel``), so ``q = (x, y, yaw, q_arm)`` and the FK walker treats the base coordinates as
any joint.
"""

from __future__ import annotations

import math
import os
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Sequence

import numpy as np
import pinocchio as pin

from ..bases import BASE_JOINTS, BaseSpec
from .errors import RobotError
from .sources import resolve_urdf
from .urdf_check import check_urdf

if TYPE_CHECKING:   # the symbolic kinematics import CasADi when they are built: a tuner of a built planner
    import casadi as ca   # needs none


def _build_model(urdf: Path) -> pin.Model:
    """The Pinocchio model of a checked URDF; what Pinocchio still refuses becomes a :class:`RobotError`."""
    check_urdf(urdf)
    try:
        return pin.buildModelFromUrdf(str(urdf))
    except (ValueError, RuntimeError) as e:
        raise RobotError(f"URDF {urdf}: Pinocchio cannot build a model from it ({e}); its URDF parser's "
                         "messages above say why") from None


@dataclass(frozen=True)
class _JointStep:
    """One moving joint of the reduced model, as the FK walker needs it."""

    name: str
    parent: int               # parent joint id (0 = universe)
    rotation: np.ndarray      # placement in the parent joint frame
    translation: np.ndarray
    kind: str                 # "revolute" | "prismatic"
    axis: np.ndarray          # unit axis in the joint frame
    continuous: bool          # Pinocchio stores (cos, sin)


def _skew(u: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -u[2], u[1]], [u[2], 0.0, -u[0]], [-u[1], u[0], 0.0]])


def _axis_rotation(axis: np.ndarray, c: ca.SX, s: ca.SX) -> ca.SX:
    """Rotation by angle theta (c = cos, s = sin) about a unit axis: R = I + s [u]x + (1 - c) [u]x^2."""
    import casadi as ca

    for k in range(3):  # exact, cheap forms for the coordinate axes
        if abs(abs(axis[k]) - 1.0) < 1e-12:
            s = s * np.sign(axis[k])
            i, j = (k + 1) % 3, (k + 2) % 3
            R = ca.SX.zeros(3, 3)
            R[k, k] = 1
            R[i, i] = c
            R[j, j] = c
            R[i, j] = -s
            R[j, i] = s
            return R
    K = _skew(axis)
    return ca.DM.eye(3) + s * ca.DM(K) + (1 - c) * ca.DM(K @ K)


#: half-width of the range that :meth:`Robot.random_configuration` samples an unbounded coordinate in, by kind
#: (the base's x and y [m], its yaw [rad])
UNBOUNDED_SAMPLING = {"prismatic": 1.0, "revolute": math.pi}


@dataclass
class Robot:
    """A robot reduced to its actuated joints, with symbolic forward kinematics.

    Attributes:
        name: the robot name or URDF stem.
        urdf: path of the URDF file.
        model: Pinocchio model reduced to the actuated joints.
        full_model: the model as loaded (all joints), used to build the simulation scene.
        joint_names: actuated joints, in the order of ``q``.
        locked: locked joints of ``full_model`` and the values they are held at.
        q_min, q_max: joint limits from the model ([-pi, pi] for continuous joints, -inf/inf for the base
            coordinates; see :attr:`limited`).
        base: the planar base the arm is mounted on (``None``: a fixed base); its coordinates
            :data:`~fabgen.bases.BASE_JOINTS` are the first three of ``q``.
    """

    name: str
    urdf: Path
    model: pin.Model
    full_model: pin.Model
    joint_names: list[str]
    locked: dict[str, float]
    q_min: np.ndarray
    q_max: np.ndarray
    _steps: list[_JointStep] = field(repr=False, default_factory=list)
    base: BaseSpec | None = None

    @property
    def dof(self) -> int:
        return len(self.joint_names)

    @property
    def limited(self) -> np.ndarray:
        """Per actuated joint: True when it has position limits. Continuous joints have none (their
        q_min/q_max of -pi/pi only bound random sampling), nor have the base coordinates (q_min/q_max
        -inf/inf)."""
        return np.array([not st.continuous for st in self._steps]) & np.isfinite(self.q_min) & np.isfinite(self.q_max)

    @property
    def prismatic(self) -> np.ndarray:
        """Per actuated joint: True for a prismatic joint (its coordinate in metres), False for a revolute one."""
        return np.array([st.kind == "prismatic" for st in self._steps], dtype=bool)

    @property
    def frame_names(self) -> list[str]:
        """Every frame name of the reduced model (links, fixed frames, joints), once each, universe excluded;
        a name that a link and a joint share means the link (see :meth:`frame_id`)."""
        return list(dict.fromkeys(f.name for f in self.model.frames if f.name != "universe"))

    @property
    def link_names(self) -> list[str]:
        """Frames that are URDF links (bodies), the valid names for collision spheres and goals."""
        return [f.name for f in self.model.frames if f.type == pin.FrameType.BODY]

    def frame_id(self, name: str, what: str = "link") -> int:
        """Id of frame ``name`` of the reduced model, resolved by kind.

        A URDF may give a link and a joint the same name (z1's fixed joint and link ``gripperStator``,
        so100's joint and link ``gripper``), so Pinocchio has several frames of that name. A link (body frame)
        of that name is meant first (collision spheres and goals name links); otherwise the one frame of that
        name (a joint frame). Raises a :class:`RobotError` listing the valid links when no frame has the
        name, or when several frames of the same kind have it.
        """
        matches = [i for i, f in enumerate(self.model.frames) if f.name == name]
        bodies = [i for i in matches if self.model.frames[i].type == pin.FrameType.BODY]
        chosen = bodies if bodies else matches
        if len(chosen) == 1:
            return chosen[0]
        if not chosen:
            raise RobotError(f"unknown {what} {name!r} for robot {self.name}; valid links: "
                             f"{', '.join(self.link_names)}")
        kinds = ", ".join(str(self.model.frames[i].type) for i in chosen)
        raise RobotError(f"{what} {name!r} of robot {self.name} is ambiguous: {len(chosen)} frames have the name "
                         f"({kinds}); rename one of them in the URDF")

    def check_link(self, link: str, what: str = "link") -> None:
        """Raise a :class:`RobotError` listing the valid links when ``link`` is not a frame of the robot."""
        self.frame_id(link, what)

    # --- symbolic kinematics ------------------------------------------------------------------------
    def joint_poses(self, q: ca.SX) -> list[tuple[ca.SX, ca.SX]]:
        """World placements (R, p) of every joint frame of the reduced model, index = joint id."""
        import casadi as ca

        if q.shape != (self.dof, 1):
            raise ValueError(f"q has shape {q.shape}, expected ({self.dof}, 1)")
        poses: list[tuple[ca.SX, ca.SX]] = [(ca.SX.eye(3), ca.SX.zeros(3, 1))]
        for i, st in enumerate(self._steps):
            Rp, pp = poses[st.parent]
            R0 = Rp @ ca.DM(st.rotation) if st.parent else ca.SX(ca.DM(st.rotation))
            p0 = pp + Rp @ ca.DM(st.translation) if st.parent else ca.SX(ca.DM(st.translation))
            if st.kind == "revolute":
                R = R0 @ _axis_rotation(st.axis, ca.cos(q[i]), ca.sin(q[i]))
                p = p0
            else:
                R = R0
                p = p0 + R0 @ (ca.DM(st.axis) * q[i])
            poses.append((R, p))
        return poses

    def frame_pose(self, q: ca.SX, frame: str, poses: list | None = None) -> tuple[ca.SX, ca.SX]:
        """World rotation (3x3) and position (3x1) of ``frame`` as CasADi SX of ``q``."""
        import casadi as ca

        f = self.model.frames[self.frame_id(frame, "frame")]
        Rj, pj = (poses or self.joint_poses(q))[f.parentJoint]
        return Rj @ ca.DM(f.placement.rotation), pj + Rj @ ca.DM(f.placement.translation)

    def sphere_states(self, spheres: Sequence, qs: np.ndarray) -> np.ndarray:
        """``(len(qs), S, 4)``: centre ``p_l(q) + R_l(q) offset`` [m] and radius of each collision sphere (a spec's
        :class:`~fabgen.spec.CollisionSphere`: ``link``, ``offset``, ``radius``) at each configuration, from the
        planner's forward kinematics (:meth:`fk_function` of the spheres' links, made once per set of links)."""
        links = list(dict.fromkeys(s.link for s in spheres))
        cache = self.__dict__.setdefault("_sphere_fk", {})
        fk = cache.get(tuple(links))
        if fk is None:
            fk = cache[tuple(links)] = self.fk_function(links)
        out = np.zeros((len(qs), len(spheres), 4))
        out[:, :, 3] = [s.radius for s in spheres]
        for n, q in enumerate(np.asarray(qs, dtype=float)):
            poses = fk(q)
            frame = {link: (np.array(poses[2 * k]), np.array(poses[2 * k + 1]).ravel()) for k, link in enumerate(links)}
            for m, s in enumerate(spheres):
                R, p = frame[s.link]
                out[n, m, :3] = p + R @ np.array(s.offset, dtype=float)
        return out

    def fk_function(self, frames: Sequence[str] | None = None) -> ca.Function:
        """CasADi Function q -> (R_f, p_f) for each distinct frame (all frames by default), outputs
        interleaved in first-occurrence order."""
        import casadi as ca

        frames = list(dict.fromkeys(frames or self.frame_names))
        q = ca.SX.sym("q", self.dof)
        poses = self.joint_poses(q)
        outs, names = [], []
        for fr in frames:
            R, p = self.frame_pose(q, fr, poses)
            outs += [R, p]
            names += [f"R_{fr}", f"p_{fr}"]
        return ca.Function("fk", [q], outs, ["q"], names)

    # --- numeric helpers ----------------------------------------------------------------------------
    def pinocchio_q(self, q: np.ndarray) -> np.ndarray:
        """Our coordinates -> Pinocchio's configuration of the reduced model ((cos, sin) for continuous)."""
        q = np.asarray(q, dtype=float).reshape(self.dof)
        out = []
        for qi, st in zip(q, self._steps):
            out += [np.cos(qi), np.sin(qi)] if st.continuous else [qi]
        return np.array(out)

    def sampling_box(self) -> tuple[np.ndarray, np.ndarray]:
        """(low, high) per coordinate: the joint limits (continuous joints [-pi, pi]); an unbounded coordinate
        (the base's) within :data:`UNBOUNDED_SAMPLING` of 0."""
        half = np.array([UNBOUNDED_SAMPLING[st.kind] for st in self._steps])
        finite = np.isfinite(self.q_min) & np.isfinite(self.q_max)
        return np.where(finite, self.q_min, -half), np.where(finite, self.q_max, half)

    def random_configuration(self, rng: np.random.Generator) -> np.ndarray:
        """A uniform sample in :meth:`sampling_box` (inside the joint limits)."""
        return rng.uniform(*self.sampling_box())

    def neutral(self) -> np.ndarray:
        """Mid-range configuration (0 for an unbounded coordinate)."""
        low, high = self.sampling_box()
        return 0.5 * (low + high)


def _classify(jm) -> tuple[str, bool]:
    short = jm.shortname()
    if short.startswith("JointModelRUB") or "RevoluteUnbounded" in short:
        return "revolute", True
    if short.startswith("JointModelR") and ("Revolute" in short or re.fullmatch(r"JointModelR[XYZ]", short)):
        return "revolute", False
    if short.startswith("JointModelP") and ("Prismatic" in short or re.fullmatch(r"JointModelP[XYZ]", short)):
        return "prismatic", False
    raise RobotError(f"joint type {short} is not supported (revolute, continuous, prismatic and fixed are)")


def _reduced_model(full: pin.Model, lock_ids: list[int], q_ref: np.ndarray) -> pin.Model:
    """``full`` with the joints ``lock_ids`` locked at ``q_ref`` (Pinocchio's ``buildReducedModel``), also when
    a joint shares its name with another frame (a link of the same name).

    Pinocchio looks joints up by name while it reduces and refuses a name that several frames have, so such
    joints are renamed in a copy of the model for the reduction and get their names back afterwards (the
    locked ones become fixed-joint frames of their own name).
    """
    work = pin.Model(full)
    taken = {f.name for f in full.frames}
    renamed: dict[str, str] = {}
    for j in range(1, full.njoints):
        name = full.names[j]
        if sum(f.name == name for f in full.frames) > 1:
            tmp = f"{name}#joint"
            while tmp in taken:
                tmp += "#"
            taken.add(tmp)
            renamed[tmp] = name
            work.names[j] = tmp
            for i, f in enumerate(work.frames):
                if f.type == pin.FrameType.JOINT and f.name == name and f.parentJoint == j:
                    frame = work.frames[i]
                    frame.name = tmp
                    work.frames[i] = frame
    reduced = pin.buildReducedModel(work, lock_ids, q_ref)
    for j in range(1, reduced.njoints):
        reduced.names[j] = renamed.get(reduced.names[j], reduced.names[j])
    for i, f in enumerate(reduced.frames):
        if f.name in renamed:
            frame = reduced.frames[i]
            frame.name = renamed[f.name]
            reduced.frames[i] = frame
    return reduced


def _base_model(base: BaseSpec) -> tuple[pin.Model, int]:
    """The planar base alone: joints ``base_x`` (prismatic along x), ``base_y`` (along y), ``base_yaw`` (revolute
    about z), unbounded, at the world origin; the base body (the description's box, uniform mass) on
    ``base_yaw`` with its frame (the middle of the axle on the floor) ``reference_offset`` behind the reference
    frame. Returns the model and the id of the base body's frame."""
    desc = base.description
    v_max = base.max_velocity
    # velocity bounds of the coordinates: |xdot|, |ydot| <= |v| + l |omega| for a differential drive
    v_planar = v_max.linear + base.reference_offset * v_max.angular
    model = pin.Model()
    model.name = desc.name
    unbounded = (np.array([-np.inf]), np.array([np.inf]))
    joint, frame = 0, 0
    for name, jm, v in zip(BASE_JOINTS, (pin.JointModelPX(), pin.JointModelPY(), pin.JointModelRZ()),
                           (v_planar, v_planar, v_max.angular)):
        joint = model.addJoint(joint, jm, pin.SE3.Identity(), name, np.array([np.inf]), np.array([v]), *unbounded)
        frame = model.addJointFrame(joint, frame)
    axle = pin.SE3(np.eye(3), np.array([-base.reference_offset, 0.0, 0.0]))   # base frame in the reference frame
    body = pin.SE3(np.eye(3), np.array(desc.body_center))
    model.appendBodyToJoint(joint, pin.Inertia.FromBox(desc.mass, *desc.body_size), axle * body)
    return model, model.addBodyFrame(desc.link, joint, axle, frame)


def _mount_on_base(base: BaseSpec, arm: pin.Model, urdf: Path) -> pin.Model:
    """``arm`` (a full model) with its root attached to the base body at the mount pose: one model whose first
    three joints are the base's. An arm link named ``world`` (UR5, xArm7: the URDF's anchor to the world) is
    renamed ``arm_world``, since on a base it is no longer the world.

    Raises:
        RobotError: an arm frame with the name of a base joint or of the base link.
    """
    model, link = _base_model(base)
    arm = pin.Model(arm)
    for i, f in enumerate(arm.frames):
        if f.name == "world" and f.type == pin.FrameType.BODY:
            frame = arm.frames[i]
            frame.name = "arm_world"
            arm.frames[i] = frame
    taken = {f.name for f in model.frames} - {"universe"}
    clash = sorted(taken & {f.name for f in arm.frames})
    if clash:
        raise RobotError(f"URDF {urdf}: frame(s) {', '.join(clash)} of the arm have the name of a frame of the base "
                         f"({', '.join(sorted(taken))}); rename them in the URDF")
    mount = pin.SE3(pin.rpy.rpyToMatrix(*base.mount_rpy), np.array(base.mount_xyz))
    return pin.appendModel(model, arm, link, mount)


def load_robot(source: str | os.PathLike, joints: Sequence[str] | None = None,
               locked: dict[str, float] | None = None, base: BaseSpec | None = None) -> Robot:
    """Load a robot by example-robot-data name or URDF path.

    Args:
        source: robot name (see :func:`available_robots`) or path to a URDF file.
        joints: actuated joints, in kinematic-tree order (the order of ``q``); ``None`` actuates every
            movable joint.
        locked: values of locked joints (default: 0 clipped into the joint's limits).
        base: a planar base to mount the arm on; its coordinates :data:`~fabgen.bases.BASE_JOINTS` come
            first in ``q``, before ``joints`` (the arm's).
    """
    urdf = resolve_urdf(source)
    full = _build_model(urdf)
    movable = [full.names[j] for j in range(1, full.njoints) if full.joints[j].nv > 0]
    if not movable:
        raise RobotError(f"URDF {urdf}: the robot has no movable joint; a planner needs at least one")
    if joints is None:
        joints = movable
    joints = list(joints)
    if not joints:
        raise RobotError(f"no actuated joint: list at least one of the movable joints ({', '.join(movable)}), "
                         "or leave joints out to actuate them all")
    if base is not None and set(joints) & set(BASE_JOINTS):
        raise RobotError(f"joint(s) {', '.join(j for j in joints if j in BASE_JOINTS)} in joints: the base's "
                         f"coordinates ({', '.join(BASE_JOINTS)}) come first by themselves; list only the arm's "
                         f"joints ({', '.join(movable)})")
    unknown = [j for j in joints if j not in movable]
    if unknown:
        raise RobotError(f"unknown joint(s) {', '.join(map(repr, unknown))} for robot {urdf.stem}; "
                         f"movable joints: {', '.join(movable)}")
    if len(set(joints)) != len(joints):
        twice = sorted({j for j in joints if joints.count(j) > 1})
        raise RobotError(f"joint(s) {', '.join(map(repr, twice))} listed more than once in joints; list each once")
    locked = dict(locked or {})
    bad_locked = [j for j in locked if j not in movable or j in joints]
    if bad_locked:
        raise RobotError(f"locked joint(s) {bad_locked} are not movable joints outside the actuated set; "
                         f"movable joints: {', '.join(movable)}")
    q_ref = pin.neutral(full)
    lock_names = []
    for name in movable:
        if name in joints:
            continue
        jid = full.getJointId(name)
        jm = full.joints[jid]
        _, continuous = _classify(jm)
        lo, hi = full.lowerPositionLimit[jm.idx_q], full.upperPositionLimit[jm.idx_q]
        value = locked.get(name, float(np.clip(0.0, lo, hi)) if np.isfinite(lo) and np.isfinite(hi) else 0.0)
        locked[name] = value
        if continuous:
            q_ref[jm.idx_q:jm.idx_q + 2] = [np.cos(value), np.sin(value)]
        else:
            q_ref[jm.idx_q] = value
        lock_names.append(name)
    if base is not None:   # the base's coordinates (one each in q) before the arm's
        full = _mount_on_base(base, full, urdf)
        joints = [*BASE_JOINTS, *joints]
        q_ref = np.concatenate([np.zeros(len(BASE_JOINTS)), q_ref])
    lock_ids = [full.getJointId(name) for name in lock_names]
    model = _reduced_model(full, lock_ids, q_ref) if lock_ids else full
    # The FK walker needs parents before children, and q is indexed by joint id: q is in tree order.
    tree_order = [model.names[j] for j in range(1, model.njoints)]
    if tree_order != joints:
        raise RobotError(f"list the joints in kinematic-tree order: {', '.join(tree_order)}")

    steps: list[_JointStep] = []
    q_min, q_max = [], []
    for j in range(1, model.njoints):
        jm = model.joints[j]
        kind, continuous = _classify(jm)
        jd = jm.createData()
        jm.calc(jd, pin.neutral(model))
        S = np.array(jd.S).reshape(6)
        axis = S[3:] if kind == "revolute" else S[:3]
        axis = axis / np.linalg.norm(axis)
        M = model.jointPlacements[j]
        name = model.names[j]
        steps.append(_JointStep(name, int(model.parents[j]), np.array(M.rotation), np.array(M.translation),
                                kind, axis, continuous))
        if continuous:
            lo, hi = -np.pi, np.pi
        else:
            lo, hi = model.lowerPositionLimit[jm.idx_q], model.upperPositionLimit[jm.idx_q]
            if not lo < hi:   # check_urdf refused non-finite limits and lower > upper
                raise RobotError(f"URDF {urdf}: joint {name!r}: lower and upper limit are both {lo:g}; give it a "
                                 "range, or lock it (leave it out of joints)")
        q_min.append(float(lo))
        q_max.append(float(hi))
    name = str(source) if not str(source).endswith(".urdf") else urdf.stem
    return Robot(name=name if base is None else f"{base.model}_{name}", urdf=urdf, model=model, full_model=full,
                 joint_names=joints, locked=locked, q_min=np.array(q_min), q_max=np.array(q_max), _steps=steps,
                 base=base)

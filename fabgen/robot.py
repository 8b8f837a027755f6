"""Robot front end: load a robot with Pinocchio and build its symbolic forward kinematics in CasADi.

A robot is given by an example-robot-data name (``panda``, ``ur5``, ``xarm7``, ... ; see
:func:`available_robots`) or by a URDF path. The actuated joints are chosen by name; every other movable
joint is locked at a reference value (the Panda's fingers, for instance), with Pinocchio's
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

import functools
import math
import os
import re
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence

import casadi as ca
import numpy as np
import pinocchio as pin

from .bases import BASE_JOINTS, BaseSpec


class RobotError(ValueError):
    """A robot, joint or link that does not exist or cannot be handled."""


# Curated short names for example-robot-data URDFs (every URDF stem is accepted as well).
_ALIASES: dict[str, str] = {
    "panda": "panda_description/urdf/panda.urdf",
    "ur3": "ur_description/urdf/ur3_robot.urdf",
    "ur5": "ur_description/urdf/ur5_robot.urdf",
    "ur10": "ur_description/urdf/ur10_robot.urdf",
    "xarm7": "xarm_description/urdf/xarm7.urdf",
    "z1": "z1_description/urdf/z1.urdf",
    "so100": "so_arm_description/urdf/so100.urdf",
    "so101": "so_arm_description/urdf/so101.urdf",
}


@functools.lru_cache(maxsize=1)
def example_robot_data_dir() -> Path:
    """The ``share`` folder that holds ``example-robot-data/robots`` (package:// paths resolve against it)."""
    import importlib.metadata as md

    try:
        dist = md.distribution("example-robot-data")
    except md.PackageNotFoundError:  # pragma: no cover - dependency of the package
        raise RobotError("example-robot-data is not installed; run `pip install example-robot-data`") from None
    for f in dist.files or ():
        if str(f).endswith("example-robot-data/package.xml"):
            return Path(dist.locate_file(f)).resolve().parent.parent
    raise RobotError("could not locate example-robot-data's robots folder in its installed files")


def _urdf_files(robots: Path) -> list[Path]:
    """Every URDF that example-robot-data ships: ``<package>/urdf/*.urdf`` and ``<package>/robots/*.urdf``."""
    return sorted([*robots.glob("*/urdf/*.urdf"), *robots.glob("*/robots/*.urdf")])


def _package_prefix(urdf: Path) -> str:
    """The package folder of an example-robot-data URDF without its ``_description``/``_data`` suffix."""
    return re.sub(r"_(description|data)$", "", urdf.parent.parent.name)


@functools.lru_cache(maxsize=1)
def available_robots() -> dict[str, Path]:
    """Every robot name that :func:`load_robot` accepts, mapped to its URDF path (aliases first).

    A URDF is named by its file stem; a stem that several packages ship (``anymal``) or that an alias takes
    (``ur3``) is prefixed with the package (``anymal_b_simple_anymal``, ``ur_ur3``), so every URDF has a name.
    """
    robots = example_robot_data_dir() / "example-robot-data" / "robots"
    out: dict[str, Path] = {}
    for alias, rel in _ALIASES.items():
        if (robots / rel).is_file():
            out[alias] = robots / rel
    files = _urdf_files(robots)
    stems = [urdf.stem for urdf in files]
    for urdf in files:
        if urdf in out.values():
            continue
        unique = stems.count(urdf.stem) == 1 and urdf.stem not in out
        out[urdf.stem if unique else f"{_package_prefix(urdf)}_{urdf.stem}"] = urdf
    return out


#: robot models fabgen ships: ``fabgen/robots/<name>/<name>.urdf`` (the KUKA LBR iiwa 7 R800, ``iiwa7``)
ROBOTS_DIR = Path(__file__).parent / "robots"


@functools.lru_cache(maxsize=1)
def shipped_robots() -> dict[str, Path]:
    """The robot models fabgen ships (:data:`ROBOTS_DIR`), name -> URDF path; a name here is resolved before an
    example-robot-data name of the same spelling."""
    if not ROBOTS_DIR.is_dir():
        return {}
    return {d.name: d / f"{d.name}.urdf" for d in sorted(ROBOTS_DIR.iterdir()) if (d / f"{d.name}.urdf").is_file()}


def resolve_urdf(source: str | os.PathLike) -> Path:
    """A robot name (fabgen's own models, then example-robot-data's) or URDF path -> an existing URDF path; an
    unknown name lists the valid ones."""
    s = str(source)
    if s.endswith(".urdf") or os.sep in s or "/" in s:
        p = Path(s).expanduser()
        if not p.is_file():
            raise RobotError(f"URDF file {s!r} does not exist")
        return p.resolve()
    own = shipped_robots()
    if s in own:
        return own[s]
    robots = available_robots()
    if s not in robots:
        raise RobotError(f"unknown robot {s!r}; use a URDF path or one of: {', '.join([*own, *robots])} "
                         "(`fabgen robots` lists example-robot-data's)")
    return robots[s]


#: the largest URDF file that is read [bytes] (example-robot-data's largest is a few hundred KiB)
MAX_URDF_BYTES = 32 * 1024 * 1024
#: URDF joint types and whether they need a ``<limit>`` element (the URDF specification's rule)
_URDF_JOINT_TYPES = {"revolute": True, "prismatic": True, "continuous": False, "fixed": False,
                     "floating": False, "planar": False}


def _number_attribute(el: ET.Element, key: str, where: str, urdf: Path) -> float | None:
    """Attribute ``key`` of ``el`` checked to be a finite number (``None`` when absent)."""
    raw = el.get(key)
    if raw is None:
        return None
    try:
        v = float(raw)
    except ValueError:
        v = math.nan
    if not math.isfinite(v):
        raise RobotError(f"URDF {urdf}: {where}: <{el.tag} {key}=\"{raw}\"> must be a finite number")
    return v


def _vector_attribute(el: ET.Element | None, key: str, where: str, urdf: Path) -> list[float] | None:
    """Attribute ``key`` of ``el`` checked to be three finite numbers (``None`` when absent)."""
    raw = None if el is None else el.get(key)
    if raw is None:
        return None
    try:
        values = [float(v) for v in raw.split()]
    except ValueError:
        values = []
    if len(values) != 3 or not all(math.isfinite(v) for v in values):
        raise RobotError(f"URDF {urdf}: {where}: <{el.tag} {key}=\"{raw}\"> must be three finite numbers")
    return values


def _read_urdf_xml(urdf: Path) -> ET.Element:
    """The ``<robot>`` element of a URDF file of bounded size, without DTD."""
    size = urdf.stat().st_size
    if size > MAX_URDF_BYTES:
        raise RobotError(f"URDF {urdf}: {size} bytes, more than the {MAX_URDF_BYTES} a robot file may have")
    text = urdf.read_bytes()
    if not text.strip():
        raise RobotError(f"URDF {urdf}: the file is empty; a URDF is an XML <robot> with links and joints")
    if b"<!DOCTYPE" in text or b"<!ENTITY" in text:
        raise RobotError(f"URDF {urdf}: a DOCTYPE or ENTITY declaration is not accepted in a URDF; remove it")
    try:
        root = ET.fromstring(text)
    except ET.ParseError as e:
        raise RobotError(f"URDF {urdf}: not well-formed XML ({e}); is the file truncated?") from None
    if root.tag != "robot":
        raise RobotError(f"URDF {urdf}: the root element is <{root.tag}>, a URDF's is <robot>")
    return root


def _check_link(link: ET.Element, where: str, urdf: Path) -> None:
    """The numbers of a link that Pinocchio's parser would otherwise skip (it loads the link with mass 0):
    origins of its inertial, visual and collision elements, mass (finite, >= 0) and inertia (finite)."""
    for el in link:
        if el.tag in ("inertial", "visual", "collision"):
            _vector_attribute(el.find("origin"), "xyz", f"{where} <{el.tag}>", urdf)
            _vector_attribute(el.find("origin"), "rpy", f"{where} <{el.tag}>", urdf)
    mass = link.find("inertial/mass")
    if mass is not None:
        m = _number_attribute(mass, "value", f"{where} <inertial>", urdf)
        if m is None or m < 0:
            raise RobotError(f"URDF {urdf}: {where} <inertial>: <mass value> must be a number >= 0, got "
                             f"{mass.get('value')!r}")
    inertia = link.find("inertial/inertia")
    if inertia is not None:
        for key in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz"):
            _number_attribute(inertia, key, f"{where} <inertial>", urdf)


def _check_joint(joint: ET.Element, where: str, links: list[str], urdf: Path) -> tuple[str, str]:
    """Type, parent and child links, origin, axis and limits of a joint; returns (parent, child)."""
    kind = joint.get("type")
    if kind not in _URDF_JOINT_TYPES:
        raise RobotError(f"URDF {urdf}: {where}: type {kind!r} is not a URDF joint type; use one of "
                         f"{', '.join(_URDF_JOINT_TYPES)}")
    ends = []
    for role in ("parent", "child"):
        el = joint.find(role)
        link = None if el is None else el.get("link")
        if link is None:
            raise RobotError(f"URDF {urdf}: {where}: missing <{role} link=\"...\"/>")
        if link not in links:
            raise RobotError(f"URDF {urdf}: {where}: {role} link {link!r} is not a <link> of the file; "
                             f"links: {', '.join(links)}")
        ends.append(link)
    _vector_attribute(joint.find("origin"), "xyz", where, urdf)
    _vector_attribute(joint.find("origin"), "rpy", where, urdf)
    axis = _vector_attribute(joint.find("axis"), "xyz", where, urdf)
    if axis is not None and kind in ("revolute", "continuous", "prismatic") and not any(axis):
        raise RobotError(f"URDF {urdf}: {where}: <axis xyz=\"{joint.find('axis').get('xyz')}\"> is not a "
                         "direction; give a non-zero axis")
    if _URDF_JOINT_TYPES[kind]:
        limit = joint.find("limit")
        if limit is None:
            raise RobotError(f"URDF {urdf}: {where} ({kind}) has no <limit>; add <limit lower=\"..\" "
                             "upper=\"..\" effort=\"..\" velocity=\"..\"/> (or make it continuous)")
        for key in ("effort", "velocity"):
            if _number_attribute(limit, key, where, urdf) is None:
                raise RobotError(f"URDF {urdf}: {where}: <limit> has no {key} attribute (the URDF needs it)")
        lower = _number_attribute(limit, "lower", where, urdf)
        upper = _number_attribute(limit, "upper", where, urdf)
        lower = 0.0 if lower is None else lower   # the URDF default of both is 0
        upper = 0.0 if upper is None else upper
        if lower > upper:
            raise RobotError(f"URDF {urdf}: {where}: lower limit {lower:g} > upper limit {upper:g}; swap them")
    return ends[0], ends[1]


def _check_tree(links: list[str], edges: list[tuple[str, str, str]], urdf: Path) -> None:
    """One root link, at most one parent joint per link, every link reached from the root.

    ``edges``: (joint, parent link, child link).
    """
    parent_joint: dict[str, str] = {}
    children: dict[str, list[str]] = {}
    for joint, parent, child in edges:
        if child in parent_joint:
            raise RobotError(f"URDF {urdf}: link {child!r} is the child of two joints, {parent_joint[child]!r} and "
                             f"{joint!r}; a URDF is a tree, every link has at most one parent joint")
        parent_joint[child] = joint
        children.setdefault(parent, []).append(child)
    roots = [link for link in links if link not in parent_joint]
    if len(roots) != 1:
        found = f"{len(roots)} root links ({', '.join(roots)})" if roots else "no root link (the joints form a cycle)"
        raise RobotError(f"URDF {urdf}: {found}; a URDF is one tree, with one link that is no joint's child")
    reached, todo = set(roots), list(roots)
    while todo:
        for child in children.get(todo.pop(), []):
            if child not in reached:
                reached.add(child)
                todo.append(child)
    if len(reached) != len(links):
        cut = [link for link in links if link not in reached]
        raise RobotError(f"URDF {urdf}: links {', '.join(cut)} are not connected to the root link {roots[0]} "
                         "(their joints form a cycle); a URDF is one tree")


def check_urdf(urdf: Path) -> None:
    """Check a URDF file before Pinocchio reads it, so that errors say what is wrong (Pinocchio's own say
    only that the file "does not contain a valid URDF model", and it loads some broken links with mass 0).

    Checked: size (at most :data:`MAX_URDF_BYTES`), well-formed XML without a DTD, a ``<robot>`` root with at
    least one named ``<link>``, unique link names and joint names, link masses, inertias and origins (finite
    numbers), every joint's name, type, parent and child links (links of the file), origin and axis (three
    finite numbers, a non-zero axis), the ``<limit>`` of revolute and prismatic joints (present, with ``effort`` and
    ``velocity``, finite numbers, ``lower <= upper``), and the tree: one root link, at most one parent joint
    per link, every link connected to the root.

    Raises:
        RobotError: naming the file, the element and the fix.
    """
    root = _read_urdf_xml(urdf)
    links: list[str] = []
    for i, link in enumerate(root.findall("link")):
        name = link.get("name")
        if not name:
            raise RobotError(f"URDF {urdf}: <link> number {i + 1} has no name attribute")
        if name in links:
            raise RobotError(f"URDF {urdf}: link {name!r} is defined twice")
        _check_link(link, f"link {name!r}", urdf)
        links.append(name)
    if not links:
        raise RobotError(f"URDF {urdf}: no <link> element; a robot needs at least one link")
    edges = []
    for i, joint in enumerate(root.findall("joint")):
        name = joint.get("name")
        if not name:
            raise RobotError(f"URDF {urdf}: <joint> number {i + 1} has no name attribute")
        if any(name == e[0] for e in edges):
            raise RobotError(f"URDF {urdf}: joint {name!r} is defined twice; give every joint its own name")
        edges.append((name, *_check_joint(joint, f"joint {name!r}", links, urdf)))
    _check_tree(links, edges, urdf)


def _build_model(urdf: Path) -> pin.Model:
    """The Pinocchio model of a checked URDF; what Pinocchio still refuses becomes a :class:`RobotError`."""
    check_urdf(urdf)
    try:
        return pin.buildModelFromUrdf(str(urdf))
    except (ValueError, RuntimeError) as e:
        raise RobotError(f"URDF {urdf}: Pinocchio cannot build a model from it ({e}); its URDF parser's "
                         "messages above say why") from None


def package_dirs_for(urdf: Path) -> list[str]:
    """Folders that ``package://NAME/...`` mesh paths of ``urdf`` resolve against."""
    dirs = [str(example_robot_data_dir())]
    for parent in list(urdf.parents)[:4]:
        dirs.append(str(parent))
    return dirs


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
        f = self.model.frames[self.frame_id(frame, "frame")]
        Rj, pj = (poses or self.joint_poses(q))[f.parentJoint]
        return Rj @ ca.DM(f.placement.rotation), pj + Rj @ ca.DM(f.placement.translation)

    def fk_function(self, frames: Sequence[str] | None = None) -> ca.Function:
        """CasADi Function q -> (R_f, p_f) for each distinct frame (all frames by default), outputs
        interleaved in first-occurrence order."""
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


#: groups of :func:`describe_robot`, in the order ``fabgen robots`` lists them
ROBOT_GROUPS = ("arm", "multi_arm", "mobile", "legged", "aerial", "hand", "other")
_LEG_WORDS = {"leg", "hip", "knee", "foot", "thigh", "calf", "shank", "ankle", "haa", "hfe", "kfe"}
_MOBILE_WORDS = {"wheel", "caster"}
_AERIAL_WORDS = {"rotor", "propeller", "flying", "quadrotor", "drone"}
#: words of a gripper's or a finger's joint name (z1's ``jointGripper``, the Panda's ``panda_finger_joint1``)
_GRIPPER_WORDS = {"gripper", "finger", "fingertip", "jaw", "claw", "thumb"}
#: words of a finger's link name; not ``gripper``: an arm's last link may be the gripper's body (so100's)
_FINGER_WORDS = _GRIPPER_WORDS - {"gripper"}
#: the most movable joints of one finger chain of a hand (from the palm to the fingertip)
_MAX_FINGER_JOINTS = 5
#: the fewest joints of an arm's chain (a position in space needs three; two make a pendulum or a planar linkage)
MIN_ARM_JOINTS = 3
#: link names that mark a tool frame, in order of preference (regular expressions on the lower-case name)
TOOL_NAMES = (("a tool centre point", r"tcp"), ("a tool frame", r"tool"), ("a flange", r"flange"),
              ("an end effector", r"(^|_)ee($|_)|eef|end_?effector"), ("a hand", r"hand"),
              ("a gripper", r"gripper|grasp"))


def tool_rank(link: str) -> int:
    """The index in :data:`TOOL_NAMES` of the first pattern that ``link`` matches (``len(TOOL_NAMES)``: none)."""
    return next((i for i, (_, pattern) in enumerate(TOOL_NAMES) if re.search(pattern, link.lower())), len(TOOL_NAMES))


@dataclass(frozen=True)
class RobotSummary:
    """What ``fabgen robots`` says of a URDF, read from its XML (no model is built).

    Attributes:
        group: one of :data:`ROBOT_GROUPS` (:func:`describe_robot` states the rules).
        actuated_joints: movable joints (revolute, continuous, prismatic), all of them.
        end_effectors: leaf links reached through at least one movable joint.
        note: why a URDF is in its group where the name does not say it (a pendulum, a single finger, the links
            where a multi-arm robot's chains branch), or why it is not usable (no movable joint, not a valid URDF).
        arm_joints: an arm's chain, root first: the movable joints from the root to its tool, without the
            gripper's (only for ``arm``).
        gripper_joints: movable joints of a gripper or fingers (:func:`gripper_joints`).
        tool_frames: an arm's end-effector candidates, best first: its last link and the links fixed to it (not a
            finger's), by :data:`TOOL_NAMES`, then the deeper first (only for ``arm``).
    """

    group: str
    actuated_joints: int
    end_effectors: tuple[str, ...]
    note: str = ""
    arm_joints: tuple[str, ...] = ()
    gripper_joints: tuple[str, ...] = ()
    tool_frames: tuple[str, ...] = ()

    @property
    def joint_count(self) -> str:
        """The count ``fabgen robots`` prints: an arm's chain with the gripper apart (``7 (+2 gripper)``), else
        every movable joint."""
        if self.group != "arm":
            return str(self.actuated_joints)
        grip = len(self.gripper_joints)
        return f"{len(self.arm_joints)}" + (f" (+{grip} gripper)" if grip else "")


def _words(name: str) -> set[str]:
    """The words of a link or joint name, lower case (``LHipYaw`` -> hip, l, yaw; ``FL_KFE`` -> fl, kfe)."""
    return {w.lower() for w in re.findall(r"[A-Z]+(?![a-z])|[A-Z]?[a-z]+", name)}


_MOVABLE = ("revolute", "continuous", "prismatic")


@dataclass(frozen=True)
class _UrdfTree:
    """A checked URDF's tree from its XML: ``parent[child link] = (joint, type, parent link)``, ``children[link]
    = [(joint, type, child link), ...]`` in file order."""

    name: str
    links: list[str]
    joints: list[tuple[str, str, str, str]]   # (name, type, parent, child)
    parent: dict[str, tuple[str, str, str]]
    children: dict[str, list[tuple[str, str, str]]]

    @classmethod
    def read(cls, urdf: Path) -> "_UrdfTree":
        root = _read_urdf_xml(urdf)
        joints = [(j.get("name"), j.get("type"), j.find("parent").get("link"), j.find("child").get("link"))
                  for j in root.findall("joint")]
        children: dict[str, list[tuple[str, str, str]]] = {}
        for name, kind, parent, child in joints:
            children.setdefault(parent, []).append((name, kind, child))
        return cls(root.get("name") or "", [link.get("name") for link in root.findall("link")], joints,
                   {child: (name, kind, parent) for name, kind, parent, child in joints}, children)

    def chain(self, link: str) -> list[tuple[str, str, str]]:
        """The joints from the root to ``link``, root first, as (joint, type, parent link)."""
        out = []
        while link in self.parent:
            out.append(self.parent[link])
            link = self.parent[link][2]
        return out[::-1]

    def gripper_joints(self) -> list[str]:
        """See :func:`gripper_joints`."""
        out: list[str] = []
        todo = [link for link in self.links if link not in self.parent]   # the root
        state = {todo[0]: (False, False)}   # link -> (a movable joint not named a gripper's above, in a gripper)
        while todo:
            link = todo.pop()
            arm_above, in_gripper = state[link]
            for joint, kind, child in self.children.get(link, []):
                grip, arm = in_gripper, arm_above
                if kind in _MOVABLE:
                    named = bool(_words(joint) & _GRIPPER_WORDS or _words(child) & _FINGER_WORDS)
                    grip = in_gripper or (named and arm_above)
                    if grip:
                        out.append(joint)
                    arm = arm or not named
                state[child] = (arm, grip)
                todo.append(child)
        return [name for name, *_ in self.joints if name in out]


def gripper_joints(urdf: Path) -> list[str]:
    """The movable joints of a URDF that belong to a gripper or fingers, in file order: a joint named with a
    gripper word (gripper, finger, fingertip, jaw, claw, thumb) or moving a link named with a finger word (all but
    gripper), behind at least one movable joint that is not such (a finger robot's own joints are its chain,
    not a gripper's), and every movable joint behind one of those. An arm's planner locks them."""
    return _UrdfTree.read(urdf).gripper_joints()


def gripper_links(urdf: Path) -> set[str]:
    """The links of a URDF's gripper or fingers: those a :func:`gripper_joints` joint moves, and those named with a
    finger word (fingertip, jaw, claw, thumb; the Kinova's fixed ``j2s6s200_link_finger_1``). Never a goal."""
    tree = _UrdfTree.read(urdf)
    grip = set(tree.gripper_joints())
    return {link for link in tree.links
            if _words(link) & _FINGER_WORDS or any(joint in grip for joint, _, _ in tree.chain(link))}


def describe_robot(urdf: Path) -> RobotSummary:
    """Classify a URDF from its kinematic tree and names (the first rule that holds). Words are those of the
    link and joint names, the ``<robot name>`` and the file name.

    1. ``other``: it fails :func:`check_urdf`;
    2. ``legged``: a word speaks of legs (leg, hip, knee, ankle, foot, thigh, calf, shank, or the HAA/HFE/KFE
       joints of quadrupeds); humanoids with legs and legged robots that carry an arm are legged;
    3. ``aerial``: a word speaks of flight (rotor, propeller, flying, quadrotor, drone): multicopters and the arms
       they carry;
    4. ``other``: no movable joint;
    5. ``mobile``: a floating or planar joint, or wheels or casters by name;
    6. ``hand``: at least 3 leaf chains with movable joints that branch off one link without a movable joint in
       between (a palm), each with at most 5 movable joints (fingers);
    7. ``multi_arm`` (humanoid upper bodies, two arms on a torso): the movable joints that are not a gripper's
       (:func:`gripper_joints`) do not lie on one chain from the root;
    8. ``other``: one chain whose every movable joint is named a finger's (a single finger), or of fewer than
       :data:`MIN_ARM_JOINTS` joints (a pendulum, a planar linkage);
    9. ``arm``: one chain of at least :data:`MIN_ARM_JOINTS` joints from a fixed base to the tool, the gripper's
       joints apart.
    """
    try:
        check_urdf(urdf)
    except RobotError as e:
        return RobotSummary("other", 0, (), str(e).removeprefix(f"URDF {urdf}: "))
    tree = _UrdfTree.read(urdf)
    movable = [name for name, kind, _, _ in tree.joints if kind in _MOVABLE]
    has_children = set(tree.children)
    chains = {leaf: tree.chain(leaf) for leaf in tree.links if leaf not in has_children}
    moving = {leaf: c for leaf, c in chains.items() if any(k in _MOVABLE for _, k, _ in c)}
    words = set().union(_words(tree.name), _words(urdf.stem),
                        *(_words(x) for x in tree.links + [name for name, *_ in tree.joints]))
    n, ends = len(movable), tuple(moving)
    if words & _LEG_WORDS:
        return RobotSummary("legged", n, ends)
    if words & _AERIAL_WORDS:
        return RobotSummary("aerial", n, ends, "" if movable else "no movable joint")
    if not movable:
        return RobotSummary("other", 0, (), "no movable joint")
    if any(k in ("floating", "planar") for _, k, _, _ in tree.joints) or words & _MOBILE_WORDS:
        return RobotSummary("mobile", n, ends)
    grip = tuple(tree.gripper_joints())
    if len(moving) >= 3:
        first_moving = [next(i for i, (_, k, _) in enumerate(c) if k != "fixed") for c in moving.values()]
        palm = [c[i][2] for c, i in zip(moving.values(), first_moving)]
        if len(set(palm)) == 1 and all(sum(k != "fixed" for _, k, _ in c) <= _MAX_FINGER_JOINTS
                                       for c in moving.values()):
            return RobotSummary("hand", n, ends, gripper_joints=grip)
    arm = [j for j in movable if j not in grip]
    joint_child = {name: child for name, _, _, child in tree.joints}
    above = {j: {name for name, k, _ in tree.chain(joint_child[j]) if name in arm} for j in arm}
    last = max(arm, key=lambda j: len(above[j]))
    if len(above[last]) < len(arm):   # some arm joint is not above the deepest one: the chains branch
        arm_set = set(arm)
        branches = [link for link in tree.links
                    if sum(_holds_joint(tree, joint, child, arm_set) for joint, _, child in tree.children.get(link, []))
                    > 1]
        return RobotSummary("multi_arm", n, ends, f"its movable joints branch at {', '.join(branches)}",
                            gripper_joints=grip)
    chain = tuple(name for name, _, _ in tree.chain(joint_child[last]) if name in arm)
    if all(_words(j) & _FINGER_WORDS for j in chain) and not grip:
        return RobotSummary("other", n, ends, f"one chain of {len(chain)} finger joints (a single finger), not an arm")
    if len(chain) < MIN_ARM_JOINTS:
        return RobotSummary("other", n, ends, f"one chain of {len(chain)} movable joint{'s' if len(chain) > 1 else ''}"
                                              " (a pendulum or a planar linkage), not an arm", gripper_joints=grip)
    return RobotSummary("arm", n, ends, arm_joints=chain, gripper_joints=grip,
                        tool_frames=_tool_frames(tree, joint_child[last]))


def _holds_joint(tree: _UrdfTree, joint: str, child: str, joints: set[str]) -> bool:
    """Whether ``joint`` (into ``child``) or a joint in ``child``'s subtree is one of ``joints``."""
    todo = [(joint, child)]
    while todo:
        j, link = todo.pop()
        if j in joints:
            return True
        todo += [(j2, c) for j2, _, c in tree.children.get(link, [])]
    return False


def _tool_frames(tree: _UrdfTree, last_link: str) -> tuple[str, ...]:
    """The link moved by an arm's last joint and the links fixed to it (through fixed joints; no finger link),
    ordered by :data:`TOOL_NAMES` and then the deeper (more links from the root) first."""
    found, todo = [last_link], [last_link]
    while todo:
        for _, kind, child in tree.children.get(todo.pop(), []):
            if kind == "fixed" and not _words(child) & _FINGER_WORDS:
                found.append(child)
                todo.append(child)
    return tuple(sorted(found, key=lambda link: (tool_rank(link), -len(tree.chain(link)), found.index(link))))

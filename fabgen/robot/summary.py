"""What ``fabgen robots`` says of a URDF, read from its XML without building a model (:func:`describe_robot`,
:class:`RobotSummary`): its group (arm, hand, legged, ...), an arm's chain and tool frames, and the joints and
links of a gripper or fingers (:func:`gripper_joints`, :func:`gripper_links`)."""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

from .errors import RobotError
from .urdf_check import check_urdf, read_urdf_xml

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
        root = read_urdf_xml(urdf)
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

"""The proposals around the spheres: self-collision pairs, the goal link and its joints, the tool axis, and the
mounting plane of the links that only turn about vertical axes.

Two links are adjacent when they move together (the same joint of the reduced model carries them: a hand and its
locked fingers, the links fixed to the world) or one joint connects them. A pair of links that are not adjacent is
proposed when their spheres overlap in at least :data:`PAIR_MIN_FRACTION` of :data:`PAIR_SAMPLES` configurations
drawn uniformly within the joint limits, and are farther apart at the neutral (mid-range) pose than the two links'
tolerances together: they can approach each other, and not by the spheres' margins alone (:func:`propose_pairs`).

The goal link of an arm (:func:`fabgen.robot.describe_robot`: one chain from a fixed base) is its best tool frame:
the link its last joint moves or a link fixed to it, the first by :data:`fabgen.robot.TOOL_NAMES` (tcp, tool,
flange, end effector, hand, gripper), then the deeper; a gripper's or fingers' joints
(:func:`fabgen.robot.gripper_joints`) are not part of the chain. Of another robot it is the deepest link (most
joints from the root) named like a tool frame, else the deepest link, never one of a gripper or fingers. The
joints from the root to the goal link are actuated and every other movable joint (the gripper's among them) is
locked at 0 (clipped into its limits; :func:`fabgen.spheres.robot_fit.fit_robot`).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from typing import Sequence

import numpy as np
import pinocchio as pin

from ..robot import TOOL_NAMES, Robot, describe_robot, gripper_links, tool_rank
from .fit import LinkFit

#: configurations sampled for the self-collision pairs
PAIR_SAMPLES = 1000
#: a pair is proposed when its spheres overlap in at least this fraction of the sampled configurations
PAIR_MIN_FRACTION = 0.01
#: the goal frame's offset from the last actuated joint above which it gives the tool axis [m]
TOOL_AXIS_MIN_OFFSET = 0.01
#: an axis within this angle of a coordinate axis of the goal frame is written as that axis [rad]
TOOL_AXIS_SNAP = math.radians(2.0)


@dataclass(frozen=True)
class PairProposal:
    """Two links' sphere distance over the sampled configurations (negative: the spheres overlap) [m]."""

    links: tuple[str, str]
    closest: float
    overlap_fraction: float
    neutral: float


def carrier_joint(robot: Robot, link: str) -> int:
    """The id of the joint of the reduced model that carries ``link`` (0: the link is fixed to the world)."""
    return int(robot.model.frames[robot.frame_id(link)].parentJoint)


def adjacent(robot: Robot, a: str, b: str) -> bool:
    """Whether links ``a`` and ``b`` move together (one joint of the reduced model carries both) or one joint
    connects them."""
    ja, jb = carrier_joint(robot, a), carrier_joint(robot, b)
    return ja == jb or int(robot.model.parents[ja]) == jb or int(robot.model.parents[jb]) == ja


def sphere_distances(robot: Robot, fits: dict[str, LinkFit], pairs: Sequence[tuple[str, str]],
                     configurations: np.ndarray) -> np.ndarray:
    """``(len(configurations), len(pairs))``: per configuration and pair, the smallest distance between a sphere
    of one link and a sphere of the other (``|c_i - c_j| - r_i - r_j``, Pinocchio's forward kinematics)."""
    model, data = robot.model, robot.model.createData()
    links = list(dict.fromkeys(x for p in pairs for x in p))
    ids = {link: robot.frame_id(link) for link in links}
    out = np.empty((len(configurations), len(pairs)))
    for n, q in enumerate(configurations):
        pin.forwardKinematics(model, data, robot.pinocchio_q(q))
        world = {}
        for link in links:
            M = pin.updateFramePlacement(model, data, ids[link])
            world[link] = fits[link].centres @ M.rotation.T + M.translation
        for k, (a, b) in enumerate(pairs):
            d = np.linalg.norm(world[a][:, None, :] - world[b][None, :, :], axis=2)
            out[n, k] = (d - fits[a].radii[:, None] - fits[b].radii[None, :]).min()
    return out


def propose_pairs(robot: Robot, fits: dict[str, LinkFit], rng: np.random.Generator,
                  samples: int = PAIR_SAMPLES) -> tuple[list[PairProposal], dict[str, list[PairProposal]]]:
    """Self-collision pairs (see the module docstring): the proposed ones, and the others by reason
    (``adjacent``, ``apart``: never overlap in the samples, ``rare``: in fewer than :data:`PAIR_MIN_FRACTION` of
    them, ``neutral``: closer at the neutral pose than the two links' tolerances together).

    The spheres of a link reach up to its tolerance beyond it, so two links' spheres closer than the sum of their
    tolerances may be that close by their margins alone: such a pair (a compact wrist's links two joints apart)
    would hold the joints between them at rest, and is not proposed."""
    links = list(fits)
    candidates = [(a, b) for i, a in enumerate(links) for b in links[i + 1:]]
    rejected: dict[str, list[PairProposal]] = {"adjacent": [], "apart": [], "rare": [], "neutral": []}
    rejected["adjacent"] = [PairProposal(p, math.nan, math.nan, math.nan) for p in candidates if adjacent(robot, *p)]
    candidates = [p for p in candidates if not adjacent(robot, *p)]
    if not candidates:
        return [], rejected
    Q = np.array([robot.random_configuration(rng) for _ in range(samples)])
    d = sphere_distances(robot, fits, candidates, Q)
    d0 = sphere_distances(robot, fits, candidates, robot.neutral()[None, :])[0]
    proposed = []
    for k, (a, b) in enumerate(candidates):
        deeper = (b, a) if _depth(robot, b) > _depth(robot, a) else (a, b)
        p = PairProposal(deeper, float(d[:, k].min()), float((d[:, k] < 0).mean()), float(d0[k]))
        if d0[k] < fits[a].tolerance + fits[b].tolerance:
            rejected["neutral"].append(p)
        elif p.closest >= 0:
            rejected["apart"].append(p)
        elif p.overlap_fraction < PAIR_MIN_FRACTION:
            rejected["rare"].append(p)
        else:
            proposed.append(p)
    return proposed, rejected


def _depth(robot: Robot, link: str) -> int:
    """The number of joints between the root and ``link``."""
    j, n = carrier_joint(robot, link), 0
    while j > 0:
        n, j = n + 1, int(robot.model.parents[j])
    return n


def _frame_depth(robot: Robot, link: str) -> int:
    f, n = robot.frame_id(link), 0
    while f > 0:
        n, f = n + 1, int(robot.model.frames[f].parentFrame)
    return n


def propose_goal(robot: Robot) -> tuple[str, str]:
    """(goal link, why) of a robot with every movable joint (see the module docstring): an arm's best tool frame
    (:func:`fabgen.robot.describe_robot`: its chain's last link or a link fixed to it, by
    :data:`~fabgen.robot.TOOL_NAMES`), else the deepest link named like a tool frame, else the deepest link; never a
    link of the gripper or fingers (:func:`fabgen.robot.gripper_links`), whose joints are locked."""
    summary = describe_robot(robot.urdf)
    grip = f"; gripper joint{'s' if len(summary.gripper_joints) > 1 else ''} {', '.join(summary.gripper_joints)} " \
           "locked" if summary.gripper_joints else ""
    if summary.group == "arm":
        link = summary.tool_frames[0]
        rank = tool_rank(link)
        what = f"{TOOL_NAMES[rank][0]} by its name" if rank < len(TOOL_NAMES) else "no link is named like a tool frame"
        return link, f"{what}, at the end of the arm's chain of {len(summary.arm_joints)} joints{grip}"
    skip = gripper_links(robot.urdf)
    links = [link for link in robot.link_names if link not in skip] or robot.link_names
    for what, pattern in TOOL_NAMES:
        named = [link for link in links if re.search(pattern, link.lower())]
        if named:
            link = max(named, key=lambda x: (_depth(robot, x), _frame_depth(robot, x)))
            return link, f"{what} by its name, {_depth(robot, link)} joints from the root{grip}"
    link = max(links, key=lambda x: (_depth(robot, x), _frame_depth(robot, x)))
    return link, (f"no link is named like a tool frame: the last link of the longest chain ({_depth(robot, link)} "
                  f"joints){grip}")


def chain_joints(robot: Robot, link: str) -> list[str]:
    """The joints from the root to ``link``, root first."""
    j, out = carrier_joint(robot, link), []
    while j > 0:
        out.append(robot.model.names[j])
        j = int(robot.model.parents[j])
    return out[::-1]


def mounting_plane(robot: Robot, link: str) -> tuple[np.ndarray, float] | None:
    """The base's mounting plane ``z = 0`` (the world's, where a fixed base stands and the table scenario's top
    lies) as a half-space ``n . p >= h`` of ``link``'s frame, for a link that only turns about vertical axes
    (every joint from the root to it revolute about the world's z at the neutral pose, so about z at every pose:
    the link's points keep their heights): ``n = R^T e_z``, ``h = -p_z``. ``None`` for any other link, and for the
    links fixed to the world (their spheres avoid no obstacle)."""
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, robot.pinocchio_q(robot.neutral()))
    j = carrier_joint(robot, link)
    if j == 0 or robot.base is not None:
        return None
    while j > 0:
        step = robot._steps[j - 1]
        axis = data.oMi[j].rotation @ step.axis
        if step.kind != "revolute" or abs(abs(float(axis[2])) - 1.0) > 1e-9:
            return None
        j = int(robot.model.parents[j])
    M = data.oMf[robot.frame_id(link)]
    return M.rotation.T @ np.array([0.0, 0.0, 1.0]), -float(M.translation[2])


def propose_tool_axis(robot: Robot, goal: str) -> tuple[tuple[float, float, float], str]:
    """(tool axis in the goal link's frame, why) of a robot reduced to the chain to ``goal``: the direction from
    the last actuated joint's origin to the goal frame's origin, ``a = R_g^T (p_g - p_j) / |p_g - p_j|`` at the
    neutral pose (constant along the chain's last link), when that offset is at least
    :data:`TOOL_AXIS_MIN_OFFSET` (the tool points away from the wrist: the Panda's TCP, the UR's tool0, the
    Kinova's end effector along x); else the last joint's axis ``R_g^T R_j s`` (a roll joint at the flange: the
    xArm7's link_eef). An axis within :data:`TOOL_AXIS_SNAP` of a coordinate axis is that axis exactly."""
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, robot.pinocchio_q(robot.neutral()))
    G = data.oMf[robot.frame_id(goal)]
    last = robot.model.njoints - 1
    J = data.oMi[last]
    offset = G.rotation.T @ (G.translation - J.translation)
    joint = robot.joint_names[-1]
    if np.linalg.norm(offset) >= TOOL_AXIS_MIN_OFFSET:
        axis, why = offset / np.linalg.norm(offset), (f"from joint {joint} to the goal frame, "
                                                      f"{np.linalg.norm(offset):.3f} m")
    else:
        axis = G.rotation.T @ J.rotation @ robot._steps[-1].axis
        why = f"the axis of joint {joint} (the goal frame is {np.linalg.norm(offset) * 1e3:.0f} mm from it)"
    k = int(np.argmax(np.abs(axis)))
    if math.acos(min(1.0, abs(float(axis[k])))) <= TOOL_AXIS_SNAP:
        axis = np.where(np.arange(3) == k, np.sign(axis[k]), 0.0)
    return tuple(float(round(x, 4)) + 0.0 for x in axis), why

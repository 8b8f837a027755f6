"""Links that move together fitted as one body.

With the chain to the goal actuated and every other joint locked, each joint of the reduced model carries a set
of links that keep their relative placement at every pose (a hand and its locked fingers, a head on a torso,
a link and its tool frames). Where a joint carries more than :data:`SEPARATE_LINKS` of them (with geometry),
their union is one rigid body: :func:`rigid_bodies` gathers the set's shapes into the frame of its **root**, the
set's link nearest its carrier joint (the link whose frame the joint places; ties in URDF order),
``p_root = X_root^-1 X_link p_link`` for the shapes of every member. The fit then covers the body as a whole:
where a robot has many small links on one joint (a hand's 30 finger links) a few spheres cover what one set of
spheres per link covered, and the self-collision pairs are proposed between bodies, not between every two of
their links. One or two links on a joint (a UR wrist and its flange) keep a set of spheres each and pairs of
their own: merging those changed specs that pass the any-arm matrix only narrowly (docs/spheres.md).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
import pinocchio as pin

from ..robot import Robot
from .link_geometry import LinkGeometry
from .proposals import carrier_joint


#: the most links with geometry on one joint that are fitted each on its own (a link and its flange, a wrist and
#: its tool: a set of spheres each, and self-collision pairs of their own); more are one body
SEPARATE_LINKS = 2


@dataclass
class Body:
    """The links one joint of the reduced model carries (``members``, the root first) and their shapes in the
    root's frame."""

    root: str
    members: list[str]
    geometry: LinkGeometry


def _placement(robot: Robot, link: str) -> pin.SE3:
    """The link's frame relative to its carrier joint's frame."""
    return robot.model.frames[robot.frame_id(link)].placement


def _distance_from_joint(X: pin.SE3) -> tuple[float, float]:
    return float(np.linalg.norm(X.translation)), float(np.linalg.norm(pin.log3(X.rotation)))


def rigid_bodies(robot: Robot, geometry: dict[str, LinkGeometry]) -> dict[str, Body]:
    """``root -> Body`` of the links in ``geometry`` grouped by the joint that carries them (module docstring),
    in the order of their roots in ``geometry``; a joint that carries at most :data:`SEPARATE_LINKS`
    of them keeps a body per link."""
    groups: dict[int, list[str]] = {}
    for link in geometry:
        groups.setdefault(carrier_joint(robot, link), []).append(link)
    bodies = {}
    for links in groups.values():
        if len(links) <= SEPARATE_LINKS:
            bodies.update({link: Body(link, [link], geometry[link]) for link in links})
            continue
        root = min(links, key=lambda link: _distance_from_joint(_placement(robot, link)))
        to_root = _placement(robot, root).inverse()
        shapes, sources = [], []
        for link in [root] + [x for x in links if x != root]:
            X = to_root * _placement(robot, link)
            R, t = X.rotation, X.translation
            shapes += [replace(s, rotation=R @ s.rotation, translation=R @ s.translation + t)
                       for s in geometry[link].shapes]
            sources.append(geometry[link].source)
        source = sources[0] if len(set(sources)) == 1 else "+".join(dict.fromkeys(sources))
        members = [root] + [x for x in links if x != root]
        bodies[root] = Body(root, members, LinkGeometry(root, shapes, source))
    order = list(geometry)
    return dict(sorted(bodies.items(), key=lambda item: order.index(item[0])))

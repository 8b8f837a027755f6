"""Links that move together, fitted as one body (fabgen.spheres.bodies)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from fabgen.robot import load_robot
from fabgen.spheres import read_link_geometry
from fabgen.spheres.bodies import SEPARATE_LINKS, rigid_bodies

PANDA_JOINTS = [f"panda_joint{i}" for i in range(1, 8)]


def _panda():
    robot = load_robot("panda", PANDA_JOINTS, {"panda_finger_joint1": 0.0, "panda_finger_joint2": 0.0})
    return robot, read_link_geometry(robot.urdf, robot.link_names)


def test_the_links_one_joint_carries_are_one_body_placed_as_pinocchio_places_them():
    """The hand and its locked fingers move with panda_link7: one body rooted there. Every member's shape points,
    placed by the body's root and by the member's own frame (Pinocchio's forward kinematics at a random
    configuration), are the same points."""
    robot, geometry = _panda()
    bodies = rigid_bodies(robot, geometry)
    body = bodies["panda_link7"]
    assert set(body.members) == {"panda_link7", "panda_hand", "panda_leftfinger", "panda_rightfinger"}
    assert body.members[0] == "panda_link7" and not {"panda_hand", "panda_leftfinger"} & set(bodies)
    # a joint with at most SEPARATE_LINKS links keeps a body per link
    assert all(bodies[f"panda_link{i}"].members == [f"panda_link{i}"] for i in range(1, 7))
    data = robot.model.createData()
    q = robot.random_configuration(np.random.default_rng(3))
    pin.framesForwardKinematics(robot.model, data, q)
    root = data.oMf[robot.frame_id("panda_link7")]
    shapes = iter(body.geometry.shapes)
    rng = np.random.default_rng(0)
    for link in body.members:
        frame = data.oMf[robot.frame_id(link)]
        for own in geometry[link].shapes:
            gathered = next(shapes)
            local = rng.normal(size=(20, 3)) * 0.05
            a = own._link(local) @ frame.rotation.T + frame.translation
            b = gathered._link(local) @ root.rotation.T + root.translation
            np.testing.assert_allclose(a, b, atol=1e-12, err_msg=link)
    assert next(shapes, None) is None
    assert SEPARATE_LINKS < len(body.members)

"""Symbolic FK and Jacobians against Pinocchio."""

import casadi as ca
import numpy as np
import pinocchio as pin
import pytest

from fabgen.robot import RobotError, available_robots, load_robot

ROBOTS = {"panda": [f"panda_joint{i}" for i in range(1, 8)], "ur5": None, "xarm7": None,
          # prismatic (aligned and unaligned) finger joints actuated; continuous joints
          "panda_fingers": None, "double_pendulum_continuous": None}


@pytest.mark.parametrize("name", list(ROBOTS))
def test_fk_and_jacobians_match_pinocchio(name):
    robot = load_robot(name.replace("panda_fingers", "panda"), ROBOTS[name])
    frames = robot.frame_names
    q = ca.SX.sym("q", robot.dof)
    poses = robot.joint_poses(q)
    outs = []
    for fr in frames:
        R, p = robot.frame_pose(q, fr, poses)
        Jp = ca.jacobian(p, q)
        # angular Jacobian: column i is vee(dR/dq_i R^T)
        cols = []
        for i in range(robot.dof):
            W = ca.jacobian(ca.vec(R), q[i])
            W = ca.reshape(W, 3, 3) @ R.T
            cols.append(ca.vertcat(W[2, 1], W[0, 2], W[1, 0]))
        outs += [R, p, Jp, ca.horzcat(*cols)]
    f = ca.Function("fkj", [q], outs)
    data = robot.model.createData()
    rng = np.random.default_rng(42)
    for _ in range(100):
        qv = robot.random_configuration(rng)
        qp = robot.pinocchio_q(qv)
        pin.computeJointJacobians(robot.model, data, qp)
        pin.updateFramePlacements(robot.model, data)
        res = f(qv)
        for k, fr in enumerate(frames):
            fid = robot.model.getFrameId(fr)
            M = data.oMf[fid]
            J = pin.getFrameJacobian(robot.model, data, fid, pin.LOCAL_WORLD_ALIGNED)
            np.testing.assert_allclose(np.array(res[4 * k]), M.rotation, atol=1e-10, rtol=0)
            np.testing.assert_allclose(np.array(res[4 * k + 1]).ravel(), M.translation, atol=1e-10, rtol=0)
            np.testing.assert_allclose(np.array(res[4 * k + 2]), J[:3], atol=1e-9, rtol=0)
            np.testing.assert_allclose(np.array(res[4 * k + 3]), J[3:], atol=1e-9, rtol=0)


def test_joint_kinds():
    fingers = load_robot("panda")
    assert fingers.dof == 9 and [st.kind for st in fingers._steps][-2:] == ["prismatic", "prismatic"]
    pendulum = load_robot("double_pendulum_continuous")
    assert pendulum.dof == 2 and not pendulum.limited.any()
    assert pendulum.pinocchio_q(np.array([0.3, -1.0])).shape == (4,)


def test_panda_fingers_locked_and_limits():
    robot = load_robot("panda", ROBOTS["panda"])
    assert robot.dof == 7 and set(robot.locked) == {"panda_finger_joint1", "panda_finger_joint2"}
    assert robot.q_min[3] == pytest.approx(-3.0718) and robot.q_max[3] == pytest.approx(-0.0698)


def test_robot_errors():
    with pytest.raises(RobotError, match="unknown robot 'nosuchbot'.*panda"):
        load_robot("nosuchbot")
    with pytest.raises(RobotError, match="unknown joint.*movable joints: panda_joint1"):
        load_robot("panda", ["panda_joint1", "elbow"])
    with pytest.raises(RobotError, match="does not exist"):
        load_robot("/tmp/missing_robot.urdf")
    assert {"panda", "ur5", "xarm7"} <= set(available_robots())

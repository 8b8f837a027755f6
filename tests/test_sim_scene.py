"""The MuJoCo scene: same kinematics as fabgen's FK, locked joints welded, gravity compensated, contacts filtered."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from fabgen.sim.control import ControlConfig
from fabgen.sim.scenarios import ROBOT_SETUPS
from fabgen.sim.scene import Table, build_scene
from fabgen.spec import load_robot_for, load_spec

ROBOTS = ("panda", "ur5", "xarm7")


@pytest.fixture(scope="module", params=ROBOTS)
def robot_scene(request):
    spec = load_spec(request.param)
    robot = load_robot_for(spec)
    return spec, robot, build_scene(robot, spec)


def test_body_poses_equal_fabgen_fk(robot_scene):
    spec, robot, scene = robot_scene
    m, d = scene.model, mujoco.MjData(scene.model)
    links = list(scene.link_bodies)
    assert set(robot.link_names) <= set(links)  # every link of the planner exists as a body
    fk = robot.fk_function(links)
    rng = np.random.default_rng(7)
    for _ in range(25):
        q = robot.random_configuration(rng)
        d.qpos[:] = q
        mujoco.mj_kinematics(m, d)
        out = fk(q)
        for i, link in enumerate(links):
            b = scene.link_bodies[link]
            np.testing.assert_allclose(d.xpos[b], np.array(out[2 * i + 1]).ravel(), atol=1e-9, err_msg=link)
            np.testing.assert_allclose(d.xmat[b].reshape(3, 3), np.array(out[2 * i]), atol=1e-9, err_msg=link)


def test_sphere_sites_follow_the_spec(robot_scene):
    spec, robot, scene = robot_scene
    m, d = scene.model, mujoco.MjData(scene.model)
    spheres = spec.obstacle_spheres()
    links = list(dict.fromkeys(s.link for s in spheres))
    fk = robot.fk_function(links)
    q = robot.random_configuration(np.random.default_rng(1))
    d.qpos[:] = q
    mujoco.mj_kinematics(m, d)
    out = fk(q)
    for i, s in enumerate(spheres):
        k = links.index(s.link)
        R, p = np.array(out[2 * k]), np.array(out[2 * k + 1]).ravel()
        np.testing.assert_allclose(d.site_xpos[scene.sphere_sites[i]], p + R @ np.array(s.offset), atol=1e-9)
    np.testing.assert_allclose(scene.sphere_radii, [s.radius for s in spheres])


def test_only_actuated_joints_with_urdf_limits(robot_scene):
    spec, robot, scene = robot_scene
    m = scene.model
    assert m.nq == m.nv == m.nu == robot.dof  # locked joints (the Panda's fingers) are welded
    assert [m.joint(i).name for i in range(m.njnt)] == robot.joint_names
    for i in range(m.njnt):
        if m.jnt_limited[i]:
            np.testing.assert_allclose(m.jnt_range[i], [robot.q_min[i], robot.q_max[i]])


def test_locked_fingers_are_welded_at_their_value():
    spec = load_spec("panda")
    robot = load_robot_for(spec)
    scene = build_scene(robot, spec)
    d = mujoco.MjData(scene.model)
    mujoco.mj_kinematics(scene.model, d)
    hand, left = scene.link_bodies["panda_hand"], scene.link_bodies["panda_leftfinger"]
    offset = d.xmat[hand].reshape(3, 3).T @ (d.xpos[left] - d.xpos[hand])
    np.testing.assert_allclose(offset, [0.0, 0.0, 0.0584], atol=1e-9)  # URDF finger joint origin, value 0


def test_gravity_is_compensated_at_rest():
    spec = load_spec("panda")
    robot = load_robot_for(spec)
    scene = build_scene(robot, spec)
    m, d = scene.model, mujoco.MjData(scene.model)
    q0 = np.array(ROBOT_SETUPS["panda"].start)
    d.qpos[:] = q0
    for _ in range(200):  # 1 s, zero velocity command
        mujoco.mj_step(m, d)
    assert np.abs(d.qpos - q0).max() < 1e-9
    assert np.linalg.norm(m.opt.gravity) > 9  # gravity is on, compensated per body


def test_robot_touches_obstacles_and_table_only(robot_scene):
    spec, robot, scene = robot_scene
    full = build_scene(robot, spec, obstacles=np.array([[5.0, 0, 0, 0.1]]), table=Table(top=-5.0))
    m, d = full.model, mujoco.MjData(full.model)
    rng = np.random.default_rng(3)
    for _ in range(50):  # the robot's own links overlap at many configurations: no contact is reported
        d.qpos[:] = robot.random_configuration(rng)
        mujoco.mj_forward(m, d)
        assert d.ncon == 0
    # an obstacle on the end effector is a contact
    d.qpos[:] = robot.neutral()
    mujoco.mj_kinematics(m, d)
    ee = d.xpos[full.goal_body].copy()
    touching = build_scene(robot, spec, obstacles=np.array([[*ee, 0.05]]))
    d2 = mujoco.MjData(touching.model)
    d2.qpos[:] = robot.neutral()
    mujoco.mj_forward(touching.model, d2)
    assert d2.ncon > 0
    assert all(touching.robot_geoms[c.geom].sum() == 1 for c in d2.contact)


def test_physics_options_follow_the_control_config():
    spec = load_spec("panda")
    scene = build_scene(load_robot_for(spec), spec, control=ControlConfig(timestep=0.01, kv=50.0))
    assert scene.model.opt.timestep == 0.01
    assert scene.model.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    np.testing.assert_allclose(scene.model.actuator_gainprm[:, 0], 50.0)
    np.testing.assert_allclose(scene.model.actuator_ctrlrange[:, 1], load_robot_for(spec).full_model.velocityLimit[:7])


def test_obstacles_with_nonpositive_radius_are_skipped():
    spec = load_spec("panda")
    scene = build_scene(load_robot_for(spec), spec, obstacles=np.array([[0.5, 0, 0.5, 0.1], [0, 0, -1000, 0.0]]))
    assert len(scene.obstacle_geoms) == 1
    assert scene.obstacles.shape == (1, 4)

"""The MuJoCo scene of a mobile manipulator: the same kinematics as fabgen's FK, the base body, and a base that
follows qdot = J_nh u without slipping."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
import yaml

from _base_motion import base_pose_after

from fabgen.bases import BASE_JOINTS, load_base
from fabgen.bases.diff_drive import j_nh
from fabgen.bases.diff_drive import base_velocity_command, lateral_slip
from fabgen.sim.mobile import BASE_SERVO_STIFFNESS
from fabgen.sim.scene import ROBOT_CONTYPE, build_scene
from fabgen.spec import SPECS_DIR, load_robot_for, load_spec, parse_spec


def _spec(kind: str):
    if kind == "diff_drive":
        return load_spec("boxer_panda")
    data = yaml.safe_load((SPECS_DIR / "boxer_panda.yaml").read_text())
    data["base"] = {"type": "holonomic", "model": "boxer"}
    return parse_spec(data, default_name="boxer_panda")


@pytest.fixture(scope="module", params=["diff_drive", "holonomic"])
def mobile(request):
    spec = _spec(request.param)
    robot = load_robot_for(spec)
    return spec, robot, build_scene(robot, spec, obstacles=np.array([[1.5, 0.0, 0.2, 0.2]]),
                                    boxes=np.array([[0.0, 1.5, 0.3, 0.3, 0.2, 0.3, 0.4]]))


def test_body_poses_sites_and_base_geometry_equal_fabgen_fk(mobile):
    spec, robot, scene = mobile
    m, d = scene.model, mujoco.MjData(scene.model)
    desc = load_base("boxer")
    links = list(scene.link_bodies)
    assert set(robot.link_names) <= set(links)
    fk = robot.fk_function(links)
    spheres = spec.obstacle_spheres()
    box = m.geom(f"{desc.link}_box")
    rng = np.random.default_rng(7)
    for _ in range(20):
        q = robot.random_configuration(rng) * np.r_[3.0, 3.0, 1.0, np.ones(robot.dof - 3)]
        d.qpos[:] = q
        mujoco.mj_kinematics(m, d)
        out = fk(q)
        pose = {}
        for i, link in enumerate(links):
            R, p = np.array(out[2 * i]), np.array(out[2 * i + 1]).ravel()
            pose[link] = R, p
            np.testing.assert_allclose(d.xpos[scene.link_bodies[link]], p, atol=1e-12, err_msg=link)
            np.testing.assert_allclose(d.xmat[scene.link_bodies[link]].reshape(3, 3), R, atol=1e-12, err_msg=link)
        for i, s in enumerate(spheres):
            R, p = pose[s.link]
            np.testing.assert_allclose(d.site_xpos[scene.sphere_sites[i]], p + R @ np.array(s.offset), atol=1e-12)
        R, p = pose[desc.link]
        np.testing.assert_allclose(d.geom_xpos[box.id], p + R @ np.array(desc.body_center), atol=1e-12)
    np.testing.assert_allclose(box.size, 0.5 * np.array(desc.body_size))
    assert scene.robot_geoms[box.id] and box.contype == ROBOT_CONTYPE
    wheels = [m.geom(f"{desc.link}_wheel_{side}") for side in ("left", "right")]
    assert all(not scene.robot_geoms[w.id] and w.contype == 0 and w.conaffinity == 0 for w in wheels)
    # the base's mass and inertia are the description's box (on base_yaw, with the arm's fixed root link)
    arm_mass = sum(I.mass for I in load_robot_for(load_spec("panda")).full_model.inertias)
    assert m.body_subtreemass[m.body("base_x_body").id] == pytest.approx(desc.mass + arm_mass + 2e-3, abs=1e-9)
    floor = m.geom("floor")
    assert floor.pos[2] == 0.0 and floor.size[0] >= 10.0 and floor.contype == 0 and floor.conaffinity == 0


def test_joints_and_servos(mobile):
    spec, robot, scene = mobile
    m = scene.model
    assert scene.joint_names == robot.joint_names and m.nu == robot.dof
    for i, name in enumerate(BASE_JOINTS):
        jnt = m.joint(name)
        assert jnt.id == i and not m.jnt_limited[i] and m.actuator(f"servo_{name}").id == i
        assert m.jnt_type[i] == (mujoco.mjtJoint.mjJNT_HINGE if name == "base_yaw" else mujoco.mjtJoint.mjJNT_SLIDE)
        assert not m.actuator_ctrllimited[i]
    np.testing.assert_allclose(m.jnt_axis[:3], np.eye(3))
    assert m.jnt_limited[3:].all()
    np.testing.assert_allclose(m.jnt_range[3:], np.c_[robot.q_min[3:], robot.q_max[3:]])
    # the servo's stiffness h kv / M_ii at the reference configuration
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    M = np.zeros((m.nv, m.nv))
    mujoco.mj_fullM(m, d, M)
    stiffness = m.opt.timestep * m.actuator_gainprm[:3, 0] / np.diag(M)[:3]
    np.testing.assert_allclose(stiffness, BASE_SERVO_STIFFNESS, rtol=1e-4)   # MuJoCo's virtual bodies: 1e-3 kg
    assert scene.base.type is spec.base.type and scene.base.offset == spec.base.reference_offset


def _drive(scene, rng, steps, command, q_arm):
    """Drive the scene from the arm's configuration ``q_arm`` with the arm's velocity servos tracking random ramps
    and the base commanded by ``command(k)`` before each physics step; yields (k, pose before, u_base, data)
    after each step."""
    m, d = scene.model, mujoco.MjData(scene.model)
    d.qpos[3:] = q_arm
    arm, arm_target = np.zeros(m.nu - 3), np.zeros(m.nu - 3)
    for k in range(steps):
        if k % 10 == 0:   # a control period of 0.05 s: the arm accelerates by at most 2 rad/s^2
            if k % 200 == 0:
                arm_target = rng.uniform(-0.5, 0.5, m.nu - 3)
            arm += np.clip(arm_target - arm, -0.1, 0.1)
        d.ctrl[3:] = arm
        before = d.qpos[:3].copy()
        u = command(k)
        scene.base.command(d, u)
        mujoco.mj_step(m, d)
        yield k, before, scene.base.clip(u), d


def test_diff_drive_follows_the_integral_of_j_nh_u():
    """Per physics step the simulated base pose equals the integral of qdot = J_nh u from the previous pose to
    1e-9, over 10 s of (v, omega) with accelerations up to 1 m/s^2 and 1 rad/s^2 (ramps, as from a planner) and a
    moving arm; the axle's lateral slip stays at the servo's precision; the whole run stays on the integral from
    the start."""
    spec = _spec("diff_drive")
    robot = load_robot_for(spec)
    scene = build_scene(robot, spec)
    offset, h = spec.base.reference_offset, scene.model.opt.timestep
    rng = np.random.default_rng(3)
    targets = rng.uniform(-1.0, 1.0, (10, 2))
    u = np.zeros(2)
    schedule = []
    for k in range(2000):
        if k % 10 == 0:
            u = u + np.clip(targets[k // 200] - u, -0.05, 0.05)
        schedule.append(u.copy())
    errors, slips, q_free = [], [], np.zeros(3)
    for k, before, u_base, d in _drive(scene, rng, len(schedule), lambda k: schedule[k], robot.neutral()[3:]):
        errors.append(np.abs(d.qpos[:3] - base_pose_after(before, u_base, offset, h, 16)).max())
        slips.append(lateral_slip(before[2], d.qvel[:3], offset, h))
        q_free = base_pose_after(q_free, u_base, offset, h, 16)
    errors, slips = np.array(errors), np.abs(slips)
    assert errors.max() < 1e-9   # measured 2.7e-11
    assert slips.max() < 1e-8    # m/s (measured 5.7e-10, 2.9e-12 m per step)
    np.testing.assert_allclose(d.qpos[:3], q_free, atol=1e-8)   # after 10 s (measured 1.6e-10)
    assert np.abs(q_free[:2]).max() > 0.5 and np.abs(np.diff(np.array(schedule), axis=0)).max() > 0
    # the agreement is not the trivial one: over a step the arc differs from h J_nh u by O(h^2)
    q0, u0 = np.array([0.0, 0.0, 0.3]), np.array([1.0, 1.0])
    assert np.abs(base_pose_after(q0, u0, offset, h, 16) - (q0 + h * j_nh(q0, offset) @ u0)).max() > 1e-5


def test_base_command_and_slip_formulas():
    rng = np.random.default_rng(8)
    for _ in range(20):
        yaw, v, w, offset = rng.uniform(-4, 4), rng.uniform(-2, 2), rng.uniform(-2, 2), rng.uniform(0, 0.6)
        h = 0.005
        cmd = base_velocity_command(yaw, v, w, offset, h)
        q0 = np.array([0.3, -0.2, yaw])
        np.testing.assert_allclose(q0 + h * cmd, base_pose_after(q0, np.array([v, w]), offset, h, 16), atol=1e-14)
        np.testing.assert_allclose(base_velocity_command(yaw, v, w, offset, 1e-9), j_nh(q0, offset) @ [v, w],
                                   atol=1e-9)
        assert abs(lateral_slip(yaw, cmd, offset, h)) < 1e-14
        # a sideways push of 0.1 m/s is measured as such
        side = cmd + 0.1 * np.r_[-np.sin(yaw + w * h / 2), np.cos(yaw + w * h / 2), 0.0]
        assert lateral_slip(yaw, side, offset, h) == pytest.approx(0.1, abs=1e-12)


def test_commands_are_clipped_in_v_and_omega():
    spec = _spec("diff_drive")
    robot = load_robot_for(spec)
    scene = build_scene(robot, spec)
    h, offset = scene.model.opt.timestep, spec.base.reference_offset
    np.testing.assert_array_equal(scene.base.clip([5.0, -3.0]), [1.0, -1.0])
    for k, before, u_base, d in _drive(scene, np.random.default_rng(0), 50, lambda k: np.array([5.0, -3.0]),
                                            robot.neutral()[3:]):
        np.testing.assert_array_equal(u_base, [1.0, -1.0])
        assert abs(lateral_slip(before[2], d.qvel[:3], offset, h)) < 1e-8   # from rest to the limits at once
    np.testing.assert_allclose(d.qvel[2], -1.0, atol=1e-9)


def test_holonomic_base_moves_at_its_world_velocity():
    spec = _spec("holonomic")
    robot = load_robot_for(spec)
    scene = build_scene(robot, spec)
    h = scene.model.opt.timestep
    targets = np.random.default_rng(4).uniform(-1.5, 1.5, (5, 3))
    u = np.zeros(3)
    schedule = []
    for k in range(1000):
        if k % 10 == 0:
            u = u + np.clip(targets[k // 200] - u, -0.05, 0.05)
        schedule.append(u.copy())
    worst = 0.0
    for k, before, u_base, d in _drive(scene, np.random.default_rng(5), len(schedule), lambda k: schedule[k],
                                            robot.neutral()[3:]):
        np.testing.assert_array_equal(u_base, np.clip(schedule[k], -np.r_[1.9, 1.9, 2.0], np.r_[1.9, 1.9, 2.0]))
        worst = max(worst, np.abs(d.qpos[:3] - (before + h * u_base)).max())
    assert worst < 1e-9


def test_base_collides_with_obstacles_on_the_floor():
    """The base's box touches a box and a sphere resting on the floor (real contacts), not the floor itself."""
    spec = _spec("diff_drive")
    robot = load_robot_for(spec)
    scene = build_scene(robot, spec, obstacles=np.array([[-1.2, 0.0, 0.15, 0.15]]),
                        boxes=np.array([[1.2, 0.0, 0.2, 0.1, 0.4, 0.2, 0.0]]))
    m = scene.model
    box = m.geom("boxer_base_link_box").id
    for v, obstacle in ((0.8, scene.box_geoms[0]), (-0.8, scene.obstacle_geoms[0])):
        touched = set()
        for k, before, u_base, d in _drive(scene, np.random.default_rng(1), 400, lambda k: np.array([v, 0.0]),
                                                robot.neutral()[3:]):
            touched |= {frozenset((int(c.geom1), int(c.geom2))) for c in d.contact[:d.ncon]}
        assert frozenset((box, int(obstacle))) in touched
        assert all(m.geom("floor").id not in pair for pair in touched)


def test_fixed_base_scene_has_no_base():
    spec = load_spec("panda")
    scene = build_scene(load_robot_for(spec), spec)
    assert scene.base is None and scene.model.nu == 7 and "base_x" not in [scene.model.joint(i).name
                                                                         for i in range(scene.model.njnt)]


def test_arm_joint_limits_hold_on_a_turning_base():
    """A Panda joint driven into its limit by its servo passes it by as much on a turning, driving base as on a
    fixed base (MuJoCo's soft limit against the servo's torque): the base's stiff servo does not upset the
    constraint solver (module docstring of fabgen.sim.mobile)."""
    push = np.r_[0.0, 2.0, 0.0, 0.0, 0.0, 0.0, 0.0]   # panda_joint2 at 2 rad/s into its upper limit
    overshoot = {}
    for name in ("panda", "boxer_panda"):
        spec = load_spec(name)
        robot = load_robot_for(spec)
        scene = build_scene(robot, spec)
        m, d = scene.model, mujoco.MjData(scene.model)
        n = robot.dof - 7
        d.qpos[n:] = robot.neutral()[n:]
        for _ in range(600):
            d.ctrl[n:] = push
            if scene.base is not None:
                scene.base.command(d, [0.8, 0.5])
            mujoco.mj_step(m, d)
        overshoot[name] = d.qpos[n + 1] - robot.q_max[n + 1]
    assert 0.0 < overshoot["panda"] < 0.1
    assert overshoot["boxer_panda"] == pytest.approx(overshoot["panda"], abs=0.01)

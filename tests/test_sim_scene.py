"""The MuJoCo scene: same kinematics as fabgen's FK, locked joints welded, gravity compensated, contacts filtered."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from fabgen.sim.control import ControlConfig
from fabgen.scenarios.scenario import ROBOT_SETUPS
from fabgen.scenarios import Table
from fabgen.sim.scene import build_scene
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


# A planar base (two massless virtual links on prismatic x and y joints, a heading joint) carrying a 2-link arm.
_PLANAR_BASE_ARM = """<robot name="planar_arm">
  <link name="world"/><link name="base_x"/><link name="base_y"/>
  <link name="base"><inertial><mass value="10"/><inertia ixx="0.5" ixy="0" ixz="0" iyy="0.4" iyz="0" izz="0.3"/>
    </inertial><collision><geometry><box size="0.4 0.4 0.2"/></geometry></collision></link>
  <link name="arm"><inertial><origin xyz="0 0 0.2"/><mass value="2"/>
    <inertia ixx="0.03" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.01"/></inertial>
    <collision><origin xyz="0 0 0.2"/><geometry><cylinder radius="0.05" length="0.4"/></geometry></collision></link>
  <link name="tool"/>
  <joint name="x" type="prismatic"><parent link="world"/><child link="base_x"/><axis xyz="1 0 0"/>
    <limit lower="-2" upper="2" effort="100" velocity="1"/></joint>
  <joint name="y" type="prismatic"><parent link="base_x"/><child link="base_y"/><axis xyz="0 1 0"/>
    <limit lower="-2" upper="2" effort="100" velocity="1"/></joint>
  <joint name="theta" type="revolute"><parent link="base_y"/><child link="base"/><axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="100" velocity="1"/></joint>
  <joint name="shoulder" type="revolute"><parent link="base"/><child link="arm"/><origin xyz="0 0 0.1"/>
    <axis xyz="0 1 0"/><limit lower="-2" upper="2" effort="100" velocity="1"/></joint>
  <joint name="tool_joint" type="fixed"><parent link="arm"/><child link="tool"/><origin xyz="0 0 0.4"/></joint>
</robot>"""


def _spec_file(tmp_path, urdf_text: str, spheres: str, goal: str):
    (tmp_path / "robot.urdf").write_text(urdf_text)
    (tmp_path / "spec.yaml").write_text(f"name: test_robot\nrobot: robot.urdf\ncollision_spheres: {spheres}\n"
                                        f"goal: {{link: {goal}}}\n")
    return load_spec(tmp_path / "spec.yaml")


def test_massless_moving_links_get_the_minimal_inertia_in_the_scene_only(tmp_path):
    from fabgen.sim.scene import MIN_BODY_INERTIA, MIN_BODY_MASS

    spec = _spec_file(tmp_path, _PLANAR_BASE_ARM, "[{link: tool, radius: 0.05}]", "tool")
    robot = load_robot_for(spec)
    scene = build_scene(robot, spec)   # MuJoCo refuses a moving body of mass 0 ("larger than mjMINVAL")
    m = scene.model
    full = robot.full_model
    for name, joint in (("base_x", "x"), ("base_y", "y")):
        assert full.inertias[full.getJointId(joint)].mass == 0   # the planner's model keeps mass 0
        b = m.body(name).id
        assert m.body_mass[b] == MIN_BODY_MASS
        np.testing.assert_allclose(m.body_inertia[b], [MIN_BODY_INERTIA] * 3)
    for link, joint in (("base", "theta"), ("arm", "shoulder")):   # massive links: Pinocchio's inertia
        b, I = m.body(link).id, full.inertias[full.getJointId(joint)]
        assert m.body_mass[b] == pytest.approx(I.mass, rel=1e-12)
        np.testing.assert_allclose(np.sort(m.body_inertia[b]), np.sort(np.linalg.eigvalsh(I.inertia)), rtol=1e-9)
        np.testing.assert_allclose(m.body_ipos[b], I.lever, atol=1e-12)
    d = mujoco.MjData(m)
    for _ in range(200):   # the scene steps: 1 s at rest, gravity compensated, nothing moves
        mujoco.mj_step(m, d)
    assert np.all(np.isfinite(d.qpos)) and np.abs(d.qpos).max() < 1e-9


def test_shipped_scenes_keep_every_body_mass(robot_scene):
    from fabgen.sim.scene import MIN_BODY_MASS

    spec, robot, scene = robot_scene
    full = robot.full_model
    masses = sorted(float(full.inertias[j].mass) for j in range(1, full.njoints) if full.inertias[j].mass > 0)
    body = sorted(float(x) for x in scene.model.body_mass if x > 0)
    np.testing.assert_allclose(body, masses, rtol=1e-12)
    assert MIN_BODY_MASS not in body


def test_a_missing_mesh_leaves_its_link_without_geometry_and_says_so(tmp_path):
    from fabgen.sim.scene import SceneWarning

    urdf = _PLANAR_BASE_ARM.replace('<box size="0.4 0.4 0.2"/>', '<mesh filename="meshes/base.stl"/>')
    spec = _spec_file(tmp_path, urdf, "[{link: tool, radius: 0.05}]", "tool")
    with pytest.warns(SceneWarning, match=r"the collision meshes of base cannot be used in the simulation \(base: "
                                          r"meshes/base.stl not found\); base has no sphere in the spec"):
        scene = build_scene(load_robot_for(spec), spec)
    assert [scene.geom_labels[g] for g in np.flatnonzero(scene.robot_geoms)] == ["arm"]   # the cylinder


# --- the dynamic world: planes, boxes, mocap obstacles, the table at the base height ---------------------------

PLANES = np.array([[0.0, 0.0, 1.0, 0.02], [0.3, -1.0, 0.2, -0.5]])          # z >= 0.02; a tilted wall
BOXES = np.array([[0.6, 0.1, 0.4, 0.15, 0.2, 0.01, 0.3], [0.5, -0.3, 0.7, 0.05, 0.1, 0.2, -1.1]])


@pytest.fixture(scope="module")
def world_scene():
    spec = load_spec("panda")
    robot = load_robot_for(spec)
    probe = np.array([[0.0, 0.0, 2.0, 0.04]])   # a mocap sphere, moved around as a distance probe
    return build_scene(robot, spec, obstacles=probe, moving=[True], planes=PLANES, boxes=BOXES)


def test_plane_and_box_clearance_equals_mujocos_geom_distance(world_scene):
    from fabgen.sim.metrics import clearance

    scene = world_scene
    m, d = scene.model, mujoco.MjData(scene.model)
    probe = scene.obstacle_geoms[0]
    radius = scene.obstacles[0, 3]
    assert list(scene.obstacle_mocap) == [0] and len(scene.plane_geoms) == 2 and len(scene.box_geoms) == 2
    rng = np.random.default_rng(5)
    checked = {"outside": 0, "inside": 0}
    for _ in range(400):
        p = rng.uniform([0.3, -0.5, 0.0], [0.9, 0.4, 1.0])
        d.mocap_pos[0] = p
        mujoco.mj_kinematics(m, d)
        for geom, kind, row in ([(g, "planes", r) for g, r in zip(scene.plane_geoms, PLANES)]
                                + [(g, "boxes", r) for g, r in zip(scene.box_geoms, BOXES)]):
            ours = float(clearance(p[None, None], np.array([radius]), np.zeros((0, 4)), **{kind: row[None]})[0])
            if abs(ours) > 0.2:
                continue   # mj_geomDistance reports distances up to distmax only
            theirs = mujoco.mj_geomDistance(m, d, int(probe), int(geom), 0.5, np.zeros(6))
            assert ours == pytest.approx(theirs, abs=1e-6), (kind, row, p)
            checked["inside" if ours < 0 else "outside"] += 1
    assert checked["outside"] > 50 and checked["inside"] > 10


def test_moving_obstacles_are_mocap_bodies_with_contacts(world_scene):
    scene = world_scene
    m, d = scene.model, mujoco.MjData(scene.model)
    assert m.nmocap == 1 and m.body_mocapid[m.geom_bodyid[scene.obstacle_geoms[0]]] == 0
    d.qpos[:] = ROBOT_SETUPS["panda"].start
    mujoco.mj_kinematics(m, d)
    hand = d.xpos[scene.goal_body].copy()
    d.mocap_pos[0] = hand + [0.5, 0, 0]
    mujoco.mj_forward(m, d)
    assert d.ncon == 0
    d.mocap_pos[0] = hand                      # moved onto the hand: a real contact
    mujoco.mj_forward(m, d)
    assert d.ncon > 0 and all(scene.obstacle_geoms[0] in c.geom for c in d.contact[:d.ncon])
    np.testing.assert_allclose(d.geom_xpos[scene.obstacle_geoms[0]], hand)
    # static obstacles stay on the world body: no mocap
    static = build_scene(load_robot_for(load_spec("panda")), load_spec("panda"),
                         obstacles=np.array([[0.5, 0, 0.5, 0.1], [0.5, 0.3, 0.5, 0.1]]), moving=[False, True])
    assert list(static.obstacle_mocap) == [-1, 0] and static.model.nmocap == 1


def test_the_base_rests_on_a_table_at_its_height_without_contact():
    spec = load_spec("panda")
    robot = load_robot_for(spec)
    scene = build_scene(robot, spec, table=Table(top=0.0))
    m, d = scene.model, mujoco.MjData(scene.model)
    table = m.geom("table").id
    d.qpos[:] = ROBOT_SETUPS["panda"].start
    mujoco.mj_forward(m, d)
    base = [g for g in np.flatnonzero(scene.robot_geoms) if m.geom_bodyid[g] == 0]   # panda_link0's mesh
    assert base and min(mujoco.mj_geomDistance(m, d, int(g), table, 0.1, np.zeros(6)) for g in base) <= 1e-9
    assert d.ncon == 0                          # it touches the table top, and MuJoCo reports no contact
    # a moving link that reaches into the table is a contact
    moving = [g for g in np.flatnonzero(scene.robot_geoms) if m.geom_bodyid[g] != 0]
    rng = np.random.default_rng(2)
    for _ in range(200):
        d.qpos[:] = robot.random_configuration(rng)
        mujoco.mj_forward(m, d)
        if min(mujoco.mj_geomDistance(m, d, int(g), table, 0.1, np.zeros(6)) for g in moving) < -0.01:
            assert d.ncon > 0
            break
    else:
        pytest.fail("no random configuration reaches into the table")


def test_panda_fingertip_reach_and_the_table_goal_height():
    from fabgen.scenarios.arm import PANDA_FINGERTIP_REACH
    from fabgen.scenarios.setups import TABLE_GOAL_Z

    spec = load_spec("panda")
    scene = build_scene(load_robot_for(spec), spec)
    m, d = scene.model, mujoco.MjData(scene.model)
    mujoco.mj_kinematics(m, d)
    R, p = d.xmat[scene.goal_body].reshape(3, 3), d.xpos[scene.goal_body]
    reach = 0.0
    for g in np.flatnonzero(scene.robot_geoms):
        if m.geom_type[g] != mujoco.mjtGeom.mjGEOM_BOX or "finger" not in m.body(m.geom_bodyid[g]).name:
            continue
        Rl = R.T @ d.geom_xmat[g].reshape(3, 3)      # the finger box in the hand frame, along the tool axis z
        reach = max(reach, (R.T @ (d.geom_xpos[g] - p))[2] + np.abs(Rl[2]) @ m.geom_size[g])
    assert reach == pytest.approx(PANDA_FINGERTIP_REACH, abs=5e-4)
    assert 0.02 <= TABLE_GOAL_Z - reach <= 0.04    # fingertips 2-4 cm above the table top at the goal

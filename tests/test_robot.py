"""Symbolic FK and Jacobians against Pinocchio."""

import casadi as ca
import numpy as np
import pinocchio as pin
import pytest

from fabgen.robot import RobotError, available_robots, load_robot

ROBOTS = {"panda": [f"panda_joint{i}" for i in range(1, 8)], "ur5": None, "xarm7": None, "z1": None, "so100": None,
          # prismatic (aligned and unaligned) finger joints actuated; continuous joints
          "panda_fingers": None, "double_pendulum_continuous": None,
          "iiwa7": None}   # fabgen's own model (fabgen/robots)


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
            fid = robot.frame_id(fr)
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


def test_shipped_robots_resolve_before_example_robot_data(tmp_path, monkeypatch):
    """fabgen's own models (fabgen/robots/<name>/<name>.urdf) are names like example-robot-data's, found first;
    the example-robot-data listing stays example-robot-data's."""
    import fabgen.robot.sources as robot_module

    assert robot_module.shipped_robots() == {"iiwa7": robot_module.ROBOTS_DIR / "iiwa7" / "iiwa7.urdf"}
    assert "iiwa7" not in available_robots()
    with pytest.raises(RobotError, match="use a URDF path or one of: iiwa7, panda, "):
        load_robot("nosuchbot")
    own = tmp_path / "panda"
    own.mkdir()
    (own / "panda.urdf").write_text((robot_module.ROBOTS_DIR / "iiwa7" / "iiwa7.urdf").read_text())
    monkeypatch.setattr(robot_module, "ROBOTS_DIR", tmp_path)
    robot_module.shipped_robots.cache_clear()
    try:
        assert robot_module.resolve_urdf("panda") == own / "panda.urdf"
    finally:
        monkeypatch.undo()
        robot_module.shipped_robots.cache_clear()
    assert robot_module.resolve_urdf("panda") == available_robots()["panda"]


def _urdf_file(tmp_path, mutate=None, text=None):
    """A URDF in tmp_path: the ur5 one after ``mutate(root)`` edits its XML tree, or ``text``."""
    import xml.etree.ElementTree as ET

    path = tmp_path / "arm.urdf"
    if text is not None:
        path.write_text(text)
        return path
    root = ET.parse(available_robots()["ur5"]).getroot()
    if mutate is not None:
        mutate(root)
    path.write_bytes(ET.tostring(root))
    return path


def _joint(root, name):
    return root.find(f"joint[@name='{name}']")


def _set_limit(name, **attrs):
    return lambda root: _joint(root, name).find("limit").attrib.update(attrs)


_MALFORMED = {
    "no_limit": (lambda r: _joint(r, "elbow_joint").remove(_joint(r, "elbow_joint").find("limit")),
                 r"joint 'elbow_joint' \(revolute\) has no <limit>"),
    "nan_limit": (_set_limit("shoulder_lift_joint", lower="nan"),
                  r"joint 'shoulder_lift_joint': <limit lower=\"nan\"> must be a finite number"),
    "text_limit": (_set_limit("wrist_1_joint", upper="pi"), r"joint 'wrist_1_joint': <limit upper=\"pi\">"),
    "no_velocity": (lambda r: _joint(r, "wrist_2_joint").find("limit").attrib.pop("velocity"),
                    r"joint 'wrist_2_joint': <limit> has no velocity attribute"),
    "lower_above_upper": (_set_limit("wrist_3_joint", lower="1.0", upper="-1.0"),
                          r"joint 'wrist_3_joint': lower limit 1 > upper limit -1; swap them"),
    "bad_parent": (lambda r: _joint(r, "elbow_joint").find("parent").set("link", "no_such_link"),
                   r"joint 'elbow_joint': parent link 'no_such_link' is not a <link> of the file; links: .*forearm"),
    "bad_child": (lambda r: _joint(r, "elbow_joint").find("child").set("link", "ghost"),
                  r"joint 'elbow_joint': child link 'ghost' is not a <link>"),
    "no_links": (lambda r: [r.remove(el) for el in r.findall("link")], r"no <link> element"),
    "duplicate_link": (lambda r: r.append(r.find("link")), r"link 'base_link' is defined twice"),
    "bad_joint_type": (lambda r: _joint(r, "elbow_joint").set("type", "hinge"),
                       r"joint 'elbow_joint': type 'hinge' is not a URDF joint type"),
}


@pytest.mark.parametrize("case", list(_MALFORMED))
def test_malformed_urdfs_name_the_file_and_the_problem(tmp_path, case):
    mutate, match = _MALFORMED[case]
    path = _urdf_file(tmp_path, mutate)
    with pytest.raises(RobotError, match=match) as err:
        load_robot(str(path))
    assert str(err.value).startswith(f"URDF {path}: ")


def _tiny(*joints: str, links: str = "abc") -> str:
    """A URDF with one-letter links and the given joints (``"parent child type"``, limits [-1, 1])."""
    body = "".join(f"<link name='{n}'/>" for n in links)
    for i, joint in enumerate(joints):
        parent, child, kind, *extra = joint.split(maxsplit=3)
        body += (f"<joint name='j{i}' type='{kind}'><parent link='{parent}'/><child link='{child}'/>{''.join(extra)}"
                 "<limit lower='-1' upper='1' effort='1' velocity='1'/></joint>")
    return f"<robot name='tiny'>{body}</robot>"


@pytest.mark.parametrize("text, match", [
    (_tiny("a b revolute"), r"2 root links \(a, c\); a URDF is one tree"),
    (_tiny("a b revolute", "a c fixed", "c b fixed"), "link 'b' is the child of two joints, 'j0' and 'j2'"),
    (_tiny("a b revolute", "b a revolute", links="ab"), r"no root link \(the joints form a cycle\)"),
    (_tiny("a b revolute", "c a fixed", "b c fixed"), r"no root link \(the joints form a cycle\)"),
    (_tiny("a b revolute", "b c fixed", "c b fixed", links="abcd"), "link 'b' is the child of two joints"),
    (_tiny("a b revolute", "c d fixed", "d c fixed", links="abcd"), "links c, d are not connected to the root link a"),
    (_tiny("a b revolute <origin xyz='0 0 zz'/>", links="ab"), r"joint 'j0': <origin xyz=\"0 0 zz\"> must be three"),
    (_tiny("a b revolute <axis xyz='0 0.0 0'/>", links="ab"), r"<axis xyz=\"0 0.0 0\"> is not a direction"),
    (_tiny("a b prismatic <axis xyz='1 nan 0'/>", links="ab"), r"<axis xyz=\"1 nan 0\"> must be three finite"),
    ("", "the file is empty"),
    ("  \n", "the file is empty"),
    ("<robot name='x'><link name='a'/>", "not well-formed XML .*truncated"),
    ("<model/>", "the root element is <model>, a URDF's is <robot>"),
    ("<!DOCTYPE robot [<!ENTITY a 'x'>]><robot name='r'><link name='&a;'/></robot>", "DOCTYPE or ENTITY"),
    ("<robot name='r'><link name='a'/><link name='b'/>"
     "<joint name='j' type='fixed'><parent link='a'/><child link='b'/></joint></robot>", "no movable joint"),
])
def test_broken_urdf_files(tmp_path, text, match):
    path = _urdf_file(tmp_path, text=text)
    with pytest.raises(RobotError, match=match):
        load_robot(str(path))


def test_truncated_urdf_is_refused(tmp_path):
    text = available_robots()["ur5"].read_text()
    path = _urdf_file(tmp_path, text=text[:len(text) // 2])
    with pytest.raises(RobotError, match=rf"URDF {path}: not well-formed XML \(.*line \d+"):
        load_robot(str(path))


def test_equal_limits_of_an_actuated_joint(tmp_path):
    path = _urdf_file(tmp_path, _set_limit("elbow_joint", lower="0.5", upper="0.5"))
    with pytest.raises(RobotError, match="joint 'elbow_joint': lower and upper limit are both 0.5"):
        load_robot(str(path))
    # locked, the same joint is fine: only actuated joints need a range
    joints = [j for j in load_robot("ur5").joint_names if j != "elbow_joint"]
    assert load_robot(str(path), joints).dof == 5


def test_every_shipped_robot_passes_the_urdf_check():
    import xml.etree.ElementTree as ET

    from fabgen.robot import check_urdf

    robots = available_robots()
    assert len(set(robots.values())) == len(robots)   # one name per URDF
    for path in robots.values():
        if ET.parse(path).getroot().find("link") is None:   # example-robot-data ships an empty ur3.urdf
            with pytest.raises(RobotError, match=rf"^URDF {path}: no <link> element"):
                check_urdf(path)
        else:
            check_urdf(path)   # raises on a false alarm


def test_every_urdf_of_example_robot_data_has_a_name():
    from fabgen.robot import example_robot_data_dir

    root = example_robot_data_dir() / "example-robot-data" / "robots"
    shipped = {p.resolve() for p in root.rglob("*.urdf")}
    assert shipped == {p.resolve() for p in available_robots().values()}
    assert available_robots()["kinova"].parent.name == "robots"   # <package>/robots/*.urdf are found too


def test_duplicate_joint_names_are_refused(tmp_path):
    text = _tiny("a b revolute", "b c revolute").replace("name='j1'", "name='j0'")
    with pytest.raises(RobotError, match="joint 'j0' is defined twice"):
        load_robot(str(_urdf_file(tmp_path, text=text)))


# URDFs whose links and joints share names: z1 (fixed joint and link gripperStator), so100 (joint and link gripper)
_CLASHES = {"z1": ("gripperStator", [f"joint{i}" for i in range(1, 7)]),
            "so100": ("gripper", ["shoulder_pan", "shoulder_lift", "elbow_flex", "wrist_flex", "wrist_roll"])}


@pytest.mark.parametrize("name", list(_CLASHES))
def test_a_name_shared_by_a_link_and_a_joint_resolves_by_kind(name):
    link, joints = _CLASHES[name]
    full = load_robot(name).full_model
    kinds = {f.type for f in full.frames if f.name == link}
    assert pin.FrameType.BODY in kinds and len(kinds) == 2   # the clash is in the model
    robot = load_robot(name, joints)   # the rest is locked (so100's joint "gripper" included)
    assert link in robot.link_names and robot.joint_names == joints
    fid = robot.frame_id(link)
    assert robot.model.frames[fid].type == pin.FrameType.BODY
    # the body frame's pose, against Pinocchio's own FK of the link (looked up by name and kind)
    data = robot.model.createData()
    qv = robot.random_configuration(np.random.default_rng(3))
    pin.framesForwardKinematics(robot.model, data, robot.pinocchio_q(qv))
    M = data.oMf[robot.model.getFrameId(link, pin.FrameType.BODY)]
    R, p = robot.fk_function([link])(qv)
    np.testing.assert_allclose(np.array(p).ravel(), M.translation, atol=1e-12)
    np.testing.assert_allclose(np.array(R), M.rotation, atol=1e-12)
    # the reduced model keeps the original names of joints and locked joints' frames
    assert [robot.model.names[j] for j in range(1, robot.model.njoints)] == joints
    assert not any("#" in f.name for f in robot.model.frames)


def test_no_actuated_joint():
    with pytest.raises(RobotError, match="no actuated joint: list at least one of the movable joints"):
        load_robot("ur5", [])


@pytest.mark.parametrize("inertial, match", [
    ("<mass value='heavy'/>", r"link 'b' <inertial>: <mass value=\"heavy\"> must be a finite number"),
    ("<mass value='-1'/>", r"link 'b' <inertial>: <mass value> must be a number >= 0, got '-1'"),
    ("<inertia ixx='1' ixy='0' ixz='0' iyy='inf' iyz='0' izz='1'/>", r"<inertia iyy=\"inf\"> must be a finite"),
    ("<origin xyz='0 0'/>", r"link 'b' <inertial>: <origin xyz=\"0 0\"> must be three finite numbers"),
])
def test_link_numbers_are_not_silently_dropped(tmp_path, inertial, match):
    # Pinocchio's parser would skip such an inertial (mass 0) with a message on stderr and load the model
    text = _tiny("a b revolute", links="ab").replace("<link name='b'/>", f"<link name='b'><inertial>{inertial}"
                                                                         "</inertial></link>")
    with pytest.raises(RobotError, match=match):
        load_robot(str(_urdf_file(tmp_path, text=text)))


def test_what_only_pinocchio_refuses_is_a_robot_error(tmp_path):
    path = _urdf_file(tmp_path, text=_tiny("a b revolute <dynamics damping='strong'/>", links="ab"))
    with pytest.raises(RobotError, match=rf"^URDF {path}: Pinocchio cannot build a model from it"):
        load_robot(str(path))


# --- fabgen robots: groups, an arm's chain and tool frames ---------------------------------------------------------
#: (group, arm joints, gripper joints) of named robots; arm joints None: not an arm
_GROUPS = {
    "panda": ("arm", 7, ["panda_finger_joint1", "panda_finger_joint2"]),
    "ur5": ("arm", 6, []),
    "kinova": ("arm", 6, []),   # its fingers are fixed joints
    "z1": ("arm", 6, ["jointGripper"]),
    "so100": ("arm", 5, ["gripper"]),   # the joint "gripper" moves the jaw; the link "gripper" is the arm's last
    "talos_left_arm": ("arm", 6, ["gripper_left_joint"]),   # the URDF starts at arm_left_1_link
    "iiwa7": ("arm", 7, []),
    "tiago": ("mobile", None, None),
    "solo12": ("legged", None, None),
    "talos_reduced": ("legged", None, None),
    "allegro_right_hand": ("hand", None, None),
    "baxter": ("multi_arm", None, None),   # two arms and a head on a torso
    "alex_nub_hands": ("multi_arm", None, None),   # a humanoid upper body
    "iris": ("aerial", None, None),
    "hextilt_flying_arm_5": ("aerial", None, None),
    "double_pendulum": ("other", None, None),
    "finger_edu": ("other", None, None),
}


@pytest.mark.parametrize("name", list(_GROUPS))
def test_robot_groups(name):
    from fabgen.robot import describe_robot, resolve_urdf

    group, n_arm, grip = _GROUPS[name]
    d = describe_robot(resolve_urdf(name))
    assert d.group == group, (name, d)
    if n_arm is not None:
        assert len(d.arm_joints) == n_arm and list(d.gripper_joints) == grip, d
        assert d.joint_count == f"{n_arm}" + (f" (+{len(grip)} gripper)" if grip else "")
    if group == "multi_arm":
        assert d.note.startswith("its movable joints branch at ") and not d.arm_joints


def test_tool_frames_best_first():
    from fabgen.robot import describe_robot, resolve_urdf

    assert describe_robot(resolve_urdf("panda")).tool_frames == ("panda_hand_tcp", "panda_hand", "panda_link8",
                                                                 "panda_link7")
    assert describe_robot(resolve_urdf("ur5")).tool_frames == ("tool0", "ee_link", "wrist_3_link")
    kinova = describe_robot(resolve_urdf("kinova")).tool_frames
    assert kinova == ("j2s6s200_end_effector", "j2s6s200_link_6")   # the fixed finger links are not tools
    assert describe_robot(resolve_urdf("z1")).tool_frames == ("gripperStator", "link06")


def test_every_arm_is_one_chain_with_its_gripper_apart():
    """For every URDF classified ``arm``, against Pinocchio's model of it (every joint movable): the arm joints
    are the chain from the root to the first tool frame, root first; every movable joint is an arm joint or a
    gripper joint; the tool frames ride on the last arm joint; no gripper joint lies on the chain."""
    from fabgen.robot import describe_robot, shipped_robots

    arms = 0
    for name, path in {**available_robots(), **shipped_robots()}.items():
        d = describe_robot(path)
        if d.group != "arm":
            continue
        arms += 1
        model = load_robot(str(path)).model
        chain, j = [], model.frames[model.getFrameId(d.tool_frames[0], pin.FrameType.BODY)].parentJoint
        while j > 0:
            chain.append(model.names[j])
            j = model.parents[j]
        assert tuple(chain[::-1]) == d.arm_joints, name
        movable = {model.names[j] for j in range(1, model.njoints)}
        assert movable == set(d.arm_joints) | set(d.gripper_joints) and not set(d.arm_joints) & set(d.gripper_joints)
        last = model.getJointId(d.arm_joints[-1])
        for frame in d.tool_frames:
            assert model.frames[model.getFrameId(frame, pin.FrameType.BODY)].parentJoint == last, (name, frame)
    assert arms >= 15


def _branch_urdf(tmp_path, joints: list[str]) -> str:
    """A URDF of links named after the joints' children: ``"name parent child"`` revolute joints from link
    ``base``."""
    links = {"base"} | {j.split()[2] for j in joints}
    body = "".join(f"<link name='{n}'/>" for n in sorted(links))
    for joint in joints:
        name, parent, child = joint.split()
        body += (f"<joint name='{name}' type='revolute'><parent link='{parent}'/><child link='{child}'/>"
                 "<axis xyz='0 0 1'/><limit lower='-1' upper='1' effort='1' velocity='1'/></joint>")
    path = tmp_path / "robot.urdf"
    path.write_text(f"<robot name='r'>{body}</robot>")
    return path


@pytest.mark.parametrize("joints, group, arm, grip, note", [
    # a gripper joint is one behind an arm joint: named so, or moving a finger's link
    (["a1 base l1", "a2 l1 l2", "a3 l2 l3", "grip_finger l3 f1", "j_jaw l3 jaw_link"], "arm", 3,
     ["grip_finger", "j_jaw"], ""),
    # a finger robot: its finger-named joints are the chain, not a gripper's
    (["finger_j1 base l1", "finger_j2 l1 l2", "finger_j3 l2 l3"], "other", 0, [], "one chain of 3 finger joints"),
    # two arms on a torso
    (["t base torso", "l1 torso la1", "l2 la1 la2", "r1 torso ra1", "r2 ra1 ra2"], "multi_arm", 0, [],
     "its movable joints branch at torso"),
    (["a1 base l1", "a2 l1 l2"], "other", 0, [], "one chain of 2 movable joints"),
])
def test_groups_of_small_trees(tmp_path, joints, group, arm, grip, note):
    from fabgen.robot import describe_robot

    d = describe_robot(_branch_urdf(tmp_path, joints))
    assert (d.group, len(d.arm_joints), list(d.gripper_joints)) == (group, arm, grip) and d.note.startswith(note), d

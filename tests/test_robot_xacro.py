"""A .xacro robot description (fabgen.robot.xacro): expanded by the xacro package into the cache, loaded as the
URDF it stands for (the same kinematics as that URDF written out), with $(find PKG) answered without ROS; a
file xacro cannot expand is a RobotError naming it."""

from __future__ import annotations

import numpy as np
import pytest

from fabgen.robot import RobotError, load_robot
from fabgen.robot.sources import package_dirs_for, resolve_urdf
from fabgen.robot.xacro import xacro_source

#: a 3-joint arm written with a macro, a property, an include and $(find) (the package folder arm_description)
XACRO = """<?xml version="1.0"?>
<robot xmlns:xacro="http://www.ros.org/wiki/xacro" name="arm">
  <xacro:property name="length" value="0.3"/>
  <xacro:include filename="$(find arm_description)/urdf/link.xacro"/>
  <link name="base"/>
  <xacro:segment name="a" parent="base" z="0.1" axis="0 0 1"/>
  <xacro:segment name="b" parent="a" z="${length}" axis="0 1 0"/>
  <xacro:segment name="c" parent="b" z="${length * 0.8}" axis="0 1 0"/>
</robot>
"""
LINK = """<?xml version="1.0"?>
<robot xmlns:xacro="http://www.ros.org/wiki/xacro">
  <xacro:macro name="segment" params="name parent z axis">
    <link name="${name}">
      <inertial><mass value="1"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>
    </link>
    <joint name="${name}_joint" type="revolute">
      <parent link="${parent}"/><child link="${name}"/>
      <origin xyz="0 0 ${z}" rpy="0 0 ${pi / 8}"/><axis xyz="${axis}"/>
      <limit lower="${-pi / 2}" upper="${pi / 2}" effort="10" velocity="2"/>
    </joint>
  </xacro:macro>
</robot>
"""


def _urdf() -> str:
    """The same arm written out by hand."""
    def segment(name, parent, z, axis):
        return (f'<link name="{name}"><inertial><mass value="1"/><inertia ixx="0.01" iyy="0.01" izz="0.01" '
                f'ixy="0" ixz="0" iyz="0"/></inertial></link><joint name="{name}_joint" type="revolute">'
                f'<parent link="{parent}"/><child link="{name}"/><origin xyz="0 0 {z}" rpy="0 0 {np.pi / 8!r}"/>'
                f'<axis xyz="{axis}"/><limit lower="{-np.pi / 2!r}" upper="{np.pi / 2!r}" effort="10" '
                'velocity="2"/></joint>')
    return ('<?xml version="1.0"?><robot name="arm"><link name="base"/>' + segment("a", "base", 0.1, "0 0 1")
            + segment("b", "a", 0.3, "0 1 0") + segment("c", "b", 0.3 * 0.8, "0 1 0") + "</robot>")


@pytest.fixture
def description(tmp_path, monkeypatch):
    monkeypatch.setenv("FABGEN_CACHE_DIR", str(tmp_path / "cache"))
    pkg = tmp_path / "ws" / "arm_description" / "urdf"
    pkg.mkdir(parents=True)
    (pkg / "link.xacro").write_text(LINK)
    (pkg / "arm.urdf.xacro").write_text(XACRO)
    (tmp_path / "arm.urdf").write_text(_urdf())
    return pkg / "arm.urdf.xacro", tmp_path / "arm.urdf"


def test_a_xacro_file_loads_as_the_urdf_it_expands_to(description):
    xacro_file, urdf = description
    robot, same = load_robot(str(xacro_file)), load_robot(str(urdf))
    assert robot.joint_names == same.joint_names == ["a_joint", "b_joint", "c_joint"]
    assert np.allclose(robot.q_max, np.pi / 2) and np.allclose(robot.q_min, -np.pi / 2)
    rng = np.random.default_rng(0)
    for _ in range(5):
        q = rng.uniform(-1.5, 1.5, 3)
        R1, p1 = (np.array(v) for v in robot.fk_function(["c"])(q))
        R2, p2 = (np.array(v) for v in same.fk_function(["c"])(q))
        assert np.allclose(p1, p2, atol=1e-12) and np.allclose(R1, R2, atol=1e-12)


def test_the_expansion_is_cached_and_meshes_resolve_beside_the_source(description):
    xacro_file, _ = description
    first = resolve_urdf(str(xacro_file))
    mtime = first.stat().st_mtime_ns
    assert resolve_urdf(str(xacro_file)) == first and first.stat().st_mtime_ns == mtime   # expanded once
    assert xacro_source(first) == xacro_file.resolve()
    assert str(xacro_file.parent.parent.parent) in package_dirs_for(first)   # package://arm_description/...
    xacro_file.write_text(XACRO.replace('value="0.3"', 'value="0.4"'))
    assert resolve_urdf(str(xacro_file)) != first   # an edited file is expanded again


def test_a_file_xacro_cannot_expand_names_it_and_why(description, tmp_path):
    xacro_file, _ = description
    xacro_file.write_text(XACRO.replace("arm_description", "no_such_package"))
    with pytest.raises(RobotError, match=r"arm.urdf.xacro: \$\(find no_such_package\): no folder"):
        load_robot(str(xacro_file))
    xacro_file.write_text(XACRO.replace("${length * 0.8}", "${missing * 0.8}"))
    with pytest.raises(RobotError, match=r"arm.urdf.xacro: xacro could not expand it: .*missing"):
        load_robot(str(xacro_file))
    with pytest.raises(RobotError, match=r"xacro file .*nothere.xacro' does not exist"):
        load_robot(str(tmp_path / "nothere.xacro"))


def test_a_spec_names_a_xacro_file_relative_to_itself(description, tmp_path):
    from fabgen.spec import load_robot_for, load_spec

    xacro_file, _ = description
    spec_file = tmp_path / "arm.yaml"
    spec_file.write_text(f"name: arm\nrobot: {xacro_file.relative_to(tmp_path)}\n"
                         "collision_spheres:\n  - {link: c, radius: 0.05}\nself_collision_pairs: []\n"
                         "goal: {link: c}\n")
    spec = load_spec(spec_file)
    assert spec.robot == str(xacro_file.resolve())
    assert load_robot_for(spec).joint_names == ["a_joint", "b_joint", "c_joint"]

"""Robots beyond the shipped specs: link/joint name clashes (z1, so100) build, and a scene that MuJoCo cannot
make (kinova's COLLADA collision meshes) is one clean error in ``sim``, ``tune`` and ``evaluate``."""

from __future__ import annotations

import numpy as np
import pytest

from fabgen.cli import main
from fabgen.runtime import Planner

# specs for example-robot-data arms whose links and joints share names; their grippers are locked
_SPECS = {
    "z1": """name: z1
robot: z1
joints: [joint1, joint2, joint3, joint4, joint5, joint6]
collision_spheres:
  - {link: link03, radius: 0.06}
  - {link: link05, radius: 0.05}
  - {link: gripperStator, radius: 0.05}     # a link and a fixed joint of the URDF
self_collision_pairs: [[gripperStator, link03]]
goal: {link: gripperStator}
""",
    "so100": """name: so100
robot: so100
joints: [shoulder_pan, shoulder_lift, elbow_flex, wrist_flex, wrist_roll]
locked: {gripper: 0.0}                       # a joint and a link of the URDF
collision_spheres:
  - {link: lower_arm, radius: 0.03}
  - {link: gripper, radius: 0.03}
goal: {link: gripper}
""",
}


@pytest.mark.parametrize("name", list(_SPECS))
def test_check_and_build_a_robot_whose_link_and_joint_share_a_name(name, tmp_path, capsys):
    spec = tmp_path / f"{name}.yaml"
    spec.write_text(_SPECS[name])
    assert main(["check", str(spec)]) == 0
    assert "sx_instructions" in capsys.readouterr().out
    out = tmp_path / "planner"
    assert main(["build", str(spec), "--out", str(out)]) == 0
    planner = Planner(out)
    from fabgen.spec import load_robot_for, load_spec

    robot = load_robot_for(load_spec(spec))
    assert planner.dof == robot.dof == len(robot.joint_names)
    q = robot.neutral()
    goal = np.array(robot.fk_function([robot.link_names[-1]])(q)[1]).ravel() + 0.05
    qddot = planner.compute(q, np.zeros(robot.dof), goal, np.zeros((0, 4)))
    assert qddot.shape == (robot.dof,) and np.all(np.isfinite(qddot)) and np.abs(qddot).max() > 0


@pytest.fixture(scope="module")
def kinova_dir(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("kinova")
    spec = tmp / "kinova.yaml"
    spec.write_text("name: kinova\nrobot: kinova\ncollision_spheres:\n  - {link: j2s6s200_link_4, radius: 0.06}\n"
                    "  - {link: j2s6s200_end_effector, radius: 0.06}\ngoal: {link: j2s6s200_end_effector}\n")
    assert main(["build", str(spec), "--out", str(tmp / "planner")]) == 0
    return tmp / "planner"


@pytest.mark.parametrize("argv", [["sim", "--duration", "1"], ["tune", "--trials", "1", "--quiet", "--no-plots"],
                                  ["evaluate", "--seeds", "1", "--quiet"]])
def test_an_unreadable_collision_mesh_is_one_clean_error_in_every_stage(kinova_dir, argv, tmp_path, capsys):
    command, *options = argv
    capsys.readouterr()
    assert main([command, str(kinova_dir), *options, "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    assert err[0].startswith(f"fabgen {command}: error: collision mesh ")
    assert "kinova_description/meshes/" in err[0] and ".dae of " in err[0]
    assert "convert the file to .stl or .obj" in err[0]

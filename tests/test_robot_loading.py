"""Robots beyond the shipped specs: link/joint name clashes (z1, so100) build, and kinova's COLLADA collision
meshes, which MuJoCo cannot read, reach its scene through coal in ``sim``, ``tune`` and ``evaluate``."""

from __future__ import annotations

import json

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


def test_kinova_scene_has_the_meshes_coal_reads(kinova_dir):
    import coal
    import mujoco
    import pinocchio as pin

    from fabgen.robot import package_dirs_for
    from fabgen.sim.scene import build_scene
    from fabgen.spec import load_robot_for, load_spec

    spec = load_spec(kinova_dir / "spec.yaml")
    robot = load_robot_for(spec)
    scene = build_scene(robot, spec)
    m = scene.model
    geometry = pin.buildGeomFromUrdf(robot.full_model, str(robot.urdf), pin.COLLISION,
                                     package_dirs=package_dirs_for(robot.urdf), mesh_loader=coal.MeshLoader())
    dae = [obj for obj in geometry.geometryObjects if obj.meshPath.endswith(".dae")]
    assert len(dae) >= 9 and scene.unusable_meshes == ()
    for obj in dae:
        g = m.geom(obj.name)
        assert g.type == mujoco.mjtGeom.mjGEOM_MESH and scene.robot_geoms[g.id]
        assert scene.geom_labels[g.id] == robot.full_model.frames[obj.parentFrame].name
        mesh = m.geom_dataid[g.id]
        assert m.mesh_vertnum[mesh] == obj.geometry.num_vertices and m.mesh_facenum[mesh] == obj.geometry.num_tris


@pytest.mark.parametrize("argv", [["sim", "--duration", "1"], ["tune", "--trials", "1", "--quiet", "--no-plots"],
                                  ["evaluate", "--seeds", "1", "--quiet"]])
def test_collada_collision_meshes_run_in_every_stage(kinova_dir, argv, tmp_path, capsys):
    command, *options = argv
    capsys.readouterr()
    assert main([command, str(kinova_dir), *options, "--out", str(tmp_path / "out"), "--json"]) == 0
    captured = capsys.readouterr()
    assert captured.err.strip() == ""   # no warning: every mesh is used
    info = json.loads(captured.out)
    if command == "sim":
        assert info["metrics"]["steps"] == 20 and info["collision"] == "urdf"
    elif command == "tune":
        assert info["trials"] == 1
    else:
        assert [s["episodes"] for s in info["sets"]] == [1]

"""The robot's collision geometry in the MuJoCo scene: meshes in formats MuJoCo cannot read (an ASCII STL) reach it
through coal with their scale applied once, mesh files found by the sphere fitter's rule, missing and unreadable
meshes give way to the spec's spheres with one warning, the spheres alone (``collision="spheres"``), contacts
named by link and obstacle, and the spheres drawn in the GIF's scene and in the plot."""

from __future__ import annotations

import json
import re
import struct
import warnings
from dataclasses import replace
from pathlib import Path

import _build
import mujoco
import numpy as np
import pytest

from fabgen.cli import main
from fabgen.robot import MeshFileError, resolve_mesh
from fabgen.robot import package_dirs_for
from fabgen.sim.control import ControlConfig, ControlError
from fabgen.sim.episode import Simulator
from fabgen.sim.plot import episode_figure
from fabgen.sim.policy import PlannerPolicy
from fabgen.sim.render import scene_options
from fabgen.scenarios.scenario import ROBOT_SETUPS, make_scenario
from fabgen.scenarios import Table
from fabgen.sim.scene import ROBOT_GROUP, SPHERE_GROUP, SceneWarning, UnusableMesh, build_scene
from fabgen.spec import SPECS_DIR, load_robot_for, load_spec
from fabgen.spheres import read_link_geometry

PANDA = load_spec("panda")
PANDA_ROBOT = load_robot_for(PANDA)
START = np.array(ROBOT_SETUPS["panda"].start)


def _fk(robot, links, q) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """fabgen's forward kinematics: link -> (R, p) at ``q``."""
    out = robot.fk_function(links)(q)
    return {link: (np.array(out[2 * i]), np.array(out[2 * i + 1]).ravel()) for i, link in enumerate(links)}


def _world_vertices(model, data, geom: int) -> np.ndarray:
    mesh = model.geom_dataid[geom]
    adr, n = model.mesh_vertadr[mesh], model.mesh_vertnum[mesh]
    return data.geom_xpos[geom] + model.mesh_vert[adr:adr + n] @ data.geom_xmat[geom].reshape(3, 3).T


# --- a mesh MuJoCo cannot read, and the scale --------------------------------------------------------------------

_TETRAHEDRON = np.array([[0.0, 0.0, 0.0], [0.1, 0.0, 0.0], [0.0, 0.07, 0.0], [0.02, 0.01, 0.05]])
_FACES = [(0, 2, 1), (0, 1, 3), (1, 2, 3), (0, 3, 2)]
_SCALE = (2.0, 3.0, 0.5)
_MESH_ARM = """<robot name="mesh_arm">
  <link name="base"/>
  <link name="arm"><inertial><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/>
    </inertial><collision><origin xyz="0.05 0 0.1" rpy="0.3 0 0"/>
    <geometry><mesh filename="ascii.stl" scale="2 3 0.5"/></geometry></collision></link>
  <link name="tool"><collision><origin xyz="0 0.02 0" rpy="0 0 0.7"/>
    <geometry><mesh filename="binary.stl" scale="2 3 0.5"/></geometry></collision></link>
  <joint name="shoulder" type="revolute"><parent link="base"/><child link="arm"/><origin xyz="0 0 0.1"/>
    <axis xyz="0 1 0"/><limit lower="-2" upper="2" effort="10" velocity="1"/></joint>
  <joint name="tool_joint" type="fixed"><parent link="arm"/><child link="tool"/><origin xyz="0 0 0.3"/></joint>
</robot>"""


def _write_stls(folder) -> None:
    """The tetrahedron as an ASCII STL (MuJoCo reads none) and as a binary STL (MuJoCo's own loader)."""
    text = ["solid tetrahedron"]
    binary = bytearray(80) + struct.pack("<I", len(_FACES))
    for face in _FACES:
        text += ["  facet normal 0 0 0", "    outer loop"]
        text += [f"      vertex {x:.9g} {y:.9g} {z:.9g}" for x, y, z in _TETRAHEDRON[list(face)]]
        text += ["    endloop", "  endfacet"]
        binary += struct.pack("<3f", 0, 0, 0) + b"".join(struct.pack("<3f", *_TETRAHEDRON[i]) for i in face) + bytes(2)
    (folder / "ascii.stl").write_text("\n".join(text + ["endsolid tetrahedron", ""]))
    (folder / "binary.stl").write_bytes(bytes(binary))


def _rpy(r: float, p: float, y: float) -> np.ndarray:
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    return (np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]]) @ np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
            @ np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]]))


def test_a_mesh_mujoco_cannot_read_reaches_it_through_coal_scaled_once(tmp_path):
    _write_stls(tmp_path)
    (tmp_path / "arm.urdf").write_text(_MESH_ARM)
    (tmp_path / "spec.yaml").write_text("name: mesh_arm\nrobot: arm.urdf\ncollision_spheres: [{link: tool, "
                                        "radius: 0.05}]\ngoal: {link: tool}\n")
    spec = load_spec(tmp_path / "spec.yaml")
    robot = load_robot_for(spec)
    with warnings.catch_warnings():
        warnings.simplefilter("error")   # both meshes are usable: no warning
        scene = build_scene(robot, spec)
    m, d = scene.model, mujoco.MjData(scene.model)
    meshes = [g for g in np.flatnonzero(scene.robot_geoms) if m.geom_type[g] == mujoco.mjtGeom.mjGEOM_MESH]
    assert [scene.geom_labels[g] for g in meshes] == ["arm", "tool"]   # tool is merged into arm's body
    assert m.geom_bodyid[meshes[0]] == m.geom_bodyid[meshes[1]] == m.body("arm").id
    placements = {"arm": (_rpy(0.3, 0, 0), np.array([0.05, 0, 0.1])), "tool": (_rpy(0, 0, 0.7), np.array([0, 0.02, 0]))}
    for q in (0.0, 0.8, -1.3):
        d.qpos[:] = q
        mujoco.mj_kinematics(m, d)
        frames = _fk(robot, ["arm", "tool"], np.array([q]))
        for g, link in zip(meshes, ("arm", "tool")):
            R, p = frames[link]
            Rc, pc = placements[link]
            expected = p + (pc + (_TETRAHEDRON * _SCALE) @ Rc.T) @ R.T   # the URDF's scale, once
            got = _world_vertices(m, d, g)
            assert len(got) == len(expected)
            gap = np.linalg.norm(expected[:, None, :] - got[None, :, :], axis=2)
            assert gap.min(axis=1).max() < 1e-6 and gap.min(axis=0).max() < 1e-6, link


# --- one rule for mesh files: the sphere fitter and the scene ------------------------------------------------------

_THREE_MESHES = """<robot name="three_meshes">
  <link name="base"/>
  <link name="l1"><inertial><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/>
    </inertial><collision><origin xyz="0.01 0 0.02" rpy="0 0.2 0"/>
    <geometry><mesh filename="package://pkg/meshes/a.stl"/></geometry></collision></link>
  <link name="l2"><inertial><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/>
    </inertial><collision><geometry><mesh filename="meshes/b.stl" scale="2 1 1"/></geometry></collision></link>
  <link name="l3"><inertial><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/>
    </inertial><collision><geometry><mesh filename="file://C_STL"/></geometry></collision></link>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/><origin xyz="0 0 0.1"/>
    <axis xyz="0 0 1"/><limit lower="-2" upper="2" effort="10" velocity="1"/></joint>
  <joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/><origin xyz="0 0 0.2"/>
    <axis xyz="0 1 0"/><limit lower="-2" upper="2" effort="10" velocity="1"/></joint>
  <joint name="j3" type="revolute"><parent link="l2"/><child link="l3"/><origin xyz="0.2 0 0"/>
    <axis xyz="0 1 0"/><limit lower="-2" upper="2" effort="10" velocity="1"/></joint>
</robot>"""


def _binary_stl(path: Path, vertices: np.ndarray) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    data = bytearray(80) + struct.pack("<I", len(_FACES))
    for face in _FACES:
        data += struct.pack("<3f", 0, 0, 0) + b"".join(struct.pack("<3f", *vertices[i]) for i in face) + bytes(2)
    path.write_bytes(bytes(data))


def _three_meshes(tmp_path) -> tuple[Path, dict[str, tuple[Path, np.ndarray]]]:
    """A URDF (``pkg/robots/r.urdf``) with a mesh by ``package://``, one relative to its folder (scaled) and one by
    ``file://``, each a tetrahedron of its own size (and another ``meshes/b.stl`` a folder up); returns the URDF and
    link -> (the file the rule finds, its vertices in the link frame)."""
    urdf = tmp_path / "pkg" / "robots" / "r.urdf"
    files = {"l1": (tmp_path / "pkg" / "meshes" / "a.stl", 1.0), "l2": (urdf.parent / "meshes" / "b.stl", 1.5),
             "l3": (tmp_path / "elsewhere" / "c.stl", 0.7)}
    for path, size in files.values():
        _binary_stl(path, size * _TETRAHEDRON)
    _binary_stl(tmp_path / "pkg" / "meshes" / "b.stl", 3.0 * _TETRAHEDRON)   # another meshes/b.stl, a folder up
    urdf.write_text(_THREE_MESHES.replace("C_STL", str(files["l3"][0])))
    placed = {"l1": (_rpy(0, 0.2, 0), np.array([0.01, 0, 0.02])), "l2": (np.eye(3), np.zeros(3)),
              "l3": (np.eye(3), np.zeros(3))}
    scale = {"l1": np.ones(3), "l2": np.array([2.0, 1.0, 1.0]), "l3": np.ones(3)}
    return urdf, {link: (path, placed[link][1] + (size * _TETRAHEDRON * scale[link]) @ placed[link][0].T)
                  for link, (path, size) in files.items()}


def _same_points(a: np.ndarray, b: np.ndarray) -> bool:
    gap = np.linalg.norm(a[:, None, :] - b[None, :, :], axis=2)
    return bool(gap.min(axis=1).max() < 1e-6 and gap.min(axis=0).max() < 1e-6)


def test_the_sphere_fitter_and_the_scene_read_the_same_mesh_files(tmp_path):
    urdf, expected = _three_meshes(tmp_path)
    filenames = {"l1": "package://pkg/meshes/a.stl", "l2": "meshes/b.stl", "l3": f"file://{expected['l3'][0]}"}
    assert {link: resolve_mesh(name, urdf) for link, name in filenames.items()} == {k: v[0] for k, v in
                                                                                  expected.items()}
    warned: list[str] = []
    geometry = read_link_geometry(urdf, ["l1", "l2", "l3"], warn=warned.append)
    assert not warned and list(geometry) == ["l1", "l2", "l3"]
    (tmp_path / "spec.yaml").write_text(f"name: three\nrobot: {urdf}\ncollision_spheres: [{{link: l3, radius: "
                                        "0.05}]\ngoal: {link: l3}\n")
    spec = load_spec(tmp_path / "spec.yaml")
    robot = load_robot_for(spec)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        scene = build_scene(robot, spec)
    m, d = scene.model, mujoco.MjData(scene.model)
    mujoco.mj_kinematics(m, d)
    frames = _fk(robot, ["l1", "l2", "l3"], np.zeros(3))
    meshes = [g for g in np.flatnonzero(scene.robot_geoms) if m.geom_type[g] == mujoco.mjtGeom.mjGEOM_MESH]
    assert [scene.geom_labels[g] for g in meshes] == ["l1", "l2", "l3"]
    for g, link in zip(meshes, ("l1", "l2", "l3")):
        (shape,) = geometry[link].shapes
        R, p = frames[link]
        in_scene = (_world_vertices(m, d, g) - p) @ R   # the scene's mesh in the link frame
        assert _same_points(shape.corners(), expected[link][1]), link
        assert _same_points(in_scene, expected[link][1]), link


def test_a_missing_mesh_file_is_named_with_the_fix_by_both(tmp_path):
    urdf, expected = _three_meshes(tmp_path)
    expected["l2"][0].unlink()
    (tmp_path / "pkg" / "meshes" / "a.stl").unlink()
    with pytest.raises(MeshFileError) as relative:
        resolve_mesh("meshes/b.stl", urdf)
    assert str(relative.value) == (f"mesh file {expected['l2'][0]} (filename \"meshes/b.stl\" of URDF {urdf}) does "
                                   "not exist; put the file there, or fix the filename (a relative path resolves "
                                   "against the URDF's folder)")
    with pytest.raises(MeshFileError) as package:
        resolve_mesh("package://pkg/meshes/a.stl", urdf)
    dirs = package_dirs_for(urdf)
    assert str(tmp_path) in dirs and str(package.value) == (
        f"mesh file package://pkg/meshes/a.stl of URDF {urdf} is under none of the package folders {', '.join(dirs)}; "
        "put it at pkg/meshes/a.stl under one of them, or give its path relative to the URDF's folder")
    with pytest.raises(MeshFileError, match="has no filename; give the mesh file's path"):
        resolve_mesh("", urdf)
    warned: list[str] = []
    geometry = read_link_geometry(urdf, ["l1", "l2", "l3"], warn=warned.append)
    assert [g.source for g in geometry.values()] == ["inertia box", "inertia box", "collision"]
    assert warned[0].startswith(f"link l1: neither its collision nor its visual geometry can be used "
                                f"({package.value})") and warned[1].startswith(f"link l2: neither its collision nor "
                                                                              f"its visual geometry can be used "
                                                                              f"({relative.value})")
    (tmp_path / "spec.yaml").write_text(f"name: three\nrobot: {urdf}\ncollision_spheres: [{{link: l2, radius: "
                                        "0.05}]\ngoal: {link: l3}\n")
    spec = load_spec(tmp_path / "spec.yaml")
    with pytest.warns(SceneWarning, match="the spec's collision spheres stand in for l2"):
        scene = build_scene(load_robot_for(spec), spec)
    assert scene.unusable_meshes == (UnusableMesh("l1", "package://pkg/meshes/a.stl", "not found"),
                                     UnusableMesh("l2", "meshes/b.stl", "not found"))


# --- meshes that are missing or unreadable ------------------------------------------------------------------------

def _panda_copy(tmp_path, meshes: dict[str, str]):
    """A copy of the Panda's URDF in ``tmp_path`` whose collision mesh of each link of ``meshes`` is the file named
    there, and the shipped Panda spec on it."""
    urdf = PANDA_ROBOT.urdf.read_text()
    for link, filename in meshes.items():
        urdf, n = re.subn(rf'(<link name="{link}">.*?<collision>.*?<mesh filename=")[^"]+(")', rf"\g<1>{filename}\2",
                          urdf, count=1, flags=re.S)
        assert n == 1, link
    (tmp_path / "panda.urdf").write_text(urdf)
    text = (SPECS_DIR / "panda.yaml").read_text()
    (tmp_path / "spec.yaml").write_text(text.replace("\nrobot: panda\n", "\nrobot: panda.urdf\n"))
    return load_spec(tmp_path / "spec.yaml")


def test_missing_and_unreadable_meshes_give_way_to_the_spec_spheres_with_one_warning(tmp_path):
    (tmp_path / "garbage.stl").write_bytes(b"no mesh in here\n" * 8)
    spec = _panda_copy(tmp_path, {"panda_link5": "meshes/missing_link5.stl", "panda_link3": "garbage.stl"})
    robot = load_robot_for(spec)
    reference = build_scene(PANDA_ROBOT, PANDA)
    with pytest.warns(SceneWarning) as caught:
        scene = build_scene(robot, spec, obstacles=np.array([[0.5, 0.0, 0.5, 0.1]]))
    assert len(caught) == 1
    text = str(caught[0].message)
    assert "the collision meshes of panda_link3, panda_link5 cannot be used" in text   # in URDF order
    assert "panda_link5: meshes/missing_link5.stl not found" in text
    assert f"panda_link3: {tmp_path / 'garbage.stl'} cannot be read" in text
    assert "the spec's collision spheres stand in for panda_link5" in text
    assert "panda_link3 has no sphere in the spec and so no collision geometry in the simulation" in text
    assert [(u.link, u.reason.split(" ")[0]) for u in scene.unusable_meshes] == [("panda_link3", "cannot"),
                                                                                 ("panda_link5", "not")]
    m, d = scene.model, mujoco.MjData(scene.model)
    geoms = np.flatnonzero(scene.robot_geoms)
    labels = [scene.geom_labels[g] for g in geoms]
    ref_labels = [reference.geom_labels[g] for g in np.flatnonzero(reference.robot_geoms)]
    assert sorted(labels) == sorted([x for x in ref_labels if x not in ("panda_link3", "panda_link5")]
                                    + ["panda_link5"] * 3)   # the other links keep their meshes
    stand_in = [g for g in geoms if scene.geom_labels[g] == "panda_link5"]
    spheres = [s for s in spec.collision_spheres if s.link == "panda_link5"]
    assert all(m.geom_type[g] == mujoco.mjtGeom.mjGEOM_SPHERE for g in stand_in)
    np.testing.assert_allclose(m.geom_size[stand_in, 0], [s.radius for s in spheres])
    q = robot.random_configuration(np.random.default_rng(4))
    d.qpos[:] = q
    mujoco.mj_kinematics(m, d)
    R, p = _fk(robot, ["panda_link5"], q)["panda_link5"]
    np.testing.assert_allclose(d.geom_xpos[stand_in], p + np.array([s.offset for s in spheres]) @ R.T, atol=1e-9)
    np.testing.assert_allclose(m.body_mass, reference.model.body_mass, rtol=1e-12)   # the spheres are massless


@pytest.mark.parametrize("command, options", [("sim", []), ("tune", ["--trials", "1", "--episodes", "2", "--no-plots"]),
                                              ("evaluate", ["--seeds", "2"])])
def test_a_missing_mesh_is_one_warning_line_in_every_stage(tmp_path_factory, command, options, tmp_path, capsys):

    folder = tmp_path_factory.getbasetemp() / "missing_link6"
    if not (folder / "p" / "manifest.json").is_file():   # one build for the three stages
        folder.mkdir(exist_ok=True)
        _panda_copy(folder, {"panda_link6": "meshes/missing_link6.stl"})
        text = (folder / "spec.yaml").read_text()
        (folder / "spec.yaml").write_text(re.sub(r"\nmax_obstacles: \d+", "\nmax_obstacles: 0", text))
        assert main(["build", str(folder / "spec.yaml"), "--out", str(folder / "p")]) == 0
    capsys.readouterr()
    quiet = [] if command == "sim" else ["--quiet"]
    assert main([command, str(folder / "p"), "--scenario", "tracking", "--duration", "1", "--json", *quiet, *options,
                 "--out", str(tmp_path / "out")]) == 0
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()   # two scenes in tune and evaluate, one line
    assert len(lines) == 1 and lines[0].startswith(f"fabgen {command}: warning: robot panda: the collision meshes "
                                                   "of panda_link6 cannot be used"), lines
    assert "panda_link6 has no sphere in the spec" in lines[0] and "--collision spheres" in lines[0]
    json.loads(captured.out)


# --- the spheres alone ---------------------------------------------------------------------------------------------

def test_collision_spheres_are_the_robots_only_geometry():
    world = {"obstacles": np.array([[0.5, 0.0, 0.5, 0.1]]), "table": Table(top=0.0),
             "planes": np.array([[0.0, 0.0, 1.0, -0.5]])}
    urdf = build_scene(PANDA_ROBOT, PANDA, **world)
    scene = build_scene(PANDA_ROBOT, PANDA, control=ControlConfig(collision="spheres"), **world)
    m, d = scene.model, mujoco.MjData(scene.model)
    spheres = PANDA.collision_spheres   # the self-collision-only one (panda_link2) too
    geoms = [m.geom(f"collision_sphere{i}_{s.link}").id for i, s in enumerate(spheres)]
    assert m.nmesh == 0 and sorted(geoms) == np.flatnonzero(scene.robot_geoms).tolist()
    assert all(m.geom_type[g] == mujoco.mjtGeom.mjGEOM_SPHERE and m.geom_group[g] == ROBOT_GROUP for g in geoms)
    assert [scene.geom_labels[g] for g in geoms] == [s.link for s in spheres]
    np.testing.assert_allclose(m.geom_size[geoms, 0], [s.radius for s in spheres])
    links = list(dict.fromkeys(s.link for s in spheres))
    for seed in range(3):
        q = PANDA_ROBOT.random_configuration(np.random.default_rng(seed))
        d.qpos[:] = q
        mujoco.mj_kinematics(m, d)
        frames = _fk(PANDA_ROBOT, links, q)
        expected = [frames[s.link][1] + frames[s.link][0] @ np.array(s.offset) for s in spheres]
        np.testing.assert_allclose(d.geom_xpos[geoms], expected, atol=1e-9)
    np.testing.assert_allclose(m.body_mass, urdf.model.body_mass, rtol=1e-12)   # same dynamics, other geometry
    assert m.npair == 2 * len(spheres)   # a pair per sphere (all on moving links) and the obstacle and the plane
    with pytest.raises(ControlError, match="collision: expected one of urdf, spheres, got 'mesh'"):
        ControlConfig(collision="mesh")


# --- contacts by link and obstacle ---------------------------------------------------------------------------------

class Hold:
    """Holds the start pose: a stiff joint-space PD (a stand-in for the planner)."""

    spec, dof, max_obstacles, max_planes, max_boxes, goal_size = PANDA, 7, 10, 1, 4, 6

    def step(self, q, qdot, goal, world, params):
        return 0, 400.0 * (START - q) - 40.0 * qdot


def _on_link4() -> tuple[float, float, float, float]:
    """An obstacle sphere at panda_link4's origin at the start pose, inside the link's mesh."""
    return (*_fk(PANDA_ROBOT, ["panda_link4"], START)["panda_link4"][1], 0.03)


def _replayed_contacts(sim: Simulator, policy, steps: int) -> dict[str, int]:
    """The physics steps in contact with the one obstacle per robot body over ``steps`` control periods, from a
    loop of its own over the simulator's model (the episode's loop, without the planner's world: the stand-in
    ignores it)."""
    m, d = sim.model, sim.data
    sim.reset()
    counts: dict[str, int] = {}
    for _ in range(steps):
        _, qddot = policy.step(d.qpos.copy(), d.qvel.copy(), None, None, None)
        d.ctrl[:] = d.qvel + sim.control.dt * qddot
        for _ in range(sim.control.substeps):
            mujoco.mj_step(m, d)
            for c in d.contact[:d.ncon]:   # the obstacle's geom and the robot's, in either order
                assert sorted([m.geom(c.geom1).name, m.geom(c.geom2).name]).count("obstacle0") == 1
            touched = {m.body(m.geom_bodyid[g]).name for c in d.contact[:d.ncon] for g in c.geom
                       if m.geom(g).name != "obstacle0"}
            for body in touched:
                counts[body] = counts.get(body, 0) + 1
        mujoco.mj_kinematics(m, d)
    return counts


def test_every_contact_step_counts_for_the_link_and_the_obstacle_it_touches():
    ring = make_scenario("ring", PANDA_ROBOT, 0, 1.0)
    sim = Simulator(PANDA, replace(ring, name="on_link4", obstacles=(_on_link4(),), table=Table(top=0.0)),
                    robot=PANDA_ROBOT)
    m = sim.run(Hold()).metrics
    pairs = {(p.link, p.other): p.steps for p in m.contact_pairs}
    assert pairs[("panda_link4", "obstacle 0")] > 0.9 * m.contact_steps > 0   # held in place against it
    assert m.failed and m.failure.startswith("in contact for ")   # held there, the episode fails by its contact
    # the same counts from a loop of its own over the periods it ran (the links touching it have meshes on their
    # own bodies)
    assert pairs == {(body, "obstacle 0"): n for body, n in _replayed_contacts(sim, Hold(), m.steps).items()}
    assert all(0 < n <= m.contact_steps for n in pairs.values()) and sum(pairs.values()) >= m.contact_steps
    assert [p.steps for p in m.contact_pairs] == sorted(pairs.values(), reverse=True)
    again = sim.run(Hold()).metrics   # the names looked up once: the same report
    assert again.contact_pairs == m.contact_pairs and again.cost == m.cost
    assert json.loads(json.dumps(m.to_dict()))["contact_pairs"][0] == {"link": m.contact_pairs[0].link,
                                                                     "other": "obstacle 0",
                                                                     "steps": m.contact_pairs[0].steps}


@pytest.fixture(scope="module")
def planner_dir():
    return str(_build.build("panda", 10).dir)


def _on_link3_mesh() -> list[float]:
    """The vertex of panda_link3's collision mesh farthest from the spec's spheres at the start pose (the spec has
    no sphere on panda_link3: an obstacle there leaves the start pose collision-free for the planner)."""
    scene = build_scene(PANDA_ROBOT, PANDA)
    m, d = scene.model, mujoco.MjData(scene.model)
    d.qpos[:] = START
    mujoco.mj_forward(m, d)
    mesh = next(g for g in np.flatnonzero(scene.robot_geoms) if scene.geom_labels[g] == "panda_link3")
    vertices = _world_vertices(m, d, mesh)
    gap = (np.linalg.norm(vertices[:, None] - d.site_xpos[scene.sphere_sites][None], axis=2)
           - scene.sphere_radii).min(axis=1)
    assert gap.max() > 0.05
    return vertices[gap.argmax()].tolist()


def test_fabgen_sim_names_the_link_and_the_obstacle_of_a_contact(planner_dir, tmp_path, capsys):
    scenario = tmp_path / "on_link3.yaml"
    scenario.write_text(json.dumps({"start": START.tolist(), "goal": {"position": [0.6, 0.0, 0.65],
                                                                      "direction": [1, 0, 0]},
                                    "obstacles": [{"position": _on_link3_mesh(), "radius": 0.03}],
                                    "duration": 1.0}))
    assert main(["sim", planner_dir, "--scenario", str(scenario), "--json", "--out", str(tmp_path)]) == 0
    info = json.loads(capsys.readouterr().out)
    m = info["metrics"]
    assert m["contact_steps"] > 0 and info["collision"] == "urdf"
    pairs = {(p["link"], p["other"]): p["steps"] for p in m["contact_pairs"]}
    assert ("panda_link3", "obstacle 0") in pairs and all(0 < n <= m["contact_steps"] for n in pairs.values())
    assert sum(pairs.values()) >= m["contact_steps"]   # every contact step has a pair
    assert main(["sim", planner_dir, "--scenario", str(scenario), "--out", str(tmp_path)]) == 0
    text = capsys.readouterr().out
    assert "contacts (robot link / what it touched: physics steps)" in text
    assert re.search(rf"panda_link3 / obstacle 0 +{pairs[('panda_link3', 'obstacle 0')]}\n", text)


# --- the spheres drawn ---------------------------------------------------------------------------------------------

def test_the_gif_scene_draws_the_spheres_in_their_group():
    scene = build_scene(PANDA_ROBOT, PANDA)
    m, d = scene.model, mujoco.MjData(scene.model)
    drawn = scene.drawn_spheres
    assert len(drawn) == len(PANDA.collision_spheres)
    assert all(m.geom_group[g] == SPHERE_GROUP and m.geom_contype[g] == 0 and m.geom_conaffinity[g] == 0
               and m.geom_rgba[g, 3] < 1 for g in drawn)
    np.testing.assert_allclose(m.geom_size[drawn, 0], [s.radius for s in PANDA.collision_spheres])
    assert not scene.robot_geoms[drawn].any()
    mujoco.mj_forward(m, d)
    shown = {}
    for spheres in (True, False):
        abstract = mujoco.MjvScene(m, maxgeom=1000)
        mujoco.mjv_updateScene(m, d, scene_options(spheres), None, mujoco.MjvCamera(), mujoco.mjtCatBit.mjCAT_ALL,
                               abstract)
        shown[spheres] = {abstract.geoms[i].objid for i in range(abstract.ngeom)
                          if abstract.geoms[i].objtype == mujoco.mjtObj.mjOBJ_GEOM}
    assert set(drawn.tolist()) <= shown[True] and not set(drawn.tolist()) & shown[False]
    assert shown[True] - shown[False] == set(drawn.tolist())


def test_the_plot_draws_the_spheres_at_the_start_and_the_end(planner_dir):
    policy = PlannerPolicy(planner_dir)
    result = Simulator(PANDA, make_scenario("ring", PANDA_ROBOT, 0, 1.0), robot=PANDA_ROBOT).run(policy)
    states = PANDA_ROBOT.sphere_states(PANDA.collision_spheres, result.q[[0, -1]])
    obstacle = [i for i, s in enumerate(PANDA.collision_spheres) if s.obstacles]
    # fabgen's FK puts them where MuJoCo's sites are (the spheres that avoid obstacles)
    np.testing.assert_allclose(states[:, obstacle, :3], result.spheres[[0, -1]], atol=1e-9)
    plain, drawn = episode_figure(result), episode_figure(result, spheres=states)
    n = 2 * len(PANDA.collision_spheres)   # at the start and at the end
    for view, (i, j) in enumerate(((0, 2), (0, 1))):   # side (x-z) and top (x-y)
        assert len(drawn.axes[view].patches) == len(plain.axes[view].patches) + n
        circles = drawn.axes[view].patches[-n:]
        np.testing.assert_allclose([c.radius for c in circles], states[:, :, 3].ravel())
        np.testing.assert_allclose([c.center for c in circles], states[:, :, [i, j]].reshape(-1, 2))


# --- the collision geometry in tune and evaluate --------------------------------------------------------------------

def test_the_collision_geometry_is_part_of_a_study_and_of_an_evaluation(planner_dir, tmp_path, capsys):

    storage = str(tmp_path / "studies.journal")
    tune = ["tune", planner_dir, "--duration", "1", "--quiet", "--no-plots", "--storage", storage, "--json"]
    assert main([*tune, "--trials", "1", "--collision", "spheres", "--out", str(tmp_path / "t")]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["study"] == "panda-ring-s0-k1-gspheres" and summary["objective"]["collision"] == "spheres"
    # the same study with the URDF's meshes is another objective: refused, naming the difference
    assert main([*tune, "--trials", "2", "--study", summary["study"], "--out", str(tmp_path / "u")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "was created for another objective" in err[0] and "'collision': ('spheres', None)" in err[0]
    evaluate = ["evaluate", planner_dir, "--seeds", "1", "--duration", "1", "--quiet", "--json"]
    reports = {}
    for collision in ("urdf", "spheres"):
        assert main([*evaluate, "--collision", collision]) == 0
        reports[collision] = json.loads(capsys.readouterr().out)
    assert reports["spheres"]["collision"] == "spheres" and reports["urdf"]["collision"] == "urdf"
    folders = {k: Path(r["files"]["json"]).parent.name for k, r in reports.items()}
    assert folders["spheres"] != folders["urdf"] and "-spheres-" in folders["spheres"]

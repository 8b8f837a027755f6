"""Collision spheres fitted by ``fabgen spheres``: coverage and tightness checked on points the fit never saw
(primitives with their own formulas, a Panda link on the mesh vertices Pinocchio loads), sphere counts against
the tolerance and the per-link budget, written specs that load and build, proposed pairs, goals and joints, the
geometry fallbacks and bad input."""

from __future__ import annotations

import math

import coal
import numpy as np
import pinocchio as pin
import pytest

from fabgen.cli import main
from fabgen.fabric import build_tree
from fabgen.robot import load_robot, package_dirs_for
from fabgen.scenarios.scenario import check_scenario, make_scenario
from fabgen.spec import load_robot_for, load_spec
from fabgen.spheres import (MAX_PER_LINK, LinkGeometry, Shape, SpheresError, fit_link, fit_robot, spec_yaml)

ROTATION = pin.rpy.rpyToMatrix(0.3, -0.5, 0.9)
TRANSLATION = np.array([0.05, -0.02, 0.1])


def _lattice_surface(kind: str, size: tuple[float, ...], n: int = 40) -> np.ndarray:
    """Points on a primitive's surface on a regular lattice (shape frame), independent of the fit's sampling."""
    u = (np.arange(n) + 0.5) / n
    if kind == "box":
        h = np.array(size)
        a, b = np.meshgrid(2 * u - 1, 2 * u - 1)
        out = []
        for axis in range(3):
            for sign in (-1.0, 1.0):
                p = np.zeros((a.size, 3))
                others = [k for k in range(3) if k != axis]
                p[:, others[0]], p[:, others[1]] = a.ravel() * h[others[0]], b.ravel() * h[others[1]]
                p[:, axis] = sign * h[axis]
                out.append(p)
        return np.concatenate(out)
    if kind == "sphere":
        theta, phi = np.meshgrid(np.arccos(1 - 2 * u), 2 * math.pi * u)
        r = size[0]
        return r * np.column_stack([(np.sin(theta) * np.cos(phi)).ravel(), (np.sin(theta) * np.sin(phi)).ravel(),
                                    np.cos(theta).ravel()])
    r, h = size   # cylinder: side, and both discs on rings
    phi, z = np.meshgrid(2 * math.pi * u, (2 * u - 1) * h)
    side = np.column_stack([r * np.cos(phi).ravel(), r * np.sin(phi).ravel(), z.ravel()])
    rho, phi = np.meshgrid(r * u, 2 * math.pi * u)
    disc = np.column_stack([(rho * np.cos(phi)).ravel(), (rho * np.sin(phi)).ravel()])
    return np.concatenate([side, np.column_stack([disc, np.full(len(disc), h)]),
                           np.column_stack([disc, np.full(len(disc), -h)])])


def _distance_outside(kind: str, size: tuple[float, ...], q: np.ndarray) -> np.ndarray:
    """How far shape-frame points lie outside the primitive (0 inside), its own closed forms."""
    if kind == "box":
        return np.linalg.norm(np.maximum(np.abs(q) - np.array(size), 0.0), axis=1)
    if kind == "sphere":
        return np.maximum(np.linalg.norm(q, axis=1) - size[0], 0.0)
    r, h = size
    radial = np.maximum(np.hypot(q[:, 0], q[:, 1]) - r, 0.0)
    return np.hypot(radial, np.maximum(np.abs(q[:, 2]) - h, 0.0))


PRIMITIVES = {"box": (0.12, 0.05, 0.03), "cylinder": (0.05, 0.15), "sphere": (0.07,)}


def _fit(kind: str, **options):
    shape = Shape(kind, ROTATION, TRANSLATION, PRIMITIVES[kind])
    return fit_link(LinkGeometry(kind, [shape], "collision"), **options)


@pytest.mark.parametrize("kind", list(PRIMITIVES))
@pytest.mark.parametrize("tolerance", [0.02, 0.04])
def test_spheres_cover_a_primitive_and_stay_within_the_tolerance(kind, tolerance):
    """Lattice points of the surface lie inside the spheres (up to the sample spacing, at most the tolerance);
    random points of every sphere lie within the tolerance of the primitive."""
    fit = _fit(kind, tolerance=tolerance)
    centres = (fit.centres - TRANSLATION) @ ROTATION   # back into the shape frame
    surface = _lattice_surface(kind, PRIMITIVES[kind])
    outside = (np.linalg.norm(surface[:, None] - centres[None], axis=2) - fit.radii[None]).min(axis=1)
    assert outside.max() <= min(tolerance, math.sqrt(3) * fit.spacing)
    assert fit.uncovered <= math.sqrt(3) * fit.spacing and fit.excess <= tolerance + 1e-9
    rng = np.random.default_rng(3)
    for c, r in zip(centres, fit.radii):
        v = rng.normal(size=(400, 3))
        points = c + r * rng.uniform(size=(400, 1)) ** (1 / 3) * v / np.linalg.norm(v, axis=1, keepdims=True)
        assert _distance_outside(kind, PRIMITIVES[kind], points).max() <= tolerance + 1e-9


def test_a_sphere_is_fitted_by_itself():
    fit = _fit("sphere", per_link=3)
    assert len(fit.radii) == 1 and fit.tolerance < 1e-6   # single-precision distances
    np.testing.assert_allclose(fit.centres[0], TRANSLATION, atol=1e-9)


@pytest.mark.parametrize("kind", ["box", "cylinder"])
def test_a_smaller_tolerance_takes_more_spheres(kind):
    counts = [len(_fit(kind, tolerance=t).radii) for t in (0.08, 0.04, 0.02)]
    assert counts[0] < counts[1] < counts[2], counts


@pytest.mark.parametrize("kind", ["box", "cylinder"])
def test_per_link_is_a_budget_and_more_spheres_fit_tighter(kind):
    fits = [_fit(kind, per_link=n) for n in (1, 2, 4)]
    for n, fit in zip((1, 2, 4), fits):
        assert len(fit.radii) <= n and fit.excess <= fit.tolerance + 1e-9
    assert fits[0].tolerance > fits[1].tolerance >= fits[2].tolerance


def test_a_tolerance_that_needs_too_many_spheres_says_so():
    with pytest.raises(SpheresError, match=f"link box: more than {MAX_PER_LINK} spheres are needed for a tolerance "
                                           "of 0.005 m; raise --tolerance, or give --per-link"):
        _fit("box", tolerance=0.005)


def _box_mesh(lo, hi) -> tuple[np.ndarray, np.ndarray]:
    """The 8 corners and 12 outward triangles of an axis-aligned box."""
    V = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])], dtype=float)
    quads = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    return V, np.array([t for a, b, c, d in quads for t in ((a, b, c), (a, c, d))])


def test_a_mesh_of_two_overlapping_shells():
    """Two closed boxes in one mesh (as the UR arms' meshes are made): the winding number tells inside from
    outside, the face of the second box inside the first is not boundary, and the fit covers the union's surface
    and stays within the tolerance of the union (its distance in closed form; 0.06 m, since a box's sharp edges
    need many spheres for less)."""
    from fabgen.spheres import boundary_triangles, mesh_shape, winding_number

    (Va, Ta), (Vb, Tb) = _box_mesh((-0.1, -0.1, -0.1), (0.1, 0.1, 0.1)), _box_mesh((0, -0.05, -0.05), (0.3, 0.05, 0.05))
    V, T = np.concatenate([Va, Vb]), np.concatenate([Ta, Tb + 8])
    w = winding_number(np.array([[-0.05, 0.0, 0.0], [0.2, 0.0, 0.0], [0.05, 0.0, 0.0], [0.2, 0.09, 0.0]]), V, T)
    np.testing.assert_allclose(np.abs(w), [1, 1, 2, 0], atol=1e-4)
    boundary = boundary_triangles(V, T)
    inner = np.flatnonzero(~boundary)
    assert len(inner) == 2 and np.allclose(V[T[inner]][:, :, 0], 0.0)   # the second box's face x = 0
    bvh = coal.BVHModelOBBRSS()
    bvh.beginModel(len(T), len(V))
    bvh.addVertices(V)
    bvh.addTriangles(T)
    bvh.endModel()
    fit = fit_link(LinkGeometry("two", [mesh_shape(bvh, ROTATION, TRANSLATION)], "collision"), tolerance=0.06)
    centres = (fit.centres - TRANSLATION) @ ROTATION

    def outside(q):   # distance to the union of the two boxes
        return np.minimum(_distance_outside("box", (0.1, 0.1, 0.1), q),
                          _distance_outside("box", (0.15, 0.05, 0.05), q - np.array([0.15, 0.0, 0.0])))

    def strictly_inside(q, half, centre):
        return np.all(np.abs(q - centre) < np.array(half) - 1e-9, axis=1)

    a = _lattice_surface("box", (0.1, 0.1, 0.1))
    b = _lattice_surface("box", (0.15, 0.05, 0.05)) + np.array([0.15, 0.0, 0.0])
    surface = np.concatenate([a[~strictly_inside(a, (0.15, 0.05, 0.05), np.array([0.15, 0.0, 0.0]))],
                              b[~strictly_inside(b, (0.1, 0.1, 0.1), np.zeros(3))]])   # the union's surface
    gap = (np.linalg.norm(surface[:, None] - centres[None], axis=2) - fit.radii).min(axis=1)
    assert gap.max() <= min(0.06, math.sqrt(3) * fit.spacing)
    rng = np.random.default_rng(5)
    for c, r in zip(centres, fit.radii):
        v = rng.normal(size=(300, 3))
        assert outside(c + r * v / np.linalg.norm(v, axis=1, keepdims=True)).max() <= 0.06 + 1e-6


@pytest.fixture(scope="module")
def panda_fit():
    return fit_robot("panda")   # the default tolerance, 0.04 m


def test_panda_spheres_contain_the_collision_mesh_vertices(panda_fit):
    """Every vertex of the collision meshes (and corner of the fingers' boxes) as Pinocchio loads and places them
    lies in its body's spheres as the spec writes them, at a random configuration: up to the sample spacing and at
    most 1 cm (a quarter of the default tolerance) for a link fitted alone; within the fit's bound for the hand
    body (the fingers' box corners lie up to 11.4 mm out)."""
    robot = panda_fit.robot
    geometry = pin.buildGeomFromUrdf(robot.model, str(robot.urdf), pin.COLLISION,
                                     package_dirs=package_dirs_for(robot.urdf))
    data = robot.model.createData()
    q = robot.random_configuration(np.random.default_rng(1))
    pin.framesForwardKinematics(robot.model, data, q)
    checked = 0
    for obj in geometry.geometryObjects:
        link = robot.model.frames[obj.parentFrame].name
        if not any(link in members for members in panda_fit.bodies.values()):
            continue
        own = link
        link = panda_fit.body_of(link)   # the spheres of the body it moves with
        placement = data.oMi[obj.parentJoint] * obj.placement
        if isinstance(obj.geometry, coal.Box):   # the fingers' boxes: their corners
            local = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)]) * obj.geometry.halfSide
        else:
            local = np.array(obj.geometry.vertices())
        vertices = local @ placement.rotation.T + placement.translation
        M = data.oMf[robot.frame_id(link)]
        spheres = panda_fit.spheres(link)
        centres = np.array([o for _, o in spheres]) @ M.rotation.T + M.translation
        radii = np.array([r for r, _ in spheres])
        outside = (np.linalg.norm(vertices[:, None] - centres[None], axis=2) - radii).min(axis=1)
        # a link fitted alone: within the sample spacing and 1 cm; a member of a body of several links (the
        # fingers' boxes in panda_link7's body): within the fit's bound, sqrt(3) spacings (docs/spheres.md)
        bound = math.sqrt(3) * panda_fit.fits[link].spacing
        assert outside.max() <= (min(0.01, bound) if panda_fit.bodies[link] == [link] else bound), (link, own)
        checked += 1
    assert checked >= 9


def test_panda_spec_loads_builds_and_names_the_goal_and_joints(panda_fit, tmp_path):
    out = tmp_path / "panda.yaml"
    out.write_text(spec_yaml(panda_fit, out))
    spec = load_spec(out)
    assert spec.goal.link == "panda_hand_tcp" and spec.joints == [f"panda_joint{i}" for i in range(1, 8)]
    assert spec.locked == {"panda_finger_joint1": 0.0, "panda_finger_joint2": 0.0}
    assert len(spec.collision_spheres) == panda_fit.sphere_count
    assert not any(s.obstacles for s in spec.collision_spheres if s.link == "panda_link0")   # fixed to the world
    assert (spec.max_obstacles, spec.max_planes, spec.max_boxes) == (10, 1, 4)
    tree = build_tree(spec)
    assert tree.robot.dof == 7 and tree.n_instructions > 0


def _actuated_joints_between(urdf, a: str, b: str, actuated: set[str]) -> int:
    """Actuated joints on the path between two links of the URDF's tree (from its XML): the joints on one
    link's way to the root and not on the other's."""
    import xml.etree.ElementTree as ET

    parent = {j.find("child").get("link"): (j.get("name"), j.find("parent").get("link"))
              for j in ET.parse(urdf).getroot().findall("joint")}

    def to_root(link: str) -> set[str]:
        joints = set()
        while link in parent:
            joint, link = parent[link]
            joints.add(joint)
        return joints

    return len((to_root(a) ^ to_root(b)) & actuated)


def test_pairs_are_not_adjacent_and_apart_at_the_neutral_pose(panda_fit):
    """Each proposed pair has at least two actuated joints between its links (the URDF's tree), and its spheres
    are farther apart at the neutral pose than the two tolerances (CasADi forward kinematics, not the fit's); the
    Panda's wrist pair, within its margins at rest, is not proposed."""
    robot = panda_fit.robot
    assert panda_fit.pairs
    fk = robot.fk_function(list(panda_fit.fits))
    poses = fk(robot.neutral())
    names = list(dict.fromkeys(panda_fit.fits))
    for pair in panda_fit.pairs:
        a, b = pair.links
        assert _actuated_joints_between(robot.urdf, a, b, set(robot.joint_names)) >= 2, (a, b)
        world = {}
        for link in (a, b):
            k = names.index(link)
            R, p = np.array(poses[2 * k]), np.array(poses[2 * k + 1]).ravel()
            world[link] = (panda_fit.fits[link].centres @ R.T + p, panda_fit.fits[link].radii)
        d = np.linalg.norm(world[a][0][:, None] - world[b][0][None], axis=2) - world[a][1][:, None] - world[b][1][None]
        assert d.min() == pytest.approx(pair.neutral, abs=1e-9)
        assert d.min() >= panda_fit.fits[a].tolerance + panda_fit.fits[b].tolerance   # not by the margins alone
        assert pair.closest < 0 and pair.overlap_fraction > 0
    assert ("panda_link7", "panda_link5") in {p.links for p in panda_fit.rejected["neutral"]}
    adjacent = {p.links for p in panda_fit.rejected["adjacent"]}
    assert ("panda_link6", "panda_link7") in adjacent or ("panda_link7", "panda_link6") in adjacent
    # the hand and its fingers move with panda_link7: one body, never a pair
    assert {"panda_hand", "panda_leftfinger", "panda_rightfinger"} <= set(panda_fit.bodies["panda_link7"])


def test_ur5_through_the_command_line(tmp_path, capsys):
    out = tmp_path / "ur5.yaml"
    assert main(["spheres", "ur5", "--per-link", "2", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "upper_arm_link" in text and "self-collision pairs" in text and f"wrote {out}" in text
    spec = load_spec(out)
    assert spec.goal.link == "tool0" and len(spec.joints) == 6
    links = [s.link for s in spec.collision_spheres]
    assert max(links.count(link) for link in links) <= 2
    assert "made by `fabgen spheres ur5 --per-link 2`" in out.read_text()
    build_tree(spec)
    capsys.readouterr()
    assert main(["spheres", "ur5", "--out", str(out)]) == 2   # an existing file is not replaced
    assert "exists; give another path, or --force" in capsys.readouterr().err


_URDF = """<robot name="two">
  <link name="base"><collision><geometry><box size="0.2 0.2 0.1"/></geometry></collision></link>
  <joint name="j1" type="revolute"><parent link="base"/><child link="arm"/><origin xyz="0 0 0.1"/>
    <axis xyz="0 0 1"/><limit lower="-2" upper="2" effort="1" velocity="1"/></joint>
  <link name="arm">
    <inertial><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.002"/></inertial>
    <visual><origin xyz="0 0 0.15"/><geometry><cylinder radius="0.04" length="0.3"/></geometry></visual>
    <collision><geometry><mesh filename="missing_arm.stl"/></geometry></collision>
  </link>
  <joint name="j2" type="revolute"><parent link="arm"/><child link="tool"/><origin xyz="0 0 0.3"/>
    <axis xyz="0 1 0"/><limit lower="-2" upper="2" effort="1" velocity="1"/></joint>
  <link name="tool">
    <inertial><mass value="0.5"/><inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.0005"/></inertial>
    <collision><geometry><mesh filename="missing_tool.stl"/></geometry></collision>
  </link>
</robot>
"""


def test_unreadable_meshes_fall_back_with_a_warning_naming_the_link(tmp_path):
    urdf = tmp_path / "two.urdf"
    urdf.write_text(_URDF)
    fit = fit_robot(str(urdf), tolerance=0.03)
    assert fit.fits["arm"].source == "visual" and fit.fits["tool"].source == "inertia box"
    assert any(w.startswith("link arm: its collision geometry cannot be used (mesh file ") and "missing_arm.stl" in w
               and "its visual geometry is fitted instead" in w for w in fit.warnings)
    assert any(w.startswith("link tool: neither its collision nor its visual geometry") for w in fit.warnings)
    # the arm's spheres cover the visual cylinder (0.04 m radius, 0.3 m long above the joint)
    side = np.array([[0.04 * math.cos(a), 0.04 * math.sin(a), z] for a in np.linspace(0, 6.2, 12)
                     for z in np.linspace(0.0, 0.3, 13)])
    arm = fit.fits["arm"]
    assert ((np.linalg.norm(side[:, None] - arm.centres[None], axis=2) - arm.radii).min(axis=1) <= 0.03).all()
    assert fit.goal == "tool" and fit.joints == ["j1", "j2"]
    out = tmp_path / "two.yaml"
    out.write_text(spec_yaml(fit, out))
    assert load_spec(out).robot == str(urdf.resolve())


@pytest.mark.parametrize("argv, message", [
    (["--tolerance", "0.001"], "--tolerance: must be a number of metres in [0.005, 0.2], got 0.001"),
    (["--tolerance", "nan"], "--tolerance: must be a number of metres in [0.005, 0.2], got nan"),
    (["--per-link", "0"], f"--per-link: must be a whole number of spheres in [1, {MAX_PER_LINK}], got 0"),
    (["--per-link", "33"], f"--per-link: must be a whole number of spheres in [1, {MAX_PER_LINK}], got 33"),
    (["--links", "panda_link3", "nowhere"], "--links: unknown link(s) 'nowhere'; valid links: panda_link0, "),
    (["--goal", "nowhere"], "--goal: unknown link 'nowhere'; valid links: panda_link0, "),
    (["--goal", "panda_link0"], "--goal: link 'panda_link0' is fixed to the robot's root"),
])
def test_bad_input_is_one_line_naming_the_option(argv, message, tmp_path, capsys):
    assert main(["spheres", "panda", *argv, "--out", str(tmp_path / "p.yaml")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("fabgen spheres: error: ") and message in err[0], err
    assert not (tmp_path / "p.yaml").exists()


def test_bad_robot_and_output_paths(tmp_path, capsys):
    assert main(["spheres", "nosuchbot", "--out", str(tmp_path / "x.yaml")]) == 2
    assert "unknown robot 'nosuchbot'; use a URDF path or one of: iiwa7, panda" in capsys.readouterr().err
    assert main(["spheres", "panda", "--out", str(tmp_path / "x.txt")]) == 2
    assert "--out: " in capsys.readouterr().err
    assert main(["spheres", "panda", "--out", str(tmp_path / "no" / "x.yaml")]) == 2
    assert "does not exist; create it" in capsys.readouterr().err
    with pytest.raises(SystemExit):   # argparse: the two ways are exclusive
        main(["spheres", "panda", "--tolerance", "0.03", "--per-link", "2", "--out", str(tmp_path / "y.yaml")])
    with pytest.raises(SpheresError, match="give one of them"):
        fit_robot("panda", tolerance=0.03, per_link=2)


def test_z1_gripper_is_locked_and_the_goal_is_the_arms_tool_frame(tmp_path):
    """z1's gripper joint moves gripperMover: it is locked, and the goal is the arm's tool frame (the gripper's
    stator, fixed to link06); the written spec names both and builds."""
    fit = fit_robot("z1")
    assert fit.joints == [f"joint{i}" for i in range(1, 7)] and fit.locked == {"jointGripper": 0.0}
    assert fit.goal == "gripperStator" and "gripper joint jointGripper locked" in fit.goal_reason
    out = tmp_path / "z1.yaml"
    out.write_text(spec_yaml(fit, out))
    spec = load_spec(out)
    assert spec.joints == fit.joints and spec.locked == fit.locked and spec.goal.link == "gripperStator"
    assert tuple(spec.goal.orientation.axis) == fit.tool_axis == (1.0, 0.0, 0.0)
    assert build_tree(spec).robot.dof == 6


@pytest.mark.parametrize("name, goal, axis", [
    ("panda", "panda_hand_tcp", (0.0, 0.0, 1.0)), ("ur5", "tool0", (0.0, 0.0, 1.0)),
    ("kinova", "j2s6s200_end_effector", (1.0, 0.0, 0.0)), ("z1", "gripperStator", (1.0, 0.0, 0.0)),
    ("talos_left_arm", "wrist_left_ft_tool_link", (0.0, 0.0, -1.0)),
    ("xarm7", "link_eef", (0.0, 0.0, 1.0)),   # link_eef sits on joint7's axis: the axis is the joint's
])
def test_the_tool_axis_points_from_the_wrist_through_the_goal_frame(name, goal, axis):
    """Against Pinocchio's FK at random configurations of the chain: the goal frame's axis, in the world, is the
    direction from the last joint's origin to the goal frame's origin (or the last joint's axis when the goal
    frame lies on it)."""
    from fabgen.robot import describe_robot
    from fabgen.spheres import TOOL_AXIS_MIN_OFFSET, propose_goal, propose_tool_axis

    full = load_robot(name)
    assert propose_goal(full)[0] == goal
    d = describe_robot(full.urdf)
    robot = load_robot(name, list(d.arm_joints))
    assert propose_tool_axis(robot, goal)[0] == axis
    data = robot.model.createData()
    rng = np.random.default_rng(7)
    for _ in range(5):
        pin.framesForwardKinematics(robot.model, data, robot.pinocchio_q(robot.random_configuration(rng)))
        G, J = data.oMf[robot.frame_id(goal)], data.oMi[robot.model.njoints - 1]
        world_axis = G.rotation @ np.array(axis)
        offset = G.translation - J.translation
        if np.linalg.norm(offset) >= TOOL_AXIS_MIN_OFFSET:
            np.testing.assert_allclose(world_axis, offset / np.linalg.norm(offset), atol=1e-3)
        else:
            joint_axis = J.rotation @ robot._steps[-1].axis
            np.testing.assert_allclose(world_axis, joint_axis, atol=1e-3)


def test_a_link_turning_about_the_vertical_stays_above_the_mounting_plane(tmp_path):
    """The UR5's shoulder turns about the vertical only: its written spheres stay above z = 0 at every sampled
    pose (Pinocchio's FK of the spec), and still hold its collision mesh's vertices; links behind a tilted joint
    and links fixed to the world get no plane."""
    from fabgen.spheres import MOUNTING_CLEARANCE, mounting_plane

    fit = fit_robot("ur5")
    robot = fit.robot
    assert fit.fits["shoulder_link"].mounted and not fit.fits["upper_arm_link"].mounted
    assert mounting_plane(robot, "upper_arm_link") is None and mounting_plane(robot, "base_link") is None
    out = tmp_path / "ur5.yaml"
    out.write_text(spec_yaml(fit, out))
    spec = load_spec(out)
    data = robot.model.createData()
    rng = np.random.default_rng(4)
    shoulder = [s for s in spec.collision_spheres if s.link == "shoulder_link"]
    for _ in range(50):
        pin.framesForwardKinematics(robot.model, data, robot.pinocchio_q(robot.random_configuration(rng)))
        M = data.oMf[robot.frame_id("shoulder_link")]
        for s in shoulder:
            assert (M.translation + M.rotation @ np.array(s.offset))[2] - s.radius >= MOUNTING_CLEARANCE - 2e-4
    geometry = pin.buildGeomFromUrdf(robot.model, str(robot.urdf), pin.COLLISION,
                                     package_dirs=package_dirs_for(robot.urdf))
    [obj] = [o for o in geometry.geometryObjects if robot.model.frames[o.parentFrame].name == "shoulder_link"]
    placement = robot.model.frames[robot.frame_id("shoulder_link")].placement.inverse() * obj.placement
    local = np.array(obj.geometry.vertices()) @ placement.rotation.T + placement.translation   # the link's frame
    centres, radii = np.array([s.offset for s in shoulder]), np.array([s.radius for s in shoulder])
    outside = (np.linalg.norm(local[:, None] - centres[None], axis=2) - radii).min(axis=1)
    assert outside.max() <= math.sqrt(3) * fit.fits["shoulder_link"].spacing


def test_a_five_joint_arm_gets_a_position_goal(tmp_path):
    """so100 (5 joints) cannot point its tool along one axis at every goal position: the written spec's goal is a
    position goal, the axis left as a comment to add where the arm can hold it, and the ring world (refused with an
    orientation goal) is drawn for it."""
    fit = fit_robot("so100")
    assert len(fit.joints) == 5
    out = tmp_path / "so100.yaml"
    text = spec_yaml(fit, out)
    out.write_text(text)
    spec = load_spec(out)
    assert spec.goal.orientation is None and "  # orientation: {axis: [" in text
    sc = make_scenario("ring", load_robot_for(spec), 0, spec=spec)
    assert check_scenario(sc, load_robot_for(spec), spec, np.random.default_rng(0)) is None

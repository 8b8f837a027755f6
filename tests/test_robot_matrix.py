"""The any-arm matrix: every fixed-base arm with at least 5 joints in its chain to the tool gets a spec from
``fabgen spheres`` that builds, and with the manual parameters at least 8 of 10 seeds of ``ring`` and of
``table`` reach the goal without contact. An arm with 5 joints (the SO-100 and SO-101) gets a position goal
(:data:`fabgen.spheres.output.ORIENTATION_DOF`). One entry is a URDF path rather than a name (:data:`URDF_PATHS`):
fabgen's iiwa7 written with mesh files that do not exist, as a URDF copied without its meshes is (the reference
implementation's iiwa7 URDF names meshes beside it): ``fabgen spheres`` fits each link's inertia box, and the
simulator stands the spec's spheres in for the meshes.

Which robots: :func:`fabgen.robot.describe_robot` puts a URDF in the ``arm`` group when its movable joints form
one chain from a fixed base to the tool (the gripper's joints apart); those with at least 5 chain joints, of
example-robot-data and fabgen's own models, are :data:`MATRIX`, :data:`VARIANTS` and :data:`EXCLUDED` together
(checked below). A variant has its base model's chain (the joint placements and axes of the arm's joints, checked
below) and differs in joint limits or collision geometry; its base model's entry covers it:

* ``panda_collision``: the Panda with primitive collision shapes (cylinders and spheres) instead of meshes;
* ``ur3_joint_limited_robot``, ``ur5_joint_limited_robot``, ``ur10_joint_limited_robot``: every joint within
  +-pi instead of +-2 pi (the elbow's +-pi as in the base model);
* ``ur3_gripper``, ``ur5_gripper``: the same +-pi limits (pi/2 written with fewer digits); despite the name,
  neither URDF has a gripper link or joint.

One qualifying robot is not in the matrix (:data:`EXCLUDED`): ``talos_left_arm``. Its URDF starts at
``arm_left_1_link``, behind the shoulder's first joint, so its arm hangs from the shoulder and cannot raise its
tool above it: no start pose like the Panda's (tool above the shoulder, pointing forward) exists for its spheres,
and the scenarios' setup cannot be derived (the closest pose misses the tool position by 3.75 cm). Its test
checks that its spec builds and that ``ring`` and ``table`` refuse it with the error that names the fix (a setup
section in the spec). The table would stay infeasible even so: the URDF's base is the shoulder, and a sphere of
``arm_left_2_link`` (its geometry reaches below the shoulder's joint) lies 2.2 cm below the base's height at every
pose, inside a table top there.

Tiago's arm (``fabgen spheres tiago``: the torso lift and the arm's 7 joints, the hand's, head's and wheels' locked)
is a mobile robot's, not in the ``arm`` group; :func:`test_tiagos_arm_builds_small` checks the size of its planner
(fewer, larger spheres: :mod:`fabgen.spheres.bodies`). Its scenarios' setup cannot be derived: the Panda's start
maps to a point 0.65 m above its shoulder, beside its head, and the closest pose misses it by 0.27 m (0.22 m
once the target is moved towards the shoulder as far as the derivation goes).

Each robot's planner is built once for the module at ``-O1`` (the tests' build; ``fabgen build`` defaults to
``-O2``), from the spec that ``fabgen spheres ROBOT`` writes at its default tolerance (0.04 m), or at
:data:`TOLERANCES`' for the UR5 and UR10: at 0.04 m their upper arms' spheres reach the table top (at the base's
height) in the table scenario's start pose, and the table's barrier holds the arm above the goals (0 of 10 each,
the upper arm's spheres 0 mm from the table at the end); at 0.03 m, 8 and 9 of 10. The scenarios are made with the
spec (``make_scenario(..., spec=)``: its setup, derived for an arm fabgen has none for, and its spheres'
feasibility). Nothing is cached across runs.

Episodes last :data:`DURATION` s: with the manual parameters most seeds reach the goal within 5 s, the slowest
(UR10 and iiwa7 ring seeds) in 19.5 s (``benchmarks/robot_matrix.py`` runs the scenarios' 30 s and records each
seed's time to the goal); at 10 s two of those rows would be at 8 of 10. The benchmark measures the same matrix
with the -O2 build and times each step.

The UR3's table row, 3 of 10 when its derived start pose had the shoulder lift at 4.6 rad (1.7 rad from its
limit, where three seeds stalled) and the Panda's obstacle radii, is 8 of 10 with the start pose nearest the
middle of the joint ranges and the clutter scaled to the arm (``fabgen/scenarios/setups.py``).
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from fabgen.cli import main
from fabgen.codegen import build_planner
from fabgen.robot import available_robots, describe_robot, load_robot, resolve_urdf, shipped_robots
from fabgen.sim.episode import Simulator
from fabgen.sim.policy import PlannerPolicy
from fabgen.scenarios.scenario import ScenarioError, make_scenario
from fabgen.spec import load_robot_for, load_spec
from fabgen.spheres.output import ORIENTATION_DOF

def iiwa7_without_meshes(folder: Path) -> Path:
    """fabgen's iiwa7 URDF written into ``folder`` with every geometry a mesh file that does not exist."""
    n = iter(range(1, 1000))
    text = re.sub(r"<geometry>.*?</geometry>", lambda _: f'<geometry><mesh filename="meshes/part_{next(n)}.stl"/>'
                  "</geometry>", resolve_urdf("iiwa7").read_text(), flags=re.S)
    out = folder / "iiwa7.urdf"
    out.write_text(text)
    return out


#: matrix entries given as a URDF path: name -> writes the URDF into a folder and returns its path
URDF_PATHS = {"iiwa7_urdf_no_meshes": iiwa7_without_meshes}
#: the matrix: one entry per kinematic model, and the URDF-path entries
MATRIX = ("panda", "ur3", "ur5", "ur10", "xarm7", "kinova", "z1", "iiwa7", "so100", "so101", *URDF_PATHS)


def robot_source(name: str, folder: Path) -> str:
    """What ``fabgen spheres`` is given for a matrix entry: its name, or the path of its URDF (written into
    ``folder``)."""
    return str(URDF_PATHS[name](folder)) if name in URDF_PATHS else name


#: variant -> its base model in :data:`MATRIX` (module docstring)
VARIANTS = {"panda_collision": "panda", "ur3_joint_limited_robot": "ur3", "ur3_gripper": "ur3",
            "ur5_joint_limited_robot": "ur5", "ur5_gripper": "ur5", "ur10_joint_limited_robot": "ur10"}
#: qualifying robots that cannot be in the matrix -> the reason
EXCLUDED = {"talos_left_arm": "its URDF starts behind the shoulder's first joint: no start pose with the tool "
                               "above the shoulder, so no derived setup (module docstring)"}
#: ``fabgen spheres --tolerance`` of a robot whose default (0.04 m) is too coarse (module docstring)
TOLERANCES = {"ur5": 0.03, "ur10": 0.03}
#: the fewest chain joints of a matrix arm
MIN_JOINTS = 5
SCENARIOS = ("ring", "table")
SEEDS = range(10)
#: of the 10 seeds, the fewest that must reach the goal without contact
NEED = 8
#: episode length [s]
DURATION = 20.0


def qualifying_arms() -> dict[str, object]:
    """name -> summary of every robot in the ``arm`` group with at least :data:`MIN_JOINTS` chain joints."""
    out = {}
    for name, path in {**shipped_robots(), **available_robots()}.items():
        d = describe_robot(path)
        if d.group == "arm" and len(d.arm_joints) >= MIN_JOINTS:
            out[name] = d
    return out


def test_the_matrix_is_every_qualifying_arm():
    arms = qualifying_arms()
    named = set(MATRIX) - set(URDF_PATHS)
    assert set(arms) == named | set(VARIANTS) | set(EXCLUDED), sorted(set(arms) ^ (named | set(VARIANTS)))
    assert set(VARIANTS.values()) <= set(MATRIX) and not set(MATRIX) & (set(VARIANTS) | set(EXCLUDED))


@pytest.mark.parametrize("variant", list(VARIANTS))
def test_a_variant_has_its_base_models_chain(variant):
    """Pinocchio's models of the two URDFs: the same arm joints, joint types, placements and axes (to 1e-6)."""
    base = VARIANTS[variant]
    chains = []
    for name in (base, variant):
        d = describe_robot(resolve_urdf(name))
        model = load_robot(name).full_model
        rows = []
        for joint in d.arm_joints:
            j = model.getJointId(joint)
            jm = model.joints[j]
            data = jm.createData()
            jm.calc(data, pin.neutral(model)[jm.idx_q:jm.idx_q + jm.nq])
            rows.append((joint, jm.shortname(), model.jointPlacements[j].homogeneous, np.array(data.S)))
        chains.append(rows)
    assert [r[:2] for r in chains[0]] == [r[:2] for r in chains[1]]
    for a, b in zip(*chains):
        np.testing.assert_allclose(a[2], b[2], atol=1e-6, err_msg=a[0])
        np.testing.assert_allclose(a[3], b[3], atol=1e-6, err_msg=a[0])


@pytest.fixture(scope="module")
def arms(tmp_path_factory):
    """``arms(name) -> (spec, policy)`` of a matrix robot, made on first use for the module: ``fabgen
    spheres NAME`` and ``fabgen build --opt=-O1``."""
    made: dict[str, tuple] = {}

    def arm(name: str) -> tuple:
        if name not in made:
            folder = tmp_path_factory.mktemp(name)
            spec_file = folder / f"{name}.yaml"
            tolerance = ["--tolerance", str(TOLERANCES[name])] if name in TOLERANCES else []
            assert main(["spheres", robot_source(name, folder), *tolerance, "--out", str(spec_file)]) == 0
            assert main(["build", str(spec_file), "--opt=-O1", "--out", str(folder / "build")]) == 0
            made[name] = load_spec(spec_file), PlannerPolicy(folder / "build")
        return made[name]

    return arm


@pytest.mark.slow
@pytest.mark.parametrize("name", MATRIX + tuple(EXCLUDED))
def test_the_spheres_spec_is_the_arms_chain_and_builds(arms, name):
    """The spec actuates the arm's chain, locks the gripper's joints, aims at the arm's best tool frame, and its
    build loads with the chain's joints."""
    spec, policy = arms(name)
    d = describe_robot(load_robot_for(spec).urdf)
    assert spec.joints == list(d.arm_joints) and set(spec.locked) == set(d.gripper_joints)
    assert spec.goal.link == d.tool_frames[0]
    assert (spec.goal.orientation is not None) == (len(d.arm_joints) >= ORIENTATION_DOF)
    assert policy.dof == len(d.arm_joints) and policy.planner.manifest["joints"][0]["name"] == d.arm_joints[0]
    if name in URDF_PATHS:   # its meshes are missing: every moving link's spheres cover its inertia box
        text = spec.source.read_text()
        assert text.count("beyond its inertia box geometry") == len(d.arm_joints)
        assert "beyond its collision geometry" not in text


@pytest.mark.slow
@pytest.mark.parametrize("name, scenario", [(n, s) for n in MATRIX for s in SCENARIOS])
def test_reached_without_contact(arms, name, scenario):
    spec, policy = arms(name)
    robot = load_robot_for(spec)
    rows, ok = [], 0
    for seed in SEEDS:   # until NEED of the seeds reached (the claim holds whatever the rest do) or cannot
        m = Simulator(spec, make_scenario(scenario, robot, seed, DURATION, spec=spec), robot=robot).run(policy).metrics
        rows.append((seed, m.success, round(m.final_distance, 3), m.contact_steps, m.failure))
        ok += m.success and m.contact_steps == 0 and m.failure is None
        if ok >= NEED or len(rows) - ok > len(SEEDS) - NEED:
            break
    assert ok >= NEED, (name, scenario, rows)


@pytest.mark.slow
@pytest.mark.parametrize("name", list(EXCLUDED))
def test_an_excluded_arm_is_refused_with_the_fix(arms, name):
    spec, _ = arms(name)
    robot = load_robot_for(spec)
    for scenario in SCENARIOS:
        with pytest.raises(ScenarioError, match=rf"robot {name}: found no collision-free start pose of spec "
                                                rf"{name}'s spheres .* give the spec a setup section with setup.start"):
            make_scenario(scenario, robot, 0, DURATION, spec=spec)


@pytest.mark.slow
def test_tiagos_arm_builds_small(tmp_path, capsys):
    """``fabgen spheres tiago`` (its hand's 30 finger links and its head fitted with the links they move with, the
    base and the torso with fewer, larger spheres) writes a spec whose planner is at most 2 MiB of C."""
    spec_file = tmp_path / "tiago.yaml"
    assert main(["spheres", "tiago", "--out", str(spec_file)]) == 0
    err = capsys.readouterr().err
    assert "link base_link: fixed to the world (a self-collision partner only), fitted with at most 8" in err
    spec = load_spec(spec_file)
    assert spec.joints[0] == "torso_lift_joint" and len(spec.joints) == 8 and spec.goal.link == "hand_tool_link"
    fitted = {s.link for s in spec.collision_spheres}
    assert not any(link.startswith("hand_") for link in fitted), fitted   # the hand's links: one body
    res = build_planner(spec_file, tmp_path / "build", opt="-O1")
    assert res.c_bytes <= 2 * 1024 * 1024, res.c_bytes

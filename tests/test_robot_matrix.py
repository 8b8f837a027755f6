"""The any-arm matrix: every fixed-base arm with at least 6 joints in its chain to the tool gets a spec from
``fabgen spheres`` that builds, and with the manual parameters at least 8 of 10 seeds of ``ring`` and of
``table`` reach the goal without contact.

Which robots: :func:`fabgen.robot.describe_robot` puts a URDF in the ``arm`` group when its movable joints form
one chain from a fixed base to the tool (the gripper's joints apart); those with at least 6 chain joints, of
example-robot-data and fabgen's own models, are :data:`MATRIX`, :data:`VARIANTS` and :data:`EXCLUDED` together
(checked below). A variant has its base model's chain (the joint placements and axes of the arm's joints, checked
below) and differs in joint limits or collision geometry; its base model's entry covers it:

* ``panda_collision``: the Panda with primitive collision shapes (cylinders and spheres) instead of meshes;
* ``ur3_joint_limited_robot``, ``ur5_joint_limited_robot``, ``ur10_joint_limited_robot``: every joint within
  +-pi instead of +-2 pi (the elbow's +-pi as in the base model);
* ``ur3_gripper``, ``ur5_gripper``: the same +-pi limits (pi/2 written with fewer digits); despite the name,
  neither URDF has a gripper link or joint.

Every qualifying robot is in the matrix: :data:`EXCLUDED` is empty. (The 5-joint SO-100 and SO-101 do not
qualify; ``talos_left_arm`` qualifies with 6: its URDF starts at ``arm_left_1_link``, behind the shoulder's first
joint.)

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

Known failures (:data:`KNOWN_FAILURES`, strict: a fixed one fails the test until its mark goes), measured by the
benchmark:

* ``ur3`` on ``table``: 3 of 10. The arm stops 7-24 cm short, no contact: the upper arm's spheres 1-2 cm above the
  table and an arm link 1.5-6 cm from an obstacle, ``shoulder_lift_joint`` at its limit in 3 seeds: a reactive
  planner's local minimum in the clutter near the table. At 0.03 m the table gives 7 of 10 and ``ring`` drops to
  7 (the wrist held 8 mm from the forearm by the ``ee_link`` - ``forearm_link`` pair).
* ``talos_left_arm``: the scenarios' setup cannot be derived for its spheres: no collision-free start pose with
  the tool above the shoulder pointing forward (the closest misses that tool position by 3.75 cm); the spec would
  need a setup section. The table would stay infeasible: the URDF's base is the shoulder, and a sphere of
  ``arm_left_2_link`` (its geometry reaches below the shoulder's joint) lies 2.2 cm below the base's height at
  every pose, inside a table top there.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from fabgen.cli import main
from fabgen.robot import available_robots, describe_robot, load_robot, resolve_urdf, shipped_robots
from fabgen.sim.episode import Simulator
from fabgen.sim.policy import PlannerPolicy
from fabgen.sim.scenarios import ScenarioError, make_scenario
from fabgen.spec import load_robot_for, load_spec

#: the matrix: one entry per kinematic model
MATRIX = ("panda", "ur3", "ur5", "ur10", "xarm7", "kinova", "z1", "iiwa7", "talos_left_arm")
#: variant -> its base model in :data:`MATRIX` (module docstring)
VARIANTS = {"panda_collision": "panda", "ur3_joint_limited_robot": "ur3", "ur3_gripper": "ur3",
            "ur5_joint_limited_robot": "ur5", "ur5_gripper": "ur5", "ur10_joint_limited_robot": "ur10"}
#: qualifying robots that cannot be in the matrix -> the reason
EXCLUDED: dict[str, str] = {}
#: ``fabgen spheres --tolerance`` of a robot whose default (0.04 m) is too coarse (module docstring)
TOLERANCES = {"ur5": 0.03, "ur10": 0.03}
#: (robot, scenario) -> (the exception, why) of the rows that do not reach 8 of 10 (module docstring)
KNOWN_FAILURES = {
    ("ur3", "table"): (AssertionError, "3 of 10: stops short of the goal in the clutter near the table"),
    ("talos_left_arm", "ring"): (ScenarioError, "no collision-free start pose can be derived for its spheres"),
    ("talos_left_arm", "table"): (ScenarioError, "no collision-free start pose can be derived for its spheres"),
}
#: the fewest chain joints of a matrix arm
MIN_JOINTS = 6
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
    assert set(arms) == set(MATRIX) | set(VARIANTS) | set(EXCLUDED), sorted(set(arms) ^ (set(MATRIX) | set(VARIANTS)))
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
            assert main(["spheres", name, *tolerance, "--out", str(spec_file)]) == 0
            assert main(["build", str(spec_file), "--opt=-O1", "--out", str(folder / "build")]) == 0
            made[name] = load_spec(spec_file), PlannerPolicy(folder / "build")
        return made[name]

    return arm


@pytest.mark.slow
@pytest.mark.parametrize("name", MATRIX)
def test_the_spheres_spec_is_the_arms_chain_and_builds(arms, name):
    """The spec actuates the arm's chain, locks the gripper's joints, aims at the arm's best tool frame, and its
    build loads with the chain's joints."""
    spec, policy = arms(name)
    d = describe_robot(resolve_urdf(name))
    assert spec.joints == list(d.arm_joints) and set(spec.locked) == set(d.gripper_joints)
    assert spec.goal.link == d.tool_frames[0] and spec.goal.orientation is not None
    assert policy.dof == len(d.arm_joints) and policy.planner.manifest["joints"][0]["name"] == d.arm_joints[0]


def _cases() -> list:
    """(robot, scenario) of the matrix, the known failures marked (strict)."""
    out = []
    for name in MATRIX:
        for scenario in SCENARIOS:
            known = KNOWN_FAILURES.get((name, scenario))
            marks = [pytest.mark.xfail(raises=known[0], reason=known[1], strict=True)] if known else []
            out.append(pytest.param(name, scenario, marks=marks, id=f"{name}-{scenario}"))
    return out


@pytest.mark.slow
@pytest.mark.parametrize("name, scenario", _cases())
def test_reached_without_contact(arms, name, scenario):
    spec, policy = arms(name)
    robot = load_robot_for(spec)
    rows = []
    for seed in SEEDS:
        m = Simulator(spec, make_scenario(scenario, robot, seed, DURATION, spec=spec), robot=robot).run(policy).metrics
        rows.append((seed, m.success, round(m.final_distance, 3), m.contact_steps, m.failure))
    ok = sum(success and contacts == 0 and failure is None for _, success, _, contacts, failure in rows)
    assert ok >= NEED, (name, scenario, rows)

"""The goal pose search (fabgen.scenarios.feasibility) and the feasible built-in scenarios: poses it accepts are
collision-free with the goal link on the goal by fabgen's CasADi FK too (the search's own check uses
Pinocchio's), impossible goals are refused, and the generators redraw until a world is feasible."""

from __future__ import annotations

import numpy as np
import pytest

import fabgen.scenarios.scenario as S
from fabgen.scenarios.feasibility import (AXIS_TOLERANCE, MARGIN, POSITION_TOLERANCE, World,
                                          goal_pose_problem, pose_violation)
from fabgen.spec import load_robot_for, load_spec


@pytest.fixture(scope="module")
def panda():
    spec = load_spec("panda")
    return spec, load_robot_for(spec)


def _casadi_check(robot, spec, q, goal, direction, world: World) -> tuple[float, float, float]:
    """Goal distance, tool axis cosine and smallest clearance of the obstacle spheres at ``q`` by fabgen's FK."""
    links = list(dict.fromkeys([spec.goal.link] + [s.link for s in spec.collision_spheres]))
    out = robot.fk_function(links)(q)
    pose = {link: (np.array(out[2 * i]), np.array(out[2 * i + 1]).ravel()) for i, link in enumerate(links)}
    R, p = pose[spec.goal.link]
    clear = np.inf
    for s in spec.obstacle_spheres():
        Rl, pl = pose[s.link]
        c = pl + Rl @ np.array(s.offset)
        for o in world.obstacles:
            clear = min(clear, np.linalg.norm(c - o[:3]) - o[3] - s.radius)
    return float(np.linalg.norm(p - goal)), float(R @ np.array(spec.goal.orientation.axis) @ direction), clear


@pytest.mark.parametrize("seed", range(4))
def test_an_accepted_ring_pose_holds_by_the_other_forward_kinematics(panda, seed):
    spec, robot = panda
    sc = S.make_scenario("ring", robot, seed, spec=spec)
    world = World(sc.obstacle_array())
    result = goal_pose_problem(robot, spec, world, True).solve(sc.goal, sc.direction, world, [np.array(sc.start)],
                                                                rng=np.random.default_rng(seed))
    assert result.feasible and result.violation == 0.0 and result.clearance >= MARGIN - 1e-6
    distance, cosine, clear = _casadi_check(robot, spec, result.q, np.array(sc.goal), np.array(sc.direction), world)
    assert distance <= POSITION_TOLERANCE + 1e-9
    assert cosine >= np.cos(AXIS_TOLERANCE) - 1e-9
    assert clear >= MARGIN - 1e-6 and abs(clear - result.clearance) < 1e-9
    low, high = robot.sampling_box()
    assert np.all(result.q >= low) and np.all(result.q <= high)


def test_a_goal_inside_an_obstacle_is_refused(panda):
    spec, robot = panda
    goal = np.array([0.6, 0.0, 0.6])
    world = World(np.array([[*goal, 0.2]]))
    result = goal_pose_problem(robot, spec, world, True).solve(goal, (1.0, 0.0, 0.0), world,
                                                               [robot.neutral()], rng=np.random.default_rng(0))
    assert not result.feasible and result.violation > 0.05
    # what it names is violated at the pose it returns, by the amount it says
    assert pose_violation(robot, spec, result.q, goal, (1.0, 0.0, 0.0), world) == (result.violation, result.what)


def test_every_table_scenario_is_feasible_and_its_draws_are_counted(panda):
    spec, robot = panda
    scenarios = [S.make_scenario("table", robot, seed, spec=spec) for seed in range(10)]
    assert all(S.check_scenario(sc, robot, spec, np.random.default_rng(1)) is None for sc in scenarios)
    # the first draw of a seed is what the generator always gave: seeds 1, 4 and 7 of the Panda's table leave no
    # collision-free pose at the goal, and were drawn again
    draws = [sc.draws for sc in scenarios]
    assert draws[0] == 1 and all(d > 1 for d in (draws[1], draws[4], draws[7]))
    assert S.make_scenario("table", robot, 4, spec=spec) == scenarios[4]   # deterministic


def test_a_file_whose_goal_is_unreachable_is_refused_or_flagged(panda, tmp_path):
    spec, robot = panda
    path = tmp_path / "blocked.yaml"
    path.write_text("goal: {position: [0.6, 0.0, 0.6], direction: [1, 0, 0]}\n"
                    "obstacles:\n  - {position: [0.6, 0.0, 0.6], radius: 0.2}\n")
    with pytest.raises(S.ScenarioError, match=r"blocked.yaml: infeasible for spec panda's collision spheres: no "
                                              r"collision-free pose of the goal link at \[0.6, 0.0, 0.6\]"):
        S.make_scenario(path, robot, spec=spec)
    sc = S.make_scenario(path, robot, spec=spec, strict=False)
    assert sc.unreachable.startswith("no collision-free pose")
    colliding = tmp_path / "colliding.yaml"
    colliding.write_text("goal: {position: [0.5, 0.0, 0.6], direction: [1, 0, 0]}\n"
                         "obstacles:\n  - {position: [0.0134, 0.0, 1.0141], radius: 0.05}\n")   # on the hand
    assert S.make_scenario(colliding, robot, spec=spec, strict=False).unreachable.startswith(
        "the start pose collides: sphere panda_")


def test_a_goal_region_out_of_reach_stops_the_generator(panda, monkeypatch):
    spec, robot = panda
    from dataclasses import replace

    from fabgen.spec import SetupSpec
    far = replace(spec, setup=SetupSpec(ring_goal=((1.6, -0.1, 0.6), (1.7, 0.1, 0.7))))
    monkeypatch.setattr("fabgen.scenarios.arm.MAX_DRAWS", 2)
    with pytest.raises(S.ScenarioError, match=r"scenario ring, seed 0: none of 2 draws is feasible for spec panda's "
                                              r"collision spheres .*goal position.*give the spec a setup section"):
        S.make_scenario("ring", robot, 0, spec=far)

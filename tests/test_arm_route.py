"""An arm's way around (fabgen.sim.arm_route): the clearance function against Pinocchio and each kind's exact
distance, the stall detector, the sampling planner's path checked state by state, the wrapper transparent where
the arm does not stall, and the compiled Panda on arm_trap, which the reactive planner stalls on: with the way
around it reaches the goal without contact; `fabgen sim` routes arm_trap by default."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pinocchio as pin
import pytest

import _build
from fabgen.cli import main
from fabgen.scenarios import arm as A
from fabgen.scenarios.feasibility import World, goal_pose_problem, pose_violation
from fabgen.scenarios.scenario import make_scenario
from fabgen.sim import arm_route as AR
from fabgen.sim.episode import Simulator
from fabgen.sim.policy import PlannerPolicy
from fabgen.spec import load_robot_for, load_spec
from fabgen.world import by_port


@pytest.fixture(scope="module")
def panda_spec():
    return load_spec("panda")


@pytest.fixture(scope="module")
def panda_robot(panda_spec):
    return load_robot_for(panda_spec)


def _exact_clearances(robot, spec, q: np.ndarray, world: World) -> tuple[float, float]:
    """(keep, rest) of AR.Clearance, by Pinocchio's forward kinematics and each kind's exact distance."""
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, robot.pinocchio_q(q))
    centres = np.array([data.oMf[robot.frame_id(s.link)].act(np.array(s.offset, dtype=float))
                        for s in spec.collision_spheres])
    keep, rest = [np.inf], [np.inf]
    for port, rows in world.rows.items():
        kind = by_port(port)
        for row in rows:
            for s, c in zip(spec.collision_spheres, centres):
                if s.obstacles:
                    (rest if kind.support else keep).append(float(kind.distance(c, row)) - s.radius)
    spheres = spec.collision_spheres
    for a, b in spec.sphere_pairs():
        rest.append(float(np.linalg.norm(centres[a] - centres[b])) - spheres[a].radius - spheres[b].radius)
    return min(keep), min(rest)


def _hand(robot, spec, q: np.ndarray) -> np.ndarray:
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, robot.pinocchio_q(q))
    return data.oMf[robot.frame_id(spec.goal.link)].translation.copy()


def test_the_clearance_function_agrees_with_pinocchio_and_the_exact_distances(panda_robot, panda_spec):
    world = World(obstacles=[(0.5, 0.2, 0.5, 0.1)], planes=[(0.0, 0.0, 1.0, 0.0)],
                  boxes=[(0.4, -0.3, 0.2, 0.05, 0.2, 0.2, 0.3)])
    check = AR.Clearance(panda_robot, panda_spec, world)
    rng = np.random.default_rng(3)
    for _ in range(20):
        q = panda_robot.random_configuration(rng)
        assert check(q) == pytest.approx(_exact_clearances(panda_robot, panda_spec, q, world), abs=2e-6)
    assert AR.Clearance(panda_robot, panda_spec, World())(q)[0] == np.inf   # no slot that keeps a margin


def test_the_stall_detector_waits_for_the_stall_time_and_ignores_progress_and_arrival():
    dt = 0.05
    steps = int(round(AR.STALL_TIME / dt))
    moving, stalled, near = AR.StallDetector(), AR.StallDetector(), AR.StallDetector()
    # 1 cm/s of progress: 1.5 cm per stall time, more than STALL_PROGRESS
    assert not any(moving.update(k * dt, 0.5 - 0.01 * k * dt) for k in range(3 * steps))
    flags = [stalled.update(k * dt, 0.3) for k in range(3 * steps)]
    assert not any(flags[:steps]) and all(flags[steps:])   # from STALL_TIME on
    assert not any(near.update(k * dt, AR.STALL_DISTANCE / 2) for k in range(3 * steps))   # at the goal


@pytest.fixture(scope="module")
def trap(panda_robot, panda_spec):
    """arm_trap's seed 0 (a wall) with its world, start pose and a goal pose behind the wall."""
    sc = make_scenario("arm_trap", panda_robot, 0, spec=panda_spec)
    world = World(planes=[(0.0, 0.0, 1.0, sc.table.top)], boxes=sc.boxes)
    q0 = np.array(sc.start)
    target = goal_pose_problem(panda_robot, panda_spec, world, orientation=True).solve(
        sc.goal, sc.direction, world, [q0], q_ref=q0, rng=np.random.default_rng(0), nearest=True)
    assert target.feasible
    return sc, world, q0, target.q


def test_arm_trap_puts_a_wall_or_a_u_between_the_hand_and_the_goal(panda_robot, panda_spec):
    shapes = set()
    for seed in range(8):
        sc = make_scenario("arm_trap", panda_robot, seed, spec=panda_spec)
        assert sc == make_scenario("arm_trap", panda_robot, seed, spec=panda_spec) and not sc.obstacles
        goal = np.array(sc.goal)
        bearing = np.arctan2(goal[1], goal[0])
        u = np.array([np.cos(bearing), np.sin(bearing)])
        assert abs(bearing) <= A.TRAP_BEARING + 1e-9 and A.TRAP_GOAL_DISTANCE[0] <= goal[:2] @ u <= A.TRAP_GOAL_DISTANCE[1]
        near = sc.boxes[0]   # the wall, or the U's wall nearest the base: across the bearing, before the goal
        assert np.isclose(near[6], bearing) and np.isclose(u[0] * near[1] - u[1] * near[0], 0.0, atol=1e-9)
        assert 0.0 < np.array(near[:2]) @ u < goal[:2] @ u
        world = World(planes=[(0.0, 0.0, 1.0, sc.table.top)], boxes=sc.boxes)
        start = np.array(sc.start)
        assert pose_violation(panda_robot, panda_spec, start, world=world)[0] == 0.0   # clear at the start
        assert _hand(panda_robot, panda_spec, start)[:2] @ u < np.array(near[:2]) @ u   # the hand: before the wall
        shapes.add("U" if len(sc.boxes) == 3 else "wall")
        height = 2 * near[5]
        assert A.TRAP_U_HEIGHT[0] <= height <= A.TRAP_U_HEIGHT[1] if len(sc.boxes) == 3 else \
            A.TRAP_WALL_HEIGHT[0] <= height <= A.TRAP_WALL_HEIGHT[1]
    assert shapes == {"wall", "U"}


def test_the_sampling_planners_path_is_collision_free_state_by_state(panda_robot, panda_spec, trap):
    sc, world, q0, q1 = trap
    path = AR.plan_joint_path(panda_spec, world, q0, q1, seed=1)
    assert path is not None and np.allclose(path[0], q0, atol=1e-9) and np.allclose(path[-1], q1, atol=1e-9)
    steps = np.linalg.norm(np.diff(path, axis=0), axis=1)
    assert steps.max() <= AR.PATH_SPACING + 1e-9
    for a, b in zip(path[:-1], path[1:]):   # every state and four between each two
        for t in np.linspace(0.0, 1.0, 5):
            q = (1 - t) * a + t * b
            assert pose_violation(panda_robot, panda_spec, q, world=world, margin=AR.MIN_CLEARANCE)[0] <= 1e-4


@pytest.fixture(scope="module")
def panda():
    return PlannerPolicy(_build.build("panda").dir)


def test_the_way_around_changes_nothing_where_the_arm_does_not_stall(panda, panda_robot):
    sc = make_scenario("table", panda_robot, 1, duration=6.0)
    sc = dataclasses.replace(sc, obstacles=sc.obstacles[:_build.SLOTS])   # the test build's slots
    routed = AR.ArmRoutePolicy(panda)
    a, b = (Simulator(panda.spec, sc).run(p) for p in (panda, routed))
    assert routed.plans == 0 and np.array_equal(a.q, b.q) and np.array_equal(a.qdot, b.qdot)


def test_arm_trap_the_way_around_reaches_where_the_reactive_planner_stalls(panda, panda_robot):
    routed = AR.ArmRoutePolicy(panda)
    for seed in (0, 2):   # a wall, a U
        sc = make_scenario("arm_trap", panda_robot, seed, spec=panda.spec)
        reactive = Simulator(panda.spec, sc).run(panda).metrics
        assert not reactive.success and reactive.contact_steps == 0   # it stalls before the wall
        routed.reset()
        routed.seed = seed
        m = Simulator(panda.spec, sc).run(routed).metrics
        assert routed.found >= 1 and m.success and m.contact_steps == 0, (seed, routed.plans, m)


def test_a_failed_sampling_planner_leaves_the_episode_reactive(panda, panda_robot, tmp_path):
    """The sampling planner's process fails (its spec file is gone): the episode goes on as the reactive one."""
    spec_file = tmp_path / "panda.yaml"
    spec_file.write_text(panda.spec.source.read_text())
    spec = load_spec(spec_file)
    routed = AR.ArmRoutePolicy(PlannerPolicy(panda.planner.path, spec=spec))
    spec_file.unlink()
    sc = make_scenario("arm_trap", panda_robot, 0, spec=panda.spec)
    a, b = Simulator(spec, sc).run(panda), Simulator(spec, sc).run(routed)
    assert routed.plans >= 1 and routed.found == 0 and "the sampling planner's process failed" in routed.error
    assert str(spec_file) in routed.error and np.array_equal(a.q, b.q)


def test_fabgen_sim_routes_arm_trap_and_leaves_the_papers_scenarios_reactive(panda, tmp_path, capsys):
    assert main(["sim", str(panda.planner.path), "--scenario", "arm_trap", "--seed", "1", "--json",
                 "--out", str(tmp_path)]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["route"]["plans"] >= 1 and info["route"]["found"] >= 1 and info["metrics"]["success"]
    assert info["metrics"]["contact_steps"] == 0
    assert main(["sim", str(panda.planner.path), "--scenario", "shelf", "--duration", "1", "--json",
                 "--out", str(tmp_path)]) == 0
    assert json.loads(capsys.readouterr().out)["route"] is None


def test_a_mobile_base_is_refused_with_where_its_route_is():
    boxer = PlannerPolicy(_build.build("boxer_panda").dir)
    with pytest.raises(ValueError, match="is on a mobile base: its way around is a route on the floor"):
        AR.ArmRoutePolicy(boxer)


def test_fabgen_tune_tunes_arm_trap_through_the_way_around(panda, tmp_path, capsys):
    """arm_trap's studies run their episodes with the way around (a study of their own: -route), --route off
    the reactive planner, which stalls; validation runs as the trials do."""
    common = ["--scenario", "arm_trap", "--trials", "2", "--storage", str(tmp_path / "s.db"), "--json",
              "--no-plots", "--quiet", "--validation-episodes", "1"]
    assert main(["tune", str(panda.planner.path), *common, "--out", str(tmp_path / "a")]) == 0
    routed = json.loads(capsys.readouterr().out)
    assert routed["study"] == "panda-arm_trap-s0-k1-route" and routed["objective"]["route"] == "way around"
    assert routed["manual"]["metrics"]["success"] == 1.0 and routed["manual"]["metrics"]["contact_steps"] == 0
    assert routed["validation"]["sets"]["start"]["validation_mean"] is not None
    assert main(["tune", str(panda.planner.path), *common, "--route", "off", "--out", str(tmp_path / "b")]) == 0
    reactive = json.loads(capsys.readouterr().out)
    assert reactive["study"] == "panda-arm_trap-s0-k1" and "route" not in reactive["objective"]
    assert reactive["manual"]["metrics"]["success"] == 0.0 and reactive["manual"]["cost"] > routed["manual"]["cost"]

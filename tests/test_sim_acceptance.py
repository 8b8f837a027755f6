"""Acceptance: the compiled planner with the manual parameters in the built-in scenarios, 10 seeds each.

Success = reached within the goal tolerance (0.05 m) with no MuJoCo contact. With the paper's five Panda
spheres the (old, table 0.1 m below the base) table scenario gave 7/10: seeds 4 and 6 touched obstacles with
panda_link5's mesh where the spheres do not cover it (its wrist-side hump reaches 0.13 m from the link origin,
its sphere 0.08 m). The shipped spec adds two spheres on panda_link5, which removed every table contact. On
the table at the base height (seen by the planner as a plane, goal 0.14 m above it) seed 4 is a miss of the
scenario, not the planner: it puts an obstacle's surface 3.1 cm from the goal, inside the hand's spheres
(0.1 m and 0.08 m) at the goal (the 0.15 m xy exclusion of the paper's scenario is smaller than obstacle radius
+ sphere radius), so the planner stops short. On ``dynamic`` seed 9 brushes a crossing sphere for one
control step (1.2 mm deep). ``benchmarks/scenario_success.py`` measures the dynamic world's scenarios
(dynamic, shelf, table, tracking) in one table.
"""

from __future__ import annotations

from dataclasses import replace

import _build
import numpy as np
import pytest

from fabgen.fabric import build_tree
from fabgen.sim.episode import Simulator
from fabgen.sim.metrics import FAILURE_COST
from fabgen.sim.policy import PlannerPolicy, TreePolicy
from fabgen.scenarios.scenario import make_scenario
from fabgen.spec import load_robot_for

SEEDS = range(10)


def _policy(robot: str) -> PlannerPolicy:
    return PlannerPolicy(_build.build(robot, 10).dir)


def _reached_without_contact(policy: PlannerPolicy, scenario: str) -> tuple[int, list]:
    robot = load_robot_for(policy.spec)
    rows = []
    for seed in SEEDS:
        m = Simulator(policy.spec, make_scenario(scenario, robot, seed), robot=robot).run(policy).metrics
        rows.append((seed, m.success, round(m.final_distance, 3), m.contact_steps, m.failure))
    return sum(ok and contacts == 0 and failure is None for _, ok, _, contacts, failure in rows), rows


@pytest.mark.slow
@pytest.mark.parametrize("robot", ["panda", "ur5", "xarm7"])
def test_ring_reached_without_contact(robot):
    n, rows = _reached_without_contact(_policy(robot), "ring")
    assert n >= 8, rows


@pytest.mark.slow
@pytest.mark.parametrize("scenario", ["table", "shelf"])
def test_panda_table_and_shelf_reached_without_contact(scenario):
    n, rows = _reached_without_contact(_policy("panda"), scenario)
    assert n >= 8, rows
    assert all(contacts == 0 for *_, contacts, _ in rows), rows


@pytest.mark.slow
def test_panda_dodges_crossing_spheres_and_static_leaves_do_not():
    """``dynamic``: with the obstacles' velocity and acceleration at least 8 of 10 seeds reach the goal without
    contact (measured 9); the same planner given the positions at rest (the static-world planner) fails on
    more than half (measured 3 of 10)."""
    policy = _policy("panda")
    n, rows = _reached_without_contact(policy, "dynamic")
    assert n >= 8, rows
    robot = load_robot_for(policy.spec)
    static = sum(bool(m.success and m.contact_steps == 0) for m in
                 (Simulator(policy.spec, make_scenario("dynamic", robot, seed), robot=robot)
                  .run(policy, observe="static").metrics for seed in SEEDS))
    assert static <= 5 and static < n, static


@pytest.mark.slow
def test_panda_tracks_a_goal_at_0_1_m_s_within_1_cm():
    policy = _policy("panda")
    robot = load_robot_for(policy.spec)
    lags = [Simulator(policy.spec, make_scenario("tracking", robot, seed), robot=robot).run(policy).metrics.tracking_lag
            for seed in SEEDS]
    assert np.mean(lags) < 0.01, lags


def test_compiled_and_symbolic_planners_drive_the_same_episode():
    compiled = _policy("panda")
    robot = load_robot_for(compiled.spec)
    sim = Simulator(compiled.spec, replace(make_scenario("ring", robot, 2), duration=5.0), robot=robot)
    a = sim.run(compiled)
    b = sim.run(TreePolicy(build_tree(compiled.spec)))
    np.testing.assert_allclose(a.q, b.q, atol=1e-8)
    assert a.metrics.cost == pytest.approx(b.metrics.cost, rel=1e-8)
    assert a.metrics.planner_time_mean < b.metrics.planner_time_mean


def test_planner_failure_is_a_worst_case_episode():
    policy = _policy("panda")
    robot = load_robot_for(policy.spec)
    bad = replace(make_scenario("ring", robot, 0), goal=(np.nan, 0.0, 0.6))  # the C library rejects the input
    r = Simulator(policy.spec, bad, robot=robot).run(policy)
    assert r.metrics.failed and r.metrics.cost == FAILURE_COST and r.metrics.steps == 0
    assert r.metrics.failure == "planner status -2 at step 0" and r.status == -2

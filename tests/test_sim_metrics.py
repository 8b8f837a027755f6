"""Episode metrics on hand-made trajectories with known answers."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from fabgen.sim.metrics import (FAILURE_COST, W_CLEAR, W_DIST, W_PATH, clearance, clearance_cost, episode_metrics,
                                time_to_goal)

GOAL = np.zeros(3)
EE = np.array([[1.0, 0, 0], [0.5, 0, 0], [0.0, 0, 0], [0.0, 0, 0]])  # T = 3 steps, reaches the goal at step 2
OBST = np.array([[0.5, 0.5, 0.0, 0.2]])
RADII = np.array([0.1])


def test_paper_weights():
    assert (W_DIST, W_PATH, W_CLEAR) == (0.7, 0.1, 0.2)


def test_clearance_is_the_surface_distance_of_the_closest_pair():
    spheres = EE[:, None, :]
    d = np.sqrt(0.5) - 0.3
    np.testing.assert_allclose(clearance(spheres, RADII, OBST), [d, 0.2, d, d])
    two = np.concatenate([spheres, spheres + [0, 0, 1.0]], axis=1)  # a second, far sphere changes nothing
    np.testing.assert_allclose(clearance(two, np.array([0.1, 0.1]), OBST), [d, 0.2, d, d])
    assert np.all(np.isinf(clearance(spheres, RADII, np.zeros((0, 4)))))


def test_known_trajectory():
    clear = clearance(EE[:, None, :], RADII, OBST)
    m = episode_metrics(EE, GOAL, clear, dt=0.05, tolerance=0.05, planner_times=np.array([1e-5, 2e-5, 3e-5]))
    assert m.c_dist == pytest.approx((1 + 0.5 + 0 + 0) / 4)  # the paper's sum 1.5 over 4 samples, d_0 = 1
    assert m.c_path == pytest.approx(1.0)                     # straight path of length d_0
    c_clear = 1 - 0.2 / (np.sqrt(0.5) - 0.3)                 # closest approach relative to the start
    assert m.c_clear == pytest.approx(c_clear)
    assert m.cost == pytest.approx(0.7 * 0.375 + 0.1 * 1.0 + 0.2 * c_clear)
    assert m.success and not m.failed and m.failure is None
    assert m.time_to_goal == pytest.approx(0.1)  # within tolerance from step 2 on
    assert m.final_distance == 0.0 and m.min_clearance == pytest.approx(0.2) and m.steps == 3
    assert m.planner_time_mean == pytest.approx(2e-5) and m.planner_time_max == pytest.approx(3e-5)


def test_distance_cost_is_comparable_across_durations():
    long = np.concatenate([EE, np.zeros((96, 3))])  # the same motion, then 96 more steps at the goal
    short = episode_metrics(EE, GOAL, np.full(4, np.inf), dt=0.05)
    longer = episode_metrics(long, GOAL, np.full(100, np.inf), dt=0.05)
    assert longer.c_dist == pytest.approx(1.5 / 100) and short.c_dist == pytest.approx(1.5 / 4)
    never = episode_metrics(np.ones((601, 3)), GOAL, np.full(601, np.inf), dt=0.05)
    assert never.c_dist == pytest.approx(1.0) and never.c_path == 0.0 and not never.success


def test_clearance_cost_penalizes_closeness():
    far = np.array([0.5, 0.5, 0.5])
    graze = np.array([0.5, 0.01, 0.5])
    hit = np.array([0.5, -0.02, 0.5])
    assert clearance_cost(far) == 0.0
    assert clearance_cost(graze) == pytest.approx(0.98)
    assert clearance_cost(hit) == pytest.approx(1.04) and clearance_cost(hit) > 1
    assert clearance_cost(np.array([0.001, 0.0])) == pytest.approx(1.0)   # D_0 floored at 1 cm
    assert clearance_cost(np.full(3, np.inf)) == 0.0                       # no obstacles


def test_time_to_goal_needs_the_goal_to_be_kept():
    assert time_to_goal(np.array([1.0, 0.01, 0.2, 0.01, 0.0]), 0.5, 0.05) == pytest.approx(1.5)
    assert time_to_goal(np.array([1.0, 0.01, 0.2]), 0.5, 0.05) is None
    assert time_to_goal(np.array([0.0, 0.0]), 0.5, 0.05) == 0.0


def test_failure_has_the_worst_case_cost():
    clear = np.full(4, np.inf)
    m = episode_metrics(EE, GOAL, clear, dt=0.05, failure="planner status -3 at step 3")
    assert m.cost == FAILURE_COST and m.failed and not m.success and m.time_to_goal is None
    assert m.c_dist == pytest.approx(0.375)  # the partial trajectory's terms are still reported
    ok = episode_metrics(EE, GOAL, clear, dt=0.05)
    assert FAILURE_COST > 10 * ok.cost


def test_to_dict_is_json_ready():
    m = episode_metrics(EE, GOAL, np.full(4, np.inf), dt=0.05, axis_error=0.1, contact_steps=3,
                        max_penetration=0.002)
    d = m.to_dict()
    assert d["min_clearance"] is None and d["final_axis_error"] == 0.1
    assert d["contact_steps"] == 3 and d["max_penetration"] == 0.002
    assert json.loads(json.dumps(d, allow_nan=False)) == d
    assert not any(isinstance(v, float) and not math.isfinite(v) for v in d.values())


def test_contact_pairs_come_most_steps_first():
    touching = {("panda_hand", "table"): 3, ("panda_link5", "obstacle 3"): 12, ("panda_hand", "obstacle 0"): 3}
    m = episode_metrics(EE, GOAL, np.full(4, np.inf), dt=0.05, contact_steps=14, contact_pairs=touching)
    assert [(p.link, p.other, p.steps) for p in m.contact_pairs] == [
        ("panda_link5", "obstacle 3", 12), ("panda_hand", "obstacle 0", 3), ("panda_hand", "table", 3)]
    d = json.loads(json.dumps(m.to_dict()))
    assert d["contact_pairs"][0] == {"link": "panda_link5", "other": "obstacle 3", "steps": 12}
    assert episode_metrics(EE, GOAL, np.full(4, np.inf), dt=0.05).contact_pairs == ()


def test_clearance_follows_moving_obstacles_step_by_step():
    spheres = np.zeros((3, 1, 3))                       # one robot sphere at rest at the origin, radius 0.1
    moving = np.array([[[1.0, 0, 0, 0.2]], [[0.5, 0, 0, 0.2]], [[0.3, 0.4, 0, 0.2]]])   # (T, n, 4)
    np.testing.assert_allclose(clearance(spheres, RADII, moving), [0.7, 0.2, 0.2])
    # per-step rows equal to a static row give the static clearance
    static = clearance(EE[:, None, :], RADII, OBST)
    np.testing.assert_allclose(clearance(EE[:, None, :], RADII, np.repeat(OBST[None], 4, axis=0)), static)


def test_clearance_of_planes_and_boxes():
    spheres = np.array([[[0.0, 0.0, 0.3]], [[0.0, 0.0, 0.05]], [[2.0, 0.0, 1.0]]])
    table = np.array([[0.0, 0.0, 2.0, 0.0]])            # z >= 0, a normal of any length
    np.testing.assert_allclose(clearance(spheres, RADII, np.zeros((0, 4)), planes=table), [0.2, -0.05, 0.9])
    # a box of half extents (0.5, 0.5, 0.1) about (0, 0, 0.6) yawed by 45 degrees: its bottom face is nearest to
    # the first two spheres, its corner (sqrt(0.5), 0, 0.7) (box frame (0.5, -0.5, 0.1)) to the third
    box = np.array([[0.0, 0.0, 0.6, 0.5, 0.5, 0.1, np.pi / 4]])
    got = clearance(spheres, RADII, np.zeros((0, 4)), boxes=box)
    corner = np.hypot(2.0 - np.sqrt(0.5), 1.0 - 0.7)
    np.testing.assert_allclose(got, [0.1, 0.35, corner - 0.1], atol=1e-12)
    # every kind at once: the smallest gap wins
    both = clearance(spheres, RADII, np.array([[0.0, 0.0, 0.0, 0.01]]), planes=table, boxes=box)
    np.testing.assert_allclose(both, [0.1, -0.06, 0.9], atol=1e-12)


def test_plane_spheres_leave_chosen_spheres_out_of_a_planes_clearance():
    """A mobile base's spheres keep their height above the floor: the simulator leaves them out of it."""
    spheres = np.array([[[0.0, 0.0, 0.3], [1.0, 0.0, 0.2]], [[0.0, 0.0, 0.15], [2.0, 0.0, 0.2]]])
    radii = np.array([0.1, 0.19])
    floor = np.array([[0.0, 0.0, 1.0, 0.0]])
    np.testing.assert_allclose(clearance(spheres, radii, np.zeros((0, 4)), planes=floor), [0.01, 0.01])
    arm_only = clearance(spheres, radii, np.zeros((0, 4)), planes=floor, plane_spheres=np.array([[True, False]]))
    np.testing.assert_allclose(arm_only, [0.2, 0.05])
    # a sphere left out of the plane still counts against the other obstacles
    obstacle = np.array([[1.0, 0.35, 0.2, 0.1]])
    got = clearance(spheres, radii, obstacle, planes=floor, plane_spheres=np.array([[True, False]]))
    np.testing.assert_allclose(got, [0.35 - 0.29, 0.05])


def test_tracking_lag_is_the_mean_distance_over_the_last_half():
    from fabgen.sim.metrics import tracking_lag

    assert tracking_lag(np.array([9.0, 9.0, 1.0, 3.0, 2.0])) == pytest.approx(2.0)     # T = 4: steps 2, 3, 4
    assert tracking_lag(np.array([9.0, 9.0, 1.0, 3.0])) == pytest.approx(2.0)          # T = 3: steps 2, 3
    goal = np.array([[0.0, 0, 0], [0.1, 0, 0], [0.2, 0, 0], [0.3, 0, 0]])             # a goal moving along x
    ee = goal - [0.01, 0.0, 0.0]                                                       # 1 cm behind it
    m = episode_metrics(ee, goal, np.full(4, np.inf), dt=0.05)
    assert m.tracking_lag == pytest.approx(0.01) and m.final_distance == pytest.approx(0.01) and m.success
    assert episode_metrics(ee, goal[0], np.full(4, np.inf), dt=0.05).tracking_lag is None   # a goal at rest

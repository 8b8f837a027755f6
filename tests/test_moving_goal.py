"""A moving goal (fabgen.fabric.moving_goal): the reference acceleration carries the hand with a curved goal path
exactly, the posture term moves only the arm's self-motion, a goal at rest changes nothing, and the planner
follows the circle scenario's goal within the issue's lag targets and the joint velocity limits."""

from __future__ import annotations

from dataclasses import replace

import casadi as ca
import numpy as np
import pytest
from conftest import PANDA_Q0

from fabgen.fabric import build_tree
from fabgen.fabric.moving_goal import posture_velocity, reference_velocity
from fabgen.layout import WorldInputs
from fabgen.scenarios.arm import CIRCLE_RADIUS, CIRCLE_SPEED, CIRCLE_SPEED_SHARE, lap_speed
from fabgen.scenarios.scenario import make_scenario
from fabgen.spec import load_spec


@pytest.fixture(scope="module")
def attractor_only():
    """The Panda's planner with every leaf off: the base inertia and the two attractors."""
    spec = load_spec("panda")
    spec = replace(spec, leaves={k: False for k in spec.leaves})
    return build_tree(spec, max_obstacles=1)


def _hand(tree):
    """q -> (p, J, Jdot qdot) of the hand and of the tool tip (the tool axis times its lever)."""
    o = tree.spec.goal.orientation
    q, qd = ca.SX.sym("q", 7), ca.SX.sym("qd", 7)
    R, p = tree.robot.fk_function(["panda_hand"])(q)
    tip = R @ ca.DM(np.asarray(o.axis) * o.length)
    out = []
    for x in (p, tip):
        J = ca.jacobian(x, q)
        out += [x, J, ca.jtimes(J @ qd, q, qd)]
    return ca.Function("hand", [q, qd], out)


def test_the_hand_accelerates_with_the_goal_on_its_path(attractor_only):
    """On the path (``x = 0``) and moving with it (``qdot = qdot_ref``), the hand's acceleration ``J qddot + Jdot
    qdot`` is the goal's, and the tool axis's is zero: the base inertia no longer takes a share of the goal's
    acceleration (without the reference acceleration it does, and the attractor supplies it from a lag)."""
    tree = attractor_only
    hand = _hand(tree)
    F = tree.terms_function("qddot", "qdot_ref")
    rng = np.random.default_rng(41)
    for _ in range(20):
        q = PANDA_Q0 + rng.normal(scale=0.3, size=7)
        p, _, _, tip, _, _ = (np.array(v) for v in hand(q, np.zeros(7)))
        goal = np.r_[p.ravel(), tip.ravel() / tree.spec.goal.orientation.length]
        gdot = rng.normal(size=3)
        gdot *= CIRCLE_SPEED / np.linalg.norm(gdot)
        gddot = np.cross(rng.normal(size=3), gdot)
        gddot *= CIRCLE_SPEED ** 2 / CIRCLE_RADIUS / np.linalg.norm(gddot)
        world = WorldInputs(goal_velocity=gdot, goal_acceleration=gddot)
        qd = np.zeros(7)
        for _ in range(30):   # the fixed point qdot = qdot_ref(q) (the posture term makes it depend on nothing else)
            qd = np.array(F(*tree.args(q, qd, goal, world=world))[1]).ravel()
        qdd, ref = (np.array(v).ravel() for v in F(*tree.args(q, qd, goal, world=world)))
        np.testing.assert_allclose(ref, qd, atol=1e-12)
        _, J, Jdq, _, Jt, Jtdq = (np.array(v) for v in hand(q, qd))
        np.testing.assert_allclose(J @ qd, gdot, atol=1e-3 * CIRCLE_SPEED)
        np.testing.assert_allclose(J @ qdd + Jdq.ravel(), gddot, atol=5e-3 * np.linalg.norm(gddot))
        assert np.linalg.norm(Jt @ qdd + Jtdq.ravel()) < 5e-3 * np.linalg.norm(gddot)


def test_the_posture_term_moves_the_self_motion_only(panda_tree):
    """The reference velocity with the posture term moves the hand and the tool axis as the one without it (the
    posture's share is in the sub-goals' null space, up to the damping) and lowers the posture cost ``H``."""
    robot = panda_tree.robot
    q, v = ca.SX.sym("q", 7), ca.SX.sym("v", 3)
    R, p = robot.fk_function(["panda_hand"])(q)
    o = panda_tree.spec.goal.orientation
    tip = R @ ca.DM(np.asarray(o.axis) * o.length) / o.length
    J = [ca.jacobian(p, q), ca.jacobian(tip, q)]
    post = posture_velocity(q, robot.q_min, robot.q_max, robot.limited)
    with_post = reference_velocity(J, [v, ca.SX.zeros(3)], post, ca.SX(1.0))
    without = reference_velocity(J, [v, ca.SX.zeros(3)])
    f = ca.Function("f", [q, v], [with_post, without, ca.vertcat(*J), post])
    rng = np.random.default_rng(42)
    mid = 0.5 * (robot.q_min + robot.q_max)
    for _ in range(30):
        qq = PANDA_Q0 + rng.normal(scale=0.6, size=7)
        a, b, JJ, post_v = (np.array(x) for x in f(qq, rng.normal(size=3) * 0.2))
        np.testing.assert_allclose(JJ @ a, JJ @ b, atol=1e-3)
        null = (a - b).ravel()
        assert null @ post_v.ravel() > 0 or np.linalg.norm(null) < 1e-9
        grad_H = (qq - mid) / (0.5 * (robot.q_max - robot.q_min)) ** 2
        assert grad_H @ null <= 1e-12


def test_a_goal_at_rest_gets_no_reference_motion(panda_tree):
    """``gdot = gddot = 0``: no posture term, no reference acceleration (the static planner bit for bit)."""
    F = panda_tree.terms_function("qdot_ref", "qddot_ref")
    rng = np.random.default_rng(43)
    for _ in range(20):
        q, qd = PANDA_Q0 + rng.normal(scale=0.3, size=7), rng.normal(size=7)
        goal = np.r_[rng.uniform([0.3, -0.3, 0.3], [0.7, 0.3, 0.7]), rng.normal(size=3)]
        ref, acc = (np.array(v) for v in F(*panda_tree.args(q, qd, goal)))
        assert np.all(ref == 0) and np.all(acc == 0)


def test_circle_scenarios_can_be_followed(panda_tree):
    """The circle scenario's draws: a circle of the stated radius and speed about a centre in the ring goal box,
    the tool along its plane's normal, away from the base and down, and a lap within the share of the joint
    velocity limits; the same seed, the same circle."""
    robot, spec = panda_tree.robot, load_spec("panda")
    for seed in range(3):
        sc = make_scenario("circle", robot, seed, spec=spec)
        path = sc.goal_path
        c, k = np.array(path.center), np.array(path.axis)
        assert abs(path.angular_velocity) * CIRCLE_RADIUS == pytest.approx(CIRCLE_SPEED)
        assert np.linalg.norm(np.array(sc.goal) - c) == pytest.approx(CIRCLE_RADIUS)
        assert abs(abs(np.dot(sc.direction, k)) - 1) < 1e-12
        assert np.dot(sc.direction, np.r_[c[:2] / np.linalg.norm(c[:2]), -1.0]) >= 0
        assert lap_speed(robot, spec, sc) <= CIRCLE_SPEED_SHARE
        assert make_scenario("circle", robot, seed, spec=spec) == sc


def test_the_planner_follows_the_circle(planner):
    """Two held-out circle seeds: the compiled Panda planner's lag (mean goal distance over the second half) is at
    most 10 mm, the largest distance over the second half at most 25 mm, and every command within the URDF
    velocity limits (before the reference acceleration, the posture term and the limits: 3 of 10 seeds met the
    lag targets, commands up to 58 times the limits)."""
    from fabgen.sim import PlannerPolicy, run_episode

    policy = PlannerPolicy(planner)
    for seed in (104, 107):
        res = run_episode(policy, "circle", seed=seed)
        d = np.linalg.norm(res.ee - res.goal, axis=1)
        assert res.metrics.tracking_lag <= 0.010, seed
        assert d[len(d) // 2:].max() <= 0.025, seed
        assert np.max(np.abs(res.qdot[:-1] + 0.05 * res.qddot) / planner.velocity_limits) <= 1 + 1e-9

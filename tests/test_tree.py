"""Properties of the assembled tree: energy conservation, obstacle behaviour, rest at goal, convergence."""

import casadi as ca
import numpy as np
import yaml

from conftest import PANDA_Q0
from fabgen.fabric import build_tree
from fabgen.params import index, manual_vector
from fabgen.scenarios.arm import ring_scenario
from fabgen.spec import SPECS_DIR, parse_spec

P = manual_vector()


def _rows(obstacles):
    """Flat (x, y, z, r) obstacle values as (k, 4) rows at rest."""
    return np.reshape(obstacles, (-1, 4))


def _spec(**changes):
    d = yaml.safe_load((SPECS_DIR / "panda.yaml").read_text())
    d.update(changes)
    return parse_spec(d)


def test_energized_unforced_system_conserves_its_lagrangian(panda_tree):
    """qddot = -h - alpha_le qdot keeps the summed Lagrangian (its energy) constant: RK4, 1 s."""
    F = panda_tree.terms_function("h", "alpha_le", "L")
    goal = np.array([0.5, 0, 0.5, 1, 0, 0])
    # obstacles the arm moves towards, so obstacle and limit leaves are active
    obst = np.array([0.35, 0.0, 0.75, 0.1, 0.4, 0.2, 0.6, 0.1, 0.3, -0.2, 0.5, 0.1])
    rng = np.random.default_rng(5)

    def rhs(q, qd):
        h, a, _ = F(*panda_tree.args(q, qd, goal, _rows(obst), P))
        return qd, -np.array(h).ravel() - float(a) * qd

    for _ in range(3):
        q = PANDA_Q0 + rng.normal(scale=0.1, size=7)
        qd = rng.normal(scale=0.5, size=7)
        E0 = float(F(*panda_tree.args(q, qd, goal, _rows(obst), P))[2])
        dt = 1e-3
        for _ in range(1000):
            k1 = rhs(q, qd)
            k2 = rhs(q + dt / 2 * k1[0], qd + dt / 2 * k1[1])
            k3 = rhs(q + dt / 2 * k2[0], qd + dt / 2 * k2[1])
            k4 = rhs(q + dt * k3[0], qd + dt * k3[1])
            q = q + dt / 6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0])
            qd = qd + dt / 6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1])
        E1 = float(F(*panda_tree.args(q, qd, goal, _rows(obst), P))[2])
        assert abs(E1 - E0) / E0 < 1e-4


def test_obstacle_approaching_repels_receding_is_ignored_disabled_is_nothing(panda_tree):
    f = panda_tree.function
    R = panda_tree.terms_function("M", "f")
    goal = np.array([0.6, 0, 0.65, 1, 0, 0])
    q = PANDA_Q0.copy()
    fk = panda_tree.robot.fk_function(["panda_hand"])
    hand = np.array(fk(q)[1]).ravel()
    J = np.array(ca.Function("J", [s := ca.SX.sym("q", 7)], [ca.jacobian(fk(s)[1], s)])(q))
    direction = np.array([1.0, 0, 0])
    qd_towards = np.linalg.pinv(J) @ (0.3 * direction)      # hand moves along +x
    obst_ahead = np.concatenate([hand + np.array([0.25, 0, 0]), [0.05], np.zeros(8)])
    none = np.zeros(12)
    # approaching: the obstacle term accelerates the hand away from the obstacle (-x)
    d = np.array(f(*panda_tree.args(q, qd_towards, goal, _rows(obst_ahead), P))[0]).ravel() - np.array(f(*panda_tree.args(q, qd_towards, goal, _rows(none), P))[0]).ravel()
    assert (J @ d)[0] < -1e-3
    # receding: exactly no obstacle term in M, f
    M1, f1 = R(*panda_tree.args(q, -qd_towards, goal, _rows(obst_ahead), P))
    M0, f0 = R(*panda_tree.args(q, -qd_towards, goal, _rows(none), P))
    assert np.array_equal(np.array(M1), np.array(M0)) and np.array_equal(np.array(f1), np.array(f0))
    # a disabled slot (radius <= 0) anywhere, even at the hand, changes nothing
    disabled = np.concatenate([hand, [-1.0], hand, [0.0], np.zeros(4)])
    for qd in (qd_towards, -qd_towards):
        assert np.array_equal(np.array(f(*panda_tree.args(q, qd, goal, _rows(disabled), P))[0]), np.array(f(*panda_tree.args(q, qd, goal, _rows(none), P))[0]))


def test_disabled_slots_equal_a_spec_with_fewer_slots():
    t2, t3 = build_tree(_spec(max_obstacles=2)), build_tree(_spec(max_obstacles=3))
    rng = np.random.default_rng(1)
    goal = np.array([0.6, 0.1, 0.6, 1, 0, 0])
    for _ in range(20):
        q = t2.robot.random_configuration(rng)
        qd = rng.normal(size=7)
        obs2 = np.concatenate([rng.uniform(-0.8, 0.8, 3), [0.1], rng.uniform(-0.8, 0.8, 3), [0.05]])
        obs3 = np.concatenate([obs2, rng.uniform(-0.8, 0.8, 3), [0.0]])
        o2, o3 = t2.function(*t2.args(q, qd, goal, _rows(obs2), P)), t3.function(*t3.args(q, qd, goal, _rows(obs3), P))
        for a, b in zip(o2, o3):
            np.testing.assert_allclose(np.array(a), np.array(b), rtol=1e-13, atol=1e-13)


def test_at_rest_at_the_goal_stays_at_rest(panda_tree):
    fk = panda_tree.robot.fk_function(["panda_hand"])
    rng = np.random.default_rng(2)
    for _ in range(5):
        q = PANDA_Q0 + rng.normal(scale=0.2, size=7)
        R, p = (np.array(a) for a in fk(q))
        goal = np.concatenate([p.ravel(), R[:, 2]])
        out = panda_tree.function(*panda_tree.args(q, np.zeros(7), goal, _rows(np.array([1.5, 1.5, 1.5, 0.1] * 3)), P))
        assert np.abs(np.array(out[0])).max() < 1e-10
        assert float(out[1]) == 0


def test_penetration_is_finite_and_flagged(panda_tree):
    fk = panda_tree.robot.fk_function(["panda_hand"])
    hand = np.array(fk(PANDA_Q0)[1]).ravel()
    obst = np.concatenate([hand + 0.01, [0.1], np.zeros(8)])
    out = panda_tree.function(*panda_tree.args(PANDA_Q0, np.full(7, 0.2), np.array([0.6, 0, 0.6, 1, 0, 0]), _rows(obst), P))
    assert float(out[1]) == 1 and float(out[2]) < 0
    assert np.all(np.isfinite(np.array(out[0])))


def _integrate(tree, goal, obst, seconds, dt=0.01, p=P):
    f = tree.function
    err = tree.terms_function("goal_error")
    q, qd = PANDA_Q0.copy(), np.zeros(7)
    contact, min_dist, min_err = False, np.inf, np.inf
    for _ in range(int(seconds / dt)):
        qdd, c, md, *_ = f(*tree.args(q, qd, goal, _rows(obst), p))
        min_err = min(min_err, float(err(*tree.args(q, qd, goal, _rows(obst), p))))
        contact |= float(c) > 0
        min_dist = min(min_dist, float(md))
        qd = qd + dt * np.array(qdd).ravel()
        q = q + dt * qd
    return float(err(*tree.args(q, qd, goal, _rows(obst), p))), contact, min_dist, min_err


def test_panda_reaches_goal_without_obstacles():
    """Manual parameters, double integrator: within 1 cm in 10 s (pose goals and position-only goals)."""
    tree = build_tree(_spec(max_obstacles=1))
    for goal_pos in ([0.6, 0.0, 0.65], [0.5, 0.2, 0.6]):
        # with the tool-axis sub-goal, position and orientation settle jointly: within 1 cm in 10 s,
        # then a slow final approach
        err, contact, _, min_err = _integrate(tree, np.array(goal_pos + [1, 0, 0]), np.zeros(4), 10.0)
        assert min_err < 0.01 and err < 0.015 and not contact
    position_only = P.copy()
    position_only[index("w_goal_orientation")] = 0.0
    for goal_pos in ([0.7, -0.15, 0.68], [0.55, -0.2, 0.6], [0.5, -0.2, 0.4], [0.3, 0.4, 0.3]):
        err, contact, _, _ = _integrate(tree, np.array(goal_pos + [1, 0, 0]), np.zeros(4), 10.0, p=position_only)
        assert err < 0.01 and not contact


def test_panda_passes_into_the_ring_without_touching():
    tree = build_tree(_spec(max_obstacles=10))
    for seed in (0, 1):   # the ring scenario's geometry: 10 spheres of 0.08 m, 0.27 m around the goal
        ring = ring_scenario(tree.robot, seed)
        goal = ring.goal_vector(tree.layout.goal_size)
        err, contact, min_dist, _ = _integrate(tree, goal, np.array(ring.obstacles, dtype=float)[:, :4], 15.0)
        assert not contact and min_dist > 0
        assert err < 0.05   # inside the ring


def test_goal_function_gives_zero_attractor_error(panda_tree):
    goal_of = panda_tree.goal_function("goal")
    errors = panda_tree.terms_function("goal_error", "orientation_error")
    rng = np.random.default_rng(4)
    for _ in range(10):
        q = panda_tree.robot.random_configuration(rng)
        goal = np.array(goal_of(q)).ravel()
        assert goal.shape == (6,) and abs(np.linalg.norm(goal[3:]) - 1) < 1e-12
        e_pos, e_axis = (float(v) for v in errors(*panda_tree.args(q, np.zeros(7), goal, _rows(np.zeros(12)), P)))
        assert e_pos < 1e-12 and e_axis < 1e-12


def test_goal_direction_is_normalized(panda_tree):
    q = PANDA_Q0 + 0.1
    goal = np.array([0.6, 0.0, 0.6, 0.2, 0.1, 0.9])
    scaled = goal.copy()
    scaled[3:] *= 7.0
    a = panda_tree.function(*panda_tree.args(q, np.full(7, 0.1), goal, _rows(np.zeros(12)), P))[0]
    b = panda_tree.function(*panda_tree.args(q, np.full(7, 0.1), scaled, _rows(np.zeros(12)), P))[0]
    np.testing.assert_allclose(np.array(a), np.array(b), rtol=1e-12, atol=1e-12)

"""The conventions fabgen shares with the reference implementation, and each one it does not (the README's
conventions; ``benchmarks/compare_reference.py`` measures them against the reference itself).

* attractor: Lagrangian ``xdot^T G xdot`` (metric ``2 G``), the weight scales the forcing only;
* pullback: the curvature term is ``+ Jdot qdot`` (the reference computes it with the opposite sign);
* moving goal: the damping acts on ``qdot - J^+ gdot`` (the reference's ``qdot - M_f^-1 J^T gdot`` does not move
  the hand with the goal), with ``beta`` at the goal error ``|fk - g|`` (the reference's dynamic attractor reads
  it at ``|fk|``); fabgen adds the reference acceleration and the posture term (tests/test_moving_goal.py);
* moving obstacle: its part of ``alpha_le`` is that of the obstacle at rest where it is (the reference's dynamic
  leaf carries the obstacle's motion);
* output: capped at ``max_acceleration``, then within the velocity limits over a horizon
  (tests/test_velocity_limits.py) (the reference returns the fabric's acceleration uncapped).

``conventions: reference`` (the spec's) takes the reference's side of the last three: tested below without the
reference (numpy formulas), measured against it in ``benchmarks/results/compare_reference.md``.
"""

from dataclasses import replace

import casadi as ca
import numpy as np
import pinocchio as pin
import pytest

from conftest import PANDA_Q0, sphere_centres
from fabgen.fabric import build_tree
from fabgen.fabric.leaves.attractor import attractor_leaf
from fabgen.fabric.leaves.distance import sphere_distance_function
from fabgen.fabric.leaves.obstacles import ObstacleLeaves
from fabgen.layout import WorldInputs
from fabgen.params import index, manual_vector
from fabgen.spec import load_spec


def _G(x):
    """The attractor's metric scale, written independently: ((2 - 0.3) exp(-(0.75 |x|)^2) + 0.3)."""
    return (2.0 - 0.3) * np.exp(-(0.75 * np.linalg.norm(x)) ** 2) + 0.3


def _psi(x):
    r = np.linalg.norm(x)
    return 5.0 * (r + np.log1p(np.exp(-20.0 * r)) / 10.0)


def _grad(fun, x, e=1e-6):
    return np.array([(fun(x + e * d) - fun(x - e * d)) / (2 * e) for d in np.eye(len(x))])


def _leaf_function():
    x, v, w = ca.SX.sym("x", 3), ca.SX.sym("xdot", 3), ca.SX.sym("w")
    leaf = attractor_leaf(x, v, w)
    return ca.Function("leaf", [x, v, w], [leaf.M, leaf.f, leaf.f_le, leaf.L])


def test_attractor_metric_is_twice_G_and_the_weight_scales_only_the_forcing():
    leaf = _leaf_function()
    rng = np.random.default_rng(8)
    for _ in range(30):
        x = rng.normal(size=3) * rng.uniform(0.01, 1.5)
        v = rng.normal(size=3)
        w = rng.uniform(0.1, 20.0)
        M, f, f_le, L = (np.array(a) for a in leaf(x, v, w))
        G = _G(x)
        np.testing.assert_allclose(M, 2 * G * np.eye(3), rtol=1e-14, atol=0)
        np.testing.assert_allclose(f.ravel(), 2 * w * G * _grad(_psi, x), rtol=1e-7, atol=1e-9)
        # closed form of grad psi: k tanh(a r) x / r
        r = np.linalg.norm(x)
        np.testing.assert_allclose(f.ravel(), 2 * w * G * 5 * np.tanh(10 * r) * x / r, rtol=1e-12)
        # the Lagrangian and its Euler-Lagrange forcing (d/dx dL/dxdot) xdot - dL/dx, by central differences
        Lag = lambda xx, vv: _G(xx) * vv @ vv
        assert L.item() == pytest.approx(Lag(x, v), rel=1e-13)
        dLdv = lambda xx: _grad(lambda vv: Lag(xx, vv), v, e=1e-4)
        d2 = np.array([(dLdv(x + 1e-4 * d) - dLdv(x - 1e-4 * d)) / 2e-4 for d in np.eye(3)]).T
        np.testing.assert_allclose(f_le.ravel(), d2 @ v - _grad(lambda xx: Lag(xx, v), x), rtol=1e-5, atol=1e-7)
        # the weight does not touch the metric, the Lagrangian or f_le; w = 0 leaves no forcing at all
        M0, f0, f_le0, L0 = (np.array(a) for a in leaf(x, v, 0.0))
        assert np.array_equal(M0, M) and np.array_equal(f_le0, f_le) and L0.item() == L.item()
        assert not f0.any()


def test_attractor_is_finite_at_the_goal():
    """x = 0: the metric is 2 G(0) = 4 I and forcing and f_le are exactly zero (no 0/0 of |x|)."""
    M, f, f_le, L = (np.array(a) for a in _leaf_function()(np.zeros(3), np.array([0.3, -0.2, 0.1]), 5.0))
    np.testing.assert_allclose(M, 4 * np.eye(3), rtol=1e-15)
    assert not f.any() and not f_le.any()
    assert L.item() == pytest.approx(2 * 0.14, rel=1e-14)


def test_pullback_curvature_term_is_plus_jdot_qdot(panda_tree):
    """The pulled attractors equal ``J^T (M xddot + f)`` with ``xddot = d^2/dt^2 phi(q(t))`` (finite differences).

    Pulling ``M xddot + f = 0`` along ``x = phi(q)`` substitutes ``xddot = J qddot + Jdot qdot``, so
    ``M_q qddot + f_q = J^T (M xddot + f)`` for every ``qddot``: the curvature term enters with ``+``.
    The sign the reference implementation uses (``- Jdot qdot``) is shown to disagree by far more than
    the tolerance.
    """
    tree = panda_tree
    model, data = tree.robot.model, tree.robot.model.createData()
    o = tree.spec.goal.orientation
    frame = model.getFrameId(tree.spec.goal.link)
    terms = tree.terms_function("M", "f", "M_f", "f_f")
    rng = np.random.default_rng(21)
    goal = np.array([0.55, 0.1, 0.6, 0.3, 0.2, 0.9])
    d = goal[3:] / np.linalg.norm(goal[3:])

    def task(q):
        """Position error and tool-axis-tip error: the two attractor maps, from Pinocchio's FK."""
        pin.framesForwardKinematics(model, data, tree.robot.pinocchio_q(q))
        T = data.oMf[frame]
        return T.translation - goal[:3], T.rotation @ (np.asarray(o.axis) * o.length) - d * o.length

    for weights in ((1.0, 5.0), (3.0, 0.0)):
        p = manual_vector()
        p[index("w_goal_position")], p[index("w_goal_orientation")] = weights
        for _ in range(5):
            q = PANDA_Q0 + rng.normal(scale=0.3, size=7)
            qd, qdd = rng.normal(size=7), rng.normal(size=7)
            M, f, M_f, f_f = (np.array(a) for a in terms(*tree.args(q, qd, goal, None, p)))
            # the forced tree minus the root tree: the two pulled attractors
            pulled = (M_f - M) @ qdd + (f_f - f).ravel()
            e, h = 1e-6, 1e-4
            path = lambda t: q + t * qd + 0.5 * t**2 * qdd
            ref, wrong = np.zeros(7), np.zeros(7)
            for k, w in enumerate(weights):
                phi = lambda qq: task(qq)[k]
                x = phi(q)
                J = np.array([(phi(q + e * ei) - phi(q - e * ei)) / (2 * e) for ei in np.eye(7)]).T
                xddot = (phi(path(h)) - 2 * x + phi(path(-h))) / h**2
                Jdq = (phi(q + h * qd) - 2 * x + phi(q - h * qd)) / h**2
                G = _G(x)
                Mx, fx = 2 * G * np.eye(3), 2 * w * G * _grad(_psi, x)
                ref += J.T @ (Mx @ xddot + fx)
                wrong += J.T @ (Mx @ (xddot - 2 * Jdq) + fx)   # J qddot - Jdot qdot
            np.testing.assert_allclose(pulled, ref, rtol=1e-5, atol=1e-5)
            assert np.abs(wrong - pulled).max() > 1e3 * 1e-5


def test_moving_goal_reference_velocity_moves_the_hand_with_the_goal_unlike_the_reference(panda_tree):
    """fabgen's ``qdot_ref`` moves the hand at the goal velocity (``J qdot_ref = gdot`` within 1 %); the
    reference's target velocity ``M_f^-1 J^T gdot`` (its ``_target_velocity`` through ``Minv`` of the forced
    geometry) moves it at a fraction of it, off by more than 30 %."""
    tree = panda_tree
    fk = tree.robot.fk_function([tree.spec.goal.link])
    s = ca.SX.sym("q", 7)
    J_of = ca.Function("J", [s], [ca.jacobian(fk(s)[1], s)])
    terms = tree.terms_function("qdot_ref", "M_f")
    rng = np.random.default_rng(22)
    for _ in range(10):
        q = PANDA_Q0 + rng.normal(scale=0.2, size=7)
        R, p = (np.array(v) for v in fk(q))
        goal = np.r_[p.ravel() + rng.normal(scale=0.02, size=3), R[:, 2]]     # near the goal, as when tracking
        gdot = rng.normal(size=3) * 0.1
        ref, M_f = (np.array(v) for v in terms(*tree.args(q, np.zeros(7), goal, world=WorldInputs(goal_velocity=gdot))))
        J = np.array(J_of(q))
        np.testing.assert_allclose(J @ ref.ravel(), gdot, atol=1e-2 * np.linalg.norm(gdot))
        reference = np.linalg.solve(M_f, J.T @ gdot)
        assert np.linalg.norm(J @ reference - gdot) > 0.3 * np.linalg.norm(gdot)


def _at_rest_energy_terms(x, gp, p):
    """A default obstacle leaf's part ``[m (g . pdot)^2, (g . pdot)(f - f_le)]`` of ``alpha_le`` at rest, written
    independently: approaching (``g . pdot < 0``), ``L = k_fin x^-b_fin xdot^2`` gives ``m = 2 k_fin x^-b_fin`` and
    ``f_le = -k_fin b_fin x^(-b_fin - 1) xdot^2``; ``f = m h`` with ``h = -k_geo x^-b_geo xdot^2``."""
    k_fin, b_fin = p[index("k_fin_col")], p[index("beta_fin_col")]
    k_geo, b_geo = p[index("k_geo_col")], p[index("beta_geo_col")]
    m = 2 * k_fin * x ** -b_fin
    f = m * -k_geo * x ** -b_geo * gp ** 2
    f_le = -k_fin * b_fin * x ** (-b_fin - 1) * gp ** 2
    return np.array([m * gp ** 2, gp * (f - f_le)])


def test_moving_obstacle_alpha_le_terms_are_those_of_the_obstacle_at_rest():
    """A moving obstacle's leaf enters ``alpha_le`` (its ``E`` output) with the terms of the same obstacle at rest
    where it is: equal, bit for bit, whatever its velocity and acceleration, and equal to the at-rest formula
    (numpy); its pull into the sphere's space (``f3``) does carry the motion. The reference's dynamic leaf
    carries the motion in its energy too (``benchmarks/results/compare_reference.md``, dynamic stage)."""
    leaf = sphere_distance_function(ObstacleLeaves())
    rng = np.random.default_rng(31)
    p_vec = manual_vector()
    for _ in range(20):
        r, r_o = rng.uniform(0.05, 0.12), rng.uniform(0.05, 0.15)
        u = rng.normal(size=3)
        u /= np.linalg.norm(u)
        o = rng.normal(size=3)
        p = o + u * (r + r_o) * rng.uniform(1.05, 1.6)
        pdot = -u * rng.uniform(0.1, 1.0) + rng.normal(scale=0.2, size=3)
        pdot -= max(0.0, pdot @ u + 0.05) * u            # approaching: g . pdot < 0
        odot, oddot = rng.normal(scale=0.5, size=3), rng.normal(scale=2.0, size=3)
        rest = leaf(p, pdot, np.r_[o, r_o, np.zeros(6)], r, p_vec)
        moving = leaf(p, pdot, np.r_[o, r_o, odot, oddot], r, p_vec)
        E_rest, E_moving = np.array(rest[6]).ravel(), np.array(moving[6]).ravel()
        assert np.array_equal(E_moving, E_rest)
        x = np.linalg.norm(p - o) / (r + r_o) - 1
        gp = u @ pdot / (r + r_o)
        np.testing.assert_allclose(E_rest, _at_rest_energy_terms(x, gp, p_vec), rtol=1e-12)
        assert np.abs(np.array(moving[1]) - np.array(rest[1])).max() > 1e-6 * np.abs(np.array(rest[1])).max()


def test_the_output_cap_scales_a_state_above_it_and_leaves_others_exact(panda_tree):
    """Near contact, approaching fast, the fabric's acceleration (``qddot_fabric``, what the reference returns)
    exceeds the spec's cap; the capped acceleration (``qddot_capped``, which the velocity limits then bound) is it
    scaled by ``cap / max_i |a_i|`` (direction kept, largest entry the cap). Away from contact it is the fabric's
    acceleration exactly."""
    tree = panda_tree
    cap = tree.spec.max_acceleration
    terms = tree.terms_function("qddot_capped", "qddot_fabric")
    goal = np.array([0.5, 0.0, 0.6, 0.0, 0.0, -1.0])
    spheres = tree.spec.obstacle_spheres()
    centres = sphere_centres(tree)(PANDA_Q0)
    qd = np.random.default_rng(32).normal(scale=0.5, size=7)
    above = 0
    for c, s in zip(centres, spheres):
        # an obstacle 0.5 % of the radii's sum from contact, on the side the sphere moves towards
        qs = ca.SX.sym("q", 7)
        R, pos = tree.robot.frame_pose(qs, s.link)
        centre = pos + R @ ca.DM(s.offset)
        v = np.array(ca.Function("v", [qs], [ca.jacobian(centre, qs) @ ca.DM(qd)])(PANDA_Q0)).ravel()
        if np.linalg.norm(v) < 0.05:
            continue
        r_o = 0.1
        o = c + v / np.linalg.norm(v) * (r_o + s.radius) * 1.005
        q_out, a = (np.array(t).ravel() for t in terms(*tree.args(PANDA_Q0, qd, goal, np.array([[*o, r_o]]))))
        if np.abs(a).max() <= cap:
            continue
        above += 1
        np.testing.assert_allclose(q_out, a * cap / np.abs(a).max(), rtol=1e-14, atol=1e-14 * cap)
        assert np.abs(q_out).max() == cap
    assert above >= 3
    q_out, a = (np.array(t).ravel() for t in terms(*tree.args(PANDA_Q0, qd, goal, None)))
    assert np.abs(a).max() < cap and np.array_equal(q_out, a)


def _s_beta(r, p):
    return 0.5 * (np.tanh(-p[index("alpha_b")] * (r - p[index("r_shift")])) + 1)


def test_damping_reads_the_goal_error_where_the_reference_s_dynamic_attractor_reads_the_hand_position(panda_tree):
    """fabgen's ``beta = s_beta(|fk - g|) B_max + B_min + max(0, alpha_le - alpha_ex)`` (numpy, with Pinocchio's
    hand position); the reference's dynamic attractor substitutes its forward map ``fk`` (not ``fk - g``) into
    ``s_beta``, so at the goal it damps by ``(s_beta(0) - s_beta(|fk|)) B_max`` less (about 1.5 with the manual
    values and the hand 1 m from the base's origin, as near the start pose); asserted above 10 % of beta."""
    import pinocchio as pin

    tree = panda_tree
    model, data = tree.robot.model, tree.robot.model.createData()
    frame = model.getFrameId(tree.spec.goal.link)
    terms = tree.terms_function("beta", "alpha_ex", "alpha_le")
    p = manual_vector()
    rng = np.random.default_rng(33)
    for _ in range(10):
        q = PANDA_Q0 + rng.normal(scale=0.2, size=7)
        pin.framesForwardKinematics(model, data, tree.robot.pinocchio_q(q))
        hand = data.oMf[frame].translation.copy()
        goal = np.r_[hand + rng.normal(scale=0.02, size=3), 0.0, 0.0, -1.0]
        beta, a_ex, a_le = (float(t) for t in terms(*tree.args(q, rng.normal(size=7), goal, None)))
        rest = p[index("B_min")] + max(0.0, a_le - a_ex)
        assert beta == pytest.approx(_s_beta(np.linalg.norm(hand - goal[:3]), p) * p[index("B_max")] + rest,
                                     rel=1e-12)
        reference = _s_beta(np.linalg.norm(hand), p) * p[index("B_max")] + rest
        assert beta - reference > 0.1 * beta


# ---------------------------------------------------------------------------------------------------------
# conventions: reference
# ---------------------------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def reference_tree():
    """The Panda tree of ``panda_tree`` (3 obstacle slots) with ``conventions: reference``."""
    return build_tree(replace(load_spec("panda"), conventions="reference", max_acceleration=None), max_obstacles=3)


def test_the_conventions_field_refuses_other_values_and_its_default_leaves_the_hash():
    import yaml

    from fabgen.spec import SPECS_DIR, SpecError, parse_spec

    d = yaml.safe_load((SPECS_DIR / "panda.yaml").read_text())
    assert "conventions" not in d and "max_acceleration" not in d
    plain = parse_spec(d)
    assert plain.conventions == "fabgen" and "conventions" not in plain.to_dict()
    assert parse_spec({**d, "conventions": "fabgen"}).hash() == plain.hash()
    with pytest.raises(SpecError, match=r"^conventions: expected one of fabgen, reference, got 'nonsense'"):
        parse_spec({**d, "conventions": "nonsense"})
    with pytest.raises(SpecError, match=r"^max_acceleration: conventions: reference has no output cap"):
        parse_spec({**d, "conventions": "reference", "max_acceleration": 100})
    reference = parse_spec({**d, "conventions": "reference"})
    assert reference.max_acceleration is None and reference.hash() != plain.hash()
    assert parse_spec(reference.to_dict()) == reference   # the dict reads back (no cap written)


def test_reference_conventions_take_a_moving_leaf_s_energy_in_the_obstacle_s_frame():
    """With ``conventions: reference`` a moving obstacle's leaf enters ``alpha_le`` as itself: its terms at the
    relative rate ``xdot = g . (pdot - odot)`` (numpy, the at-rest formula there), where fabgen's take the robot's
    own ``g . pdot``; the two differ by that motion term. Its pull carries the curvature term in full:
    ``f3 = g (f + m c) - M3 oddot`` with ``c = (|v|^2 - (u . v)^2) / ((r + r_o) |d|)``, ``v = pdot - odot``."""
    fabgen, reference = (sphere_distance_function(ObstacleLeaves(None, c)) for c in ("fabgen", "reference"))
    rng = np.random.default_rng(34)
    p_vec = manual_vector()
    k_geo, b_geo = p_vec[index("k_geo_col")], p_vec[index("beta_geo_col")]
    checked = 0
    while checked < 20:
        r, r_o = rng.uniform(0.05, 0.12), rng.uniform(0.05, 0.15)
        u = rng.normal(size=3)
        u /= np.linalg.norm(u)
        o = rng.normal(size=3)
        dist = (r + r_o) * rng.uniform(1.05, 1.6)
        p = o + u * dist
        pdot, odot, oddot = rng.normal(scale=0.5, size=3), rng.normal(scale=0.5, size=3), rng.normal(size=3)
        g = u / (r + r_o)
        xdot, gp = g @ (pdot - odot), g @ pdot
        if not (xdot < -0.05 and gp < -0.05):
            continue   # both approaching: the formula's branch
        slot = np.r_[o, r_o, odot, oddot]
        E_fab = np.array(fabgen(p, pdot, slot, r, p_vec)[6]).ravel()
        out = reference(p, pdot, slot, r, p_vec)
        E_ref = np.array(out[6]).ravel()
        x = dist / (r + r_o) - 1
        np.testing.assert_allclose(E_ref, _at_rest_energy_terms(x, xdot, p_vec), rtol=1e-12)
        np.testing.assert_allclose(E_fab, _at_rest_energy_terms(x, gp, p_vec), rtol=1e-12)
        assert np.abs(E_ref - E_fab).max() > 1e-3 * np.abs(E_fab).max()
        v = pdot - odot
        m = 2 * p_vec[index("k_fin_col")] * x ** -p_vec[index("beta_fin_col")]
        c = (v @ v - (u @ v) ** 2) / ((r + r_o) * dist)
        f3 = g * (m * -k_geo * x ** -b_geo * xdot ** 2 + m * c) - m * np.outer(g, g) @ oddot
        np.testing.assert_allclose(np.array(out[1]).ravel(), f3, rtol=1e-10)
        checked += 1


def _fast_approaches(tree):
    """``(qdot, goal, obstacle row)`` at ``PANDA_Q0``: for each obstacle sphere moving at least 5 cm/s under one
    seeded ``qdot``, an obstacle of radius 0.1 just ahead of it (0.5 % of the radii's sum beyond contact): states
    whose fabric acceleration is far above fabgen's default cap."""
    qd = np.random.default_rng(32).normal(scale=0.5, size=7)
    goal = np.array([0.5, 0.0, 0.6, 0.0, 0.0, -1.0])
    for c, s in zip(sphere_centres(tree)(PANDA_Q0), tree.spec.obstacle_spheres()):
        qs = ca.SX.sym("q", 7)
        R, pos = tree.robot.frame_pose(qs, s.link)
        v = np.array(ca.Function("v", [qs], [ca.jacobian(pos + R @ ca.DM(s.offset), qs) @ ca.DM(qd)])(PANDA_Q0))
        v = v.ravel()
        if np.linalg.norm(v) >= 0.05:
            yield qd, goal, np.array([[*(c + v / np.linalg.norm(v) * (0.1 + s.radius) * 1.005), 0.1]])


def test_reference_conventions_do_not_cap_the_output(reference_tree):
    """On a state where the fabric's acceleration is above fabgen's default cap (1e4) the reference-conventions
    planner returns it exactly; its output bound says none."""
    tree = reference_tree
    assert tree.output_bound["max_acceleration"] is None and tree.output_bound["conventions"] == "reference"
    terms = tree.terms_function("qddot", "qddot_fabric")
    above = 0
    for qd, goal, obst in _fast_approaches(tree):
        q_out, a = (np.array(t).ravel() for t in terms(*tree.args(PANDA_Q0, qd, goal, obst)))
        above += np.abs(a).max() > 1e4
        assert np.array_equal(q_out, a)
    assert above >= 3


def test_reference_conventions_damp_as_the_reference_s_dynamic_attractor(reference_tree):
    """``beta = s_beta(|fk|) B_max + B_min + max(0, alpha_le - alpha_ex)`` and ``qddot = -h_f - (alpha_ex + beta)
    (qdot - M_f^-1 J_ee^T gdot)`` (numpy, with Pinocchio's hand position and Jacobian), for a moving goal."""
    tree = reference_tree
    model, data = tree.robot.model, tree.robot.model.createData()
    frame = model.getFrameId(tree.spec.goal.link)
    terms = tree.terms_function("beta", "alpha_ex", "alpha_le", "M_f", "h_f", "qddot")
    p = manual_vector()
    rng = np.random.default_rng(35)
    for _ in range(10):
        q, qd = PANDA_Q0 + rng.normal(scale=0.2, size=7), rng.normal(size=7)
        pq = tree.robot.pinocchio_q(q)
        pin.computeJointJacobians(model, data, pq)
        pin.framesForwardKinematics(model, data, pq)
        hand = data.oMf[frame].translation.copy()
        J = pin.getFrameJacobian(model, data, frame, pin.LOCAL_WORLD_ALIGNED)[:3, :7]
        goal = np.r_[hand + rng.normal(scale=0.05, size=3), 0.0, 0.0, -1.0]
        gdot = rng.normal(scale=0.2, size=3)
        world = WorldInputs(goal_velocity=gdot, goal_acceleration=rng.normal(scale=0.3, size=3))
        beta, a_ex, a_le, M_f, h_f, qddot = (np.array(t) for t in terms(*tree.args(q, qd, goal, world=world)))
        beta, a_ex, a_le = beta.item(), a_ex.item(), a_le.item()
        expected = _s_beta(np.linalg.norm(hand), p) * p[index("B_max")] + p[index("B_min")] + max(0.0, a_le - a_ex)
        assert beta == pytest.approx(expected, rel=1e-12)
        qdot_ref = np.linalg.solve(M_f, J.T @ gdot)
        np.testing.assert_allclose(qddot.ravel(), -h_f.ravel() - (a_ex + beta) * (qd - qdot_ref),
                                   rtol=1e-9, atol=1e-9 * np.abs(qddot).max())


def test_a_reference_conventions_planner_builds_loads_runs_and_documents_no_cap():
    """The C library of a ``conventions: reference`` spec loads; its manifest's bound is null, its header says
    there is none, and its output on a state above fabgen's default cap is the fabric's acceleration."""
    import _build
    from fabgen.runtime import Planner

    res = _build.build(_build.spec_file("panda", "panda_reference", conventions="reference"), 1)
    planner = Planner(res.dir)
    assert planner.manifest["output_bound"]["max_acceleration"] is None
    header = (res.dir / planner.manifest["files"]["header"]).read_text()
    assert "Output bound: none." in header and "qddot = a, uncapped." in header
    assert "M_f^-1 J_ee^T goal_velocity" in header and "min(1, max_acceleration" not in header
    tree = _build.tree(_build.spec_file("panda", "panda_reference", conventions="reference"), 1)
    fabric = tree.terms_function("qddot_fabric")
    above = 0
    for qd, goal, obst in _fast_approaches(tree):
        a = np.array(fabric(*tree.args(PANDA_Q0, qd, goal, obst))).ravel()
        status, out = planner.try_compute(PANDA_Q0, qd, goal, obst)
        if status == 0 and np.abs(a).max() > 1e4:   # no other sphere in contact with the obstacle
            above += 1
            np.testing.assert_allclose(out, a, rtol=1e-9)
    assert above >= 1

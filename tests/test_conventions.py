"""The conventions fabgen shares with the reference implementation, and the one it does not.

* attractor: Lagrangian ``xdot^T G xdot`` (metric ``2 G``), the weight scales the forcing only;
* pullback: the curvature term is ``+ Jdot qdot`` (the reference computes it with the opposite sign);
* moving goal: the damping acts on ``qdot - J^+ gdot`` (the reference's ``qdot - M_f^-1 J^T gdot`` does not move
  the hand with the goal).
"""

import casadi as ca
import numpy as np
import pinocchio as pin
import pytest

from conftest import PANDA_Q0
from fabgen.fabric.leaves.attractor import attractor_leaf
from fabgen.params import index, manual_vector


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
    from fabgen.layout import WorldInputs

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

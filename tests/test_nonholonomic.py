"""Differential-drive kinematics (J_nh, its curvature term) against the base's motion, and the solve in u against
numpy's least squares."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from fabgen.bases.diff_drive import j_nh, jdot_nh_u
from fabgen.fabric.nonholonomic import solve_in_u
from fabgen.spec import load_robot_for, load_spec

N = 10   # a base and a 7-joint arm
OFFSETS = (0.0, 0.2, 0.55)


def _unicycle(C0, theta0, v, omega, offset, t):
    """The reference point and heading at time t of a unicycle with axle middle C0 and heading theta0 at t = 0,
    driven at constant (v, omega): the axle moves on its circle (a line for omega = 0), the point is ``offset``
    ahead of it."""
    theta = theta0 + omega * t
    if abs(omega) > 1e-12:
        C = C0 + v / omega * np.array([np.sin(theta) - np.sin(theta0), np.cos(theta0) - np.cos(theta)])
    else:
        C = C0 + v * t * np.array([np.cos(theta0), np.sin(theta0)])
    return np.r_[C + offset * np.array([np.cos(theta), np.sin(theta)]), theta]


def _state(rng, offset):
    """A random q (reference point first) and u, and the axle middle of q."""
    q = np.r_[rng.uniform(-3, 3, 2), rng.uniform(-4, 4), rng.uniform(-2, 2, N - 3)]
    u = np.r_[rng.uniform(-1.5, 1.5), rng.uniform(-2, 2), rng.uniform(-1, 1, N - 3)]
    C = q[:2] - offset * np.array([np.cos(q[2]), np.sin(q[2])])
    return q, u, C


@pytest.mark.parametrize("offset", OFFSETS)
def test_j_nh_is_the_velocity_of_the_rolling_base(offset):
    """Central differences of the unicycle's exact motion (no J_nh in it) give J_nh u, the arm moving at qdot_arm."""
    rng = np.random.default_rng(1)
    eps = 1e-5
    for _ in range(50):
        q, u, C = _state(rng, offset)
        qdot = j_nh(q, offset) @ u
        base = (_unicycle(C, q[2], u[0], u[1], offset, eps) - _unicycle(C, q[2], u[0], u[1], offset, -eps)) / (2 * eps)
        np.testing.assert_allclose(qdot[:3], base, atol=1e-9)
        np.testing.assert_array_equal(qdot[3:], u[2:])


@pytest.mark.parametrize("offset", OFFSETS)
def test_curvature_term(offset):
    """Jdot_nh u: the second central difference of the exact motion at constant u, the derivative of J_nh(q(t)) u
    along qdot = J_nh u by central differences, and CasADi's derivative of J_nh u."""
    rng = np.random.default_rng(2)
    q_s, u_s = ca.SX.sym("q", N), ca.SX.sym("u", N - 1)
    Ju = j_nh(q_s, offset) @ u_s
    ad = ca.Function("ad", [q_s, u_s], [ca.jacobian(Ju, q_s) @ Ju, jdot_nh_u(q_s, u_s, offset)])
    for _ in range(50):
        q, u, C = _state(rng, offset)
        acc = jdot_nh_u(q, u, offset)
        e = 1e-4
        motion = [_unicycle(C, q[2], u[0], u[1], offset, t) for t in (-e, 0.0, e)]
        np.testing.assert_allclose(acc[:3], (motion[0] - 2 * motion[1] + motion[2]) / e ** 2, atol=1e-6)
        e = 1e-6
        qdot = j_nh(q, offset) @ u
        fd = (j_nh(q + e * qdot, offset) @ u - j_nh(q - e * qdot, offset) @ u) / (2 * e)
        np.testing.assert_allclose(acc, fd, atol=1e-8)
        exact, symbolic = (np.array(x).ravel() for x in ad(q, u))
        np.testing.assert_allclose(acc, exact, atol=1e-14)
        np.testing.assert_allclose(symbolic, acc, atol=1e-14)
        assert not acc[2:].any()


def test_numpy_and_casadi_agree_and_columns_are_orthogonal():
    rng = np.random.default_rng(3)
    q_s = ca.SX.sym("q", N)
    for offset in OFFSETS:
        f = ca.Function("J", [q_s], [j_nh(q_s, offset)])
        for _ in range(10):
            q, u, _ = _state(rng, offset)
            J = j_nh(q, offset)
            assert J.shape == (N, N - 1)
            np.testing.assert_allclose(np.array(f(q)), J, atol=1e-15)
            np.testing.assert_allclose(J.T @ J, np.diag(np.r_[1.0, 1.0 + offset ** 2, np.ones(N - 3)]), atol=1e-15)


def test_base_at_rest_leaves_the_arm_alone():
    """With u_base = 0 the arm's rows of J_nh are the identity, nothing moves the base, the curvature term is zero;
    a metric that does not couple base and arm gives the arm the fixed-base solution -M_arm^-1 f_arm."""
    rng = np.random.default_rng(4)
    for offset in OFFSETS:
        q, u, _ = _state(rng, offset)
        J = j_nh(q, offset)
        np.testing.assert_array_equal(J[3:, 2:], np.eye(N - 3))
        assert not J[3:, :2].any() and not J[:3, 2:].any()
        u[:2] = 0.0
        np.testing.assert_array_equal(j_nh(q, offset) @ u, np.r_[0.0, 0.0, 0.0, u[2:]])
        np.testing.assert_array_equal(jdot_nh_u(q, u, offset), np.zeros(N))
        M = np.zeros((N, N))
        M[:3, :3], M[3:, 3:] = _spd(rng, 3), _spd(rng, N - 3)
        f = rng.normal(size=N)
        udot = _solve(M, f, J, jdot_nh_u(q, u, offset))
        np.testing.assert_allclose(udot[2:], -np.linalg.solve(M[3:, 3:], f[3:]), atol=1e-12)


def _spd(rng, n, low=0.05):
    A = rng.normal(size=(n, n))
    Q, _ = np.linalg.qr(A)
    return Q @ np.diag(rng.uniform(low, 20.0, n)) @ Q.T


def _solve(M, f, J, jdot_u, floor=1e-3):
    return np.array(ca.evalf(solve_in_u(ca.SX(M), ca.SX(f), ca.SX(J), ca.SX(jdot_u), floor))).ravel()


def test_solve_in_u_is_the_least_squares_solution():
    """udot minimizes |J udot + Jdot u + M^-1 f| in M's norm: numpy's lstsq of L^T (J udot + Jdot u) = -L^-1 f
    (M = L L^T) gives the same, the normal equations hold, a reachable qddot comes back exactly, and damping
    passes through."""
    rng = np.random.default_rng(5)
    for offset in OFFSETS:
        for _ in range(20):
            q, u, _ = _state(rng, offset)
            M, f = _spd(rng, N), rng.normal(scale=5.0, size=N)
            J, jdu = j_nh(q, offset), jdot_nh_u(q, u, offset)
            udot = _solve(M, f, J, jdu)
            L = np.linalg.cholesky(M)
            ref, *_ = np.linalg.lstsq(L.T @ J, -(L.T @ jdu + np.linalg.solve(L, f)), rcond=None)
            np.testing.assert_allclose(udot, ref, rtol=1e-9, atol=1e-9)
            A, b = J.T @ M @ J, J.T @ (f + M @ jdu)   # the pulled system, written out
            np.testing.assert_allclose(A @ udot, -b, atol=1e-9 * np.abs(b).max())
            # the residual qddot - (J udot + Jdot u) with qddot = -M^-1 f is M-orthogonal to J's range
            residual = -np.linalg.solve(M, f) - (J @ udot + jdu)
            np.testing.assert_allclose(J.T @ M @ residual, 0.0, atol=1e-9 * np.abs(f).max())
            # a qddot the base can follow is reproduced
            a = rng.normal(size=N - 1)
            np.testing.assert_allclose(_solve(M, -M @ (J @ a + jdu), J, jdu), a, atol=1e-9)
            # the speed-controlled damping (a_ex + beta) M qdot comes out as -(a_ex + beta) u
            c = rng.uniform(0.0, 10.0)
            np.testing.assert_allclose(_solve(M, f + c * M @ (J @ u), J, jdu), udot - c * u, atol=1e-9)


def test_on_the_boxer_panda_the_axle_never_moves_sideways():
    """The robot model's axle frame (boxer_base_link, from fabgen's FK) moves along its own x axis at speed v, its
    yaw at omega, for qdot = J_nh u with the spec's offset."""
    spec = load_spec("boxer_panda")
    robot = load_robot_for(spec)
    offset = spec.base.reference_offset
    q = ca.SX.sym("q", robot.dof)
    R, p = robot.frame_pose(q, "boxer_base_link")
    f = ca.Function("axle", [q], [R, ca.jacobian(p, q)])
    rng = np.random.default_rng(6)
    for _ in range(20):
        qv = robot.random_configuration(rng) * np.r_[3.0, 3.0, 1.0, np.ones(robot.dof - 3)]
        u = rng.uniform(-1, 1, robot.dof - 1)
        Rv, Jp = (np.array(x) for x in f(qv))
        velocity = Jp @ j_nh(qv, offset) @ u
        np.testing.assert_allclose(velocity, u[0] * Rv[:, 0], atol=1e-14)
        assert (j_nh(qv, offset) @ u)[2] == u[1]


def test_errors():
    with pytest.raises(ValueError, match="q has 2 entries; a mobile base's configuration starts with x, y, yaw"):
        j_nh(np.zeros(2), 0.2)
    with pytest.raises(ValueError, match="u has 10 entries for a configuration of 10; u = .* has n - 1"):
        jdot_nh_u(np.zeros(10), np.zeros(10), 0.2)

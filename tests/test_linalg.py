import casadi as ca
import mpmath
import numpy as np

from fabgen.fabric.linalg import cholesky_solve
from fabgen.params import M_BASE_FLOOR


def _solver(floor: float) -> ca.Function:
    M, b = ca.SX.sym("M", 7, 7), ca.SX.sym("b", 7)
    return ca.Function("solve", [M, b], [cholesky_solve(M, b, floor)])


def test_cholesky_solve_matches_numpy_on_ill_conditioned_spd():
    f = _solver(M_BASE_FLOOR)
    rng = np.random.default_rng(0)
    for cond in (1e1, 1e4, 1e8):
        Q, _ = np.linalg.qr(rng.normal(size=(7, 7)))
        A = Q @ np.diag(np.geomspace(1, cond, 7)) @ Q.T
        rhs = rng.normal(size=7)
        x = np.array(f(A, rhs)).ravel()
        np.testing.assert_allclose(A @ x, rhs, rtol=0, atol=1e-12 * cond)
        np.testing.assert_allclose(x, np.linalg.solve(A, rhs), rtol=1e-14 * cond * 10, atol=1e-14 * cond)


def test_pivot_floor_never_acts_on_a_matrix_above_it():
    """For M >= floor I every exact pivot is >= floor: the floored solve equals the unfloored one bit for bit."""
    floored, plain = _solver(M_BASE_FLOOR), _solver(0.0)
    rng = np.random.default_rng(1)
    for _ in range(20):
        G = rng.normal(size=(3, 7)) * rng.uniform(0, 30)
        A = M_BASE_FLOOR * np.eye(7) + G.T @ G                    # rank-3 leaf metrics on the base inertia
        rhs = rng.normal(size=7)
        assert np.array_equal(np.array(floored(A, rhs)), np.array(plain(A, rhs)))


def test_solve_of_a_barrier_dominated_metric_is_accurate():
    """The tree's hard case, with the floor's magnitudes: m_b I, plus rank-1 leaf metrics m j j^T with
    m <= 2e10 and |j|^2 <= 100 and forcings m j a in their range, plus an attractor (metric 0.6 .. 4 on a 3-D
    subspace, forcing up to 20 w with w <= 100). The relative error against a 40-digit solve stays below
    cond(M) * 1e-16 with cond(M) <= lambda_max / m_b (the accuracy of a backward-stable solve), and
    |x| <= |b| / m_b holds."""
    f = _solver(M_BASE_FLOOR)
    rng = np.random.default_rng(2)
    with mpmath.workdps(40):
        for _ in range(60):
            A, rhs = M_BASE_FLOOR * np.eye(7), np.zeros(7)
            for _ in range(rng.integers(1, 4)):
                j = rng.normal(size=7)
                j *= rng.uniform(0.1, 10) / np.linalg.norm(j)
                m = 2e10 * 10 ** rng.uniform(-6, 0)
                A += m * np.outer(j, j)
                rhs += m * j * rng.normal(0, 1e3)
            P = np.linalg.qr(rng.normal(size=(7, 3)))[0]
            A += P @ np.diag(rng.uniform(0.6, 4, 3)) @ P.T
            rhs += P @ rng.uniform(-2000, 2000, 3)
            x = np.array(f(A, rhs)).ravel()
            exact = np.array([float(e) for e in mpmath.lu_solve(mpmath.matrix(A.tolist()),
                                                                  mpmath.matrix(rhs.tolist()))])
            cond = np.linalg.eigvalsh(A)[-1] / M_BASE_FLOOR
            assert np.max(np.abs(x - exact)) <= cond * 1e-16 * np.max(np.abs(exact))
            assert np.linalg.norm(x) <= np.linalg.norm(rhs) / M_BASE_FLOOR * (1 + 1e-9)

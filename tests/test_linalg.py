import casadi as ca
import numpy as np

from fabgen.fabric.linalg import cholesky_solve


def test_cholesky_solve_matches_numpy_on_ill_conditioned_spd():
    M, b = ca.SX.sym("M", 7, 7), ca.SX.sym("b", 7)
    f = ca.Function("solve", [M, b], [cholesky_solve(M, b)])
    rng = np.random.default_rng(0)
    for cond in (1e1, 1e4, 1e8):
        Q, _ = np.linalg.qr(rng.normal(size=(7, 7)))
        A = Q @ np.diag(np.geomspace(1, cond, 7)) @ Q.T
        rhs = rng.normal(size=7)
        x = np.array(f(A, rhs)).ravel()
        np.testing.assert_allclose(A @ x, rhs, rtol=0, atol=1e-12 * cond)
        np.testing.assert_allclose(x, np.linalg.solve(A, rhs), rtol=1e-14 * cond * 10, atol=1e-14 * cond)

"""Leaves against independent computations: finite-difference Euler-Lagrange and the numerical chain rule."""


import numpy as np
import pinocchio as pin
import pytest
import yaml

from fabgen.fabric import build_tree
from fabgen.fabric.leaves.limits import JointLimitLeaves
from fabgen.fabric.leaves.obstacles import ObstacleLeaves
from fabgen.fabric.leaves.self_collision import SelfCollisionLeaves
from fabgen.params import index, manual_vector
from fabgen.spec import SPECS_DIR, parse_spec

from conftest import sphere_centres

FAMILIES = [(JointLimitLeaves, "limit"), (ObstacleLeaves, "col"), (SelfCollisionLeaves, "self")]


def _fd_euler_lagrange(L, x, v, e=1e-4):
    """M = d2L/dv2 and f = (d2L/dx dv) v - dL/dx by central differences."""
    M = (L(x, v + e) - 2 * L(x, v) + L(x, v - e)) / e**2
    dLdv = lambda xx: (L(xx, v + e) - L(xx, v - e)) / (2 * e)
    f = (dLdv(x + e) - dLdv(x - e)) / (2 * e) * v - (L(x + e, v) - L(x - e, v)) / (2 * e)
    return M, f


@pytest.mark.parametrize("cls,suffix", FAMILIES)
def test_leaf_metric_and_forcing_match_finite_differences(cls, suffix):
    leaf = cls()
    rng = np.random.default_rng(3)
    for _ in range(50):
        p = manual_vector()
        p[index(f"k_fin_{suffix}")] = rng.uniform(0.01, 1)
        p[index(f"k_geo_{suffix}")] = rng.uniform(0.01, 1)
        p[index(f"beta_fin_{suffix}")] = rng.integers(1, 6)
        p[index(f"beta_geo_{suffix}")] = rng.integers(1, 6)
        x = rng.uniform(0.1, 2.0)
        v = rng.choice([-1, 1]) * rng.uniform(0.05, 2.0)   # away from the switch at v = 0
        M, f, f_le, Lv = (float(a) for a in leaf.scalar_function(x, v, p))
        # the paper's formulas, written independently
        kf, bf = p[index(f"k_fin_{suffix}")], p[index(f"beta_fin_{suffix}")]
        kg, bg = p[index(f"k_geo_{suffix}")], p[index(f"beta_geo_{suffix}")]
        L = lambda xx, vv: kf / xx**bf * (1.0 if vv < 0 else 0.0) * vv**2
        M_fd, fle_fd = _fd_euler_lagrange(L, x, v)
        h = -kg / x**bg * v**2
        assert Lv == pytest.approx(L(x, v), rel=1e-12, abs=1e-14)
        assert M == pytest.approx(M_fd, rel=1e-5, abs=1e-9)
        assert f_le == pytest.approx(fle_fd, rel=1e-5, abs=1e-8)
        assert f == pytest.approx(M_fd * h, rel=1e-5, abs=1e-9)
        if v > 0:
            assert M == 0 and f == 0 and f_le == 0   # receding leaves contribute nothing


def _obstacle_only_tree(n_slots=2):
    d = yaml.safe_load((SPECS_DIR / "panda.yaml").read_text())
    d["leaves"] = {"joint_limits": False, "obstacles": True, "self_collision": False}
    d["max_obstacles"] = n_slots
    return build_tree(parse_spec(d))


def test_pulled_obstacle_leaves_equal_numerical_chain_rule():
    tree = _obstacle_only_tree()
    spec, robot = tree.spec, tree.robot
    terms = tree.terms_function("M", "f", "f_le")
    leaf = ObstacleLeaves()
    centres = sphere_centres(tree)

    rng = np.random.default_rng(11)
    p = manual_vector()
    goal = np.array([0.5, 0, 0.5, 1, 0, 0])
    e = 1e-6
    for _ in range(10):
        q = robot.random_configuration(rng)
        qd = rng.normal(size=robot.dof)
        while True:   # two obstacles near, not touching, the spheres: every leaf x in (0.1, ...)
            obst = []
            for c in centres(q)[:2]:
                u = rng.normal(size=3)
                obst += list(c + u / np.linalg.norm(u) * 0.15 * rng.uniform(1.2, 2.0)) + [0.05]
            obst = np.array(obst)
            xs = [np.linalg.norm(c - obst[4 * j:4 * j + 3]) / (0.05 + s.radius) - 1
                  for c, s in zip(centres(q), spec.obstacle_spheres()) for j in range(2)]
            if min(xs) > 0.1:
                break
        M_ref = p[index("m_base")] * np.eye(robot.dof)
        f_ref = np.zeros(robot.dof)
        fle_ref = np.zeros(robot.dof)
        for k, s in enumerate(spec.obstacle_spheres()):
            for j in range(2):
                o, r_o = obst[4 * j:4 * j + 3], obst[4 * j + 3]
                phi = lambda qq: np.linalg.norm(centres(qq)[k] - o) / (r_o + s.radius) - 1
                J = np.array([(phi(q + e * ei) - phi(q - e * ei)) / (2 * e) for ei in np.eye(robot.dof)])
                # Jdot qdot = d/dt (J qdot) = qdot^T Hess(phi) qdot, by second differences along qdot
                eps = 1e-4
                Jdq = (phi(q + eps * qd) - 2 * phi(q) + phi(q - eps * qd)) / eps**2
                m, f, fle, _ = (float(a) for a in leaf.scalar_function(phi(q), J @ qd, p))
                M_ref += m * np.outer(J, J)
                f_ref += J * (f + m * Jdq)
                fle_ref += J * (fle + m * Jdq)
        M, f, fle = (np.array(a) for a in terms(*tree.args(q, qd, goal, obst.reshape(-1, 4), p)))
        np.testing.assert_allclose(M, M_ref, rtol=1e-6, atol=1e-8)
        np.testing.assert_allclose(f.ravel(), f_ref, rtol=1e-4, atol=1e-6)
        np.testing.assert_allclose(fle.ravel(), fle_ref, rtol=1e-4, atol=1e-6)


def test_pulled_self_collision_leaves_equal_numerical_chain_rule():
    d = yaml.safe_load((SPECS_DIR / "panda.yaml").read_text())
    d["leaves"] = {"joint_limits": False, "obstacles": False, "self_collision": True}
    tree = build_tree(parse_spec(d))
    spec, robot = tree.spec, tree.robot
    terms = tree.terms_function("M", "f", "f_le")
    leaf = SelfCollisionLeaves()
    data = robot.model.createData()

    def centre(q, k):
        s = spec.collision_spheres[k]
        pin.framesForwardKinematics(robot.model, data, robot.pinocchio_q(q))
        M = data.oMf[robot.model.getFrameId(s.link)]
        return M.translation + M.rotation @ np.array(s.offset)

    rng = np.random.default_rng(12)
    p = manual_vector()
    goal = np.array([0.5, 0, 0.5, 1, 0, 0])
    e, eps = 1e-6, 1e-4
    checked = active = 0
    while checked < 10:
        q = robot.random_configuration(rng)
        qd = rng.normal(size=robot.dof)
        M_ref = p[index("m_base")] * np.eye(robot.dof)
        f_ref = np.zeros(robot.dof)
        fle_ref = np.zeros(robot.dof)
        xs = []
        for i, j in spec.sphere_pairs():
            r = spec.collision_spheres[i].radius + spec.collision_spheres[j].radius
            phi = lambda qq: np.linalg.norm(centre(qq, i) - centre(qq, j)) / r - 1
            xs.append(phi(q))
            J = np.array([(phi(q + e * ei) - phi(q - e * ei)) / (2 * e) for ei in np.eye(robot.dof)])
            Jdq = (phi(q + eps * qd) - 2 * phi(q) + phi(q - eps * qd)) / eps**2
            m, f, fle, _ = (float(a) for a in leaf.scalar_function(phi(q), J @ qd, p))
            M_ref += m * np.outer(J, J)
            f_ref += J * (f + m * Jdq)
            fle_ref += J * (fle + m * Jdq)
        if min(xs) < 0.1:   # keep clear of the penetration floor
            continue
        M, f, fle = (np.array(a) for a in terms(*tree.args(q, qd, goal, None, p)))
        np.testing.assert_allclose(M, M_ref, rtol=1e-6, atol=1e-8)
        np.testing.assert_allclose(f.ravel(), f_ref, rtol=1e-4, atol=1e-6)
        np.testing.assert_allclose(fle.ravel(), fle_ref, rtol=1e-4, atol=1e-6)
        checked += 1
        active += bool(np.abs(M_ref - p[index("m_base")] * np.eye(robot.dof)).max() > 0)
    assert active >= 3   # approaching pairs were part of the comparison

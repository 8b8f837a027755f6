"""Leaves of the dynamic world against independent computations.

Moving sphere obstacles, planes and boxes: the pulled q-space terms against the numerical chain rule on a
time-dependent map (finite differences along the trajectory ``(q + qdot t, t)``), with the distances from
:mod:`fabgen.geometry` (numpy) and those checked against MuJoCo's own distance of the same geoms. The dynamic
attractor: a goal at rest reproduces the static planner exactly, and a moving goal is followed without lag.
"""

from __future__ import annotations

import casadi as ca
import mujoco
import numpy as np
import pytest
import yaml

from fabgen.fabric import build_tree
from fabgen.fabric.leaves.distance import kind_leaf_function, sphere_distance_function
from fabgen.fabric.leaves.obstacles import ObstacleLeaves
from fabgen.world import by_port
from fabgen.world.box import box_frame, box_signed_distance
from fabgen.world.kind import yaw_matrix
from fabgen.world.sphere import MOVING_SPEED_SCALE
from fabgen.layout import WorldInputs
from fabgen.params import index, manual_vector
from fabgen.spec import SPECS_DIR, parse_spec

SPHERE, PLANE, BOX = (by_port(p) for p in ("obstacles", "planes", "boxes"))
sphere_distance, plane_distance, box_distance = SPHERE.distance, PLANE.distance, BOX.distance


def plane_distance_function(fam, gate=False):
    return kind_leaf_function(fam, PLANE, gate)


def box_distance_function(fam, gate=False):
    return kind_leaf_function(fam, BOX, gate)

from conftest import PANDA_Q0, sphere_centres


def _world_tree():
    d = yaml.safe_load((SPECS_DIR / "panda.yaml").read_text())
    d["leaves"] = {"joint_limits": False, "obstacles": True, "self_collision": False}
    d.update(max_obstacles=2, max_planes=1, max_boxes=1)
    return build_tree(parse_spec(d))


@pytest.fixture(scope="module")
def world_tree():
    return _world_tree()


def test_moving_sphere_leaf_at_rest_is_the_static_leaf():
    """Zero obstacle velocity and acceleration: every output of the moving leaf equals the static leaf's."""
    fam = ObstacleLeaves()
    moving, static = sphere_distance_function(fam, moving=True), sphere_distance_function(fam, moving=False)
    rng = np.random.default_rng(1)
    p_vec = manual_vector()
    for _ in range(200):
        p, pdot, o = rng.normal(size=3), rng.normal(size=3), rng.normal(size=3) * 0.3
        r, r_o = rng.uniform(0.03, 0.15, 2)
        a = [np.array(v) for v in moving(p, pdot, np.r_[o, r_o, np.zeros(6)], r, p_vec)]
        b = [np.array(v) for v in static(p, pdot, np.r_[o, r_o], r, p_vec)]
        for va, vb in zip(a, b):
            np.testing.assert_allclose(va, vb, rtol=1e-12, atol=1e-12 * max(1.0, np.abs(vb).max()))


def _world_rows(kind: str, rng, centres: list[np.ndarray], radii: list[float]):
    """Rows of one kind near, not touching, the collision spheres (every leaf x > 0.1), and ``phi(k, c, t)``,
    the leaf distance of sphere ``k`` with centre ``c`` at time ``t`` (numpy geometry)."""
    if kind == "spheres":
        rows = []
        for c in centres[:2]:
            u = rng.normal(size=3)
            rows.append(np.r_[c + u / np.linalg.norm(u) * 0.3 * rng.uniform(1.1, 1.6), 0.05,
                              rng.normal(size=3) * 0.4, rng.normal(size=3)])
        rows = np.array(rows)

        def phi(k, c, t, j):
            o = rows[j, :3] + rows[j, 4:7] * t + 0.5 * rows[j, 7:10] * t ** 2
            return (sphere_distance(c, np.r_[o, rows[j, 3]]) + rows[j, 3]) / (rows[j, 3] + radii[k]) - 1
        return WorldInputs(obstacles=rows), phi, 2
    if kind == "planes":
        n = rng.normal(size=3)
        offset = min(np.dot(n, c) - np.linalg.norm(n) * r * rng.uniform(1.2, 2.0) for c, r in zip(centres, radii))
        row = np.r_[n, offset]
        return WorldInputs(planes=row[None]), lambda k, c, t, j: plane_distance(c, row) / radii[k] - 1, 1
    c0 = centres[rng.integers(len(centres))]
    u = rng.normal(size=3)
    h = rng.uniform(0.02, 0.08, 3)
    row = np.r_[c0 + u / np.linalg.norm(u) * rng.uniform(0.3, 0.4), h, rng.uniform(-np.pi, np.pi)]
    return WorldInputs(boxes=row[None]), lambda k, c, t, j: box_distance(c, row) / radii[k] - 1, 1


@pytest.mark.parametrize("kind", ["spheres", "planes", "boxes"])
def test_pulled_world_leaves_equal_numerical_chain_rule(world_tree, kind):
    """``M_q = m_b I + sum m J J^T``, ``f_q = sum J (f + m xddot_0)`` with ``J = dphi/dq``, ``xdot = d/dt phi`` and
    ``xddot_0 = d^2/dt^2 phi(q + qdot t, t)`` (the curvature, the obstacle's motion included) by finite
    differences of the numpy distance; for moving spheres this is the relative map and dynamic pull, less the
    documented share ``(1 - s)`` of the relative curvature (``fabgen.fabric.leaves.distance``)."""
    tree = world_tree
    spec, robot = tree.spec, tree.robot
    terms = tree.terms_function("M", "f", "f_le")
    leaf = ObstacleLeaves()
    centres = sphere_centres(tree)
    radii = [s.radius for s in spec.obstacle_spheres()]
    rng = np.random.default_rng({"spheres": 31, "planes": 32, "boxes": 33}[kind])
    p = manual_vector()
    goal = np.array([0.5, 0, 0.5, 1, 0, 0])
    e, eps = 1e-6, 1e-4
    checked = active = 0
    while checked < 8:
        q = robot.random_configuration(rng)
        qd = rng.normal(size=robot.dof)
        world, phi, n_slots = _world_rows(kind, rng, centres(q), radii)
        xs = [phi(k, c, 0.0, j) for k, c in enumerate(centres(q)) for j in range(n_slots)]
        if min(xs) < 0.1:
            continue
        M_ref = p[index("m_base")] * np.eye(robot.dof)
        f_ref, fle_ref = np.zeros(robot.dof), np.zeros(robot.dof)
        for k in range(len(radii)):
            for j in range(n_slots):
                def along(t, dq=np.zeros(robot.dof)):
                    return phi(k, centres(q + qd * t + dq)[k], t, j)
                J = np.array([(along(0, e * ei) - along(0, -e * ei)) / (2 * e) for ei in np.eye(robot.dof)])
                xdot = (along(eps) - along(-eps)) / (2 * eps)
                xddot0 = (along(eps) - 2 * along(0) + along(-eps)) / eps ** 2
                if kind == "spheres":
                    # the documented departure: the relative map's curvature enters with the static share s
                    row = world.obstacles[j]
                    share = MOVING_SPEED_SCALE ** 2 / (MOVING_SPEED_SCALE ** 2 + row[4:7] @ row[4:7])   # s
                    c = centres(q)[k]
                    pdot = (centres(q + eps * qd)[k] - centres(q - eps * qd)[k]) / (2 * eps)
                    d, v = c - row[:3], pdot - row[4:7]
                    u = d / np.linalg.norm(d)
                    curvature = (v @ v - (u @ v) ** 2) / ((row[3] + radii[k]) * np.linalg.norm(d))
                    xddot0 -= (1 - share) * curvature
                m, f, fle, _ = (float(a) for a in leaf.scalar_function(along(0), xdot, p))
                M_ref += m * np.outer(J, J)
                f_ref += J * (f + m * xddot0)
                fle_ref += J * (fle + m * xddot0)
        M, f, fle = (np.array(a) for a in terms(*tree.args(q, qd, goal, params=p, world=world)))
        np.testing.assert_allclose(M, M_ref, rtol=1e-6, atol=1e-8)
        np.testing.assert_allclose(f.ravel(), f_ref, rtol=1e-4, atol=1e-5)
        np.testing.assert_allclose(fle.ravel(), fle_ref, rtol=1e-4, atol=1e-5)
        checked += 1
        active += bool(np.abs(M_ref - p[index("m_base")] * np.eye(robot.dof)).max() > 0)
    assert active >= 3


def _mujoco_distance(other: dict, p: np.ndarray, r: float) -> float:
    """MuJoCo's signed distance between a sphere geom (radius r at p) and another geom."""
    spec = mujoco.MjSpec()
    spec.worldbody.add_geom(type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[r, 0, 0], pos=p)
    spec.worldbody.add_geom(**other)
    m = spec.compile()
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    return mujoco.mj_geomDistance(m, d, 0, 1, 10.0, None)


def test_box_distance_gradient_against_finite_differences_and_mujoco():
    """The symbolic box distance equals the numpy one inside and outside; its gradient is the finite difference
    of the distance (away from the inner medial planes); outside, distance minus radius is MuJoCo's
    sphere-box distance."""
    p_sym, box_sym = ca.SX.sym("p", 3), ca.SX.sym("box", 7)
    s, grad_b, _, _ = box_signed_distance(p_sym, box_sym)
    fn = ca.Function("box", [p_sym, box_sym], [s, box_frame(box_sym) @ grad_b])
    rng = np.random.default_rng(5)
    n_out = n_in = 0
    for i in range(300):
        row = np.r_[rng.normal(size=3) * 0.3, rng.uniform(0.02, 0.3, 3), rng.uniform(-np.pi, np.pi)]
        p = row[:3] + (rng.normal(size=3) * 0.3 if i % 3 else yaw_matrix(row[6]) @ (row[3:6] * rng.uniform(-1, 1, 3)))
        d_sym, g_sym = (np.array(v).ravel() for v in fn(p, row))
        assert d_sym[0] == pytest.approx(box_distance(p, row), abs=1e-12)
        e = 1e-7
        g_fd = np.array([(box_distance(p + e * ei, row) - box_distance(p - e * ei, row)) / (2 * e) for ei in np.eye(3)])
        b = yaw_matrix(row[6]).T @ (p - row[:3])
        depth = np.sort(row[3:6] - np.abs(b))
        inside = box_distance(p, row) < 0
        if inside and depth[1] - depth[0] < 1e-5:
            continue    # on an inner medial plane the distance has no derivative
        np.testing.assert_allclose(g_sym, g_fd, atol=1e-6)
        if not inside:
            n_out += 1
            r = rng.uniform(0.02, 0.1)
            if box_distance(p, row) > r + 1e-3:
                quat = np.zeros(4)
                mujoco.mju_axisAngle2Quat(quat, np.array([0.0, 0.0, 1.0]), row[6])
                mj = _mujoco_distance(dict(type=mujoco.mjtGeom.mjGEOM_BOX, size=row[3:6], pos=row[:3], quat=quat), p, r)
                assert mj == pytest.approx(box_distance(p, row) - r, abs=1e-6)
        else:
            n_in += 1
    assert n_out > 100 and n_in > 50


def test_plane_distance_against_the_leaf_and_mujoco():
    """The plane leaf's distance output is ``(n . p - d) / (|n| r) - 1``; a MuJoCo plane geom through the same
    half-space gives the same sphere distance; a zero normal disables the slot."""
    fam = ObstacleLeaves()
    leaf = plane_distance_function(fam)
    rng = np.random.default_rng(6)
    params = manual_vector()
    for _ in range(50):
        n = rng.normal(size=3)
        row = np.r_[n, rng.normal()]
        p, r = rng.normal(size=3), rng.uniform(0.03, 0.15)
        x = float(leaf(p, rng.normal(size=3), row, r, params)[5])
        assert x == pytest.approx(plane_distance(p, row) / r - 1, rel=1e-12, abs=1e-12)
        # MuJoCo's plane: the z axis of its frame is the normal, through the point n_hat * d_hat
        n_hat = n / np.linalg.norm(n)
        quat = np.zeros(4)
        mujoco.mju_quatZ2Vec(quat, n_hat)
        mj = _mujoco_distance(dict(type=mujoco.mjtGeom.mjGEOM_PLANE, size=[0, 0, 1],
                                   pos=n_hat * row[3] / np.linalg.norm(n), quat=quat), p, r)
        if mj < 5.0:   # within the query's distmax
            assert mj == pytest.approx(plane_distance(p, row) - r, abs=1e-9)
    off = [np.array(v) for v in leaf(p, rng.normal(size=3), np.zeros(4), r, params)]
    assert all(np.all(v == 0) for v in off[:5]) and off[5].item() == 1e6


def test_box_leaf_disabled_slot_and_penetration():
    """A half extent <= 0 disables a box slot exactly; inside a box the leaf is finite, flagged, and pushes
    out through the nearest face."""
    leaf = box_distance_function(ObstacleLeaves())
    params = manual_vector()
    p, pdot = np.array([0.1, 0.02, 0.0]), np.array([-0.3, 0.1, 0.2])
    off = [np.array(v) for v in leaf(p, pdot, np.r_[0.1, 0, 0, 0.1, 0.0, 0.1, 0.3], 0.05, params)]
    assert all(np.all(v == 0) for v in off[:5]) and off[5].item() == 1e6
    box = np.r_[0.0, 0.0, 0.0, 0.2, 0.2, 0.2, 0.0]
    M3, f3, _, _, contact, x, _ = (np.array(v) for v in leaf(np.array([0.15, 0.0, 0.0]), np.array([-0.1, 0, 0]), box,
                                                           0.05, params))
    assert contact.item() == 1 and x.item() < 0
    assert np.all(np.isfinite(M3)) and np.all(np.isfinite(f3))
    # M3 pddot + f3 = 0 pushes along +x, out through the nearest face (x = +0.2)
    assert -f3.ravel()[0] > 0 and abs(f3.ravel()[1]) < 1e-12


def test_box_leaf_keeps_its_direction_just_outside_the_surface():
    """Within nanometres outside a face the leaf is the face's barrier at full strength (the gradient stays a
    unit vector; a floored norm shrank it and reversed the push at 1e-12 m)."""
    leaf = box_distance_function(ObstacleLeaves())
    params = manual_vector()
    box = np.r_[0.0, 0.0, 0.0, 0.1, 0.2, 0.3, 0.0]
    f3x = []
    for eps in (1e-3, 1e-8, 1e-10, 1e-12, 0.0, -1e-12):
        M3, f3, *_ = (np.array(v) for v in leaf(np.array([0.1 + eps, 0, 0]), np.array([-0.1, 0, 0]), box, 0.05, params))
        f3x.append(f3.ravel()[0])
    assert all(v < 0 for v in f3x), f3x                       # M3 pddot = -f3 pushes along +x, out of the box
    np.testing.assert_allclose(f3x[1:], f3x[1], rtol=1e-6)     # the floor's value, whatever the side


def test_world_inputs_are_checked_again_when_packed(panda_tree):
    """A field replaced after construction is validated by ``packed``: (k, 4) obstacle rows are obstacles at rest,
    as the runtime reads them, never 10-value slots of the same numbers."""
    w = WorldInputs()
    w.obstacles = np.array([[0.5, 0.0, 0.5, 0.1], [0.4, 0.2, 0.6, 0.05]])
    packed = w.packed(panda_tree.layout)["obstacles"].reshape(-1, 10)
    np.testing.assert_array_equal(packed[:2, :4], w.obstacles[:, :4])
    np.testing.assert_array_equal(packed[:2, 4:], 0.0)
    w.planes = np.zeros((2, 3))
    with pytest.raises(ValueError, match=r"planes has shape \(2, 3\)"):
        w.packed(panda_tree.layout)


def test_obstacle_moving_at_a_resting_robot_repels_it(panda_tree):
    """The issue's case: the robot at rest at its goal, an obstacle 3 cm from the hand's sphere moving towards
    it. A static obstacle at the same place changes nothing (the Finsler energy is zero at zero velocity); the
    moving one accelerates the nearest collision spheres away from it (their leaf distance x grows, from the
    numerical gradient of the numpy distance); a receding one changes nothing."""
    fk = panda_tree.robot.fk_function(["panda_hand"])
    q = PANDA_Q0.copy()
    R, hand = (np.array(v) for v in fk(q))
    hand = hand.ravel()
    goal = np.concatenate([hand, R[:, 2]])        # at the goal, at rest: qddot = 0 without obstacles
    f = panda_tree.function
    obstacle = np.r_[hand + [0.0, 0.16, 0.0], 0.05]
    base = np.array(f(*panda_tree.args(q, np.zeros(7), goal, obstacle[None]))[0]).ravel()
    assert np.abs(base).max() < 1e-10
    moving = np.r_[obstacle, 0.0, -0.3, 0.0, 0.0, 0.0, 0.0][None]     # towards the hand at 0.3 m/s
    qdd = np.array(f(*panda_tree.args(q, np.zeros(7), goal, moving))[0]).ravel()
    centres = sphere_centres(panda_tree)
    spheres = panda_tree.spec.obstacle_spheres()
    e = 1e-6
    xs, rates = [], []
    for k, sphere in enumerate(spheres):
        def x(qq):
            return (sphere_distance(centres(qq)[k], obstacle) + 0.05) / (0.05 + sphere.radius) - 1
        grad = np.array([(x(q + e * ei) - x(q - e * ei)) / (2 * e) for ei in np.eye(7)])
        xs.append(x(q))
        rates.append(grad @ qdd)
    nearest = np.argsort(xs)[:2]
    assert min(xs) > 0.01 and all(rates[k] > 1.0 for k in nearest), (xs, rates)
    receding = moving.copy()
    receding[0, 5] = 0.3
    qdd = np.array(f(*panda_tree.args(q, np.zeros(7), goal, receding))[0]).ravel()
    assert np.abs(qdd).max() < 1e-10               # moving away: no leaf


def test_a_moving_obstacle_does_not_inflate_the_damping(panda_tree):
    """A sphere approaching a slowly moving robot: ``alpha_le`` (and with it the damping's energy term) is that of
    the same obstacle at rest where it is (with the full moving leaf it diverged to 1e3-1e5 as the robot's speed
    went to zero, and the damping cancelled the repulsion)."""
    terms = panda_tree.terms_function("alpha_le")
    fk = panda_tree.robot.fk_function(["panda_hand"])
    rng = np.random.default_rng(14)
    p = manual_vector()
    for _ in range(20):
        q = PANDA_Q0 + rng.normal(scale=0.1, size=7)
        qd = rng.normal(scale=1e-3, size=7)                          # nearly at rest
        R, hand = (np.array(v) for v in fk(q))
        u = rng.normal(size=3)
        u /= np.linalg.norm(u)
        row = np.r_[hand.ravel() + 0.2 * u, 0.05, -0.4 * u, np.zeros(3)]   # 2 cm from the hand sphere, closing
        goal = np.r_[hand.ravel() + 0.3, R[:, 2]]
        at_rest = row.copy()
        at_rest[4:] = 0.0
        a_le = float(terms(*panda_tree.args(q, qd, goal, row[None], p))[0])
        assert a_le == pytest.approx(float(terms(*panda_tree.args(q, qd, goal, at_rest[None], p))[0]), rel=1e-12)


def test_goal_at_rest_is_the_static_planner_exactly(panda_tree):
    """``gdot = gddot = 0`` gives ``qdot_ref = 0`` and ``qddot = -h_f - (alpha_ex + beta) qdot`` bit for bit."""
    terms = panda_tree.terms_function("qdot_ref", "h_f", "alpha_ex", "beta", "qddot_fabric")
    rng = np.random.default_rng(8)
    for _ in range(20):
        q, qd = PANDA_Q0 + rng.normal(scale=0.3, size=7), rng.normal(size=7)
        goal = np.r_[rng.uniform([0.3, -0.3, 0.3], [0.7, 0.3, 0.7]), rng.normal(size=3)]
        ref, h_f, a_ex, beta, qdd = (np.array(v) for v in terms(*panda_tree.args(q, qd, goal)))
        assert np.all(ref == 0)
        np.testing.assert_array_equal(qdd.ravel(), (-h_f - (a_ex + beta) * qd[:, None]).ravel())


def test_reference_velocity_moves_the_hand_with_the_goal(panda_tree):
    """``J_ee qdot_ref`` is the goal velocity and the tool-axis tip stays (up to the damping)."""
    terms = panda_tree.terms_function("qdot_ref")
    fk = panda_tree.robot.fk_function(["panda_hand"])
    s = ca.SX.sym("q", 7)
    R, p = fk(s)
    o = panda_tree.spec.goal.orientation
    Jf = ca.Function("J", [s], [ca.jacobian(p, s), ca.jacobian(R @ ca.DM(np.asarray(o.axis) * o.length), s)])
    rng = np.random.default_rng(9)
    for _ in range(20):
        q = PANDA_Q0 + rng.normal(scale=0.3, size=7)
        world = WorldInputs(goal_velocity=rng.normal(size=3) * 0.2)
        ref = np.array(terms(*panda_tree.args(q, np.zeros(7), np.r_[0.5, 0, 0.5, 1, 0, 0], world=world))).ravel()
        J_ee, J_tip = (np.array(v) for v in Jf(q))
        np.testing.assert_allclose(J_ee @ ref, world.goal_velocity, atol=1e-2 * np.linalg.norm(world.goal_velocity))
        assert np.linalg.norm(J_tip @ ref) < 1e-2 * np.linalg.norm(world.goal_velocity)


def _track(tree, speed: float, tell_velocity: bool, travel: float = 0.35, dt: float = 0.005) -> float:
    """Lag behind a goal moving along +y at ``speed`` for ``travel`` metres from the reached start pose: the mean
    distance over the last 40 % of the time (the transient is over), double integrator with the manual
    parameters."""
    seconds = travel / speed
    fk = tree.robot.fk_function(["panda_hand"])
    err = tree.terms_function("goal_error")
    q, qd = PANDA_Q0.copy(), np.zeros(7)
    R, g0 = (np.array(v) for v in fk(q))
    direction = R[:, 2]
    v = np.array([0.0, speed, 0.0])
    lags = []
    for i in range(int(seconds / dt)):
        t = i * dt
        goal = np.r_[g0.ravel() + v * t, direction]
        world = WorldInputs(goal_velocity=v if tell_velocity else np.zeros(3))
        args = tree.args(q, qd, goal, world=world)
        qdd = np.array(tree.function(*args)[0]).ravel()
        if t > 0.6 * seconds:
            lags.append(float(err(*args)))
        qd = qd + dt * qdd
        q = q + dt * qd
    return float(np.mean(lags))


def test_moving_goal_is_followed_without_lag(panda_tree):
    """With the goal velocity as input the lag behind a goal moving at 0.1 m/s is a few millimetres (2.1 mm
    measured; 25 mm when the goal is treated as static, today's attractor), at 0.3 m/s about 1 cm (31 mm
    static): the remaining lag comes from the base inertia m_b in the arm's weakly actuated directions."""
    for speed, bound, ratio in ((0.1, 0.005, 5.0), (0.3, 0.015, 2.0)):
        dynamic, static = _track(panda_tree, speed, True), _track(panda_tree, speed, False)
        assert dynamic < bound, (speed, dynamic)
        assert static > 0.02 and static > ratio * dynamic, (speed, static, dynamic)

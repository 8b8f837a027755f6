"""The planner of a mobile manipulator (fabgen.fabric.tree with a spec's base section): the parameter table and
layout it grows, the fabric solved in the actuated velocities of a differential drive, the reduction to the
fixed-base planner with the base frozen, and the per-entry acceleration caps.

Independent computations: numpy least squares of the q-space fabric in M's norm (from the tree's own M_f, f_f
and the numpy J_nh of fabgen.fabric.nonholonomic, itself checked against the unicycle's motion in
test_nonholonomic.py), and the fixed-base Panda planner with the obstacles and goal moved by the arm's mount.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
import yaml

from fabgen.bases.diff_drive import j_nh, jdot_nh_u
from fabgen.fabric import build_tree
from fabgen.fabric.velocity_limits import VELOCITY_HORIZON
from fabgen.layout import WorldInputs
from fabgen.params import ARM_TABLE, BASE_PARAMETERS, MOBILE_TABLE, N_PARAMS
from fabgen.spec import SPECS_DIR, load_spec, velocity_bounds

OFFSET = 0.2   # boxer_panda's base.reference_offset


def _write_spec(tmp_path, kind: str, *, footprint: bool = True, name: str | None = None):
    """boxer_panda with ``base.type: kind``; without footprint spheres, the base's self-collision pair and braking
    if ``footprint`` is False (then the arm's spheres and leaves are exactly panda.yaml's)."""
    d = yaml.safe_load((SPECS_DIR / "boxer_panda.yaml").read_text())
    d["name"] = name or f"mobile_{kind}"
    d["base"]["type"] = kind
    if kind == "holonomic":
        d["base"].pop("reference_offset")
    if not footprint:
        d["base"]["footprint_spheres"] = False
        d["base"]["braking"] = False   # a fixed-base planner does not brake (tests/test_braking.py)
        d["self_collision_pairs"] = [p for p in d["self_collision_pairs"] if "boxer_base_link" not in p]
        d["max_boxes"] = load_spec("panda").max_boxes
    path = tmp_path / f"{d['name']}.yaml"
    path.write_text(yaml.safe_dump(d))
    return load_spec(str(path))


@pytest.fixture(scope="module")
def diff_tree():
    return build_tree("boxer_panda")


def _state(rng, tree):
    """A random state near the robot: base anywhere, arm in its limits, u or qdot random, a goal and obstacles
    around the base, the floor."""
    robot, lay = tree.robot, tree.layout
    q = np.r_[rng.uniform(-2, 2, 2), rng.uniform(-np.pi, np.pi),
              rng.uniform(robot.q_min[3:] + 0.1, robot.q_max[3:] - 0.1)]
    u = rng.normal(size=lay.n_velocity) * 0.4
    goal = np.r_[q[:2] + rng.uniform(-1, 1, 2), rng.uniform(0.3, 1.2), rng.normal(size=3)]
    obstacles = np.c_[q[:2] + rng.uniform(-1.5, 1.5, (4, 2)), rng.uniform(0.1, 1.2, (4, 1)), np.full((4, 1), 0.1)]
    world = WorldInputs(goal_velocity=rng.normal(size=3) * 0.05, obstacles=obstacles,
                        planes=np.array([[0.0, 0.0, 1.0, 0.0]]))
    return q, u, goal, world


def test_the_parameter_table_and_layout_grow_from_the_base(diff_tree):
    """A fixed-base planner keeps the 20 entries of Table 1 and the goal weights; a mobile one appends the base
    weights (tuned, shared names at the same index); a differential drive's velocity port has dof - 1 entries."""
    fixed = build_tree("panda")
    assert fixed.layout.table == ARM_TABLE and fixed.layout.n_params == N_PARAMS == 20
    assert fixed.layout.n_velocity == fixed.layout.dof == 7 and fixed.layout.base == "fixed"
    lay = diff_tree.layout
    assert lay.table == MOBILE_TABLE and lay.n_params == 23 and lay.base == "diff_drive"
    assert MOBILE_TABLE.names[:N_PARAMS] == ARM_TABLE.names
    assert [p.name for p in MOBILE_TABLE.parameters[N_PARAMS:]] == ["m_base_x", "m_base_y", "m_rot"]
    assert all(p.tuned and p.low > 0 for p in BASE_PARAMETERS)
    assert (lay.dof, lay.n_velocity, lay.output("qddot").size, lay.input("params").size) == (10, 9, 9, 23)
    assert "omega" in lay.input("qdot").doc
    # the Function's ports follow the layout
    assert diff_tree.function.size1_in(1) == 9 and diff_tree.function.size1_out(0) == 9
    assert diff_tree.function.size1_in(8) == 23


def test_udot_is_the_least_squares_solution_of_the_q_space_fabric(diff_tree):
    """For a differential drive, udot (before the cap) = argmin |J_nh a + Jdot_nh u + M_f^-1 f_f|_{M_f} minus the
    speed control's damping (alpha_ex + beta)(u - u_ref): checked against numpy's lstsq on the Cholesky factor,
    with J_nh and Jdot_nh u from numpy, at seeded states."""
    F = diff_tree.terms_function("M_f", "f_f", "alpha_ex", "beta", "qdot_ref", "qddot_fabric", "qddot")
    rng = np.random.default_rng(3)
    p = MOBILE_TABLE.manual_vector()
    for _ in range(25):
        q, u, goal, world = _state(rng, diff_tree)
        M, f, a_ex, beta, u_ref, udot_fabric, udot = (np.array(x, dtype=float) for x in
                                                      F(*diff_tree.args(q, u, goal, params=p, world=world)))
        u_ref, udot_fabric, udot = u_ref.ravel(), udot_fabric.ravel(), udot.ravel()
        J, c = j_nh(q, OFFSET), jdot_nh_u(q, u, OFFSET)
        L = np.linalg.cholesky(M)
        target = -np.linalg.solve(M, f.ravel()) - c
        a = np.linalg.lstsq(L.T @ J, L.T @ target, rcond=None)[0]
        want = a - (a_ex.item() + beta.item()) * (u - u_ref)
        assert np.allclose(udot_fabric, want, rtol=1e-7, atol=1e-8 * max(1.0, np.abs(want).max()))
        # the residual of the q-space fabric is M_f-orthogonal to the base's feasible directions
        r = J @ a - target
        assert np.abs(J.T @ M @ r).max() <= 1e-5 * max(1.0, np.abs(J.T @ M @ target).max())
        assert u_ref.shape == (9,) and udot.shape == (9,)


def test_the_reference_velocity_of_a_moving_goal_is_in_u(diff_tree):
    """u_ref moves the hand with the goal through the base and arm: (J_ee J_nh) u_ref ~ goal velocity (damped
    least squares, 3e-3), so a goal moving at constant speed is followed by the actuated velocities."""
    F = diff_tree.terms_function("qdot_ref")
    rng = np.random.default_rng(8)
    robot = diff_tree.robot
    qs = ca.SX.sym("q", robot.dof)
    _, p_ee = robot.frame_pose(qs, diff_tree.spec.goal.link)
    jac = ca.Function("J", [qs], [ca.jacobian(p_ee, qs)])
    for _ in range(5):
        q, u, goal, _ = _state(rng, diff_tree)
        vg = rng.normal(size=3) * 0.1
        world = WorldInputs(goal_velocity=vg)
        u_ref = np.array(F(*diff_tree.args(q, u, goal[:3].tolist() + [0, 0, 1], world=world))).ravel()
        tip_free = np.array(jac(q)) @ j_nh(q, OFFSET) @ u_ref
        assert np.abs(tip_free - vg).max() < 0.02 * np.abs(vg).max() + 1e-6


@pytest.mark.parametrize("kind", ["diff_drive", "holonomic"])
def test_with_the_base_frozen_the_planner_is_the_fixed_base_planner(tmp_path, kind):
    """Base at rest and base weights 1e9 (the base cannot move): the arm's accelerations equal the fixed-base Panda
    planner's for the same arm state, with the goal, obstacles and floor moved by the arm's mount on the base,
    and the base's own accelerations vanish; diagnostics agree. The outputs are compared before the velocity
    limits (``qddot_braked``) and after them where no limit binds: where every arm joint is at its limit, the
    only freedom left is the base's, which then takes up a little of what the arm cannot do."""
    mobile = build_tree(_write_spec(tmp_path, kind, footprint=False))
    fixed = build_tree("panda")
    assert [s.link for s in mobile.spec.collision_spheres] == [s.link for s in fixed.spec.collision_spheres]
    robot = mobile.robot
    qs = ca.SX.sym("q", robot.dof)
    root = ca.Function("root", [qs], [robot.frame_pose(qs, "panda_link0")[1]])
    p = MOBILE_TABLE.manual_vector()
    for name in ("m_base_x", "m_base_y", "m_rot"):
        p[MOBILE_TABLE.index(name)] = 1e9
    rng = np.random.default_rng(11)
    n_base = mobile.layout.n_velocity - 7
    braked_m, braked_f = mobile.terms_function("qddot_braked"), fixed.terms_function("qddot_braked")
    limits = np.array([v for _, v, _ in velocity_bounds(fixed.spec, fixed.robot)])
    compared = 0
    for _ in range(10):
        qa = rng.uniform(fixed.robot.q_min + 0.2, fixed.robot.q_max - 0.2)
        qda = rng.normal(size=7) * 0.3
        q = np.r_[0.0, 0.0, 0.0, qa]
        off = np.array(root(q)).ravel()   # the arm's root in the world, base at the origin
        goal = np.r_[rng.uniform(0.3, 0.6), rng.uniform(-0.3, 0.3), rng.uniform(0.3, 0.8), 0, 0, 1]
        obst = np.c_[rng.uniform(-0.7, 0.7, (3, 2)), rng.uniform(0.2, 1.0, (3, 1)), np.full((3, 1), 0.08)]
        moved = obst.copy()
        moved[:, :3] += off
        out_m = mobile.function(*mobile.args(q, np.r_[np.zeros(n_base), qda], np.r_[goal[:3] + off, goal[3:]],
                                             params=p, world=WorldInputs(obstacles=moved,
                                                                         planes=[[0, 0, 1.0, off[2]]])))
        out_f = fixed.function(*fixed.args(qa, qda, goal, params=ARM_TABLE.manual_vector(),
                                           world=WorldInputs(obstacles=obst, planes=[[0, 0, 1.0, 0.0]])))
        bm = np.array(braked_m(*mobile.args(q, np.r_[np.zeros(n_base), qda], np.r_[goal[:3] + off, goal[3:]],
                                            params=p, world=WorldInputs(obstacles=moved,
                                                                        planes=[[0, 0, 1.0, off[2]]])))).ravel()
        bf = np.array(braked_f(*fixed.args(qa, qda, goal, params=ARM_TABLE.manual_vector(),
                                           world=WorldInputs(obstacles=obst, planes=[[0, 0, 1.0, 0.0]])))).ravel()
        am, af = np.array(out_m[0]).ravel(), np.array(out_f[0]).ravel()
        outputs = [(bm, bf)] + ([(am, af)] if np.all(np.abs(qda + VELOCITY_HORIZON * bf) <= limits) else [])
        for m, f in outputs:
            scale = max(1.0, np.abs(f).max())
            assert np.abs(m[n_base:] - f).max() <= 1e-6 * scale
            assert np.abs(m[:n_base]).max() <= 1e-5 * scale
        compared += len(outputs) - 1
        for dm, df in zip(out_m[1:], out_f[1:]):
            assert abs(float(dm) - float(df)) <= 1e-6 * max(1.0, abs(float(df)))
    assert compared >= 3


def test_the_base_weights_shape_how_much_the_base_moves(diff_tree):
    """A light base moves more than a heavy one towards a goal out of the arm's reach: |vdot| falls with m_base_x
    (the root metric's weight), the arm's share grows."""
    q = np.r_[0.0, 0.0, 0.0, np.array([0, -0.8, 0, -2.3, 0, 1.6, 0.8])]
    goal = np.array([3.0, 0.0, 0.8, 1.0, 0.0, 0.0])
    F = diff_tree.terms_function("qddot_fabric")   # before the cap
    vdot = []
    for w in (0.1, 1.0, 10.0):
        p = MOBILE_TABLE.manual_vector()
        p[MOBILE_TABLE.index("m_base_x")] = w
        p[MOBILE_TABLE.index("m_base_y")] = w
        vdot.append(np.array(F(*diff_tree.args(q, np.zeros(9), goal, params=p))).ravel()[0])
    assert vdot[0] > vdot[1] > vdot[2] > 0


def test_the_output_is_capped_per_entry_with_the_base_limits(diff_tree):
    """|vdot| <= base.max_acceleration.linear, |omegadot| <= .angular, the arm's entries <= the spec's
    max_acceleration; above a cap the whole vector is scaled by one factor (direction kept)."""
    F = diff_tree.terms_function("qddot_braked", "qddot_capped")   # before the velocity limits
    spec = diff_tree.spec
    caps = np.r_[spec.base.max_acceleration.linear, spec.base.max_acceleration.angular,
                 np.full(7, spec.max_acceleration)]
    assert diff_tree.output_bound["max_acceleration"] == caps.tolist()
    rng = np.random.default_rng(4)
    scaled = 0
    for _ in range(40):
        q, u, goal, world = _state(rng, diff_tree)
        raw, out = (np.array(x).ravel() for x in F(*diff_tree.args(q, u * 5, goal, world=world)))
        assert np.all(np.abs(out) <= caps * (1 + 1e-12))
        ratio = np.max(np.abs(raw) / caps)
        if ratio > 1:
            scaled += 1
            assert np.allclose(out, raw / ratio, rtol=1e-12)
            assert np.isclose(np.max(np.abs(out) / caps), 1.0)
        else:
            assert np.array_equal(out, raw)
    assert scaled > 0   # the base's 1 m/s^2 caps bite in these states


def test_the_leaves_read_the_shared_prefix_of_the_parameter_vector(diff_tree):
    """The leaf functions take the 20 entries every table shares (the C library passes the planner's vector,
    whose prefix they read); the base weights enter the root metric only: M's arm block is independent of them
    and its base diagonal grows with them."""
    st = diff_tree.stages
    assert all(fn.size1_in(4) == N_PARAMS for _, fn, _ in st.leaves)
    F = diff_tree.terms_function("M")
    rng = np.random.default_rng(2)
    q, u, goal, world = _state(rng, diff_tree)
    p = MOBILE_TABLE.manual_vector()
    p2 = p.copy()
    p2[MOBILE_TABLE.index("m_base_x")] += 2.0
    p2[MOBILE_TABLE.index("m_rot")] += 0.5
    M1, M2 = (np.array(F(*diff_tree.args(q, u, goal, params=v, world=world))) for v in (p, p2))
    assert np.allclose(np.diag(M2 - M1), np.r_[2.0, 0.0, 0.5, np.zeros(7)], atol=1e-12)
    assert np.abs((M2 - M1) - np.diag(np.diag(M2 - M1))).max() == 0.0


def test_the_solve_in_u_departs_from_the_references_pseudo_inverse_only_off_the_feasible_motions(diff_tree):
    """The reference solves udot = (M J)^+ (-f - M Jdot u - a_ex M qdot) - beta u with a damped pseudo-inverse
    ((M J)^T M J + 1e-6 I)^-1 (M J)^T: least squares in the Euclidean norm of M qddot + f (weight M^2). fabgen
    takes the least squares in M's norm (the pull of the fabric along qdot = J_nh u). Written out here from
    those formulas: both agree (to the damping) when the q-space fabric's acceleration is one the base can follow,
    and differ otherwise (the convention the README states)."""
    F = diff_tree.terms_function("M_f", "f_f", "alpha_ex", "beta", "qddot_fabric")
    rng = np.random.default_rng(21)
    p = MOBILE_TABLE.manual_vector()
    differs = 0
    for _ in range(20):
        q, u, goal, _ = _state(rng, diff_tree)   # a goal at rest: u_ref = 0
        M, f, a_ex, beta, ours = (np.array(x, dtype=float) for x in F(*diff_tree.args(q, u, goal, params=p)))
        a_ex, beta, ours = a_ex.item(), beta.item(), ours.ravel()
        J, c = j_nh(q, OFFSET), jdot_nh_u(q, u, OFFSET)
        MJ = M @ J

        def reference(force):
            rhs = -force - M @ c - a_ex * M @ (J @ u)
            return np.linalg.solve(MJ.T @ MJ + 1e-6 * np.eye(9), MJ.T @ rhs) - beta * u

        def fabgen(force):
            return np.linalg.solve(J.T @ M @ J, J.T @ (-force - M @ c)) - (a_ex + beta) * u

        assert np.allclose(fabgen(f.ravel()), ours, rtol=1e-7, atol=1e-8 * max(1.0, np.abs(ours).max()))
        # a force whose acceleration the base can follow: M^-1 f = -(J a + c) for some a
        feasible = -M @ (J @ rng.normal(size=9) + c)
        ref_f, ours_f = reference(feasible), fabgen(feasible)
        assert np.allclose(ref_f, ours_f, rtol=1e-4, atol=1e-4 * max(1.0, np.abs(ours_f).max()))
        scale = max(1.0, np.abs(ours).max())
        differs += np.abs(reference(f.ravel()) - ours).max() > 1e-3 * scale
    assert differs >= 10   # off the feasible motions the two norms give different udot

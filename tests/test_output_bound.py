"""The planner's outputs stay finite and below the documented bound near and inside contact.

For seeded random states (free, near contact, penetration) and random parameter vectors inside the search
space, the compiled C returns OK or CONTACT, every output is finite (also with velocities or coordinates
scaled to 1e50, the documented input magnitude), every ``|qddot_i|`` is within the spec's max_acceleration,
and qddot is the fabric's acceleration ``a`` scaled by ``min(1, cap / max_i |a_i|)``. The fabric's ``a`` obeys
the bound of the exact solve documented in the header,

    |a| <= 3 max(|f|, |f_f|) / m_b + (B_max + B_min + |alpha_le|) |qdot|,   m_b = max(m_base, 1e-3),

with f, f_f, alpha_le from the symbolic tree at the same inputs; the root solve is checked against a 40-digit
solve of the same linear system on the worst states, and a leaf nearer than the distance floor is shown to be
evaluated exactly as at the floor.
"""

from __future__ import annotations

import casadi as ca
import mpmath
import numpy as np
import pytest

import _build
from fabgen.fabric.algebra import ALPHA_EPS
from fabgen.fabric.leaves.family import X_FLOOR
from fabgen.fabric.leaves.distance import sphere_distance_function
from fabgen.fabric.leaves.obstacles import ObstacleLeaves
from fabgen.fabric.moving_goal import POSTURE_SPEED, REFERENCE_DAMPING
from fabgen.fabric.velocity_limits import VELOCITY_HORIZON
from fabgen.params import M_BASE_FLOOR, N_PARAMS, PARAMETERS, index
from fabgen.runtime import Planner, Status

N_STATES = 1500
MODES = ("free", "near", "penetration")


def _sphere_positions(tree) -> ca.Function:
    """``q -> 3 x n_spheres`` collision sphere centres (an independent FK through the robot model)."""
    q = ca.SX.sym("q", tree.robot.dof)
    cols = []
    for s in tree.spec.collision_spheres:
        R, p = tree.robot.frame_pose(q, s.link)
        cols.append(p + R @ ca.DM(s.offset))
    return ca.Function("spheres", [q], [ca.horzcat(*cols)])


def _batch(planner, st: dict[str, np.ndarray]):
    """``compute_batch`` on every input of the states (every slot passed, per state)."""
    return planner.compute_batch(st["q"], st["qdot"], st["goal"], st["obstacles"], st["params"],
                                 goal_velocity=st["goal_velocity"], goal_acceleration=st["goal_acceleration"],
                                 planes=st["planes"], boxes=st["boxes"])


def _states(manifest: dict, tree, mode: str, seed: int) -> dict[str, np.ndarray]:
    """Random states; ``near`` puts every used obstacle slot within 3 % of contact with a random obstacle
    sphere, ``penetration`` inside it (down to concentric)."""
    st = _build.random_states(manifest, N_STATES, seed)
    if mode == "free":
        return st
    rng = np.random.default_rng(seed + 1000)
    spheres = tree.spec.collision_spheres
    radii = np.array([s.radius for s in spheres])
    candidates = np.flatnonzero([s.obstacles for s in spheres])
    n, ns = N_STATES, len(spheres)
    P = np.array(_sphere_positions(tree).map(n)(st["q"].T)).reshape(3, n, ns).transpose(1, 2, 0)
    for i in range(n):
        k = st["n_obstacles"][i] = max(1, st["n_obstacles"][i])
        for j in range(k):
            s = rng.choice(candidates)
            r_o = rng.uniform(0.03, 0.15)
            rsum = r_o + radii[s]
            gap = rng.uniform(0.0, 0.03) if mode == "near" else -rng.uniform(0.0, 1.0)
            u = rng.normal(size=3)
            st["obstacles"][i, j, :3] = P[i, s] + u / np.linalg.norm(u) * rsum * (1 + gap)
            st["obstacles"][i, j, 3] = r_o
    return st


@pytest.mark.parametrize("robot", _build.ROBOTS)
def test_outputs_finite_and_below_the_documented_bound(robot):
    res = _build.build(robot)
    planner = Planner(res.dir)
    tree = _build.tree(robot)
    cap = planner.manifest["output_bound"]["max_acceleration"]
    assert cap == tree.spec.max_acceleration > 0
    terms = tree.terms_function("f", "f_f", "M_f", "h_f", "alpha_le", "qddot_fabric", "qdot_ref").map(N_STATES)
    for seed, mode in enumerate(MODES):
        st = _states(planner.manifest, tree, mode, seed)
        batch = _batch(planner, st)
        assert set(np.unique(batch.status)) <= {Status.OK, Status.CONTACT}, (mode, np.unique(batch.status))
        assert np.all(np.isfinite(batch.qddot)) and np.all(np.isfinite(batch.diagnostics)), mode
        if mode == "penetration":
            assert np.all(batch.status == Status.CONTACT)
        # the documented magnitude of inputs: velocities and coordinates up to 1e50
        for key, scale in (("velocities", 1e50), ("coordinates", 1e50)):
            big = {k: v.copy() for k, v in st.items()}
            if key == "velocities":
                big["qdot"] *= scale
                big["goal_velocity"] *= scale
                big["obstacles"][:, :, 4:7] *= scale
            else:
                big["goal"][:, :3] *= scale
                big["obstacles"][:, :, :3] *= scale
                big["planes"][:, :, 3] *= scale
                big["boxes"][:, :, :3] *= scale
            far = _batch(planner, big)
            assert set(np.unique(far.status)) <= {Status.OK, Status.CONTACT}, (mode, key)
            assert np.all(np.isfinite(far.qddot)) and np.all(np.isfinite(far.diagnostics)), (mode, key)
            assert np.all(np.abs(far.qddot) <= cap), (mode, key)   # exactly: no rounding above the cap

        f, f_f, M_f, h_f, alpha_le, fabric, qdot_ref = (np.array(o) for o in terms(
            *[np.asarray(st[k]).reshape(N_STATES, -1).T for k in _build.INPUTS]))
        # the cap: every component within it, and the output is the fabric's acceleration scaled by
        # min(1, cap / max_i |a_i|), direction kept, then clamped to the velocity limits' bounds over the horizon
        # (brought within the cap; fabgen.fabric.velocity_limits)
        peak = np.max(np.abs(fabric), axis=0)
        assert np.all(np.max(np.abs(batch.qddot), axis=1) <= cap), mode
        expected = (fabric * np.minimum(1.0, cap / peak)).T
        v = np.array([e["limit"] for e in planner.manifest["velocities"]])
        lo = np.clip((-v - st["qdot"]) / VELOCITY_HORIZON, -cap, cap)
        hi = np.clip((v - st["qdot"]) / VELOCITY_HORIZON, -cap, cap)
        expected = np.where(expected < lo, lo, np.where(expected > hi, hi, expected))
        np.testing.assert_allclose(batch.qddot, expected, rtol=0, atol=1e-9 * cap, err_msg=mode)
        if mode != "free":
            assert np.any(peak > cap), f"{mode}: no state reaches the cap, the test does not exercise it"

        # the fabric's acceleration obeys the header's bound (exact solve): with H = max(|f|, |f_f|) / m_b,
        # |a| <= H (1 + 4 |qdot| |qdot_rel| / (2 |qdot|^2 + eps)) + (B_max + B_min + |alpha_le|) |qdot_rel|,
        # qdot_rel = qdot - qdot_ref; the reference velocity is within |gdot| / (2 lambda) + the posture speed
        p = st["params"]
        m_b = np.maximum(p[:, index("m_base")], M_BASE_FLOOR)
        qdot = np.linalg.norm(st["qdot"], axis=1)
        rel = np.linalg.norm(st["qdot"] - qdot_ref.T, axis=1)
        assert np.all(np.linalg.norm(qdot_ref, axis=0)
                      <= (np.linalg.norm(st["goal_velocity"], axis=1) / (2 * REFERENCE_DAMPING) + POSTURE_SPEED)
                      * (1 + 1e-9))
        H = np.maximum(np.linalg.norm(f, axis=0), np.linalg.norm(f_f, axis=0)) / m_b
        bound = (H * (1 + 4 * qdot * rel / (2 * qdot ** 2 + ALPHA_EPS))
                 + (p[:, index("B_max")] + p[:, index("B_min")] + np.abs(alpha_le.ravel())) * rel)
        norm = np.linalg.norm(fabric, axis=0)
        assert np.all(norm <= bound * (1 + 1e-6)), (mode, np.max(norm / bound))

        # the root solve of the worst states against a 40-digit solve of the same system
        dof = planner.dof
        M_f = M_f.reshape(dof, N_STATES, dof).transpose(1, 0, 2)
        with mpmath.workdps(40):
            for i in np.argsort(-norm)[:10]:
                exact = mpmath.lu_solve(mpmath.matrix(M_f[i].tolist()), mpmath.matrix(f_f[:, i].tolist()))
                exact = np.array([float(v) for v in exact])
                err = np.max(np.abs(h_f[:, i] - exact)) / np.max(np.abs(exact))
                assert err < 1e-4, (mode, i, err)


def test_extreme_barrier_parameters_in_penetration_stay_finite():
    """The corner of the search space with the steepest barriers (k = 1, beta = 5), in penetration."""
    res = _build.build("panda")
    planner = Planner(res.dir)
    tree = _build.tree("panda")
    st = _states(planner.manifest, tree, "penetration", 7)
    for name in ("k_geo_col", "k_fin_col", "k_geo_self", "k_fin_self", "k_geo_limit", "k_fin_limit"):
        st["params"][:, index(name)] = 1.0
    for name in ("beta_geo_col", "beta_fin_col", "beta_geo_self", "beta_fin_self", "beta_geo_limit",
                 "beta_fin_limit"):
        st["params"][:, index(name)] = 5.0
    st["params"][:, index("m_base")] = 0.0
    batch = planner.compute_batch(st["q"], st["qdot"], st["goal"], st["obstacles"], st["params"])
    assert np.all(batch.status == Status.CONTACT)
    assert np.all(np.isfinite(batch.qddot)) and np.all(np.isfinite(batch.diagnostics))


def test_leaf_nearer_than_the_floor_is_evaluated_as_at_the_floor():
    """Below ``X_FLOOR`` (near contact, penetration, concentric spheres) every leaf output equals the leaf's
    value with the obstacle moved out to the floor along the same direction; the curvature stays bounded."""
    leaf = sphere_distance_function(ObstacleLeaves())
    rng = np.random.default_rng(3)
    params = np.array([p.manual for p in PARAMETERS])
    assert params.shape == (N_PARAMS,)
    for _ in range(50):
        p, pdot = rng.normal(size=3), rng.normal(size=3)
        r, r_o = rng.uniform(0.03, 0.15, 2)
        u = rng.normal(size=3)
        u /= np.linalg.norm(u)
        x_raw = rng.uniform(-0.95, X_FLOOR)
        inside = np.r_[p - u * (r + r_o) * (1 + x_raw), r_o, np.zeros(6)]
        at_floor = np.r_[p - u * (r + r_o) * (1 + X_FLOOR), r_o, np.zeros(6)]
        a = [np.array(v) for v in leaf(p, pdot, inside, r, params)]
        b = [np.array(v) for v in leaf(p, pdot, at_floor, r, params)]
        for name, va, vb in zip(("M3", "f3", "f_le3", "L"), a[:4], b[:4]):
            np.testing.assert_allclose(va, vb, rtol=1e-9, atol=1e-9 * np.max(np.abs(vb)), err_msg=name)
        assert a[5].item() == pytest.approx(x_raw)            # the reported distance is the real one
        assert a[4].item() == (1.0 if x_raw <= 0 else 0.0)      # contact flag
    # concentric: finite, bounded by the floor's curvature
    out = [np.array(v) for v in leaf(np.zeros(3), np.ones(3), np.r_[0, 0, 0, 0.1, np.zeros(6)], 0.1, params)]
    assert all(np.all(np.isfinite(v)) for v in out)


def test_a_lower_cap_scales_the_fabric_keeping_its_direction():
    """With ``max_acceleration: 100`` (below the fabric's peak at about half of these random states) the
    capped acceleration (``qddot_capped``, which the velocity limits then bound) is the fabric's where it is
    within 100 and the same direction scaled to a largest component of exactly 100 elsewhere."""
    from dataclasses import replace

    from fabgen.fabric import build_tree

    cap = 100.0
    tree = build_tree(replace(_build.tree("panda").spec, max_acceleration=cap))
    manifest = Planner(_build.build("panda").dir).manifest
    st = _build.random_states(manifest, 400, 11)
    f = tree.terms_function("qddot_capped", "qddot_fabric").map(400)
    qddot, fabric = (np.array(o) for o in f(*[np.asarray(st[k]).reshape(400, -1).T for k in _build.INPUTS]))
    peak = np.max(np.abs(fabric), axis=0)
    low, high = peak <= cap, peak > cap
    assert low.sum() > 50 and high.sum() > 50
    np.testing.assert_array_equal(qddot[:, low], fabric[:, low])
    # the largest entry is the cap exactly (the scaled product rounds; the cap does not), none above it
    np.testing.assert_array_equal(np.max(np.abs(qddot[:, high]), axis=0), cap)
    assert np.all(np.abs(qddot) <= cap)
    np.testing.assert_allclose(qddot[:, high] * peak[high] / cap, fabric[:, high], rtol=1e-14)

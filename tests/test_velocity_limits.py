"""Velocity limits inside the planner (fabgen.fabric.velocity_limits): the output never asks a velocity beyond the
limits within the horizon, and it is the fabric's own acceleration wherever the bounds hold."""

from __future__ import annotations

from dataclasses import replace

import casadi as ca
import numpy as np
import pytest
from conftest import PANDA_Q0

from fabgen.codegen.manifest import load_manifest
from fabgen.fabric import build_tree
from fabgen.fabric.velocity_limits import VELOCITY_HORIZON, velocity_limited
from fabgen.params import manual_vector
from fabgen.spec import load_spec, velocity_bounds

N_STATES = 200


def _outputs(tree, seed: int, speed_share: float):
    """The limits, and at random Panda states (joint velocities uniform within ``speed_share`` of the limits,
    random goals, the manual parameters) the velocity, the capped acceleration (``qddot_capped``, before the
    velocity limits) and the output."""
    limits = np.array([v for _, v, _ in velocity_bounds(tree.spec, tree.robot)])
    F = tree.terms_function("qddot_capped", "qddot")
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(N_STATES):
        q = PANDA_Q0 + rng.normal(scale=0.4, size=7)
        qd = rng.uniform(-1, 1, size=7) * limits * speed_share
        goal = np.r_[rng.uniform([0.2, -0.5, 0.2], [0.8, 0.5, 0.9]), rng.normal(size=3)]
        capped, qddot = (np.array(v).ravel() for v in F(*tree.args(q, qd, goal)))
        out.append((qd, capped, qddot))
    return limits, out


def test_bounds_are_the_manifests_velocities(panda_build, panda_tree):
    """One source: the planner's limits are the manifest's ``velocities`` (the URDF's, for the Panda)."""
    manifest = load_manifest(panda_build.dir)
    assert ([v for _, v, _ in velocity_bounds(panda_tree.spec, panda_tree.robot)]
            == [e["limit"] for e in manifest["velocities"]])
    assert [e["limit"] for e in manifest["velocities"]] == [2.175] * 4 + [2.61] * 3


def test_the_output_never_carries_a_velocity_past_its_limit(panda_tree):
    """At random states within the limits, every output entry keeps ``qdot + tau qddot`` within ``[-v, v]``
    (so does any command of a control period ``dt <= tau``), and the fabric's own acceleration does not: the
    states exercise the bound."""
    limits, states = _outputs(panda_tree, 31, 0.98)
    beyond = 0
    for qd, fabric, out in states:
        assert np.all(np.abs(qd + VELOCITY_HORIZON * out) <= limits * (1 + 1e-12))
        beyond += bool(np.any(np.abs(qd + VELOCITY_HORIZON * fabric) > limits))
    assert beyond > N_STATES // 10, "too few states where the fabric alone exceeds a limit"


def test_inside_the_limits_the_output_is_the_fabrics_exactly(panda_tree):
    """Where the fabric's acceleration keeps every velocity within its limit over the horizon, the limited output
    is that acceleration bit for bit (the planner without limits), and elsewhere it differs."""
    limits, states = _outputs(panda_tree, 32, 0.3)
    inside = 0
    for qd, fabric, limited in states:
        if np.all(np.abs(qd + VELOCITY_HORIZON * fabric) <= limits):
            inside += 1
            np.testing.assert_array_equal(limited, fabric)
        else:
            assert not np.array_equal(limited, fabric)
    assert inside > N_STATES // 4


def test_the_bound_is_a_clamp_to_the_horizons_box():
    """For random velocities (within and beyond the limits) and accelerations: the result is the acceleration
    clamped to ``[(-v - qdot) / tau, (v - qdot) / tau]`` exactly, so at ``dt = tau`` the command is the clip of
    ``qdot + dt a`` to the limits; an entry without a limit is untouched."""
    limits = [2.0, 2.0, None, 1.5, 3.0]
    lim = np.array([np.inf if v is None else v for v in limits])
    sa, sv = ca.SX.sym("a", 5), ca.SX.sym("v", 5)
    f = ca.Function("f", [sa, sv], [velocity_limited(sa, sv, limits)])
    rng = np.random.default_rng(33)
    for _ in range(300):
        vel = rng.uniform(-1.3, 1.3, size=5) * np.where(np.isfinite(lim), lim, 1.0)
        a = rng.normal(scale=60.0, size=5)
        out = np.array(f(a, vel)).ravel()
        lo, hi = (-lim - vel) / VELOCITY_HORIZON, (lim - vel) / VELOCITY_HORIZON
        np.testing.assert_array_equal(out, np.clip(a, lo, hi))
        fin = np.isfinite(lim)
        clipped = np.clip(vel + VELOCITY_HORIZON * a, -lim, lim)
        np.testing.assert_allclose((vel + VELOCITY_HORIZON * out)[fin], clipped[fin], rtol=0, atol=1e-12)
        assert out[2] == a[2]


def test_the_bounds_stay_within_the_cap_and_a_nan_stays_nan():
    """With an output cap, a bound beyond it (a velocity measured far past its limit) is the cap: the cap holds
    for every entry; a NaN acceleration is not clamped into a number (the C wrapper reports it)."""
    sa, sv = ca.SX.sym("a", 2), ca.SX.sym("v", 2)
    f = ca.Function("f", [sa, sv], [velocity_limited(sa, sv, [2.0, 2.0], 30.0)])
    out = np.array(f([-500.0, 10.0], [10.0, 0.0])).ravel()
    assert out[0] == -30.0   # the bound (2 - 10) / tau = -160 lies beyond the cap
    assert out[1] == 10.0    # within the bound (2 - 0) / tau = 40 and the cap
    out = np.array(f([np.nan, 100.0], [0.0, 0.0])).ravel()
    assert np.isnan(out[0]) and out[1] == 30.0


def test_reference_conventions_have_no_velocity_limits():
    """``conventions: reference`` returns the reference implementation's acceleration: no limit acts."""
    spec = replace(load_spec("panda"), conventions="reference", max_acceleration=None)
    tree = build_tree(spec, max_obstacles=1)
    F = tree.terms_function("qddot", "qddot_fabric")
    q, qd = PANDA_Q0, np.full(7, 2.1)
    out, fabric = (np.array(v).ravel() for v in F(*tree.args(q, qd, np.r_[0.7, 0.3, 0.3, 1, 0, 0],
                                                            params=manual_vector())))
    np.testing.assert_array_equal(out, fabric)
    assert np.any(np.abs(qd + VELOCITY_HORIZON * fabric) > 2.175)


@pytest.mark.parametrize("drive", ["boxer_panda", "boxer_panda_holonomic"])
def test_a_mobile_planners_base_and_arm_keep_their_limits(drive):
    """On a mobile base the bounds are the base's ``max_velocity`` (in ``u`` for a differential drive) and the arm's
    URDF limits; the output keeps all of them over the horizon."""
    spec = load_spec(drive)
    tree = build_tree(spec, max_obstacles=1)
    limits = np.array([v for _, v, _ in velocity_bounds(tree.spec, tree.robot)])
    assert limits[0] == spec.base.max_velocity.linear
    F = tree.terms_function("qddot")
    rng = np.random.default_rng(34)
    n = tree.layout.n_velocity
    q0 = np.r_[np.zeros(tree.robot.dof - 7), PANDA_Q0]
    for _ in range(50):
        q = q0 + rng.normal(scale=0.3, size=tree.robot.dof)
        u = rng.uniform(-0.98, 0.98, size=n) * limits
        goal = np.r_[rng.uniform([1.0, -1.0, 0.3], [3.0, 1.0, 1.0]), rng.normal(size=3)]
        out = np.array(F(*tree.args(q, u, goal))[0]).ravel()
        assert np.all(np.abs(u + VELOCITY_HORIZON * out) <= limits * (1 + 1e-12))


def test_an_episode_starting_in_contact_commands_velocities_within_the_limits(planner):
    """A user's world with a sphere through the hand at the start: the barrier's push is enormous there, and the
    planner's command ``qdot + dt qddot`` stays within the URDF limits at every step of the episode (the
    simulator's own clip never acts on it)."""
    from fabgen.sim import PlannerPolicy, Scenario, run_episode

    hand = planner.forward_kinematics(PANDA_Q0)[:3]
    sc = Scenario("in_contact", tuple(PANDA_Q0), (0.5, 0.3, 0.5), (1.0, 0.0, 0.0),
                  obstacles=((hand[0], hand[1] + 0.05, hand[2], 0.08),), duration=4.0)
    res = run_episode(PlannerPolicy(planner), sc)
    command = res.qdot[:-1] + 0.05 * res.qddot
    assert np.max(np.abs(command) / planner.velocity_limits) <= 1 + 1e-9
    assert res.metrics.min_clearance < 0   # it did start in contact

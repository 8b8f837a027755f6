"""Braking (fabgen.fabric.braking): the base's collision spheres keep the distance they need to stop within the
base's acceleration limit. The terms against their formula, the combination's limits, and the compiled
boxer_panda driven at a wall of each world kind from a run-up that reaches its top speed: no contact."""

from __future__ import annotations

import dataclasses

import casadi as ca
import numpy as np
import pytest

import _build
from fabgen.fabric import braking as B
from fabgen.scenarios.model import Scenario
from fabgen.scenarios.setups import robot_setup
from fabgen.sim.episode import Simulator
from fabgen.sim.policy import PlannerPolicy
from fabgen.spec import SpecError, load_robot_for, load_spec
from fabgen.world import LeafMap


def _terms(x_raw, g, xdot, curvature, brake, a_ref=None, active=1.0):
    m = LeafMap(ca.DM(active), ca.DM(x_raw), ca.DM(x_raw), ca.DM(g), ca.DM(xdot), ca.DM(curvature),
                None if a_ref is None else ca.DM(a_ref))
    Mb, b = B.braking_terms(m, ca.DM(brake))
    return np.array(ca.evalf(Mb)), np.array(ca.evalf(b)).ravel()


def test_the_terms_are_the_braking_law():
    """At seeded states: the gap G = x / |g|, approach v = -xdot / |g|, a_stop = v^2 / (2 (G - m)),
    rho = a_stop / a_b, the weight from RHO_ON, M_b = w n n^T, b = w n (min(a_stop, a_max) - c / |g| + n . a_ref)."""
    rng = np.random.default_rng(0)
    for _ in range(20):
        g = rng.normal(size=3) * rng.uniform(1, 6)
        ell = 1 / np.linalg.norm(g)
        n = g * ell
        gap = rng.uniform(0.1, 1.5)
        v = rng.uniform(0.2, 1.2)
        c, a_ref, brake = rng.normal(), rng.normal(size=3), rng.uniform(0.2, 1.0)
        Mb, b = _terms(gap / ell, g, -v / ell, c, brake, a_ref)
        a_stop = v * v / (2 * max(gap - B.BRAKING_MARGIN, B.E_FLOOR))
        rho = a_stop / brake
        w = B.BRAKING_WEIGHT * min(max(rho - B.RHO_ON, 0) / (1 - B.RHO_ON), B.RHO_MAX) ** B.BRAKING_POWER
        np.testing.assert_allclose(Mb, w * np.outer(n, n), rtol=1e-12, atol=1e-12)
        target = min(a_stop, brake / B.BRAKING_SHARE) - ell * c + n @ a_ref
        np.testing.assert_allclose(b, w * target * n, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("case", ["receding", "inactive", "no budget", "far"])
def test_no_term_where_there_is_nothing_to_brake(case):
    g, gap, v, brake, active = np.array([0.0, 0.0, 2.0]), 0.5, 0.5, 0.5, 1.0
    if case == "receding":
        v = -0.5
    elif case == "inactive":
        active = 0.0
    elif case == "no budget":
        brake = 0.0
    else:   # far from the braking curve: rho below RHO_ON
        gap = B.braking_distance(v, brake) / B.RHO_ON * 1.01
    Mb, b = _terms(gap * 2.0, g, -v * 2.0, 0.3, brake, active=active)
    assert not Mb.any() and not b.any()


def test_the_combination_is_the_fabric_without_terms_and_the_law_when_it_dominates():
    rng = np.random.default_rng(1)
    W = rng.normal(size=(4, 4))
    W = W @ W.T + 4 * np.eye(4)
    a_sc, A, d = rng.normal(size=4), rng.normal(size=(3, 4)), rng.normal(size=3)
    zero = (ca.DM.zeros(3, 3), ca.DM.zeros(3), ca.DM(A), ca.DM(d))
    out = np.array(ca.evalf(B.braked(ca.DM(a_sc), ca.DM(W), [zero], 1e-9))).ravel()
    assert np.array_equal(out, a_sc)   # exactly the speed-controlled acceleration
    n, target = np.array([0.6, 0.0, 0.8]), 0.7
    for w, tol in ((1e3, 5e-2), (1e9, 1e-6)):
        term = (ca.DM(w * np.outer(n, n)), ca.DM(w * target * n), ca.DM(A), ca.DM(d))
        out = np.array(ca.evalf(B.braked(ca.DM(a_sc), ca.DM(W), [term], 1e-9))).ravel()
        assert abs(n @ (A @ out + d) - target) < tol   # the gap's acceleration is the law's


def test_every_sphere_of_a_mobile_planner_brakes_and_no_other_planners():
    spec = load_spec("boxer_panda")
    budgets = B.braking_budgets(spec)
    n = sum(s.obstacles for s in spec.collision_spheres)
    assert budgets == [B.BRAKING_SHARE * spec.base.max_acceleration.linear] * n
    assert not any(B.braking_budgets(load_spec("panda")))
    assert not any(B.braking_budgets(dataclasses.replace(spec, conventions="reference", max_acceleration=None)))
    assert B.braking_distance(1.0, 0.5) == pytest.approx(B.BRAKING_MARGIN + 1.0)
    assert B.braking_start(1.0, 0.5) == pytest.approx(B.BRAKING_MARGIN + 1.0 / B.RHO_ON)


def test_a_broad_phase_shorter_than_the_braking_reach_is_refused():
    spec = load_spec("boxer_panda")
    reach = B.braking_start(spec.base.max_velocity.linear, B.braking_budgets(spec)[0])
    with pytest.raises(SpecError, match=r"influence: 0.5 m is less than the 2.05 m at which braking starts"):
        B.braking_budgets(dataclasses.replace(spec, influence=0.5))
    assert any(B.braking_budgets(dataclasses.replace(spec, influence=reach)))


#: the walls across the base's way 6 m ahead (the floor is plane 0): a sphere, a half-space, a box, a capsule
WALL_X = 6.0
WALLS = {"sphere": {"obstacles": ((WALL_X + 0.35, 0.0, 0.35, 0.35),)},
         "plane": {"planes": ((0.0, 0.0, 1.0, 0.0), (-1.0, 0.0, 0.0, -WALL_X))},
         "box": {"boxes": ((WALL_X + 0.1, 0.0, 0.25, 0.1, 0.6, 0.25, 0.0),)},
         "capsule": {"others": (("capsules", ((WALL_X + 0.15, -0.8, 0.25, WALL_X + 0.15, 0.8, 0.25, 0.15),)),)}}


@pytest.fixture(scope="module")
def walls_planner():
    """boxer_panda with a second plane slot and a capsule slot (the walls of WALLS)."""
    path = _build.spec_file("boxer_panda", "boxer_walls", max_planes=2, max_capsules=1)
    return PlannerPolicy(_build.build(path).dir)


@pytest.mark.parametrize("kind", list(WALLS))
def test_the_base_at_top_speed_stops_before_a_wall_of_each_kind(walls_planner, kind):
    """The goal lies behind the wall: the base accelerates to at least 90 % of its top speed and brakes, the
    planner's spheres clear of the wall until it has stopped, and the base never touches it. (Against the plane,
    which rises above the hand, the stopped arm then creeps towards the goal behind it, a quasi-static push of
    the attractor that braking does not act on: its fingers, which the shipped spec's hand sphere leaves out,
    touch the plane, and its spheres come within a few millimetres of it.)"""
    policy = walls_planner
    robot = load_robot_for(policy.spec)
    start = robot_setup(robot, spec=policy.spec).start
    world = {"planes": ((0.0, 0.0, 1.0, 0.0),), **WALLS[kind]}
    sc = Scenario(f"wall_{kind}", tuple(start), (WALL_X + 2.0, 0.0, 0.8), (1.0, 0.0, 0.0), duration=14.0, **world)
    result = Simulator(policy.spec, sc, robot=robot).run(policy)
    v_max = policy.spec.base.max_velocity.linear
    assert np.max(result.u[:, 0]) >= 0.9 * v_max, np.max(result.u[:, 0])
    base = [c for c in result.metrics.contact_pairs if c.link.startswith("boxer_")]
    fingers = {"panda_leftfinger", "panda_rightfinger", "panda_hand"} if kind == "plane" else set()
    assert not base and {c.link for c in result.metrics.contact_pairs} <= fingers, result.metrics.contact_pairs
    peak = int(np.argmax(result.u[:, 0]))
    stopped = peak + int(np.argmax(np.abs(result.u[peak:, 0]) < 0.05))
    assert stopped > peak and result.clearance[:stopped + 1].min() > 0.0
    if kind != "plane":
        assert result.metrics.contact_steps == 0 and result.metrics.min_clearance > 0.0

"""Planning against a perceived field (fabgen/sim/perception.py): a field planner reaches the ring's goals
without contact planning against the field of the ring's spheres at two resolutions, its field is built once
in a static world and again when a primitive moves, and it takes more primitives than the planner has slots."""

from __future__ import annotations

import numpy as np
import pytest

import _build
from fabgen.layout import WorldInputs
from fabgen.sim.episode import run_episode
from fabgen.sim.perception import FieldPolicy, WorldField


def _field_planner():
    return _build.build(_build.spec_file("panda", "panda_field", distance_field=True))


@pytest.mark.parametrize("seed", [0])
def test_the_field_planner_reaches_the_ring_goals_at_two_resolutions(seed):
    """The field of the ring's spheres at 2 cm and 1 cm: both reach the goal with no contact and a clearance
    of the same order (the finer grid's field is closer to the exact distance; the path itself may change)."""
    build = _field_planner()
    runs = {}
    for h in (0.02, 0.01):
        source = WorldField(resolution=h)
        m = run_episode(FieldPolicy(build.dir, source), "ring", seed=seed).metrics
        assert m.success and m.contact_steps == 0 and m.min_clearance > 0.005, (h, m)
        assert source.builds == 1   # the ring is static: one field per episode
        runs[h] = m
    assert abs(runs[0.02].final_distance - runs[0.01].final_distance) < 0.01


def test_the_field_is_rebuilt_only_when_a_primitive_moves():
    source = WorldField(resolution=0.05)
    still = WorldInputs(obstacles=[[0.5, 0.0, 0.4, 0.1, 0.2, 0.0, 0.0, 0.0, 0.0, 0.0]], planes=[[0.0, 0.0, 1.0, 0.0]])
    first = source.field(still)
    # the same place (a new velocity does not move it): the same field
    assert source.field(WorldInputs(obstacles=[[0.5, 0.0, 0.4, 0.1, 0.0, 0.0, 0.0, 0.0, 0.0, 0.3]],
                                    planes=[[0.0, 0.0, 1.0, 0.0]])) is first
    moved = source.field(WorldInputs(obstacles=[[0.55, 0.0, 0.4, 0.1]], planes=[[0.0, 0.0, 1.0, 0.0]]))
    assert moved is not first and source.builds == 2
    p = np.array([[0.5, 0.0, 0.65]])
    assert first.interpolate(p)[0][0] == pytest.approx(0.15, abs=0.01)
    assert moved.interpolate(p)[0][0] == pytest.approx(np.hypot(0.05, 0.25) - 0.1, abs=0.01)


def test_a_field_policy_takes_more_primitives_than_the_planner_has_slots():
    build = _field_planner()
    policy = FieldPolicy(build.dir, WorldField(resolution=0.04))
    assert policy.slots("obstacles") >= 1000 and policy.max_obstacles >= 1000
    rng = np.random.default_rng(8)
    spheres = np.c_[rng.uniform([0.4, -0.6, 0.0], [0.9, 0.6, 1.0], (40, 3)), np.full(40, 0.04)]
    q = np.array([0.0, -1.0, 0.0, -1.501, 0.0, 1.8675, 0.0])
    goal = np.r_[policy.planner.forward_kinematics(q)[:3] + [0.1, 0.0, 0.0], 0.0, 0.0, -1.0]
    status, qddot = policy.step(q, np.zeros(7), goal, WorldInputs(obstacles=spheres), policy.planner.default_params())
    assert status == 0 and np.all(np.isfinite(qddot))
    free = policy.planner.compute(q, np.zeros(7), goal)
    assert np.max(np.abs(qddot - free)) > 1e-6   # the spheres act through the field
    plain = _build.build("panda")
    with pytest.raises(ValueError, match="has no distance field"):
        FieldPolicy(plain.dir, WorldField())

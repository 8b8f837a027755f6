"""Acceptance: the compiled planner with the manual parameters in the paper's scenarios, 10 seeds each.

Measured (compiled planner, manual parameters, goal tolerance 0.05 m, success = reached and no MuJoCo contact):
Panda ring 10/10, Panda table 7/10, UR5 ring 10/10, xArm7 ring 10/10. The three table misses are not the
simulator's: seed 1 puts an obstacle 1.2 cm inside the hand's collision sphere at the goal (the scenario's
0.15 m xy exclusion is smaller than obstacle radius + sphere radius), so the planner stops 5.5 cm short;
seeds 4 and 6 touch obstacles with panda_link5's mesh where the spec's spheres do not cover it (the
wrist-side hump of link5 reaches 0.13 m from the link origin, its sphere 0.08 m). Two more spheres on
panda_link5 (the ``PANDA_LINK5`` variant below) remove every table contact: 8/10.
"""

from __future__ import annotations

from dataclasses import replace

import _build
import numpy as np
import pytest
import yaml

from fabgen.codegen import build_planner
from fabgen.fabric import build_tree
from fabgen.sim.episode import Simulator
from fabgen.sim.metrics import FAILURE_COST
from fabgen.sim.policy import PlannerPolicy, TreePolicy
from fabgen.sim.scenarios import make_scenario
from fabgen.spec import SPECS_DIR, load_robot_for

SEEDS = range(10)
EXTRA_LINK5_SPHERES = [{"link": "panda_link5", "radius": 0.06, "offset": [0, 0.075, 0]},
                       {"link": "panda_link5", "radius": 0.065, "offset": [0, 0.03, -0.16]}]


def _policy(robot: str) -> PlannerPolicy:
    return PlannerPolicy(_build.build(robot, 10).dir)


def _reached_without_contact(policy: PlannerPolicy, scenario: str) -> tuple[int, list]:
    robot = load_robot_for(policy.spec)
    rows = []
    for seed in SEEDS:
        m = Simulator(policy.spec, make_scenario(scenario, robot, seed), robot=robot).run(policy).metrics
        rows.append((seed, m.success, round(m.final_distance, 3), m.contact_steps, m.failure))
    return sum(ok and contacts == 0 and failure is None for _, ok, _, contacts, failure in rows), rows


@pytest.mark.slow
@pytest.mark.parametrize("robot", ["panda", "ur5", "xarm7"])
def test_ring_reached_without_contact(robot):
    n, rows = _reached_without_contact(_policy(robot), "ring")
    assert n >= 8, rows


@pytest.mark.slow
def test_table_panda_with_the_papers_spheres():
    n, rows = _reached_without_contact(_policy("panda"), "table")
    assert n >= 7, rows  # 7/10 measured; see the module docstring for the three misses


@pytest.mark.slow
def test_table_panda_with_link5_covered(tmp_path_factory):
    spec = yaml.safe_load((SPECS_DIR / "panda.yaml").read_text())
    spec["name"] = "panda_link5"
    spec["collision_spheres"] += EXTRA_LINK5_SPHERES
    path = tmp_path_factory.mktemp("spec") / "panda_link5.yaml"
    path.write_text(yaml.safe_dump(spec))
    policy = PlannerPolicy(build_planner(path, out_dir=_build.root() / "panda_link5").dir)
    n, rows = _reached_without_contact(policy, "table")
    assert n >= 8, rows
    assert all(contacts == 0 for *_, contacts, _ in rows), rows


def test_compiled_and_symbolic_planners_drive_the_same_episode():
    compiled = _policy("panda")
    robot = load_robot_for(compiled.spec)
    sim = Simulator(compiled.spec, replace(make_scenario("ring", robot, 2), duration=5.0), robot=robot)
    a = sim.run(compiled)
    b = sim.run(TreePolicy(build_tree(compiled.spec)))
    np.testing.assert_allclose(a.q, b.q, atol=1e-8)
    assert a.metrics.cost == pytest.approx(b.metrics.cost, rel=1e-8)
    assert a.metrics.planner_time_mean < b.metrics.planner_time_mean


def test_planner_failure_is_a_worst_case_episode():
    policy = _policy("panda")
    robot = load_robot_for(policy.spec)
    bad = replace(make_scenario("ring", robot, 0), goal=(np.nan, 0.0, 0.6))  # the C library rejects the input
    r = Simulator(policy.spec, bad, robot=robot).run(policy)
    assert r.metrics.failed and r.metrics.cost == FAILURE_COST and r.metrics.steps == 0
    assert r.metrics.failure == "planner status -2 at step 0" and r.status == -2

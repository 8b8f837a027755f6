"""The base's route (fabgen.sim.route): the map and A* against each kind's exact distance, the footprint's
radius, and the compiled boxer_panda on mobile_blocked, which the reactive planner stalls on: with the route it
reaches the goal without contact on at least 9 of 10 seeds; `fabgen sim` routes it by default."""

from __future__ import annotations

import json

import numpy as np
import pytest

import _build
from fabgen.cli import main
from fabgen.layout import WorldInputs
from fabgen.scenarios.scenario import make_scenario
from fabgen.sim import route as R
from fabgen.sim.episode import Simulator
from fabgen.sim.policy import PlannerPolicy
from fabgen.spec import load_robot_for, load_spec
from fabgen.world import by_port

FLOOR = (0.0, 0.0, 1.0, 0.0)


def _clearance(world: WorldInputs, points: np.ndarray) -> np.ndarray:
    """The smallest distance of each (x, y) of ``points`` at the map's heights (independent of the map)."""
    out = np.full(len(points), np.inf)
    for z in R.COLUMN_HEIGHTS:
        p = np.c_[points, np.full(len(points), z)]
        for port in ("obstacles", "boxes"):
            kind = by_port(port)
            for row in kind.rows(getattr(world, port)):
                out = np.minimum(out, kind.distance(p, row))
    return out


def test_a_route_goes_around_a_wall_and_keeps_its_clearance():
    wall = (2.0, 0.0, 0.25, 0.1, 0.8, 0.25, 0.0)
    world = WorldInputs(np.zeros(3), np.zeros(3), planes=[FLOOR], boxes=[wall],
                        obstacles=[(3.0, 1.6, 0.3, 0.3)])
    radius = 0.5
    route = R.plan_route(world, np.zeros(2), np.array([4.0, 0.0]), radius)
    assert route is not None and np.allclose(route.points[0], 0) and np.allclose(route.points[-1], [4.0, 0.0])
    cells = route.points[1:-1]
    assert _clearance(world, cells).min() >= radius + R.ROUTE_MARGIN - R.ROUTE_RESOLUTION   # the map's cells
    assert np.all(np.linalg.norm(np.diff(route.points[:-1], axis=0), axis=1) <= R.ROUTE_RESOLUTION * 2 ** 0.5 + 1e-9)
    assert route.length > 4.0 + 0.5   # around, not through
    # the floor does not block; a wall across everything does
    closed = WorldInputs(np.zeros(3), np.zeros(3), planes=[FLOOR, (-1.0, 0.0, 0.0, -2.0)])
    route = R.plan_route(closed, np.zeros(2), np.array([4.0, 0.0]), radius)
    assert route is not None and route.points[-2][0] <= 2.0 - radius - R.ROUTE_MARGIN + R.ROUTE_RESOLUTION


def test_the_route_follows_its_arclength():
    route = R.Route(np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 2.0]]), np.array([0.0, 1.0, 3.0]))
    assert np.allclose(route.at(2.0), [1.0, 1.0]) and np.allclose(route.at(9.0), [1.0, 2.0])
    assert route.project(np.array([1.1, 1.9])) == 3.0 and route.project(np.array([0.9, 0.1]), 0.0, 0.5) == 0.0


def test_the_footprint_radius_holds_the_base_spheres():
    spec = load_spec("boxer_panda")
    desc = spec.base.description
    planned = np.array([spec.base.reference_offset, 0.0])
    expected = max(np.linalg.norm(np.array(c[:2]) - planned) + r for r, c in desc.footprint_spheres)
    assert R.footprint_radius(spec) == pytest.approx(expected)
    with pytest.raises(ValueError, match="a route is for a robot on a mobile base"):
        R.footprint_radius(load_spec("panda"))


@pytest.fixture(scope="module")
def boxer():
    return PlannerPolicy(_build.build("boxer_panda").dir)


def test_mobile_blocked_the_route_reaches_where_the_reactive_planner_stalls(boxer):
    robot = load_robot_for(boxer.spec)
    routed = R.RoutePolicy(boxer)
    clean = []
    for seed in range(10):
        sc = make_scenario("mobile_blocked", robot, seed)
        m = Simulator(boxer.spec, sc, robot=robot).run(routed).metrics
        clean.append(m.success and m.contact_steps == 0)
        if seed < 3:   # the reactive planner stops before the blocker (without contact: it brakes)
            r = Simulator(boxer.spec, sc, robot=robot).run(boxer).metrics
            assert not r.success and r.contact_steps == 0
    assert sum(clean) >= 9, clean


def test_fabgen_sim_routes_mobile_blocked(boxer, tmp_path, capsys):
    assert main(["sim", str(boxer.planner.path), "--scenario", "mobile_blocked", "--seed", "3", "--json",
                 "--out", str(tmp_path)]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["route"]["plans"] >= 1 and info["route"]["handed_over"] and info["metrics"]["success"]
    assert main(["sim", str(boxer.planner.path), "--scenario", "mobile_reach", "--duration", "1", "--json",
                 "--out", str(tmp_path)]) == 0
    assert json.loads(capsys.readouterr().out)["route"] is None   # the paper's scenario: reactive by default

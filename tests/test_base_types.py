"""Base types are strategies (fabgen/bases/): the registry knows the shipped ones, each owns its velocity map,
bounds and simulator commands, and a base type defined in this module alone, a rail (the base slides along its
x axis only: ``u = (v, qdot_arm)``, ``qdot = J u``), builds a planner whose C library equals its CasADi Function,
whose ``base_world_velocity`` is the generated ``J u``, and which drives the arm to a goal along the rail in
MuJoCo without leaving it."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
import yaml

import _build
from fabgen.bases import BASE_JOINTS, BASE_KINDS, BaseType, base_type, register, unregister
from fabgen.bases.diff_drive import j_nh, jdot_nh_u
from fabgen.codegen import build_planner
from fabgen.fabric import build_tree
from fabgen.runtime import Planner
from fabgen.sim import PlannerPolicy, Simulator, c_runner
from fabgen.scenarios.scenario import scenario_from_dict
from fabgen.spec import SPECS_DIR, SpecError, parse_spec


class Rail(BaseType):
    """A base on a rail along its x axis: ``q = (x, y, yaw, q_arm)`` with ``y`` and ``yaw`` held by the rail,
    ``u = (v, qdot_arm)`` and ``J = [e_x, 0, 0; 0, I]`` (``J^T J = I``)."""

    name, order = "rail", 10
    actuated = ("v",)
    velocity_doc = "actuated velocities u = (v [m/s] along the rail, then the arm's joint velocities)"
    doc = {**BaseType.doc, "summary": " * given the state of a base on a rail and its arm, it returns udot.",
           "base": "Mobile base: a rail (the {{ base.model }} base) along x.", "limits": "Base limits: |v|.",
           "command": "then send command[0] to the rail.", "dof": "/** Coordinates. */",
           "n_velocity": "/** Actuated velocities (v, the arm's joints). */", "linear_velocity": "|v|",
           "angular_velocity": "none", "linear_acceleration": "|vdot|", "angular_acceleration": "none",
           "qdot_note": ": u = (v, the arm's joint velocities)", "qddot_note": ": udot", "clip_note": "",
           "command_note": "", "world_velocity": "The base's velocity (v, 0, 0)."}

    def velocity_map(self, q, offset: float):
        import casadi as ca

        n = int(q.shape[0]) if isinstance(q, (ca.SX, ca.DM)) else len(q)
        J = ca.SX.zeros(n, n - 2) if isinstance(q, (ca.SX, ca.DM)) else np.zeros((n, n - 2))
        J[0, 0] = 1
        for i in range(3, n):
            J[i, i - 2] = 1
        return J

    def jdot_u(self, q, u, offset: float):
        import casadi as ca

        return ca.SX.zeros(int(q.shape[0]), 1)

    def velocity_bounds(self, base: Any, joints: list[str]) -> list[tuple[str, float, str]]:
        return [("v", base.max_velocity.linear, "base.max_velocity.linear")]

    def acceleration_bounds(self, base: Any) -> list[float]:
        return [base.max_acceleration.linear]

    def joint_velocity(self, yaw: float, u_base: np.ndarray, offset: float, dt: float) -> np.ndarray:
        return np.array([u_base[0], 0.0, 0.0])

    def measured_velocity(self, yaw_after: float, qvel: np.ndarray, offset: float, dt: float) -> np.ndarray:
        return np.array([qvel[0]])


RAIL = Rail()


@pytest.fixture(scope="module", autouse=True)
def rail_registered():
    """The rail is a base type while this module's tests run, and only then."""
    register(RAIL)
    yield
    unregister(RAIL)


def test_the_registry_holds_every_type_and_refuses_a_clash():
    assert BASE_KINDS == ["fixed", "holonomic", "diff_drive", "rail"]
    assert base_type("rail") is RAIL and register(RAIL) is RAIL
    class Clash(Rail):
        name = "holonomic"

    with pytest.raises(ValueError, match="a base type named 'holonomic' exists already"):
        register(Clash())
    with pytest.raises(KeyError, match="no base type is named 'tracks'; the types are fixed, holonomic"):
        base_type("tracks")
    for name, n_u in (("fixed", 7), ("holonomic", 10), ("diff_drive", 9), ("rail", 8)):
        assert base_type(name).n_velocity(7 if name == "fixed" else 10) == n_u


def test_no_module_outside_the_base_family_names_a_base_type():
    """The layout, tree, manifest, runtime, simulator and templates ask the strategy: no base type's name appears
    in fabgen's code outside fabgen/bases/ (its docstrings and comments aside) or in the templates' logic."""
    import ast
    from pathlib import Path

    root = Path(__file__).parents[1]
    names = {"fixed", "holonomic", "diff_drive"}
    found = []
    for path in (root / "fabgen").rglob("*.py"):
        if path.relative_to(root / "fabgen").parts[0] in ("bases", "robot"):   # robot/: URDF joint type "fixed"
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Compare):
                for c in [node.left, *node.comparators]:
                    if isinstance(c, ast.Constant) and c.value in names:
                        found.append(f"{path.relative_to(root)}:{node.lineno}")
    for path in (root / "templates").glob("*.j2"):
        for i, line in enumerate(path.read_text().splitlines(), 1):
            if any(f'== "{n}"' in line or f'!= "{n}"' in line for n in names):
                found.append(f"{path.relative_to(root)}:{i}")
    assert not found, found


def test_the_differential_drives_map_is_its_own_and_keeps_the_solve_well_posed():
    """J_nh from the strategy: J^T J = diag(1, 1 + l^2, I) >= I, and Jdot u the finite difference of J u."""
    dd = base_type("diff_drive")
    rng = np.random.default_rng(3)
    for _ in range(20):
        q, u, l = rng.normal(size=6), rng.normal(size=5), rng.uniform(0.0, 0.5)
        J = dd.velocity_map(q, l)
        np.testing.assert_allclose(J, j_nh(q, l))
        assert np.linalg.eigvalsh(J.T @ J).min() >= 1 - 1e-12
        e = 1e-6
        qdot = J @ u
        fd = (dd.velocity_map(q + e * qdot, l) - dd.velocity_map(q - e * qdot, l)) @ u / (2 * e)
        np.testing.assert_allclose(dd.jdot_u(q, u, l), fd, atol=1e-8)
        np.testing.assert_allclose(jdot_nh_u(q, u, l), fd, atol=1e-8)
    assert base_type("fixed").velocity_map(np.zeros(7), 0.0) is None
    assert base_type("holonomic").velocity_map(np.zeros(10), 0.0) is None


def _rail_spec(**base):
    data = yaml.safe_load((SPECS_DIR / "boxer_panda_holonomic.yaml").read_text())
    data.update(name="rail_panda", max_obstacles=2)
    data["base"] = {**data["base"], "type": "rail", **base}
    return parse_spec(data, source=SPECS_DIR / "boxer_panda_holonomic.yaml")


def test_a_rail_spec_is_parsed_by_the_strategy():
    spec = _rail_spec()
    assert spec.base.type is RAIL and spec.base.reference_offset == 0.0
    with pytest.raises(SpecError, match="base.reference_offset: only a diff_drive base plans a point ahead of its "
                                        "axle; remove it for a rail base"):
        _rail_spec(reference_offset=0.1)


@pytest.fixture(scope="module")
def rail():
    spec = _rail_spec()
    return build_planner(spec, out_dir=_build.root() / "rail_panda"), build_tree(spec), spec


def test_a_rail_planner_builds_and_equals_casadi(rail):
    res, tree, _ = rail
    planner = Planner(res.dir)
    assert planner.base == "rail" and planner.n_velocity == planner.dof - 2
    assert [v["name"] for v in planner.manifest["velocities"]][:2] == ["v", "panda_joint1"]
    rng = np.random.default_rng(11)
    lo, hi = np.array([-2, -2, -3.0]), np.array([2, 2, 3.0])
    for _ in range(30):
        q = np.r_[rng.uniform(lo, hi), np.array(tree.robot.random_configuration(rng))[3:]]
        u = rng.normal(0.0, 0.3, planner.n_velocity)
        goal = np.r_[q[:2] + rng.uniform(-1, 1, 2), 0.8, 0.0, 0.0, -1.0]
        want = np.array(tree.function(q, u, goal, np.zeros(3), np.zeros(3), *(np.array(k.unused * planner.slots(
            k.port)) for k in planner.kinds), tree.layout.table.manual_vector())[0]).ravel()
        got = planner.compute_ex(q, u, goal).qddot
        np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-9)
        # the generated world velocity is J u: along x only
        np.testing.assert_allclose(planner.base_world_velocity(q, u), [u[0], 0.0, 0.0], atol=1e-15)
    with pytest.raises(ValueError, match=r"qdot has shape \(10,\), expected \(8,\)"):
        planner.compute(q, np.zeros(10), goal)


def test_a_rail_base_drives_to_a_goal_along_the_rail_in_mujoco(rail):
    """A goal 1.2 m ahead along the rail: the base drives there (x grows, the hand gets within 5 cm), never leaving
    the rail (y and yaw at their start, to the servos' rounding)."""
    res, tree, spec = rail
    start = [0.0, 0.0, 0.0, 0.0, -1.0, 0.0, -2.3, 0.0, 1.57, 0.785]
    hand = Planner(res.dir).forward_kinematics(np.array(start))[:3]
    sc = scenario_from_dict({"name": "along", "duration": 12.0, "start": start,
                             "goal": {"position": list(hand + [1.2, 0.0, 0.0]), "direction": [0.0, 0.0, -1.0]}},
                            tree.robot, spec=spec)
    sim = Simulator(spec, sc, robot=tree.robot)
    assert sim.base is not None and sim.base.type is RAIL and sim.n_velocity == len(start) - 2
    r = sim.run(PlannerPolicy(res.dir, spec))
    assert r.q[-1, 0] > 0.8, r.q[-1, :3]
    assert np.max(np.abs(r.q[:, 1:3])) < 1e-6
    assert r.metrics.final_distance < 0.05 and r.distance[-1] < 0.1 * r.distance[0]
    assert r.slip is None and list(BASE_JOINTS) == sim.scene.joint_names[:3]
    # the type has Python formulas only (no BaseType.c_episode): its episodes run in Python, never C guessed at it
    assert r.engine == "python" and RAIL not in c_runner.mobile_bases()

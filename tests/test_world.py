"""The world-kind registry (fabgen.world): every kind's layout facts are consistent, its smooth distance (the
goal-pose search's) is its exact one, its exact one is MuJoCo's distance of the kind's own geom, and its leaf
map's gradient, rate and curvature are the finite differences of its distance; a kind compiles in only where a
spec asks for it, and rows of a kind the planner lacks are refused naming the spec field."""

from __future__ import annotations

import casadi as ca
import mujoco
import numpy as np
import pytest

from fabgen.layout import WorldInputs, planner_layout
from fabgen.world import KINDS, SCENE_KINDS, by_port, compiled_kinds

X_FLOOR = -0.5   # any floor below the sampled distances: the maps are compared away from it


def _sample(kind, rng: np.random.Generator) -> np.ndarray:
    """A slot of ``kind`` in use, at rest."""
    if kind.port == "obstacles":
        row = np.r_[rng.normal(size=3) * 0.3, rng.uniform(0.05, 0.3)]
    elif kind.port == "planes":
        row = np.r_[rng.normal(size=3), rng.normal() * 0.3]
    elif kind.port == "boxes":
        row = np.r_[rng.normal(size=3) * 0.3, rng.uniform(0.05, 0.3, 3), rng.uniform(-np.pi, np.pi)]
    elif kind.port == "capsules":
        a = rng.normal(size=3) * 0.3
        row = np.r_[a, a + rng.normal(size=3) * 0.3, rng.uniform(0.05, 0.2)]
    else:   # pragma: no cover - a new kind adds its sampler here
        raise AssertionError(f"no sampler for {kind}")
    return np.r_[row, np.zeros(kind.stride - len(row))]


def test_the_registry_is_consistent():
    assert [k.port for k in KINDS][:3] == ["obstacles", "planes", "boxes"]
    assert [k.order for k in KINDS] == sorted(k.order for k in KINDS)
    for k in KINDS:
        assert by_port(k.port) is k
        assert len(k.fields) == len(k.unused) == k.stride, k
        # a kind of obstacles has a slot count; a per-sphere kind's slots follow the spheres (a flag)
        assert k.count == f"n_{k.port}" and (k.spec_field == f"max_{k.port}") != k.per_sphere
        assert not k.in_use(np.array(k.unused)[None]).any(), f"{k}: its unused row is in use"
    with pytest.raises(KeyError, match="no world kind has the port 'cones'; the kinds are obstacles"):
        by_port("cones")
    assert [k.port for k in compiled_kinds({})] == ["obstacles", "planes", "boxes"]
    assert [k.port for k in compiled_kinds({"capsules": 1})] == ["obstacles", "planes", "boxes", "capsules"]


@pytest.mark.parametrize("port", [k.port for k in SCENE_KINDS])
def test_smooth_distance_is_the_exact_one(port):
    kind = by_port(port)
    p_sym, row_sym = ca.SX.sym("p", 3), ca.SX.sym("row", kind.stride)
    smooth = ca.Function("d", [p_sym, row_sym], [kind.smooth_distance(p_sym, row_sym)])
    rng = np.random.default_rng(SCENE_KINDS.index(kind) + 11)
    for _ in range(200):
        row, p = _sample(kind, rng), rng.normal(size=3) * 0.5
        assert float(smooth(p, row)) == pytest.approx(float(kind.distance(p, row)), abs=2e-6)


def _mujoco_distance(kind, row, p: np.ndarray, r: float) -> float:
    """MuJoCo's distance between a sphere geom (radius r at p) and the kind's geom of ``row``."""
    spec = mujoco.MjSpec()
    spec.worldbody.add_geom(type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[r, 0, 0], pos=p)
    kind.add_geom(spec.worldbody, "slot", row)
    m = spec.compile()
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    return mujoco.mj_geomDistance(m, d, 0, 1, 10.0, None)


@pytest.mark.parametrize("port", [k.port for k in SCENE_KINDS])
def test_distance_is_mujocos_distance_of_the_kinds_geom(port):
    """Outside the obstacle, the kind's signed distance minus a sphere's radius is MuJoCo's sphere-geom distance
    (MuJoCo's distances are exact for these pairs; its penetration depths are not compared)."""
    kind = by_port(port)
    rng = np.random.default_rng(SCENE_KINDS.index(kind) + 23)
    compared = 0
    for _ in range(120):
        row, p, r = _sample(kind, rng), rng.normal(size=3) * 0.6, rng.uniform(0.02, 0.1)
        gap = float(kind.distance(p, row)) - r
        if gap < 1e-3:
            continue
        assert _mujoco_distance(kind, row, p, r) == pytest.approx(gap, abs=1e-6)
        compared += 1
    assert compared > 40


def _leaf_map(kind):
    p, pdot, slot, r = ca.SX.sym("p", 3), ca.SX.sym("pdot", 3), ca.SX.sym("slot", kind.stride), ca.SX.sym("r")
    m = kind.leaf_map(p, pdot, slot, r, X_FLOOR)
    return ca.Function("map", [p, pdot, slot, r], [m.active, m.x_raw, m.x, m.g, m.xdot, m.curvature])


@pytest.mark.parametrize("port", [k.port for k in SCENE_KINDS])
def test_leaf_map_against_finite_differences(port):
    """At rest: ``g = dx/dp``, ``xdot = g . pdot`` and the curvature is ``d^2 x / dt^2`` along ``p + pdot t``,
    by central differences of the map's own ``x`` (where the nearest feature does not change within the step);
    an unused slot is inactive."""
    kind = by_port(port)
    fn = _leaf_map(kind)
    rng = np.random.default_rng(SCENE_KINDS.index(kind) + 37)
    e, checked = 1e-5, 0
    for _ in range(150):
        row, p, pdot, r = _sample(kind, rng), rng.normal(size=3) * 0.6, rng.normal(size=3), rng.uniform(0.03, 0.1)
        active, x_raw, _, g, xdot, curv = (np.array(v).ravel() for v in fn(p, pdot, row, r))
        if float(kind.distance(p, row)) < 1e-2:
            continue    # inside or at the surface: the leaf's floor, not the distance
        x = lambda pp: float(fn(pp, pdot, row, r)[1])   # noqa: E731
        g_fd = np.array([(x(p + e * ei) - x(p - e * ei)) / (2 * e) for ei in np.eye(3)])
        c_fd = (x(p + e * pdot) - 2 * x_raw[0] + x(p - e * pdot)) / e ** 2
        c_fd2 = (x(p + 2 * e * pdot) - 2 * x_raw[0] + x(p - 2 * e * pdot)) / (2 * e) ** 2
        if abs(c_fd - c_fd2) > 1e-3 * (1 + abs(c_fd)):
            continue    # the nearest feature changes within the step (a box's or capsule's edge)
        assert active[0] == 1
        np.testing.assert_allclose(g, g_fd, atol=1e-7)
        assert xdot[0] == pytest.approx(g @ pdot, abs=1e-12)
        assert curv[0] == pytest.approx(c_fd, abs=2e-3 * (1 + abs(c_fd)))
        checked += 1
    assert checked > 60
    assert float(fn(np.zeros(3), np.ones(3), np.array(kind.unused), 0.05)[0]) == 0


def test_a_moving_capsule_is_a_capsule_in_its_own_frame():
    """The capsule's map lives in its frame: its rate is ``g . (pdot - v)``, its frame's acceleration the slot's,
    and its curvature carries the static share of a moving sphere (1 at rest)."""
    kind = by_port("capsules")
    p, pdot, slot, r = ca.SX.sym("p", 3), ca.SX.sym("pdot", 3), ca.SX.sym("slot", kind.stride), ca.SX.sym("r")
    m = kind.leaf_map(p, pdot, slot, r, X_FLOOR)
    fn = ca.Function("map", [p, pdot, slot, r], [m.x_raw, m.g, m.xdot, m.a_ref])
    rng = np.random.default_rng(41)
    for _ in range(50):
        row = _sample(kind, rng)
        row[7:10], row[10:13] = rng.normal(size=3), rng.normal(size=3)
        pp, v, rr = rng.normal(size=3), rng.normal(size=3), 0.05
        x0, g, xdot, a_ref = (np.array(o).ravel() for o in fn(pp, v, row, rr))
        # x along t: the point moves with pdot, the capsule with its velocity
        e = 1e-6
        moved = lambda t: row + np.r_[row[7:10] * t, row[7:10] * t, np.zeros(7)]   # noqa: E731
        x_t = [float(fn(pp + v * t, v, moved(t), rr)[0]) for t in (-e, e)]
        assert xdot[0] == pytest.approx((x_t[1] - x_t[0]) / (2 * e), abs=1e-5)
        np.testing.assert_array_equal(a_ref, row[10:13])


def test_a_kind_compiles_in_only_where_a_spec_asks_for_it():
    plain = planner_layout(7, 3, 6, 1, 4)
    assert [p.name for p in plain.inputs][5:] == ["obstacles", "planes", "boxes", "params"]
    assert plain.slots("capsules") == 0 and "max_capsules" not in plain.to_dict()
    with_capsules = planner_layout(7, 3, 6, 1, 4, slots={"capsules": 2})
    assert [p.name for p in with_capsules.inputs][5:] == ["obstacles", "planes", "boxes", "capsules", "params"]
    assert with_capsules.input("capsules").size == 26 and with_capsules.to_dict()["max_capsules"] == 2
    with pytest.raises(ValueError, match="slots: planes has its own argument"):
        planner_layout(7, 3, 6, slots={"planes": 1})
    # rows of a kind the layout has no slots for are refused, naming the spec field
    with pytest.raises(ValueError, match="1 capsules given but the planner has no capsules slots; rebuild it with "
                                         "max_capsules in the spec"):
        WorldInputs(capsules=[[0, 0, 0, 1, 0, 0, 0.1]]).packed(plain)
    packed = WorldInputs(capsules=[[0, 0, 0, 1, 0, 0, 0.1]]).packed(with_capsules)
    np.testing.assert_array_equal(packed["capsules"][:13], [0, 0, 0, 1, 0, 0, 0.1] + [0] * 6)
    np.testing.assert_array_equal(packed["capsules"][13:], by_port("capsules").unused)
    with pytest.raises(TypeError, match="WorldInputs got cones; the world kinds are obstacles, planes, boxes"):
        WorldInputs(cones=[])


def test_the_readme_lists_every_kind():
    """The README's table of world kinds has one row per kind with its port, count, fields and spec field."""
    from pathlib import Path

    text = (Path(__file__).parents[1] / "README.md").read_text()
    rows = [line for line in text.splitlines() if line.startswith("| ") and "`n_" in line]
    assert len(rows) == len(KINDS)
    for kind, row in zip(KINDS, rows):
        cells = [c.strip() for c in row.strip("|").split("|")]
        assert cells[0] == kind.name and cells[1] == f"`{kind.port}`, `{kind.count}`"
        assert cells[2].split(" (")[0] == ", ".join(kind.fields) and cells[3] == f"`{kind.spec_field}`"

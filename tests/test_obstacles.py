"""The obstacle family's staged evaluation (:mod:`fabgen.fabric.leaves.obstacles`) and the leaf gates.

* **Gates.** Where the family's energy vanishes on receding leaves (the default switch
  ``s(xdot) = -0.5 (sgn(xdot) - 1)``), each world kind has a parameter-free gate
  ``(p, pdot, slot, r) -> (approach, contact, x)`` and the C library skips the leaf where ``approach = 0``. That is
  exact only if the skipped leaf's outputs ``M3, f3, f_le3, L, E`` are exact zeros and its ``contact`` and ``x`` are
  the gate's: checked on seeded random inputs of every kind (receding, approaching, inactive slots, penetration,
  moving obstacles whose own velocity gives ``xdot = g . (pdot - odot)`` and ``g . pdot`` opposite signs), and the
  gate's ``approach`` against the signs of the directional derivatives of the numpy distances
  (:mod:`fabgen.geometry`).
* **Which families get gates**: the default energy vanishes when receding, an energy without the switch does not
  (no gate).
* **Sums**: :meth:`ObstacleLeaves.sphere_sums` (each kind's leaf mapped over its slots) against a numpy loop over
  the slots calling the leaf function per slot, at a seeded state of the Panda tree.
* **A planner without gates**: a custom (non-switched) obstacle energy builds a C library whose leaves are never
  skipped, and its output equals the tree's CasADi Function (1e-9).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import casadi as ca
import numpy as np
import pytest

import _build
from fabgen.codegen import build_planner
from fabgen.fabric import build_tree
from fabgen.fabric.context import TaskPoint, TreeContext, World
from fabgen.fabric.leaves.distance import (GATE_OUTPUTS, LEAF_OUTPUTS, NO_DISTANCE, kind_leaf_function,
                                            sphere_distance_function)
from fabgen.fabric.leaves.obstacles import SUM_FIELDS, SUM_SIZE, ObstacleLeaves, sum_offsets
from fabgen.world import by_port, compiled_kinds
from fabgen.layout import BOX_STRIDE, OBSTACLE_STRIDE, PLANE_STRIDE
from fabgen.runtime import Planner, Status
from fabgen.spec import LeafFormulas, load_spec

sphere_distance, plane_distance, box_distance = (by_port(p).distance for p in ("obstacles", "planes", "boxes"))
#: the world kinds of a planner without optional kinds: (port, leaf function factory)
KINDS = [(k.port, lambda fam, gate=False, k=k: kind_leaf_function(fam, k, gate)) for k in compiled_kinds({})]


def plane_distance_function(fam, gate=False):
    return kind_leaf_function(fam, by_port("planes"), gate)


def box_distance_function(fam, gate=False):
    return kind_leaf_function(fam, by_port("boxes"), gate)

#: an obstacle energy that obeys the rules of fabrics (non-negative, 2-homogeneous in xdot, convex) but has no
#: switch: a receding leaf keeps its metric, so no gate may skip it
UNSWITCHED_ENERGY = "k_fin_col / x**beta_fin_col * xdot**2"
#: the leaf outputs a gate's approach = 0 declares to be exact zeros (contact and x are the gate's own)
ZERO_WHEN_RECEDING = ("M3", "f3", "f_le3", "L", "E")
#: samples per kind of the gate test
N_GATE = 4000


@dataclasses.dataclass
class Sample:
    """Leaf inputs of one kind, one row per sample, and what numpy knows about them."""

    p: np.ndarray        # (n, 3) collision sphere centres
    pdot: np.ndarray     # (n, 3) their velocities
    slot: np.ndarray     # (n, stride) the world slots
    r: np.ndarray        # (n,) collision sphere radii
    params: np.ndarray   # (n, N_PARAMS)
    active: np.ndarray   # (n,) the slot is in use (not disabled)
    #: (points (m, 3), one slot row) -> the signed distance of the points to the slot's obstacle [m]
    distance: Callable[[np.ndarray, np.ndarray], np.ndarray]
    #: (n, 3) the velocity of the sphere relative to the obstacle (pdot - odot; pdot for static geometry)
    v_rel: np.ndarray


def _common(rng: np.random.Generator, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Sphere centres, velocities (10 % at rest), radii and Table 1 parameters."""
    p = rng.uniform(-0.8, 0.8, (n, 3))
    pdot = rng.normal(0.0, 0.5, (n, 3)) * (rng.uniform(size=(n, 1)) > 0.1)
    return p, pdot, rng.uniform(0.04, 0.12, n), _build.random_params(rng, n)


def _unit(rng: np.random.Generator, n: int) -> np.ndarray:
    v = rng.normal(size=(n, 3))
    return v / np.linalg.norm(v, axis=1, keepdims=True)


def _spheres(rng: np.random.Generator, n: int) -> Sample:
    """Moving sphere obstacles at centre distances 0 .. 3 (r + r_o) (penetration included, some centred on the
    sphere), 15 % disabled (radius <= 0), 30 % at rest, the others moving at up to ~1.5 m/s, so that the
    obstacle's own velocity often reverses the sign of the approach."""
    p, pdot, r, params = _common(rng, n)
    r_o = rng.uniform(0.03, 0.2, n)
    active = rng.uniform(size=n) > 0.15
    r_o[~active] = rng.choice([0.0, -0.0, -1e-300, -0.1], (~active).sum())
    gap = rng.uniform(0.0, 3.0, n) * (r + np.abs(r_o))
    gap[rng.uniform(size=n) < 0.02] = 0.0                        # centred on the collision sphere
    o = p - _unit(rng, n) * gap[:, None]
    odot = rng.normal(0.0, 0.6, (n, 3)) * (rng.uniform(size=(n, 1)) > 0.3)
    slot = np.c_[o, r_o, odot, rng.normal(0.0, 1.0, (n, 3))]
    assert slot.shape[1] == OBSTACLE_STRIDE
    return Sample(p, pdot, slot, r, params, active, sphere_distance, pdot - odot)


def _planes(rng: np.random.Generator, n: int) -> Sample:
    """Planes of any normal length and direction, the sphere's centre from 1.5 radii below to 4 radii above
    (penetration included), 10 % disabled (zero normal)."""
    p, pdot, r, params = _common(rng, n)
    u = _unit(rng, n)
    length = rng.uniform(0.5, 2.0, n)
    height = rng.uniform(-1.5, 4.0, n) * r                       # n_hat . p - d_hat
    d = (np.sum(u * p, axis=1) - height) * length
    normal = u * length[:, None]
    active = rng.uniform(size=n) > 0.1
    normal[~active] = 0.0
    slot = np.c_[normal, d]
    assert slot.shape[1] == PLANE_STRIDE
    return Sample(p, pdot, slot, r, params, active, plane_distance, pdot)


def _boxes(rng: np.random.Generator, n: int) -> Sample:
    """Yawed boxes around the sphere's centre, which lies up to 3 radii outside the box on each axis (faces,
    edges, corners) or inside it (penetration); 10 % disabled (a half extent <= 0)."""
    p, pdot, r, params = _common(rng, n)
    h = rng.uniform(0.02, 0.2, (n, 3))
    yaw = rng.uniform(-np.pi, np.pi, n)
    b = rng.uniform(-1.0, 1.0, (n, 3)) * (h + 3.0 * r[:, None])  # the centre in the box frame
    c, s = np.cos(yaw), np.sin(yaw)
    centre = p - np.c_[c * b[:, 0] - s * b[:, 1], s * b[:, 0] + c * b[:, 1], b[:, 2]]
    active = rng.uniform(size=n) > 0.1
    off = np.flatnonzero(~active)
    h[off, rng.integers(0, 3, off.size)] = rng.choice([0.0, -0.0, -0.05], off.size)
    slot = np.c_[centre, h, yaw]
    assert slot.shape[1] == BOX_STRIDE
    return Sample(p, pdot, slot, r, params, active, box_distance, pdot)


#: kind -> (leaf factory, sampler)
GATE_KINDS = {"moving sphere": (lambda fam, gate=False: sphere_distance_function(fam, moving=True, gate=gate),
                                _spheres),
              "plane": (plane_distance_function, _planes),
              "box": (box_distance_function, _boxes)}


def _evaluate(fn: ca.Function, args: list[np.ndarray]) -> dict[str, np.ndarray]:
    """``fn`` on every row of the argument arrays: {output name: (n, size) dense array, each output
    column-major}."""
    n = args[0].shape[0]
    outs = fn.map(n)(*(np.asarray(a, dtype=float).reshape(n, -1).T for a in args))
    outs = outs if isinstance(outs, tuple) else (outs,)
    result = {}
    for i, o in enumerate(outs):
        rows, cols = fn.size_out(i)
        result[fn.name_out(i)] = np.array(ca.densify(o)).reshape(rows, n, cols).transpose(1, 2, 0).reshape(n, -1)
    return result


def _directional_sign(s: Sample, v: np.ndarray) -> np.ndarray:
    """The sign of the derivative of the numpy distance along ``v`` (+1, -1), 0 where it is not clear-cut
    (|slope| < 1e-3 |v|, one-sided slopes that disagree: a kink, or a disabled slot)."""
    out = np.zeros(len(s.p))
    step = 1e-7
    for i in np.flatnonzero(s.active):
        speed = np.linalg.norm(v[i])
        if speed == 0.0:
            continue
        e = v[i] / speed * step
        d0, d_plus, d_minus = s.distance(np.stack([s.p[i], s.p[i] + e, s.p[i] - e]), s.slot[i])
        fwd, bwd = (d_plus - d0) / step, (d0 - d_minus) / step
        if abs(fwd - bwd) < 1e-4 and min(abs(fwd), abs(bwd)) > 1e-3:
            out[i] = np.sign(fwd)
    return out


@pytest.mark.parametrize("kind", list(GATE_KINDS))
def test_gate_says_approach_0_only_where_the_leaf_is_exactly_zero(kind):
    """Wherever the gate's approach is 0 the leaf's M3, f3, f_le3, L and E are exact zeros and its contact and x
    are the gate's (so skipping the leaf in C changes nothing); wherever it is 1 the gate's contact and x are the
    leaf's too. The gate's approach is 0 exactly for the disabled slots and for leaves receding both in the
    obstacle's frame (xdot > 0) and at rest (g . pdot > 0), by the signs of the numpy distance's directional
    derivatives; every case occurs in the sample (4000 seeded inputs per kind)."""
    fam = ObstacleLeaves()
    factory, sampler = GATE_KINDS[kind]
    gate_fn, leaf_fn = factory(fam, gate=True), factory(fam)
    assert gate_fn.n_in() == 4 and [gate_fn.name_out(i) for i in range(3)] == GATE_OUTPUTS
    s = sampler(np.random.default_rng(sorted(GATE_KINDS).index(kind) + 131), N_GATE)
    gate = _evaluate(gate_fn, [s.p, s.pdot, s.slot, s.r])
    leaf = _evaluate(leaf_fn, [s.p, s.pdot, s.slot, s.r, s.params])
    assert set(leaf) == set(LEAF_OUTPUTS)
    approach = gate["approach"][:, 0]
    assert set(np.unique(approach)) == {0.0, 1.0}
    skipped, evaluated = approach == 0.0, approach == 1.0
    assert 0.1 * N_GATE < skipped.sum() < 0.9 * N_GATE, skipped.sum()

    # the skipped leaves: exact zeros, and the gate's contact and distance
    for name in ZERO_WHEN_RECEDING:
        bad = np.flatnonzero(skipped & np.any(leaf[name] != 0.0, axis=1))
        assert bad.size == 0, (f"{kind}: the gate skips leaves whose {name} is not 0", bad[:5], leaf[name][bad[:5]],
                               s.p[bad[:5]], s.pdot[bad[:5]], s.slot[bad[:5]], s.r[bad[:5]])
    np.testing.assert_array_equal(leaf["contact"], gate["contact"])
    np.testing.assert_array_equal(leaf["x"], gate["x"])

    # disabled slots are skipped, with no contact and the distance of no obstacle
    assert np.all(skipped[~s.active])
    np.testing.assert_array_equal(gate["contact"][~s.active], 0.0)
    np.testing.assert_array_equal(gate["x"][~s.active], NO_DISTANCE)

    # approach against the signs of the independent distance's derivatives along pdot - odot and pdot
    sign_rel, sign_rest = _directional_sign(s, s.v_rel), _directional_sign(s, s.pdot)
    clear = s.active & (sign_rel != 0) & (sign_rest != 0)
    expected = ~((sign_rel > 0) & (sign_rest > 0))
    assert clear.sum() > 0.5 * N_GATE, clear.sum()
    wrong = np.flatnonzero(clear & (expected != evaluated))
    assert wrong.size == 0, (f"{kind}: the gate's approach contradicts the distance's derivatives", wrong[:5])

    # every case ran: receding and approaching leaves, penetration, and (moving obstacles) both sign reversals
    assert (clear & ~expected).sum() > 0 and (clear & expected).sum() > 0
    contact = s.active & (gate["contact"][:, 0] == 1.0)
    assert contact.sum() > 0 and (contact & skipped).sum() > 0 and (contact & evaluated).sum() > 0
    # where the gate lets a leaf through, that leaf is not a zero one (the zero check above is not vacuous)
    assert np.mean(np.any(leaf["M3"][evaluated & s.active] != 0.0, axis=1)) > 0.5
    if kind == "moving sphere":
        # receding in the obstacle's frame, approaching at rest: evaluated (L = 0, but the at-rest E is not)
        flipped = clear & (sign_rel > 0) & (sign_rest < 0)
        # approaching in the obstacle's frame, receding at rest: evaluated (metric and repulsion)
        chased = clear & (sign_rel < 0) & (sign_rest > 0)
        assert flipped.sum() > 20 and chased.sum() > 20, (flipped.sum(), chased.sum())
        assert np.all(evaluated[flipped | chased])
        np.testing.assert_array_equal(leaf["L"][flipped], 0.0)
        assert np.all(np.any(leaf["E"][flipped] != 0.0, axis=1))
        assert np.all(leaf["L"][chased] > 0.0)


def test_vanishes_receding_decides_the_gates():
    """The default obstacle energy (the switch) vanishes when receding, so every world kind gets a gate; an
    energy without the switch does not (a receding leaf keeps its metric), so no kind gets one."""
    world = World(list(zip(compiled_kinds({}), (ca.SX.sym("o", OBSTACLE_STRIDE, 2), ca.SX.sym("pl", PLANE_STRIDE, 1),
                                                 ca.SX.sym("b", BOX_STRIDE, 3)))))
    default = ObstacleLeaves()
    assert default.vanishes_receding is True
    assert ObstacleLeaves(LeafFormulas(geometry=None, energy=None)).vanishes_receding is True
    kinds = [kind for kind, _ in KINDS]
    got = default.slot_functions(world)
    assert [k for k, _, _ in got] == kinds
    assert all(gate is not None and gate.n_in() == 4 for _, _, gate in got)

    plain = ObstacleLeaves(LeafFormulas(geometry=None, energy=UNSWITCHED_ENERGY))
    assert plain.vanishes_receding is False
    got = plain.slot_functions(world)
    assert [k for k, _, _ in got] == kinds and all(gate is None for _, _, gate in got)
    # and rightly so: that energy's receding leaf is not zero
    leaf = sphere_distance_function(plain, moving=True)
    out = leaf([0.5, 0, 0], [0.3, 0, 0], [0, 0, 0, 0.1, 0, 0, 0, 0, 0, 0], 0.1, _build.random_params(
        np.random.default_rng(0), 1)[0])
    assert float(out[0][0, 0]) > 0.0 and float(out[3]) > 0.0
    # a kind without slots gets no function at all
    empty = World(list(zip(compiled_kinds({}), (ca.SX(OBSTACLE_STRIDE, 0), ca.SX.sym("pl", PLANE_STRIDE, 1),
                                                 ca.SX(BOX_STRIDE, 0)))))
    assert [k for k, _, _ in default.slot_functions(empty)] == ["planes"]


def _slot_rows(rng: np.random.Generator, centres: list[np.ndarray], n_obst: int, n_planes: int,
               n_boxes: int) -> dict[str, np.ndarray]:
    """World slots near the collision spheres (so that many leaves are active and some in contact), one of
    each family disabled."""
    def pick() -> np.ndarray:
        return centres[rng.integers(len(centres))]

    obst = np.array([np.r_[pick() + rng.normal(0, 0.12, 3), rng.uniform(0.05, 0.15), rng.normal(0, 0.4, 3),
                           rng.normal(0, 1.0, 3)] for _ in range(n_obst)])
    obst[-1, 3] = 0.0
    planes = np.array([np.r_[np.array([0.1, -0.2, 1.0]) * 1.3, 1.3 * (pick()[2] - 0.05)] for _ in range(n_planes)])
    boxes = np.array([np.r_[pick() + rng.normal(0, 0.1, 3), rng.uniform(0.03, 0.12, 3), rng.uniform(-3, 3)]
                      for _ in range(n_boxes)])
    boxes[-1, 4] = -0.01
    return {"obstacles": obst, "planes": planes, "boxes": boxes}


def test_sphere_sums_equal_a_loop_over_the_slots(panda_tree):
    """At a seeded state of the Panda tree (3 obstacle, 1 plane, 4 box slots, one of each disabled, moving
    obstacles): each column of sphere_sums is, for the obstacle sphere of that column, the numpy sum over every
    slot of every kind of the leaf function's outputs (contacts counted), with the smallest distance kept."""
    tree = panda_tree
    spec, lay = tree.spec, tree.layout
    rng = np.random.default_rng(2024)
    q = np.array([0.1, -0.4, 0.2, -2.0, 0.1, 1.8, 0.7]) + rng.normal(0, 0.2, 7)
    qdot = rng.normal(0, 0.8, 7)
    points, _ = (np.array(v) for v in tree.stages.kinematics(q, qdot))
    spheres = [k for k, s in enumerate(spec.collision_spheres) if s.obstacles]
    assert [k for k, _ in tree.stages.obstacle_spheres] == spheres
    centres = [points[:3, k] for k in spheres]
    rows = _slot_rows(rng, centres, lay.slots("obstacles"), lay.slots("planes"), lay.slots("boxes"))
    params = _build.random_params(rng, 1)[0]

    # sphere_sums on symbols of the world, the sphere points and the parameters
    sym = {kind: ca.SX.sym(kind, stride, rows[kind].shape[0])
           for kind, stride in (("obstacles", OBSTACLE_STRIDE), ("planes", PLANE_STRIDE), ("boxes", BOX_STRIDE))}
    world = World([(k, sym[k.port]) for k in compiled_kinds({})])
    P = ca.SX.sym("P", 6, len(spec.collision_spheres))
    dof = tree.robot.dof
    pts = [TaskPoint(P[:3, k], P[3:6, k], ca.SX.zeros(3, dof), ca.SX.zeros(3)) for k in range(P.shape[1])]
    th = ca.SX.sym("params", len(params))
    fam = ObstacleLeaves(spec.formulas.get("obstacles"))
    ctx = TreeContext(tree.robot, spec, ca.SX.sym("q", dof), ca.SX.sym("qdot", dof), th, world, pts)
    sums_fn = ca.Function("sums", [P, *sym.values(), th], [fam.sphere_sums(pts, ctx, fam.slot_functions(world))])
    sums = np.array(sums_fn(points[:, :len(spec.collision_spheres)], *(rows[k].T for k in sym), params))
    assert sums.shape == (SUM_SIZE, len(spheres))

    # the loop: every slot of every kind, the leaf function called once per slot
    at = sum_offsets()
    leaves = {kind: factory(fam) for kind, factory in KINDS}
    n_active = 0
    for col, k in enumerate(spheres):
        want = {name: np.zeros(size) for name, size, _ in SUM_FIELDS}
        want["x"] = np.array([NO_DISTANCE])
        for kind, leaf in leaves.items():
            for row in rows[kind]:
                out = dict(zip(LEAF_OUTPUTS, (np.array(ca.densify(o)).ravel(order="F")
                                              for o in leaf(points[:3, k], points[3:, k], row,
                                                            spec.collision_spheres[k].radius, params))))
                n_active += bool(np.any(out["M3"] != 0))
                for name, _, reduction in SUM_FIELDS:
                    want[name] = np.minimum(want[name], out[name]) if reduction == "min" else want[name] + out[name]
        for name, size, reduction in SUM_FIELDS:
            got = sums[at[name]:at[name] + size, col]
            if reduction == "min":
                np.testing.assert_array_equal(got, want[name], err_msg=f"sphere {k}: {name}")
            else:
                scale = max(1.0, np.abs(want[name]).max())
                np.testing.assert_allclose(got, want[name], rtol=1e-12, atol=1e-12 * scale,
                                           err_msg=f"sphere {k}: {name}")
    # the state is a meaningful one: many active leaves, a contact, a distance below that of no obstacle
    assert n_active >= 10, n_active
    assert sums[at["contact"]].sum() >= 1 and sums[at["x"]].max() < NO_DISTANCE


def test_planner_with_an_unswitched_energy_builds_without_gates_and_equals_casadi(tmp_path):
    """A Panda planner with a custom obstacle energy without the switch (1 obstacle, 1 plane, 1 box slot):
    the manifest lists no gate, the C wrapper calls none, and on 60 seeded states of the dynamic world its
    output equals the tree's CasADi Function (1e-9), receding leaves included."""
    spec = dataclasses.replace(load_spec("panda"), name="panda_plain",
                               formulas={"obstacles": LeafFormulas(geometry=None, energy=UNSWITCHED_ENERGY)})
    res = build_planner(spec, out_dir=tmp_path / "plain", max_obstacles=1, max_planes=1, max_boxes=1)
    planner = Planner(res.dir)
    leaves = planner.manifest["codegen"]["leaves"]
    assert [x["port"] for x in leaves] == ["obstacles", "planes", "boxes"]
    assert all(x["gate"] is None for x in leaves), leaves
    # no gate function is generated, and the wrapper's slot loop calls none
    assert "_gate(" not in res.c_source.read_text() and "_gate(" not in (res.dir / "panda_plain.c").read_text()

    tree = build_tree(dataclasses.replace(spec, max_obstacles=1, max_planes=1, max_boxes=1))
    assert all(gate is None for _, _, gate in tree.stages.leaves)
    n = 60
    st = _build.random_states(planner.manifest, n, seed=4321)
    ref = _build.evaluate_tree(tree, st)
    assert all(np.all(np.isfinite(v)) for v in ref.values())
    b = planner.compute_batch(st["q"], st["qdot"], st["goal"], st["obstacles"], st["params"],
                              goal_velocity=st["goal_velocity"], goal_acceleration=st["goal_acceleration"],
                              planes=st["planes"], boxes=st["boxes"])
    contact = ref["contact"][:, 0] > 0.5
    np.testing.assert_array_equal(b.status, np.where(contact, Status.CONTACT, Status.OK))
    err = np.max(np.abs(b.qddot - ref["qddot"]) / np.maximum(1.0, np.abs(ref["qddot"])))
    assert err <= 1e-9, err
    for name in planner.diagnostic_names:
        np.testing.assert_allclose(b.diagnostic(name), ref[name][:, 0], rtol=1e-9, atol=1e-9, err_msg=name)
    # the energy matters: the default (switched) tree gives another output on the same states
    switched = _build.evaluate_tree(build_tree(dataclasses.replace(load_spec("panda"), max_obstacles=1,
                                                                   max_planes=1, max_boxes=1)), st)
    assert np.max(np.abs(switched["qddot"] - ref["qddot"])) > 1e-6

"""The ctypes Planner: calls, argument checks, status codes, threads, batch, refusal of mismatched libraries."""

from __future__ import annotations

import ctypes
import hashlib
import json
import shutil
import threading

import numpy as np
import pytest

import _build
from conftest import PANDA_Q0
from fabgen.codegen.manifest import STATUS_CODES
from fabgen.layout import UNUSED_BOX, UNUSED_OBSTACLE, UNUSED_PLANE, WorldInputs
from fabgen.params import N_PARAMS, PARAM_NAMES, manual_vector
from fabgen.runtime import Planner, PlannerError, PlannerLoadError, Status


Q0 = PANDA_Q0


def test_entry_points_agree(planner, goal):
    qd = np.linspace(-0.3, 0.3, 7)
    obs = np.array([[0.5, 0.1, 0.5, 0.08], [0.2, -0.4, 0.3, 0.1]])
    a = planner.compute(Q0, qd, goal, obs)
    status, b = planner.try_compute(Q0, qd, goal, obs)
    ex = planner.compute_ex(Q0, qd, goal, obs)
    batch = planner.compute_batch(Q0[None], qd[None], goal, obs)
    buf = planner.buffers()
    buf.q[:], buf.qdot[:], buf.goal[:] = Q0, qd, goal
    buf.obstacles[:2, :4] = obs
    buf.n_obstacles = 2
    assert buf.step() == 0 and status == 0 and ex.ok and batch.ok
    for other in (b, ex.qddot, batch.qddot[0], buf.qddot):
        np.testing.assert_array_equal(a, other)
    assert ex.contact == 0.0 and 0 < ex.min_distance < 1e6 and np.isfinite(ex.beta)
    assert ex.diagnostics == buf.diagnostics_dict()
    out = np.empty(7)
    assert planner.compute(Q0, qd, goal, obs, out=out) is out
    # the obstacle forms: (k, 4) rows at rest, (k, 10) rows with zero motion, lists
    rows = np.hstack([obs, np.zeros((2, 6))])
    np.testing.assert_array_equal(planner.compute(Q0, qd, goal, rows), a)
    np.testing.assert_array_equal(planner.compute(list(Q0), list(qd), list(goal), obs.tolist()), a)
    np.testing.assert_array_equal(planner.step_world(Q0, qd, goal, WorldInputs(obstacles=obs))[1], a)
    # obstacles change the result (of some approaching motion: receding leaves contribute nothing)
    rng = np.random.default_rng(0)
    near = np.array([[*(planner.forward_kinematics(Q0)[:3] + [0.0, 0.0, -0.2]), 0.05]])
    assert any(not np.array_equal(planner.compute(Q0, v, goal, near), planner.compute(Q0, v, goal))
               for v in rng.normal(0, 0.5, (5, 7)))
    # an empty set equals None
    np.testing.assert_array_equal(planner.compute(Q0, qd, goal, np.zeros((0, 4))), planner.compute(Q0, qd, goal))


def test_params_by_vector_and_by_name(planner, goal):
    qd = np.full(7, 0.2)
    base = planner.compute(Q0, qd, goal)
    np.testing.assert_array_equal(planner.compute(Q0, qd, goal, params=manual_vector()), base)
    vec = manual_vector()
    vec[PARAM_NAMES.index("B_max")] = 12.0
    by_vec = planner.compute(Q0, qd, goal, params=vec)
    by_name = planner.compute(Q0, qd, goal, params={"B_max": 12.0})
    np.testing.assert_array_equal(by_vec, by_name)
    assert not np.array_equal(by_vec, base)
    np.testing.assert_array_equal(planner.compute(Q0, qd, goal), base)  # per-call params do not stick
    p2 = Planner(planner.path, params={"B_max": 12.0})
    np.testing.assert_array_equal(p2.compute(Q0, qd, goal), by_vec)
    p2.set_params(None)
    np.testing.assert_array_equal(p2.compute(Q0, qd, goal), base)
    p2.params = vec
    np.testing.assert_array_equal(p2.params, vec)
    # a per-call dict applies over the planner's own params, not over the manual values
    both = vec.copy()
    both[PARAM_NAMES.index("B_min")] = 0.5
    np.testing.assert_array_equal(p2.compute(Q0, qd, goal, params={"B_min": 0.5}),
                                  planner.compute(Q0, qd, goal, params=both))
    np.testing.assert_array_equal(p2.compute_batch(Q0[None], qd[None], goal, params={"B_min": 0.5}).qddot[0],
                                  planner.compute(Q0, qd, goal, params=both))
    with pytest.raises(KeyError, match="valid names: m_base, k_geo_col"):
        planner.compute(Q0, qd, goal, params={"B_maxx": 1.0})
    with pytest.raises(KeyError, match="B_maxx"):
        p2.set_params({"B_maxx": 1.0})
    with pytest.raises(ValueError, match=f"expected \\({N_PARAMS},\\)"):
        p2.set_params(np.ones(3))


def test_shape_and_dtype_errors(planner, goal):
    with pytest.raises(ValueError, match=r"q has shape \(6,\), expected \(7,\)"):
        planner.compute(np.zeros(6), np.zeros(7), goal)
    with pytest.raises(ValueError, match="qdot has shape"):
        planner.compute(Q0, 0.0, goal)  # a scalar must not broadcast
    with pytest.raises(ValueError, match=r"goal has shape \(3,\), expected \(6,\)"):
        planner.compute(Q0, np.zeros(7), goal[:3])
    with pytest.raises(TypeError, match="complex"):
        planner.compute(Q0.astype(complex), np.zeros(7), goal)
    with pytest.raises(TypeError, match="dtype"):
        planner.compute(["a"] * 7, np.zeros(7), goal)
    with pytest.raises(ValueError, match="4 obstacles given but planner panda has 3 obstacles slots; .*max_obstacles"):
        planner.compute(Q0, np.zeros(7), goal, np.ones((4, 4)))
    with pytest.raises(ValueError, match=r"obstacles has shape \(2, 3\); pass \(k, 10\) rows \(or \(k, 4\) rows of "
                                         r"obstacles at rest\) with k <= 3"):
        planner.compute(Q0, np.zeros(7), goal, np.ones((2, 3)))
    # a flat obstacle array is refused, even where its length fits both slot sizes (20 = 5 x 4 = 2 x 10)
    for flat in (np.ones(8), np.ones(20)):
        with pytest.raises(ValueError, match=r"obstacles has shape \(\d+,\): a flat obstacle array is ambiguous"):
            planner.compute(Q0, np.zeros(7), goal, flat)
        with pytest.raises(ValueError, match=r"a flat obstacle array is ambiguous"):
            planner.compute_batch(np.tile(Q0, (2, 1)), np.zeros((2, 7)), goal, flat)
    with pytest.raises(ValueError, match="2 planes given but planner panda has 1 planes slots; .*max_planes"):
        planner.compute(Q0, np.zeros(7), goal, planes=np.ones((2, 4)))
    with pytest.raises(ValueError, match=r"planes has shape \(1, 3\); pass \(k, 4\) rows"):
        planner.compute(Q0, np.zeros(7), goal, planes=np.ones((1, 3)))
    with pytest.raises(ValueError, match=r"boxes has shape \(1, 4\); pass \(k, 7\) rows with k <= 4"):
        planner.compute(Q0, np.zeros(7), goal, boxes=np.ones((1, 4)))
    with pytest.raises(ValueError, match=r"5 boxes given but planner panda has 4 boxes slots"):
        planner.try_compute(Q0, np.zeros(7), goal, boxes=np.ones((5, 7)))
    with pytest.raises(ValueError, match=r"goal_velocity has shape \(2,\), expected \(3,\)"):
        planner.compute(Q0, np.zeros(7), goal, goal_velocity=np.ones(2))
    with pytest.raises(ValueError, match=r"goal_acceleration has shape \(\), expected \(3,\)"):
        planner.compute_ex(Q0, np.zeros(7), goal, goal_acceleration=1.0)   # a scalar must not broadcast
    with pytest.raises(TypeError, match="goal_velocity has dtype complex128"):
        planner.compute(Q0, np.zeros(7), goal, goal_velocity=np.ones(3, dtype=complex))
    with pytest.raises(TypeError, match="world is dict; pass a fabgen.layout.WorldInputs"):
        planner.step_world(Q0, np.zeros(7), goal, {"obstacles": np.zeros((1, 10))})
    with pytest.raises(ValueError, match=r"planes has shape \(2, 2, 4\); pass \(k, 4\) rows shared by all states "
                                         r"or \(3, k, 4\) per state"):
        planner.compute_batch(np.zeros((3, 7)), np.zeros((3, 7)), goal, planes=np.ones((2, 2, 4)))
    with pytest.raises(ValueError, match="4 obstacles per state but planner panda has 3 obstacles slots"):
        planner.compute_batch(np.zeros((3, 7)), np.zeros((3, 7)), goal, np.ones((3, 4, 10)))
    with pytest.raises(ValueError, match=r"goal_velocity has shape \(2, 3\), expected \(3,\) shared or \(3, 3\)"):
        planner.compute_batch(np.zeros((3, 7)), np.zeros((3, 7)), goal, goal_velocity=np.ones((2, 3)))
    with pytest.raises(ValueError, match=r"q has shape \(3, 6\), expected \(n, 7\)"):
        planner.compute_batch(np.zeros((3, 6)), np.zeros((3, 6)), goal)
    with pytest.raises(ValueError, match="goal has shape"):
        planner.compute_batch(np.zeros((3, 7)), np.zeros((3, 7)), np.zeros((2, 6)))
    # float32 and int inputs are converted
    np.testing.assert_array_equal(planner.compute(Q0.astype(np.float32).astype(float), np.zeros(7, dtype=int), goal),
                                  planner.compute(Q0.astype(np.float32), np.zeros(7), goal))


def test_nonfinite_input_status(planner, goal):
    q = Q0.copy()
    q[3] = np.nan
    with pytest.raises(PlannerError) as err:
        planner.compute(q, np.zeros(7), goal)
    assert err.value.status == Status.NONFINITE_INPUT and "q at [[3]]" in str(err.value)
    assert err.value.status_string == planner.status_string(Status.NONFINITE_INPUT)
    status, qddot = planner.try_compute(q, np.zeros(7), goal)
    assert status == Status.NONFINITE_INPUT and np.all(qddot == 0)
    with pytest.raises(PlannerError, match="obstacles at"):
        planner.compute(Q0, np.zeros(7), goal, np.array([[0.5, 0.0, np.inf, 0.1]]))
    with pytest.raises(PlannerError, match="params at"):
        planner.compute(Q0, np.zeros(7), goal, params=np.full(N_PARAMS, np.nan))
    # the new inputs: each named (with the index of the bad value), the used rows only
    for kw, where in (({"goal_velocity": np.array([0.0, np.nan, 0.0])}, r"goal_velocity at \[\[1\]\]"),
                      ({"goal_acceleration": np.array([0.0, 0.0, -np.inf])}, r"goal_acceleration at \[\[2\]\]"),
                      ({"obstacles": np.array([[0.5, 0.0, 0.4, 0.05, 0.0, np.nan, 0, 0, 0, 0]])},
                       r"obstacles at \[\[0, 5\]\]"),
                      ({"planes": np.array([[0.0, 0.0, 1.0, np.inf]])}, r"planes at \[\[0, 3\]\]"),
                      ({"boxes": np.array([[0.5, 0, 0.2, 0.1, 0.1, 0.1, 0.0], [0.5, 0, 0.2, 0.1, 0.1, 0.1, np.nan]])},
                       r"boxes at \[\[1, 6\]\]")):
        with pytest.raises(PlannerError, match=where) as err:
            planner.compute(Q0, np.zeros(7), goal, **kw)
        assert err.value.status == Status.NONFINITE_INPUT
        # and the next call without them is clean: the buffers forget them
        assert planner.try_compute(Q0, np.zeros(7), goal)[0] == Status.OK
    # slots beyond n_obstacles are never read
    buf = planner.buffers()
    buf.q[:], buf.goal[:] = Q0, goal
    buf.obstacles[:] = np.nan
    buf.obstacles[0] = [0.5, 0.0, 0.4, 0.05, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    buf.n_obstacles = 1
    assert buf.step() == Status.OK
    buf.n_obstacles = 2
    assert buf.step() == Status.NONFINITE_INPUT
    buf.n_obstacles = 0
    buf.planes[:], buf.boxes[:] = np.nan, np.nan
    assert buf.step() == Status.OK
    buf.n_boxes = 1
    assert buf.step() == Status.NONFINITE_INPUT


def test_contact_status_fills_qddot(planner, goal):
    q = Q0  # away from the goal, so the planner has something to do
    hand = planner.forward_kinematics(q)[:3]  # the goal link carries a collision sphere
    obs = np.array([[*hand, 0.1]])
    with pytest.raises(PlannerError) as err:
        planner.compute(q, np.zeros(7), goal, obs)
    assert err.value.status == Status.CONTACT and "try_compute" in str(err.value)
    status, qddot = planner.try_compute(q, np.zeros(7), goal, obs)
    assert status == Status.CONTACT and np.all(np.isfinite(qddot)) and np.any(qddot != 0)
    ex = planner.compute_ex(q, np.zeros(7), goal, obs)
    assert ex.status == Status.CONTACT and ex.contact == 1.0 and ex.min_distance <= 0
    np.testing.assert_array_equal(ex.qddot, qddot)


class _World(ctypes.Structure):
    """<name>_world as the header declares it."""

    _fields_ = [("goal_velocity", ctypes.c_void_p), ("goal_acceleration", ctypes.c_void_p),
                ("obstacles", ctypes.c_void_p), ("n_obstacles", ctypes.c_int),
                ("planes", ctypes.c_void_p), ("n_planes", ctypes.c_int),
                ("boxes", ctypes.c_void_p), ("n_boxes", ctypes.c_int)]


def _raw(planner, entry: str, argtypes: list):
    f = getattr(planner._lib, f"{planner.name}_{entry}")
    f.restype, f.argtypes = ctypes.c_int, argtypes
    return f


def _ptr(a: np.ndarray | None) -> int | None:
    return None if a is None else a.ctypes.data


def test_c_status_codes_for_bad_arguments(planner, goal):
    """The C API's NULL and count errors: ERR_BAD_ARGUMENT and qddot set to 0 (compute, compute_ex,
    compute_packed), nothing written (compute_batch); NULL goal motion, NULL params and NULL families with a
    count of 0 are valid."""
    vp, ip = ctypes.c_void_p, ctypes.c_int
    compute = _raw(planner, "compute", [vp] * 6)
    compute_ex = _raw(planner, "compute_ex", [vp] * 7)
    packed = _raw(planner, "compute_packed", [vp] * 3)
    batch = _raw(planner, "compute_batch", [ip] + [vp] * 6)
    q, qd, g, p = Q0.copy(), np.full(7, 0.1), goal.copy(), manual_vector()
    gv, ga = np.array([0.05, 0.0, 0.0]), np.zeros(3)
    obst = np.tile(np.array([0.5, 0.3, 0.5, 0.05, 0.0, -0.1, 0.0, 0.0, 0.0, 0.0]), (planner.max_obstacles, 1))
    planes, boxes = np.array([[0.0, 0.0, 1.0, -0.2]]), np.tile([0.6, -0.4, 0.2, 0.05, 0.05, 0.1, 0.3], (4, 1))
    out = np.full(7, 5.0)

    def world(**kw):
        w = _World(_ptr(gv), _ptr(ga), _ptr(obst), planner.max_obstacles, _ptr(planes), 1, _ptr(boxes), 4)
        for k, v in kw.items():
            setattr(w, k, _ptr(v) if isinstance(v, np.ndarray) else v)
        return w

    assert compute(_ptr(q), _ptr(qd), _ptr(g), ctypes.byref(world()), None, _ptr(out)) == Status.OK
    ref = out.copy()
    np.testing.assert_array_equal(ref, planner.compute(Q0, qd, goal, obst, goal_velocity=gv, planes=planes,
                                                       boxes=boxes))
    assert compute(_ptr(q), _ptr(qd), _ptr(g), ctypes.byref(world()), _ptr(p), _ptr(out)) == Status.OK
    np.testing.assert_array_equal(out, ref)  # params NULL means the manual values
    # NULL goal motion: zero; a NULL world: the goal at rest in an empty world
    assert compute(_ptr(q), _ptr(qd), _ptr(g), ctypes.byref(world(goal_velocity=None, goal_acceleration=None)),
                   None, _ptr(out)) == Status.OK
    np.testing.assert_array_equal(out, planner.compute(Q0, qd, goal, obst, planes=planes, boxes=boxes))
    assert compute(_ptr(q), _ptr(qd), _ptr(g), None, None, _ptr(out)) == Status.OK
    np.testing.assert_array_equal(out, planner.compute(Q0, qd, goal))
    # NULL families with count 0 are an empty family
    assert compute(_ptr(q), _ptr(qd), _ptr(g), ctypes.byref(world(obstacles=None, n_obstacles=0, planes=None,
                                                                  n_planes=0, boxes=None, n_boxes=0)),
                   None, _ptr(out)) == Status.OK
    np.testing.assert_array_equal(out, planner.compute(Q0, qd, goal, goal_velocity=gv))

    bad_worlds = {f"n_{port} = {n}": {f"n_{port}": n} for port, m in (("obstacles", planner.max_obstacles),
                                                                      ("planes", 1), ("boxes", 4))
                  for n in (-1, m + 1, -2**31, 2**31 - 1)}
    bad_worlds.update({f"{port} NULL": {port: None} for port in ("obstacles", "planes", "boxes")})
    diag = (ctypes.c_double * planner.n_diagnostics)()
    for what, kw in bad_worlds.items():
        w = world(**kw)
        for call, extra in ((compute, ()), (compute_ex, (ctypes.cast(diag, vp),))):
            out[:] = 5.0
            diag[:] = [5.0] * planner.n_diagnostics
            status = call(_ptr(q), _ptr(qd), _ptr(g), ctypes.byref(w), None, _ptr(out), *extra)
            assert status == Status.BAD_ARGUMENT, what
            assert np.all(out == 0), what
            assert not extra or list(diag) == [0.0] * planner.n_diagnostics, what
    for args in ((None, _ptr(qd), _ptr(g)), (_ptr(q), None, _ptr(g)), (_ptr(q), _ptr(qd), None)):
        out[:] = 5.0
        assert compute(*args, None, None, _ptr(out)) == Status.BAD_ARGUMENT and np.all(out == 0)
    assert compute(_ptr(q), _ptr(qd), _ptr(g), None, None, None) == Status.BAD_ARGUMENT
    assert compute_ex(_ptr(q), _ptr(qd), _ptr(g), None, None, None, None) == Status.BAD_ARGUMENT

    # compute_packed: counts NULL = every slot as it is; counts out of range
    buf = planner.buffers()
    inp, outputs = buf.inp.copy(), np.full(planner._n_out, 5.0)
    counts = np.zeros(3, dtype=np.intc)
    assert packed(_ptr(inp), None, _ptr(outputs)) == Status.OK   # every slot disabled (UNUSED_*): no world
    np.testing.assert_array_equal(outputs[:7], planner.compute(np.zeros(7), np.zeros(7), np.zeros(6)))
    for i, m in enumerate((planner.max_obstacles, 1, 4)):
        for n in (-1, m + 1):
            counts[:] = 0
            counts[i] = n
            outputs[:] = 5.0
            assert packed(_ptr(inp), _ptr(counts), _ptr(outputs)) == Status.BAD_ARGUMENT
            assert np.all(outputs == 0)
    assert packed(None, None, _ptr(outputs)) == Status.BAD_ARGUMENT
    assert packed(_ptr(inp), None, None) == Status.BAD_ARGUMENT

    # compute_batch: bad arguments write nothing
    n = 2
    Q, QD = np.stack([q, q]), np.stack([qd, qd])
    ports = [Q, QD, g, gv, ga, obst, planes, boxes, p]
    strides = np.array([7, 7] + [0] * 7, dtype=np.intp)
    res, status = np.full((n, 7), 5.0), np.full(n, 99, dtype=np.intc)

    def run(ports, strides=strides, counts=np.array([planner.max_obstacles, 1, 4], dtype=np.intc), n=n):
        arr = (vp * 9)(*(_ptr(a) for a in ports))
        return batch(n, arr, _ptr(strides), _ptr(counts), _ptr(res), None, _ptr(status))

    assert run(ports) == Status.OK and np.all(status == 0)
    np.testing.assert_array_equal(res[1], ref)
    bad_calls = {"q NULL": lambda: run([None] + ports[1:]), "goal NULL": lambda: run(ports[:2] + [None] + ports[3:]),
                 "obstacles NULL, count 3": lambda: run(ports[:5] + [None] + ports[6:]),
                 "n_boxes 5": lambda: run(ports, counts=np.array([0, 0, 5], dtype=np.intc)),
                 "n_planes -1": lambda: run(ports, counts=np.array([0, -1, 0], dtype=np.intc)),
                 "n_states -1": lambda: run(ports, n=-1), "strides NULL": lambda: run(ports, strides=None),
                 "inputs NULL": lambda: batch(n, None, _ptr(strides), None, _ptr(res), None, _ptr(status))}
    for what, call in bad_calls.items():
        res[:], status[:] = 5.0, 99
        assert call() == Status.BAD_ARGUMENT, what
        assert np.all(res == 5.0) and np.all(status == 99), what
    # NULL goal motion, families with count 0 and params; counts NULL: no world
    res[:] = 5.0
    assert batch(n, (vp * 9)(_ptr(Q), _ptr(QD), _ptr(g), *[None] * 6), _ptr(strides), None, _ptr(res), None,
                 None) == Status.OK
    np.testing.assert_array_equal(res[0], planner.compute(Q0, qd, goal))
    assert {int(s): planner.status_string(s) for s in Status} == {v: d for _, v, d in STATUS_CODES}
    assert planner.status_string(-99) == "unknown status"
    assert [s.name for s in Status] == ["OK", "BAD_ARGUMENT", "NONFINITE_INPUT", "NONFINITE_RESULT", "CONTACT"]


def test_unused_slots_are_disabled_by_the_library(planner, goal):
    """Rows beyond a count are never read: the library writes the disabled slots of layout.py (UNUSED_*) there,
    so k used rows equal k rows followed by disabled rows in every slot (and NaN beyond a count is ignored)."""
    qd = np.full(7, 0.2)
    obst = np.array([[0.5, 0.3, 0.5, 0.05, 0.0, -0.1, 0.0, 0.0, 0.0, 0.0]])
    planes = np.zeros((0, 4))
    boxes = np.array([[0.6, -0.4, 0.2, 0.05, 0.05, 0.1, 0.3]])
    few = planner.compute(Q0, qd, goal, obst, planes=planes, boxes=boxes)
    padded = planner.compute(Q0, qd, goal, np.vstack([obst, np.tile(UNUSED_OBSTACLE, (2, 1))]),
                             planes=np.array([UNUSED_PLANE]), boxes=np.vstack([boxes, np.tile(UNUSED_BOX, (3, 1))]))
    np.testing.assert_array_equal(few, padded)
    buf = planner.buffers()
    buf.q[:], buf.qdot[:], buf.goal[:] = Q0, qd, goal
    buf.obstacles[:], buf.planes[:], buf.boxes[:] = np.nan, np.nan, np.nan
    buf.obstacles[:1], buf.boxes[:1] = obst, boxes
    buf.n_obstacles, buf.n_boxes = 1, 1
    assert buf.step() == Status.OK
    np.testing.assert_array_equal(buf.qddot, few)


def test_threads_give_the_serial_results(planner):
    """8 threads calling one library (one Planner) with different inputs give exactly the serial results."""
    st = _build.random_states(planner.manifest, 160, seed=7)
    k = st["n_obstacles"]

    def one(i):
        return planner.try_compute(st["q"][i], st["qdot"][i], st["goal"][i], st["obstacles"][i, :k[i]],
                                   st["params"][i])

    serial = [one(i) for i in range(160)]
    results: dict[int, list] = {}
    barrier = threading.Barrier(8)
    errors = []

    def worker(t):
        try:
            barrier.wait()
            for _ in range(10):
                for i in range(t, 160, 8):
                    results.setdefault(i, []).append(one(i))
        except Exception as e:  # pragma: no cover - reported below
            errors.append(e)

    threads = [threading.Thread(target=worker, args=(t,)) for t in range(8)]
    for th in threads:
        th.start()
    for th in threads:
        th.join()
    assert not errors
    for i, (status, qddot) in enumerate(serial):
        assert len(results[i]) == 10
        for s, r in results[i]:
            assert s == status and np.array_equal(r, qddot), i


def test_batch_shared_and_per_state_inputs(planner, goal):
    st = _build.random_states(planner.manifest, 30, seed=3)
    obs = st["obstacles"][0]
    b = planner.compute_batch(st["q"], st["qdot"], goal, obs)
    for i in (0, 11, 29):
        assert b.status[i] == planner.try_compute(st["q"][i], st["qdot"][i], goal, obs)[0]
        np.testing.assert_array_equal(b.qddot[i], planner.try_compute(st["q"][i], st["qdot"][i], goal, obs)[1])
    per = planner.compute_batch(st["q"], st["qdot"], st["goal"], st["obstacles"], st["params"])
    for i in (0, 17):
        s, qddot = planner.try_compute(st["q"][i], st["qdot"][i], st["goal"][i], st["obstacles"][i],
                                       st["params"][i])
        assert per.status[i] == s
        np.testing.assert_array_equal(per.qddot[i], qddot)
    q = st["q"].copy()
    q[5, 2] = np.nan
    bad = planner.compute_batch(q, st["qdot"], goal)
    assert bad.status[5] == Status.NONFINITE_INPUT and not bad.ok
    assert np.all(np.delete(bad.status, 5) == 0) and np.all(bad.qddot[5] == 0)
    by_name = planner.compute_batch(st["q"], st["qdot"], goal, params={"B_max": 9.0})
    vec = manual_vector()
    vec[PARAM_NAMES.index("B_max")] = 9.0
    np.testing.assert_array_equal(by_name.qddot, planner.compute_batch(st["q"], st["qdot"], goal, params=vec).qddot)
    empty = planner.compute_batch(np.zeros((0, 7)), np.zeros((0, 7)), goal)
    assert empty.qddot.shape == (0, 7) and empty.ok


def test_batch_with_per_state_and_shared_world(planner, goal):
    """The new inputs in compute_batch, per state (a leading n axis) and shared, in every combination with the
    others: each state equals try_compute on that state's rows."""
    n = 12
    st = _build.random_states(planner.manifest, n, seed=21)
    world = ("goal_velocity", "goal_acceleration", "obstacles", "planes", "boxes")
    rng = np.random.default_rng(5)
    for trial in range(6):
        per = {name: bool(rng.integers(2)) if trial else True for name in world}
        kw = {name: st[name] if per[name] else st[name][3] for name in world}
        b = planner.compute_batch(st["q"], st["qdot"], st["goal"], kw.pop("obstacles"), st["params"], **kw)
        for i in range(n):
            one = {name: (st[name][i] if per[name] else st[name][3]) for name in world}
            s, qddot = planner.try_compute(st["q"][i], st["qdot"][i], st["goal"][i], one.pop("obstacles"),
                                           st["params"][i], **one)
            assert b.status[i] == s, (per, i)
            np.testing.assert_array_equal(b.qddot[i], qddot, err_msg=str((per, i)))
    # obstacles at rest per state, (n, k, 4): zero velocity and acceleration
    rest = st["obstacles"].copy()
    rest[:, :, 4:] = 0.0
    np.testing.assert_array_equal(planner.compute_batch(st["q"], st["qdot"], goal, rest[:, :, :4]).qddot,
                                  planner.compute_batch(st["q"], st["qdot"], goal, rest).qddot)
    # None is zero goal motion and an empty family
    zero = planner.compute_batch(st["q"], st["qdot"], goal, goal_velocity=np.zeros(3),
                                 goal_acceleration=np.zeros((n, 3)), planes=np.zeros((0, 4)), boxes=np.zeros((n, 0, 7)))
    np.testing.assert_array_equal(zero.qddot, planner.compute_batch(st["q"], st["qdot"], goal).qddot)


def test_step_world_is_try_compute_on_the_world(planner, goal):
    """step_world equals try_compute with the world's rows; calls in any order leave nothing behind (a call
    without goal motion, planes or boxes, or with obstacles at rest, after one with them)."""
    st = _build.random_states(planner.manifest, 8, seed=4)
    fresh = Planner(planner.path)
    out = np.empty(7)
    for i in range(8):
        w = WorldInputs(goal_velocity=st["goal_velocity"][i], goal_acceleration=st["goal_acceleration"][i],
                        obstacles=st["obstacles"][i, :st["n_obstacles"][i]], planes=st["planes"][i, :st["n_planes"][i]],
                        boxes=st["boxes"][i, :st["n_boxes"][i]])
        s, qddot = planner.step_world(st["q"][i], st["qdot"][i], st["goal"][i], w, st["params"][i])
        ref = fresh.try_compute(st["q"][i], st["qdot"][i], st["goal"][i], w.obstacles, st["params"][i],
                                goal_velocity=w.goal_velocity, goal_acceleration=w.goal_acceleration,
                                planes=w.planes, boxes=w.boxes)
        assert s == ref[0]
        np.testing.assert_array_equal(qddot, ref[1])
        assert planner.step_world(st["q"][i], st["qdot"][i], st["goal"][i], w, st["params"][i], out=out)[1] is out
        np.testing.assert_array_equal(out, qddot)
        # then a static call on the same thread's buffers: as on a planner that never saw the world
        rest = w.obstacles[:, :4]
        np.testing.assert_array_equal(planner.try_compute(st["q"][i], st["qdot"][i], st["goal"][i], rest)[1],
                                      Planner(planner.path).try_compute(st["q"][i], st["qdot"][i], st["goal"][i],
                                                                        rest)[1])
    # a WorldInputs whose rows were replaced by a wrong shape is refused naming the family
    w = WorldInputs()
    w.boxes = np.zeros((1, 6))
    with pytest.raises(ValueError, match=r"boxes has shape \(1, 6\); pass \(k, 7\) rows"):
        planner.step_world(Q0, np.zeros(7), goal, w)


def test_forward_kinematics_matches_the_robot(planner):
    tree = _build.tree("panda")
    q = Q0 + 0.1
    R, p = (np.array(v) for v in tree.robot.fk_function(["panda_hand"])(q))
    g = planner.forward_kinematics(q)
    np.testing.assert_allclose(g[:3], p.ravel(), atol=1e-12)
    np.testing.assert_allclose(g[3:], R @ np.array([0, 0, 1.0]), atol=1e-12)
    with pytest.raises(PlannerError):
        planner.forward_kinematics(np.full(7, np.nan))


def test_mismatched_library_is_refused(panda_build, tmp_path):
    d = tmp_path / "copy"
    shutil.copytree(panda_build.dir, d)
    Planner(d)  # an intact copy loads
    m = json.loads((d / "manifest.json").read_text())
    m["spec_hash"] = "0" * 64
    (d / "manifest.json").write_text(json.dumps(m))
    with pytest.raises(PlannerLoadError, match="spec hash: library '[0-9a-f]{64}', manifest '0{64}'"):
        Planner(d)
    m = json.loads((panda_build.dir / "manifest.json").read_text())
    m["versions"]["casadi"] = "0.0.1"
    (d / "manifest.json").write_text(json.dumps(m))
    with pytest.raises(PlannerLoadError, match="CasADi version"):
        Planner(d)
    # another planner's library in the folder: refused by its hash before it is loaded
    d2 = tmp_path / "foreign"
    shutil.copytree(panda_build.dir, d2)
    shutil.copy(_build.build("ur5").library, d2 / "libpanda.so")
    with pytest.raises(PlannerLoadError, match="libpanda.so is not the library that .*manifest.json describes"):
        Planner(d2)
    # and by its symbols when the manifest records its hash
    m = json.loads((panda_build.dir / "manifest.json").read_text())
    m["library_sha256"] = hashlib.sha256((d2 / "libpanda.so").read_bytes()).hexdigest()
    (d2 / "manifest.json").write_text(json.dumps(m))
    with pytest.raises(PlannerLoadError, match="does not export panda_compute"):
        Planner(d2)


def test_missing_files_are_clear_errors(panda_build, tmp_path):
    with pytest.raises(PlannerLoadError, match="does not exist"):
        Planner(tmp_path / "nowhere")
    d = tmp_path / "partial"
    shutil.copytree(panda_build.dir, d)
    (d / "manifest.json").unlink()
    with pytest.raises(PlannerLoadError, match="manifest.json is missing"):
        Planner(d)
    d3 = tmp_path / "nolib"
    shutil.copytree(panda_build.dir, d3)
    (d3 / "libpanda.so").unlink()
    with pytest.raises(PlannerLoadError, match="libpanda.so is missing"):
        Planner(d3)
    assert Planner(panda_build).name == "panda"  # a BuildResult is accepted

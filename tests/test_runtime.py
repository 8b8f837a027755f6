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
    buf.obstacles[:2] = obs
    buf.n_obstacles = 2
    assert buf.step() == 0 and status == 0 and ex.ok and batch.ok
    for other in (b, ex.qddot, batch.qddot[0], buf.qddot):
        np.testing.assert_array_equal(a, other)
    assert ex.contact == 0.0 and 0 < ex.min_distance < 1e6 and np.isfinite(ex.beta)
    assert ex.diagnostics == buf.diagnostics_dict()
    out = np.empty(7)
    assert planner.compute(Q0, qd, goal, obs, out=out) is out
    # the obstacle forms: (k, 4) rows, a flat array, lists
    np.testing.assert_array_equal(planner.compute(Q0, qd, goal, obs.ravel()), a)
    np.testing.assert_array_equal(planner.compute(list(Q0), list(qd), list(goal), obs.tolist()), a)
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
    with pytest.raises(ValueError, match="4 obstacles given but planner panda has 3 slots"):
        planner.compute(Q0, np.zeros(7), goal, np.ones((4, 4)))
    with pytest.raises(ValueError, match=r"obstacles has shape \(2, 3\)"):
        planner.compute(Q0, np.zeros(7), goal, np.ones((2, 3)))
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
    # slots beyond n_obstacles are never read
    buf = planner.buffers()
    buf.q[:], buf.goal[:] = Q0, goal
    buf.obstacles[:] = np.nan
    buf.obstacles[0] = [0.5, 0.0, 0.4, 0.05]
    buf.n_obstacles = 1
    assert buf.step() == Status.OK
    buf.n_obstacles = 2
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


def _raw(planner):
    lib = planner._lib
    f = getattr(lib, f"{planner.name}_compute")
    f.restype = ctypes.c_int
    f.argtypes = [ctypes.c_void_p] * 4 + [ctypes.c_int] + [ctypes.c_void_p] * 2
    return f


def test_c_status_codes_for_bad_arguments(planner, goal):
    f = _raw(planner)
    q, qd, g = Q0.copy(), np.zeros(7), goal.copy()
    obs = np.zeros(4 * planner.max_obstacles)
    out = np.full(7, 5.0)
    ptr = lambda a: a.ctypes.data  # noqa: E731
    assert f(ptr(q), ptr(qd), ptr(g), ptr(obs), 0, None, ptr(out)) == Status.OK
    ref = out.copy()
    p = manual_vector()
    assert f(ptr(q), ptr(qd), ptr(g), None, 0, ptr(p), ptr(out)) == Status.OK
    np.testing.assert_array_equal(out, ref)  # params NULL means the manual values
    for n in (-1, planner.max_obstacles + 1):
        out[:] = 5.0
        assert f(ptr(q), ptr(qd), ptr(g), ptr(obs), n, None, ptr(out)) == Status.BAD_ARGUMENT
        assert np.all(out == 0)
    assert f(None, ptr(qd), ptr(g), None, 0, None, ptr(out)) == Status.BAD_ARGUMENT
    assert f(ptr(q), ptr(qd), ptr(g), None, 1, None, ptr(out)) == Status.BAD_ARGUMENT  # NULL obstacles, n = 1
    assert f(ptr(q), ptr(qd), ptr(g), None, 0, None, None) == Status.BAD_ARGUMENT
    assert {int(s): planner.status_string(s) for s in Status} == {v: d for _, v, d in STATUS_CODES}
    assert planner.status_string(-99) == "unknown status"
    assert [s.name for s in Status] == ["OK", "BAD_ARGUMENT", "NONFINITE_INPUT", "NONFINITE_RESULT", "CONTACT"]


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

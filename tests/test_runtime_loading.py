"""Loading a planner folder: damaged libraries and edited manifests are refused with PlannerLoadError before
they can crash Python or be trusted; and the edge cases of the wrapper's arguments (out=, params=, dtypes,
PlannerBuffers.n_obstacles)."""

from __future__ import annotations

import hashlib
import json
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import _build
from conftest import PANDA_Q0
from fabgen.codegen import build_planner
from fabgen.params import N_PARAMS, PARAM_NAMES, manual_vector
from fabgen.params_file import ParamsFileError, save_params_file
from fabgen.runtime import Planner, PlannerLoadError
from fabgen.world import KINDS

Q0 = PANDA_Q0
QD = np.linspace(-0.3, 0.3, 7)
OBS = np.array([[0.5, 0.1, 0.5, 0.08], [0.2, -0.4, 0.3, 0.1]])


@pytest.fixture()
def folder(panda_build, tmp_path) -> Path:
    """A private copy of the Panda build folder."""
    d = tmp_path / "panda"
    shutil.copytree(panda_build.dir, d)
    return d


# ---- damaged library --------------------------------------------------------------------------------------

_LOAD_ALL = r"""
import json, sys
import numpy as np
from fabgen.runtime import Planner, PlannerLoadError
for d in sys.argv[1:]:
    try:
        p = Planner(d)
        q = np.zeros(p.dof)
        qddot = p.compute(q, q, p.forward_kinematics(q))
        out = {"dir": d, "outcome": "loaded", "finite": bool(np.all(np.isfinite(qddot)))}
    except PlannerLoadError as e:
        out = {"dir": d, "outcome": "PlannerLoadError", "message": str(e)}
    except Exception as e:
        out = {"dir": d, "outcome": type(e).__name__, "message": str(e)}
    print(json.dumps(out), flush=True)
print("done", flush=True)
"""


def test_damaged_library_is_refused_without_crashing(folder, tmp_path):
    """Truncated and bit-flipped copies of the library (which crash the dynamic loader with SIGBUS/SIGILL when
    loaded) raise PlannerLoadError naming the file and the fix; the interpreter exits normally. All copies are
    loaded by one subprocess, so that a crash shows as a signal exit code instead of killing pytest."""
    lib = folder / "libpanda.so"
    data = lib.read_bytes()
    n = len(data)
    damaged: dict[str, bytes] = {f"truncated_{k}": data[:k] for k in (0, 1, 100, n // 2, n - 1)}
    for pos in (0, 4, 0x40, n // 3, n // 2, n - 1):
        flipped = bytearray(data)
        flipped[pos] ^= 0xFF
        damaged[f"flipped_{pos}"] = bytes(flipped)
    dirs = []
    for name, content in damaged.items():
        d = tmp_path / name
        shutil.copytree(folder, d)
        (d / "libpanda.so").write_bytes(content)
        dirs.append(d)
    proc = subprocess.run([sys.executable, "-c", _LOAD_ALL, str(folder), *map(str, dirs)], capture_output=True,
                          text=True, timeout=120)
    assert proc.returncode == 0, f"exit {proc.returncode}: {proc.stderr[-2000:]}"
    lines = proc.stdout.splitlines()
    assert lines[-1] == "done"
    results = [json.loads(line) for line in lines[:-1]]
    assert [r["dir"] for r in results] == [str(folder), *map(str, dirs)]
    assert results[0] == {"dir": str(folder), "outcome": "loaded", "finite": True}  # the intact copy
    for d, r in zip(dirs, results[1:]):
        assert r["outcome"] == "PlannerLoadError", (d.name, r)
        assert str(d / "libpanda.so") in r["message"] and "SHA-256" in r["message"], (d.name, r["message"])
        assert re.search(r"rebuild the planner with `fabgen build SPEC --out .* --force`", r["message"])


def test_cached_build_with_a_damaged_library_is_rebuilt(folder):
    """A copy of a build is a cache hit; once its library is damaged, the same build recompiles it and records
    the new file's hash."""
    lib = folder / "libpanda.so"
    assert build_planner("panda", out_dir=folder, max_obstacles=_build.SLOTS).cached
    manifest = json.loads((folder / "manifest.json").read_text())
    assert manifest["library_sha256"] == hashlib.sha256(lib.read_bytes()).hexdigest()
    lib.write_bytes(lib.read_bytes()[:1000])
    with pytest.raises(PlannerLoadError, match="libpanda.so is not the library"):
        Planner(folder)
    rebuilt = build_planner("panda", out_dir=folder, max_obstacles=_build.SLOTS)
    assert not rebuilt.cached
    manifest = json.loads((folder / "manifest.json").read_text())
    assert manifest["library_sha256"] == hashlib.sha256(lib.read_bytes()).hexdigest()
    p = Planner(folder)
    assert p.compute(Q0, QD, p.forward_kinematics(Q0 + 0.2)).shape == (7,)


# ---- edited manifests -------------------------------------------------------------------------------------

def _path(m: dict, key: str) -> tuple[object, str | int]:
    """The container and the last key of a dotted path such as ``layout.inputs[1].offset``."""
    parts = [int(p) if p.isdigit() else p for p in re.findall(r"[^.\[\]]+", key)]
    obj = m
    for p in parts[:-1]:
        obj = obj[p]
    return obj, parts[-1]


#: every key the Planner reads
REQUIRED = ("manifest_version", "name", "spec_hash", "build_id", "versions", "versions.fabgen", "versions.casadi",
            "library_sha256", "files", "files.library", "layout", "layout.dof", "layout.max_obstacles",
            "layout.max_planes", "layout.max_boxes", "layout.goal_size", "layout.obstacle_stride",
            "layout.plane_stride", "layout.box_stride", "layout.goal_motion_size", "layout.n_params",
            "layout.param_names", "world", "world[0].port", "world[0].count", "world[1].slot", "world[1].slots",
            "world[2].stride", "world[2].unused",
            "layout.inputs", "layout.outputs", "layout.inputs[1].name", "layout.inputs[2].offset",
            "layout.inputs[4].size", "layout.outputs[0].size", "parameters", "parameters[3].name", "joints",
            "joints[6].name", "diagnostics", "diagnostics[1].size", "diagnostics[0].offset", "layout.base",
            "layout.n_velocity", "base", "base.type", "velocities", "velocities[3].name", "velocities[0].limit")


def _write(folder: Path, m) -> None:
    (folder / "manifest.json").write_text(json.dumps(m))


@pytest.mark.parametrize("key", REQUIRED)
def test_missing_manifest_key_is_named(folder, key):
    m = json.loads((folder / "manifest.json").read_text())
    obj, last = _path(m, key)
    del obj[last]
    _write(folder, m)
    with pytest.raises(PlannerLoadError, match=re.escape(f"{key} is missing") + ".*rebuild"):
        Planner(folder)


def _set(key: str, value):
    def edit(m):
        obj, last = _path(m, key)
        obj[last] = value
    return edit


def _swap_q_qdot(m):
    ins = m["layout"]["inputs"]
    ins[0]["offset"], ins[1]["offset"] = ins[1]["offset"], ins[0]["offset"]


def _rename_param(m):
    m["parameters"][2]["name"] = "k_geo_collision"


#: (edit, regex the PlannerLoadError must match)
EDITS = {
    "swap q/qdot offsets": (_swap_q_qdot, r"layout\.inputs\[0\] \(q\): library offset 0 size 7, manifest offset 7 "
                                          r"size 7; layout\.inputs\[1\] \(qdot\): library offset 7 size 7, "
                                          r"manifest offset 0"),
    "qddot size 1": (_set("layout.outputs[0].size", 1), r"layout\.outputs\[0\] \(qddot\): library offset 0 size 7, "
                                                         r"manifest offset 0 size 1"),
    "params size": (_set("layout.inputs[8].size", N_PARAMS - 1), r"layout\.inputs\[8\] \(params\): library"),
    "obstacles offset": (_set("layout.inputs[5].offset", 27), r"layout\.inputs\[5\] \(obstacles\): library offset 26"),
    "goal velocity size": (_set("layout.inputs[3].size", 2), r"layout\.inputs\[3\] \(goal_velocity\): library "
                                                              r"offset 20 size 3, manifest offset 20 size 2"),
    "diagnostic size": (_set("diagnostics[0].size", 0), r"diagnostics\[0\] \(offset 7, size 0\) differs from "
                                                        r"layout\.outputs\[1\]"),
    "dof as string": (_set("layout.dof", "7"), r"layout\.dof must be an integer, got a string '7'"),
    "dof as float": (_set("layout.dof", 7.0), r"layout\.dof must be an integer, got a number 7\.0"),
    "dof as bool": (_set("layout.dof", True), r"layout\.dof must be an integer, got a boolean True"),
    "dof 8": (_set("layout.dof", 8), r"joints lists 7 joints, layout\.dof is 8"),
    "negative size": (_set("layout.inputs[0].size", -7), r"layout\.inputs\[0\]\.size must be an integer in \[0, "),
    "huge slots": (_set("layout.max_obstacles", 2**40),
                   r"layout\.max_obstacles must be an integer in \[0, 2147483647\], got 1099511627776"),
    "slots mismatch": (lambda m: (_set("layout.max_obstacles", 2)(m), _set("world[0].slots", 2)(m)),
                       r"sizes: library \(7, 3, 6, \d+, 5, 1, 4, 7\), manifest \(7, 2, 6"),
    "planes mismatch": (lambda m: (_set("layout.max_planes", 2)(m), _set("world[1].slots", 2)(m)),
                        r"sizes: library \(7, 3, 6, \d+, 5, 1, 4, 7\), manifest \(7, 3, 6, \d+, 5, 2, 4, 7\)"),
    "world slots": (_set("world[2].slots", 3), r"world\[2\]\.slots is 3, layout\.max_boxes is 4"),
    "world order": (lambda m: m["world"].reverse(), r"world ports are \['boxes', 'planes', 'obstacles'\]; this "
                                                    r"fabgen's kinds are " + re.escape(str([k.port for k in KINDS]))
                                                    + r" \(in this order, obstacles, planes, boxes always\)"),
    "world unknown kind": (lambda m: m["world"].append(dict(m["world"][0], port="cones")),
                           r"world ports are \['obstacles', 'planes', 'boxes', 'cones'\]"),
    "world unused": (_set("world[0].unused", [0.0] * 4), r"world\[0\]\.unused must be 10 finite numbers"),
    "world unused nan": (_set("world[1].unused", [0.0, 0.0, None, 0.0]), r"world\[1\]\.unused must be 4 finite"),
    "world count": (_set("world[1].count", "n_plane"), r"world\[1\]\.count must be 'n_planes', got 'n_plane'"),
    "world entry": (_set("world[0]", [1]), r"world\[0\] must be an object, got a list"),
    "plane stride": (_set("layout.plane_stride", 3), r"layout\.plane_stride must be an integer in \[4, 4\]"),
    "box stride": (_set("layout.box_stride", 9), r"layout\.box_stride must be an integer in \[7, 7\]"),
    "goal motion": (_set("layout.goal_motion_size", 6), r"layout\.goal_motion_size must be an integer in \[3, 3\]"),
    "negative planes": (_set("layout.max_planes", -1), r"layout\.max_planes must be an integer in \[0, "),
    "offset as string": (_set("layout.inputs[2].offset", "14"), r"layout\.inputs\[2\]\.offset must be an integer"),
    "stride": (_set("layout.obstacle_stride", 4), r"layout\.obstacle_stride must be an integer in \[10, 10\]"),
    "param names": (_set("layout.param_names", list(reversed(PARAM_NAMES))),
                    r"layout\.param_names are .* not the parameter table's"),
    "param table": (_rename_param, r"parameters names are .*k_geo_collision.*, this fabgen's are"),
    "input names": (_set("layout.inputs[0].name", "x"), r"layout\.inputs names are \['x', 'qdot'"),
    "inputs not a list": (_set("layout.inputs", {"q": 0}), r"layout\.inputs must be a list, got an object"),
    "port not an object": (_set("layout.outputs[2]", 7), r"layout\.outputs\[2\] must be an object, got an integer 7"),
    "name": (_set("name", 5), r"name must be a string, got an integer 5"),
    "name not C": (_set("name", "panda; rm"), r"name must be a C identifier"),
    "versions": (_set("versions", ["1"]), r"versions must be an object, got a list"),
    "casadi version": (_set("versions.casadi", None), r"versions\.casadi must be a string, got null"),
    "joints": (_set("joints", {}), r"joints must be a list, got an object"),
    "joint": (_set("joints[0]", "panda_joint1"), r"joints\[0\] must be an object, got a string"),
    "hash": (_set("library_sha256", "abc"), r"library_sha256 must be 64 lowercase hex digits"),
    "library path": (_set("files.library", "../panda/libpanda.so"), r"files\.library must be a file name in the "
                                                                     r"planner folder"),
    "base type": (_set("layout.base", "omni"), r"layout\.base must be one of 'fixed', 'holonomic', 'diff_drive', "
                                               r"got 'omni'"),
    "base not a string": (_set("layout.base", None), r"layout\.base must be a string, got null"),
    "n_velocity": (_set("layout.n_velocity", 6), r"layout\.n_velocity is 6, a fixed planner with layout\.dof 7 has 7"),
    "n_velocity of a diff drive": (_set("layout.base", "diff_drive"),
                                   r"layout\.n_velocity is 7, a diff_drive planner with layout\.dof 7 has 6 \(dof - 1"),
    "base section type": (_set("base.type", "holonomic"), r"base\.type is 'holonomic', layout\.base is 'fixed'"),
    "holonomic without bounds": (lambda m: (_set("layout.base", "holonomic")(m), _set("base.type", "holonomic")(m)),
                                 r"base\.reference_offset is missing"),
    "velocities count": (lambda m: m["velocities"].pop(), r"velocities lists 6 entries, layout\.n_velocity is 7"),
    "velocity limit": (_set("velocities[2].limit", -1.0), r"velocities\[2\]\.limit must be a finite number > 0, "
                                                          r"got a number -1\.0"),
    "velocity limit string": (_set("velocities[0].limit", "2"), r"velocities\[0\]\.limit must be a finite number"),
    "velocity limits of the library": (_set("velocities[4].limit", 1.0),
                                       r"velocity limits: library \[2\.175, 2\.175, 2\.175, 2\.175, 2\.61, "
                                       r"2\.61, 2\.61\], manifest \[2\.175, 2\.175, 2\.175, 2\.175, 1\.0,"),
    "velocity unbounded in the manifest": (_set("velocities[6].limit", None), r"velocity limits: library .*2\.61\], "
                                                                              r"manifest .*inf\]"),
    "base type of the library": (lambda m: (_set("layout.base", "holonomic")(m),
                                            _set("base", {"type": "holonomic", "reference_offset": 0.0,
                                                          "max_velocity": {"linear": 1.0, "angular": 1.0}})(m)),
                                 r"base type: library 'fixed', manifest 'holonomic'"),
    "version 3": (_set("manifest_version", 3), r"manifest version 3, this fabgen reads version 4"),
    "version 5": (_set("manifest_version", 5), r"manifest version 5, this fabgen reads version 4"),
}


@pytest.mark.parametrize("case", list(EDITS))
def test_edited_manifest_is_refused_naming_the_key(folder, case):
    edit, pattern = EDITS[case]
    m = json.loads((folder / "manifest.json").read_text())
    edit(m)
    _write(folder, m)
    with pytest.raises(PlannerLoadError, match=pattern) as err:
        Planner(folder)
    assert "rebuild" in str(err.value)


def test_unreadable_manifest_files_are_refused(folder):
    path = folder / "manifest.json"
    raw = path.read_bytes()
    cases = {
        "non-UTF-8": (raw[:200] + b"\xff\xfe" + raw[200:], r"is not UTF-8 text \(byte 0xff at offset 200\)"),
        "truncated": (raw[:len(raw) // 2], r"is not valid JSON"),
        "empty": (b"", r"is not valid JSON"),
        "deeply nested": (b"[" * 200_000 + b"]" * 200_000, r"is not valid JSON"),
        "a list": (b"[1, 2]", r"the top level must be a JSON object, got a list"),
        "huge": (raw + b" " * (5 << 20), r"is larger than 4 MiB"),
    }
    for name, (content, pattern) in cases.items():
        path.write_bytes(content)
        with pytest.raises(PlannerLoadError, match=pattern + ".*rebuild") as err:
            Planner(folder)
        assert str(path) in str(err.value), name
    path.write_bytes(raw)
    assert Planner(folder).name == "panda"  # the intact manifest loads again


# ---- the wrapper's arguments ------------------------------------------------------------------------------

def test_out_must_be_a_contiguous_float64_vector(planner, goal):
    want = planner.compute(Q0, QD, goal, OBS)
    good = np.full(7, 5.0)
    assert planner.compute(Q0, QD, goal, OBS, out=good) is good
    np.testing.assert_array_equal(good, want)
    status, got = planner.try_compute(Q0, QD, goal, OBS, out=np.empty(7))
    assert status == 0
    np.testing.assert_array_equal(got, want)
    bad = {
        "int": (np.zeros(7, dtype=np.int64), TypeError, r"out has dtype int64; pass a float64 array"),
        "float32": (np.zeros(7, dtype=np.float32), TypeError, r"out has dtype float32"),
        "short": (np.zeros(1), ValueError, r"out has shape \(1,\), expected \(7,\)"),
        "2-D": (np.zeros((2, 7)), ValueError, r"out has shape \(2, 7\), expected \(7,\)"),
        "strided": (np.zeros(14)[::2], ValueError, r"out is not contiguous"),
        "list": ([0.0] * 7, TypeError, r"out is list; pass a float64 array of shape \(7,\)"),
    }
    for name, (out, exc, pattern) in bad.items():
        before = np.array(out, copy=True)
        for call in (planner.compute, planner.try_compute):
            with pytest.raises(exc, match=pattern):
                call(Q0, QD, goal, OBS, out=out)
        np.testing.assert_array_equal(np.asarray(out), before, err_msg=name)  # nothing written


def test_strings_are_parameter_file_paths_never_vectors(planner, goal):
    digits = "0" * N_PARAMS  # N_PARAMS characters: once read as a vector of zeros
    for text in ("123", "0.1,0.2", digits, ""):
        for call in (planner.compute, planner.try_compute, planner.compute_ex):
            with pytest.raises(ParamsFileError, match="is not an existing parameter file: a string is read as"):
                call(Q0, QD, goal, params=text)
        with pytest.raises(ParamsFileError, match="not an existing parameter file"):
            planner.compute_batch(Q0[None], QD[None], goal, params=text)
        with pytest.raises(ParamsFileError, match="not an existing parameter file"):
            Planner(planner.path, params=text)
        with pytest.raises(ParamsFileError, match="not an existing parameter file"):
            planner.set_params(text)
    np.testing.assert_array_equal(planner.params, manual_vector())  # the failed set_params changed nothing
    for values, pattern in (({"B_max": "8"}, r"parameter B_max = '8' is not a number"),
                            ({"B_max": True}, r"parameter B_max = True is not a number"),
                            (b"12", r"params is bytes"), (12.0, r"params is float"),
                            (set(range(N_PARAMS)), r"params is set"), (iter(range(N_PARAMS)), r"params is range_it")):
        with pytest.raises(TypeError, match=pattern):
            planner.compute(Q0, QD, goal, params=values)


def test_parameter_file_works_wherever_params_are_taken(planner, goal, tmp_path):
    path = save_params_file(tmp_path / "best.yaml", {"B_max": 12.0, "m_base": 0.4})
    vec = manual_vector()
    vec[PARAM_NAMES.index("B_max")], vec[PARAM_NAMES.index("m_base")] = 12.0, 0.4
    want = planner.compute(Q0, QD, goal, OBS, params=vec)
    assert not np.array_equal(want, planner.compute(Q0, QD, goal, OBS))
    for p in (path, str(path)):
        np.testing.assert_array_equal(planner.compute(Q0, QD, goal, OBS, params=p), want)
        np.testing.assert_array_equal(planner.try_compute(Q0, QD, goal, OBS, params=p)[1], want)
        np.testing.assert_array_equal(planner.compute_ex(Q0, QD, goal, OBS, params=p).qddot, want)
        np.testing.assert_array_equal(planner.compute_batch(np.stack([Q0, Q0]), np.stack([QD, QD]), goal, OBS,
                                                            params=p).qddot, np.stack([want, want]))
        np.testing.assert_array_equal(Planner(planner.path, params=p).compute(Q0, QD, goal, OBS), want)
    # per-call params do not stick; other real dtypes are converted
    np.testing.assert_array_equal(planner.params, manual_vector())
    np.testing.assert_array_equal(planner.compute(Q0, QD, goal, OBS, params=vec.astype(np.float32)),
                                  planner.compute(Q0, QD, goal, OBS, params=vec.astype(np.float32).astype(float)))


@pytest.mark.parametrize("dtype", [bool, complex, object])
def test_bool_complex_and_object_arrays_are_refused(planner, goal, dtype):
    args = {"q": Q0, "qdot": QD, "goal": goal, "obstacles": OBS, "params": manual_vector()}
    for name in args:
        bad = dict(args)
        bad[name] = np.ones_like(args[name], dtype=dtype)
        with pytest.raises(TypeError, match=f"{name} has dtype {np.dtype(dtype)}; pass real numbers"):
            planner.compute(**bad)
        batch = dict(bad, q=bad["q"][None], qdot=bad["qdot"][None])
        with pytest.raises(TypeError, match=f"{name} has dtype {np.dtype(dtype)}"):
            planner.compute_batch(**batch)
    with pytest.raises(TypeError, match="params has dtype bool"):
        planner.compute(Q0, QD, goal, params=[True] * N_PARAMS)  # a list of booleans is no vector either
    with pytest.raises(TypeError, match=f"q has dtype {np.dtype(dtype)}"):
        planner.forward_kinematics(np.ones(7, dtype=dtype))


def test_buffers_n_obstacles_is_checked_when_set(planner, goal):
    buf = planner.buffers()
    buf.q[:], buf.qdot[:], buf.goal[:] = Q0, QD, goal
    buf.obstacles[:2, :4] = OBS
    buf.n_obstacles = np.int64(2)
    assert buf.step() == 0 and type(buf.n_obstacles) is int
    np.testing.assert_array_equal(buf.qddot, planner.compute(Q0, QD, goal, OBS))
    m = planner.max_obstacles
    for k, exc, pattern in ((2**32, ValueError, r"n_obstacles = 4294967296 is outside \[0, 3\]"),
                            (-1, ValueError, r"n_obstacles = -1 is outside"),
                            (m + 1, ValueError, rf"n_obstacles = {m + 1} is outside \[0, {m}\]"),
                            (1.0, TypeError, r"n_obstacles must be an integer, got float 1\.0"),
                            (True, TypeError, r"n_obstacles must be an integer, got bool"),
                            ("1", TypeError, r"n_obstacles must be an integer, got str"),
                            (None, TypeError, r"got NoneType")):
        with pytest.raises(exc, match=pattern):
            buf.n_obstacles = k
        assert buf.n_obstacles == 2  # unchanged
    buf.n_obstacles = 0
    assert buf.step() == 0
    np.testing.assert_array_equal(buf.qddot, planner.compute(Q0, QD, goal))
    # the other counts, the same way
    for name, m in (("n_planes", planner.max_planes), ("n_boxes", planner.max_boxes)):
        with pytest.raises(ValueError, match=rf"{name} = {m + 1} is outside \[0, {m}\], the {name[2:]} slots"):
            setattr(buf, name, m + 1)
        with pytest.raises(TypeError, match=rf"{name} must be an integer, got float"):
            setattr(buf, name, 0.0)
        setattr(buf, name, np.int32(m))
        assert getattr(buf, name) == m and type(getattr(buf, name)) is int
    # the counts reach the library: a plane and boxes in the buffers act as passed to compute
    planes, boxes = np.array([[0.0, 0.2, 1.0, 0.1]]), np.tile([0.4, 0.3, 0.5, 0.05, 0.1, 0.05, 0.7], (4, 1))
    buf.planes[:], buf.boxes[:] = planes, boxes
    assert buf.step() == 0
    np.testing.assert_array_equal(buf.qddot, planner.compute(Q0, QD, goal, planes=planes, boxes=boxes))
    buf.n_boxes = 1
    assert buf.step() == 0
    np.testing.assert_array_equal(buf.qddot, planner.compute(Q0, QD, goal, planes=planes, boxes=boxes[:1]))



def test_buffer_views_cannot_be_rebound(planner, goal):
    """``buf.q = x`` would leave the C call reading the old array: every view refuses to be replaced, and
    writing into it reaches the planner."""
    buf = planner.buffers()
    for name in ("inp", "out", "q", "qdot", "goal", "goal_velocity", "goal_acceleration", "obstacles", "planes",
                 "boxes", "params", "qddot", "diagnostics"):
        view = getattr(buf, name)
        with pytest.raises(AttributeError, match=rf"PlannerBuffers\.{name} is a view .*buf\.{name}\[\.\.\.\]"):
            setattr(buf, name, np.zeros_like(view))
        assert getattr(buf, name) is view
    buf.q[...], buf.qdot[...], buf.goal[...] = Q0, QD, goal
    assert buf.step() == 0
    np.testing.assert_array_equal(buf.qddot, planner.compute(Q0, QD, goal))

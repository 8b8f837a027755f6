"""Code generation and build: C output equals the tree, header and manifest contents, reentrancy, cache,
compiler errors."""

from __future__ import annotations

import json
import os
import re
import shutil
import stat
import subprocess

import casadi as ca
import numpy as np
import pytest

import _build
from fabgen.codegen import BuildError, CodegenError, CompileError, CompilerNotFound, build_planner, load_manifest
from fabgen.codegen.generate import check_reentrant, check_signature
from fabgen.codegen.manifest import STATUS_CODES
from fabgen.layout import planner_layout
from fabgen.params import N_PARAMS, PARAMETERS, table_rows
from fabgen.runtime import Planner, Status
from fabgen.spec import SpecError, load_spec, parse_spec
from fabgen.world import by_port


@pytest.fixture(scope="session")
def panda():
    return _build.build("panda")


def _relative_error(got: np.ndarray, ref: np.ndarray) -> float:
    return float(np.max(np.abs(got - ref) / np.maximum(1.0, np.abs(ref)))) if got.size else 0.0


def _world(st: dict, i: int, used: bool = True) -> dict:
    """The world keywords of Planner.compute for state i: the used rows of each family (every slot when
    ``used`` is False) and the goal motion."""
    out = {"goal_velocity": st["goal_velocity"][i], "goal_acceleration": st["goal_acceleration"][i]}
    for port in ("planes", "boxes"):
        out[port] = st[port][i, :st[f"n_{port}"][i]] if used else st[port][i]
    return out


@pytest.mark.parametrize("robot", _build.ROBOTS)
def test_c_output_equals_casadi_function(robot):
    """200 seeded random states of the dynamic world (moving obstacles, planes, boxes, a moving goal): every
    output of the C library equals the tree's CasADi Function (1e-9)."""
    res = _build.build(robot)
    planner = Planner(res.dir)
    tree = _build.tree(robot)
    n = 200
    st = _build.random_states(planner.manifest, n, seed=1234)
    ref = _build.evaluate_tree(tree, st)
    assert all(np.all(np.isfinite(v)) for v in ref.values()), "reference outputs must be finite"

    # batch entry point, every slot of every state passed (unused ones disabled), every input per state
    b = planner.compute_batch(st["q"], st["qdot"], st["goal"], st["obstacles"], st["params"],
                              goal_velocity=st["goal_velocity"], goal_acceleration=st["goal_acceleration"],
                              planes=st["planes"], boxes=st["boxes"])
    contact = ref["contact"][:, 0] > 0.5
    assert 0 < contact.sum() < n, "the random states should include some contacts and some free states"
    np.testing.assert_array_equal(b.status, np.where(contact, Status.CONTACT, Status.OK))
    assert _relative_error(b.qddot, ref["qddot"]) <= 1e-9
    for name in planner.diagnostic_names:
        assert _relative_error(b.diagnostic(name), ref[name][:, 0]) <= 1e-9, name

    # single-step entry point with only the used slots: the wrapper disables the others itself
    for i in range(50):
        k = st["n_obstacles"][i]
        r = planner.compute_ex(st["q"][i], st["qdot"][i], st["goal"][i], st["obstacles"][i, :k], st["params"][i],
                               **_world(st, i))
        assert r.status == (Status.CONTACT if contact[i] else Status.OK)
        assert _relative_error(r.qddot, ref["qddot"][i]) <= 1e-9
        assert _relative_error(np.array([r.min_distance, r.beta]),
                               np.array([ref["min_distance"][i, 0], ref["beta"][i, 0]])) <= 1e-9


#: each new input kind alone: the random_states key that holds it
KINDS = {"goal_velocity": "goal_velocity", "goal_acceleration": "goal_acceleration", "moving obstacles": "obstacles",
         "planes": "planes", "boxes": "boxes"}


@pytest.mark.parametrize("kind", list(KINDS))
def test_each_new_input_kind_in_c_equals_casadi(panda, kind):
    """One new input kind at a time, the others empty or at rest: the C library equals the CasADi Function
    (1e-9) through compute, compute_batch (shared and per state) and PlannerBuffers, and the kind changes the
    output (it reaches the tree through the right port)."""
    planner = Planner(panda.dir)
    tree = _build.tree("panda")
    n = 40
    full = _build.random_states(planner.manifest, n, seed=77)
    without = _build.random_states(planner.manifest, n, seed=77, world=False)
    st = {k: v.copy() for k, v in without.items()}
    key = KINDS[kind]
    st[key] = full[key]
    if key in ("obstacles", "planes", "boxes"):
        # at least one used slot per state; the others disabled
        kind = by_port(key)
        attr, unused = kind.spec_field, kind.unused
        st[f"n_{key}"] = k = np.maximum(full[f"n_{key}"], 1)
        used = np.arange(planner.manifest["layout"][attr])[None, :] < k[:, None]
        st[key] = np.where(used[:, :, None], full[key], np.asarray(unused))
    if key == "obstacles":   # the reference: the same spheres at rest
        without = {**st, "obstacles": st["obstacles"].copy()}
        without["obstacles"][:, :, 4:] = 0.0
    ref = _build.evaluate_tree(tree, st)
    without = _build.evaluate_tree(tree, without)
    assert np.max(np.abs(ref["qddot"] - without["qddot"])) > 1e-6, f"{kind} does not change qddot"
    kw = {"goal_velocity": st["goal_velocity"], "goal_acceleration": st["goal_acceleration"], "planes": st["planes"],
          "boxes": st["boxes"]}
    b = planner.compute_batch(st["q"], st["qdot"], st["goal"], st["obstacles"], st["params"], **kw)
    assert _relative_error(b.qddot, ref["qddot"]) <= 1e-9
    assert _relative_error(b.diagnostic("min_distance"), ref["min_distance"][:, 0]) <= 1e-9
    buf = planner.buffers()
    for i in range(n):
        k = st["n_obstacles"][i]
        status, qddot = planner.try_compute(st["q"][i], st["qdot"][i], st["goal"][i], st["obstacles"][i, :k],
                                            st["params"][i], **_world(st, i))
        assert status == b.status[i] and _relative_error(qddot, ref["qddot"][i]) <= 1e-9, i
        # the same state written into PlannerBuffers, every slot of every family
        buf.q[:], buf.qdot[:], buf.goal[:], buf.params[:] = st["q"][i], st["qdot"][i], st["goal"][i], st["params"][i]
        buf.goal_velocity[:], buf.goal_acceleration[:] = st["goal_velocity"][i], st["goal_acceleration"][i]
        buf.obstacles[:], buf.planes[:], buf.boxes[:] = st["obstacles"][i], st["planes"][i], st["boxes"][i]
        buf.n_obstacles, buf.n_planes, buf.n_boxes = planner.max_obstacles, planner.max_planes, planner.max_boxes
        assert buf.step() == b.status[i]
        np.testing.assert_array_equal(buf.qddot, b.qddot[i])
    # shared: state 0's world for every state
    shared = {name: v[0] for name, v in kw.items()}
    s = planner.compute_batch(st["q"], st["qdot"], st["goal"][0], st["obstacles"][0], st["params"][0], **shared)
    ref0 = _build.evaluate_tree(tree, {**{k: np.repeat(v[:1], n, axis=0) for k, v in st.items()},
                                       "q": st["q"], "qdot": st["qdot"]})
    assert _relative_error(s.qddot, ref0["qddot"]) <= 1e-9


def test_header_documents_the_api(panda):
    h = panda.header.read_text()
    m = load_manifest(panda.dir)

    def macro(name):
        found = re.search(rf"^#define PANDA_{name} (.+)$", h, re.M)
        assert found, f"PANDA_{name} missing from the header"
        return found.group(1).strip()

    assert macro("DOF") == "7" and macro("MAX_OBSTACLES") == str(_build.SLOTS)
    assert macro("MAX_PLANES") == "1" and macro("MAX_BOXES") == "4" and macro("GOAL_MOTION_SIZE") == "3"
    assert (macro("OBSTACLE_STRIDE"), macro("PLANE_STRIDE"), macro("BOX_STRIDE")) == ("10", "4", "7")
    assert macro("N_PARAMS") == str(N_PARAMS) and macro("GOAL_SIZE") == "6"
    assert macro("N_WORLD_COUNTS") == "3" and macro("N_INPUT_PORTS") == str(len(m["layout"]["inputs"]))
    for i, port in enumerate(m["layout"]["inputs"]):
        assert macro(f"PORT_{port['name'].upper()}") == str(i)
        # every input documented, from the layout's own text
        assert re.search(rf"^ \*   {port['name']} +{port['size']} doubles at offset +{port['offset']}: "
                         rf"{re.escape(port['doc'])}$", h, re.M), port["name"]
    for i, port in enumerate(("OBSTACLES", "PLANES", "BOXES")):
        assert macro(f"COUNT_{port}") == str(i)
    assert macro("SPEC_HASH") == f'"{m["spec_hash"]}"'
    assert macro("FABGEN_VERSION") == f'"{m["versions"]["fabgen"]}"'
    assert macro("CASADI_VERSION") == f'"{ca.__version__}"'
    for name, value, _ in STATUS_CODES:
        assert int(macro(name).strip("()")) == value
    manual = [float(v) for v in macro("MANUAL_PARAMS").strip("{} ").split(",")]
    assert manual == [p.manual for p in PARAMETERS]
    for i, p in enumerate(PARAMETERS):
        assert macro(f"PARAM_{p.name.upper()}") == str(i)
    compact = re.sub(r"\s+", " ", h)
    assert ("int panda_compute(const double *q, const double *qdot, const double *goal, const panda_world *world, "
            "const double *params, double *qddot);") in compact
    assert ("typedef struct panda_world { /** PANDA_GOAL_MOTION_SIZE doubles or NULL (zero): velocity of the goal "
            "position [m/s] (0: a goal at rest). */ const double *goal_velocity;") in compact
    for field in ("const double *goal_acceleration;", "const double *obstacles; int n_obstacles;",
                  "const double *planes; int n_planes;", "const double *boxes; int n_boxes; } panda_world;"):
        assert field in compact, field
    for fn in ("int panda_compute_ex(const double *q, const double *qdot, const double *goal, const panda_world "
               "*world, const double *params, double *qddot, panda_diagnostics *diagnostics);",
               "int panda_compute_batch(int n_states, const double *const *inputs, const ptrdiff_t *strides, "
               "const int *counts, double *qddot, double *diagnostics, int *status);",
               "int panda_compute_packed(const double *inputs, const int *counts, double *outputs);",
               "void panda_world_sizes(int *max_planes, int *max_boxes);", "*panda_default_params(void)",
               "*panda_param_name(int index)", "*panda_status_string(int status)", "*panda_spec_hash(void)",
               "panda_forward_kinematics("):
        assert fn in compact, fn
    for j in m["joints"]:
        assert j["name"] in h


def test_wrapper_and_header_compile_without_warnings(panda, tmp_path):
    cc = shutil.which("cc") or shutil.which("gcc")
    for std in ("-std=c99", "-std=c11"):
        subprocess.run([cc, std, "-pedantic", "-Wall", "-Wextra", "-Werror", "-c", "-o", str(tmp_path / "w.o"),
                        str(panda.dir / "panda.c")], check=True, capture_output=True, text=True)
    user = tmp_path / "user.c"
    user.write_text('#include "panda.h"\nint main(void) {\n  double q[PANDA_DOF] = {0}, qd[PANDA_DOF] = {0}, '
                    'g[PANDA_GOAL_SIZE] = {0}, p[PANDA_N_PARAMS] = PANDA_MANUAL_PARAMS, a[PANDA_DOF];\n'
                    '  const double v[PANDA_GOAL_MOTION_SIZE] = {0.1, 0.0, 0.0};\n'
                    '  const double o[PANDA_OBSTACLE_STRIDE] = {0.5, 0.0, 0.4, 0.05, 0.0, -0.1, 0.0, 0.0, 0.0, 0.0};\n'
                    '  const double pl[PANDA_PLANE_STRIDE] = {0.0, 0.0, 1.0, -0.05};\n'
                    '  panda_world w = {0};\n  panda_diagnostics d;\n'
                    '  w.goal_velocity = v;\n  w.obstacles = o;\n  w.n_obstacles = 1;\n  w.planes = pl;\n'
                    '  w.n_planes = 1;\n'
                    '  return panda_compute_ex(q, qd, g, &w, p, a, &d) == PANDA_OK ? 0 : 1;\n}\n')
    subprocess.run([cc, "-std=c99", "-pedantic", "-Wall", "-Wextra", "-Werror", f"-I{panda.dir}", "-c", "-o",
                    str(tmp_path / "u.o"), str(user)], check=True, capture_output=True, text=True)


def test_no_mutable_global_state_and_no_heap(panda):
    """The library's objects have no writable data (.data/.bss/common) and call no allocator."""
    nm = shutil.which("nm")
    if nm is None:
        pytest.skip("nm (binutils) is not installed")
    for obj in ("panda.o", "panda_tree.o"):
        out = subprocess.run([nm, str(panda.dir / obj)], check=True, capture_output=True, text=True).stdout
        writable = [line for line in out.splitlines() if re.match(r"^\s*[0-9a-f]*\s+[bBdDcCgGsS]\s", line)]
        assert not writable, f"{obj} has writable global data: {writable}"
        undefined = re.findall(r"^\s+U (\S+)$", out, re.M)
        assert not {"malloc", "calloc", "realloc", "free"} & set(undefined), undefined
    with pytest.raises(CodegenError, match="mutable global state"):
        check_reentrant("static int counter = 0;\nint f(void) { return counter++; }\n")
    with pytest.raises(CodegenError, match="malloc"):
        check_reentrant("void f(void) { double *w = malloc(8); }\n")


def test_work_arrays_are_sized_at_generation_time(panda):
    m = load_manifest(panda.dir)
    wrapper = (panda.dir / "panda.c").read_text()
    header = (panda.dir / "panda_tree.h").read_text()
    work = m["codegen"]["work"]
    fns = m["codegen"]["functions"]
    assert set(work) == {fns["kinematics"], fns["root"], fns["fk"], *(x["function"] for x in m["codegen"]["leaves"]),
                         *(x["gate"] for x in m["codegen"]["leaves"])}
    assert [x["port"] for x in m["codegen"]["leaves"]] == ["obstacles", "planes", "boxes"]
    for fn in work:
        for field, value in work[fn].items():
            assert f"#define {fn}_{field.upper()} {value}\n" in header
    for field in ("sz_arg", "sz_res", "sz_iw", "sz_w"):
        # the stages share one set of work arrays, sized to the largest
        stack = max(w[field] for f, w in work.items() if f != fns["fk"])
        assert m["codegen"]["stack"][field] >= stack
        assert f"#define STAGE_{field.upper()} {m['codegen']['stack'][field]}\n" in wrapper
        assert f"#define FK_{field.upper()} {work[fns['fk']][field]}\n" in wrapper
    assert "casadi_real w[AT_LEAST_1(STAGE_SZ_W)];" in wrapper


def test_manifest_describes_the_build(panda):
    m = load_manifest(panda.dir)
    spec = load_spec("panda")
    tree = _build.tree("panda")
    assert m["name"] == "panda" and m["robot"]["name"] == "panda"
    assert [j["name"] for j in m["joints"]] == tree.robot.joint_names
    assert m["layout"] == planner_layout(7, _build.SLOTS, 6, 1, 4).to_dict()
    n_obst = 10 * _build.SLOTS
    assert [p["offset"] for p in m["layout"]["inputs"]] == [0, 7, 14, 20, 23, 26, 26 + n_obst, 30 + n_obst,
                                                            58 + n_obst]
    assert m["manifest_version"] == 4
    assert m["world"] == [{"port": port, "count": f"n_{port}", "slot": slot, "slots_key": attr,
                           "slots": m["layout"][attr], "stride": stride, "fields": list(by_port(port).fields),
                           "unused": list(unused),
                           "doc": next(p["doc"] for p in m["layout"]["inputs"] if p["name"] == port)}
                          for (port, attr, stride, unused), slot in [((k.port, k.spec_field, k.stride, k.unused), k.slot)
                                                                     for k in Planner(panda.dir).kinds]]
    assert m["parameters"] == table_rows()
    assert {"low", "high", "type", "distribution", "manual"} <= set(m["parameters"][0])
    assert m["versions"]["casadi"] == ca.__version__
    assert set(m["links"]) >= {s.link for s in spec.collision_spheres}
    for f in m["files"].values():
        assert (panda.dir / f).is_file(), f
    # the copy of the spec reads back to the same spec
    import yaml
    copy = parse_spec(yaml.safe_load((panda.dir / "spec.yaml").read_text()))
    assert copy.hash() == m["spec_hash"]
    assert json.loads(json.dumps(m)) == m


def test_identical_build_is_cached_and_changes_rebuild(tmp_path):
    out = tmp_path / "ur5"
    first = build_planner("ur5", out_dir=out, max_obstacles=1)
    assert not first.cached and set(first.timings) >= {"symbolic", "codegen", "compile", "total"}
    lib_mtime = first.library.stat().st_mtime_ns
    second = build_planner("ur5", out_dir=out, max_obstacles=1)
    assert second.cached and second.build_id == first.build_id and "cached" in second.summary()
    assert first.library.stat().st_mtime_ns == lib_mtime
    third = build_planner("ur5", out_dir=out, max_obstacles=1, opt="-O0")
    assert not third.cached and third.build_id != first.build_id
    assert load_manifest(out)["build"]["opt"] == ["-O0"]
    renamed = build_planner("ur5", out_dir=tmp_path / "arm", name="arm", max_obstacles=1)
    assert renamed.name == "arm" and (tmp_path / "arm" / "libarm.so").is_file()
    assert Planner(renamed.dir).compute(np.zeros(6), np.zeros(6), np.array([0.3, 0.2, 0.4, 0, 0, 1.0])).shape == (6,)


def test_slot_overrides_set_the_layout(tmp_path):
    """max_obstacles, max_planes and max_boxes override the spec's slots; zero compiles a family out."""
    res = build_planner("ur5", out_dir=tmp_path / "ur5", max_obstacles=2, max_planes=0, max_boxes=1)
    planner = Planner(res.dir)
    assert (planner.max_obstacles, planner.max_planes, planner.max_boxes) == (2, 0, 1)
    assert [p["size"] for p in planner.manifest["layout"]["inputs"][5:8]] == [20, 0, 7]
    assert "#define UR5_MAX_PLANES 0" in res.header.read_text()
    with pytest.raises(ValueError, match="1 planes given but planner ur5 has 0 planes slots; .*max_planes"):
        planner.compute(np.zeros(6), np.zeros(6), np.array([0.3, 0.2, 0.4, 0, 0, 1.0]), planes=[[0, 0, 1.0, 0]])


def test_relative_output_folder(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    res = build_planner("ur5", out_dir="rel/ur5", max_obstacles=1)
    assert res.dir == tmp_path / "rel" / "ur5" and res.library.is_file()


def test_missing_compiler_is_a_clear_error(tmp_path):
    with pytest.raises(CompilerNotFound, match="no C compiler found"):
        build_planner("panda", out_dir=tmp_path / "x", cc="/nonexistent/bin/cc", max_obstacles=1)


def test_compiler_with_arguments_keeps_them(tmp_path):
    res = build_planner("ur5", out_dir=tmp_path / "w", cc="gcc -DFABGEN_TEST_DEFINE=1", max_obstacles=1)
    assert "-DFABGEN_TEST_DEFINE=1" in load_manifest(res.dir)["build"]["cc"]
    assert "-DFABGEN_TEST_DEFINE=1" in (res.dir / "build.log").read_text()


def test_continuous_joints_are_unlimited_in_manifest_and_header(tmp_path):
    spec = tmp_path / "pendulum.yaml"
    spec.write_text("robot: double_pendulum_continuous\nmax_obstacles: 1\ngoal: {link: link2}\n"
                    "collision_spheres: [{link: link2, radius: 0.05}]\n")
    res = build_planner(spec, out_dir=tmp_path / "pendulum")
    joints = load_manifest(res.dir)["joints"]
    assert [(j["lower"], j["upper"]) for j in joints] == [(None, None), (None, None)]
    assert "[-inf, inf]" in res.header.read_text()
    assert "infinity()" in (res.dir / "pendulum_traits.hpp").read_text()
    qddot = Planner(res.dir).compute(np.array([3.0, -3.0]), np.zeros(2), np.array([0.0, 0.1, 0.3]))
    assert np.all(np.isfinite(qddot))


def test_compile_error_names_the_log(tmp_path):
    fake = tmp_path / "fakecc"
    fake.write_text('#!/bin/sh\nif [ "$1" = "--version" ]; then echo "fakecc 1.0"; exit 0; fi\n'
                    'echo "fakecc: internal error: out of registers" >&2\nexit 1\n')
    fake.chmod(fake.stat().st_mode | stat.S_IEXEC)
    out = tmp_path / "panda"
    with pytest.raises(CompileError) as err:
        build_planner("panda", out_dir=out, cc=str(fake), max_obstacles=1)
    assert str(out / "build.log") in str(err.value)
    assert "out of registers" in err.value.log.read_text()
    assert not (out / "manifest.json").exists(), "a failed build must not look finished"


def test_bad_arguments_are_rejected(tmp_path):
    with pytest.raises(BuildError, match="not a C identifier"):
        build_planner("panda", out_dir=tmp_path / "a", name="3d-arm")
    with pytest.raises(BuildError, match="reserved"):
        build_planner("panda", out_dir=tmp_path / "a", name="double")
    with pytest.raises(BuildError, match="compiler flags"):
        build_planner("panda", out_dir=tmp_path / "a", opt="O2")
    with pytest.raises(BuildError, match="max_obstacles"):
        build_planner("panda", out_dir=tmp_path / "a", max_obstacles=-1)
    with pytest.raises(BuildError, match="max_planes must be an integer >= 0, got 1.0"):
        build_planner("panda", out_dir=tmp_path / "a", max_planes=1.0)
    with pytest.raises(SpecError, match="max_boxes: must be at most"):
        build_planner("panda", out_dir=tmp_path / "a", max_boxes=10**6)
    f = tmp_path / "file"
    f.write_text("")
    with pytest.raises(BuildError, match="not a folder"):
        build_planner("panda", out_dir=f)


def test_signature_check_names_the_mismatch():
    tree = _build.tree("panda")
    q = ca.SX.sym("q", 7)
    wrong = ca.Function("panda_tree", [q], [q], ["q"], ["qddot"])
    with pytest.raises(CodegenError, match="inputs"):
        check_signature(wrong, tree.layout)
    check_signature(tree.function, tree.layout)


def test_templates_env_override(monkeypatch, tmp_path):
    from fabgen.codegen.render import templates_dir
    monkeypatch.setenv("FABGEN_TEMPLATES", str(tmp_path))
    with pytest.raises(FileNotFoundError, match="FABGEN_TEMPLATES"):
        templates_dir()
    monkeypatch.delenv("FABGEN_TEMPLATES")
    assert (templates_dir() / "planner.h.j2").is_file()
    assert os.path.isdir(templates_dir())


def test_stages_under_other_names_are_generated_under_the_planner_name(tmp_path):
    """Stage Functions with other names (and an MX root) are generated under the planner's C symbols."""
    import dataclasses

    def renamed(spec):
        t = _build.tree("xarm7", 1)
        st = t.stages
        f = st.root
        mx = f.mx_in()
        root = ca.Function("some_other_name", mx, f.call(mx), f.name_in(), f.name_out())
        kin = ca.Function("another", st.kinematics.sx_in(), st.kinematics.call(st.kinematics.sx_in()),
                          st.kinematics.name_in(), st.kinematics.name_out())
        return dataclasses.replace(t, spec=spec, stages=dataclasses.replace(st, root=root, kinematics=kin))

    res = build_planner("xarm7", out_dir=tmp_path / "x", name="xarm7", max_obstacles=1, tree_builder=renamed)
    text = res.c_source.read_text()
    assert "int xarm7_root(" in text and "int xarm7_kinematics(" in text and "int xarm7_obstacles_leaf(" in text
    planner = Planner(res.dir)
    st = _build.random_states(planner.manifest, 20, seed=5)
    ref = _build.evaluate_tree(_build.tree("xarm7", 1), st)
    b = planner.compute_batch(st["q"], st["qdot"], st["goal"], st["obstacles"], st["params"],
                              goal_velocity=st["goal_velocity"], goal_acceleration=st["goal_acceleration"],
                              planes=st["planes"], boxes=st["boxes"])
    assert _relative_error(b.qddot, ref["qddot"]) <= 1e-9

"""The generated C under the compiler's scrutiny: every C file of a built planner compiles with
``-Wall -Wextra -Werror``, and a seeded fuzzer of the C API (``templates/fuzz_planner.c.j2``) runs under
AddressSanitizer and UndefinedBehaviorSanitizer without a report or a violation of the header's contract."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
from pathlib import Path

import pytest

import _build
from fabgen.codegen.manifest import load_manifest
from fabgen.codegen.render import render_template

CC = shutil.which("cc") or shutil.which("gcc")
SANITIZE = ("-fsanitize=address,undefined", "-fno-sanitize-recover=all")
#: sanitizer reports abort the process; leaks are reported too (the library allocates nothing, the fuzzer
#: frees what it allocates)
SANITIZER_ENV = {"ASAN_OPTIONS": "abort_on_error=1:detect_leaks=1", "UBSAN_OPTIONS": "print_stacktrace=1"}
FUZZ_SEED = 20240611
FUZZ_CALLS = 100_000

needs_cc = pytest.mark.skipif(CC is None, reason="a C compiler (cc or gcc) is needed")


def _compile(args: list[str], cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run([CC, *args], cwd=cwd, capture_output=True, text=True)


def _sanitizers_link(tmp: Path) -> bool:
    """Whether the compiler builds and runs a program with the sanitizers (its runtime libraries installed)."""
    src = tmp / "probe.c"
    src.write_text("#include <stdlib.h>\nint main(void) { int *p = malloc(sizeof *p); *p = 0; free(p); return 0; }\n")
    if _compile([*SANITIZE, "-o", str(tmp / "probe"), str(src)], tmp).returncode != 0:
        return False
    return subprocess.run([str(tmp / "probe")], env={**os.environ, **SANITIZER_ENV}).returncode == 0


@pytest.mark.parametrize("robot", _build.ROBOTS)
@needs_cc
def test_every_c_file_of_a_planner_compiles_with_werror(robot, tmp_path):
    """-Wall -Wextra -Werror -pedantic at -O2 (flow-based warnings need optimization) on the wrapper and on the
    CasADi-generated tree; the tree switches off only -Wunused-parameter (CasADi's calling convention), the
    wrapper nothing."""
    planner = _build.build(robot)
    sources = sorted(planner.dir.glob("*.c"))
    assert {s.name for s in sources} == {f"{robot}.c", f"{robot}_tree.c"}
    for src in sources:
        p = _compile(["-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", "-pedantic", "-c", "-o",
                      str(tmp_path / (src.stem + ".o")), str(src)], planner.dir)
        assert p.returncode == 0, f"{src.name} does not compile warning-free:\n{p.stderr}"
    suppressed = {f.name: re.findall(r'#pragma GCC diagnostic ignored "([^"]+)"', f.read_text()) for f in sources}
    assert suppressed == {f"{robot}.c": [], f"{robot}_tree.c": ["-Wunused-parameter"]}
    # fabgen build compiled both with warnings on, and the compiler said nothing
    log = (planner.dir / "build.log").read_text()
    assert log.count("-Wall -Wextra") == 2 and "warning" not in log, log


@pytest.fixture(scope="module")
def fuzzer(tmp_path_factory) -> Path:
    """The fuzzer of the Panda planner, linked with the planner's sources, all compiled with the sanitizers."""
    if CC is None:
        pytest.skip("a C compiler (cc or gcc) is needed")
    d = tmp_path_factory.mktemp("fuzz")
    if not _sanitizers_link(d):
        pytest.skip(f"{CC} cannot build programs with {' '.join(SANITIZE)} (sanitizer runtimes not installed)")
    planner = _build.build("panda")
    src = d / "fuzz_panda.c"
    src.write_text(render_template("fuzz_planner.c.j2", load_manifest(planner.dir)))
    flags = ["-std=c99", "-O1", "-g", "-fno-omit-frame-pointer", *SANITIZE, f"-I{planner.dir}", "-Wall", "-Wextra",
             "-Werror", "-pedantic"]
    objs = []
    for c in (src, planner.dir / "panda.c", planner.dir / "panda_tree.c"):
        obj = d / (c.stem + ".o")
        p = _compile([*flags, "-c", "-o", str(obj), str(c)], d)
        assert p.returncode == 0, f"{c.name}:\n{p.stderr}"
        objs.append(str(obj))
    p = _compile([*SANITIZE, "-o", str(d / "fuzz_panda"), *objs, "-lm"], d)
    assert p.returncode == 0, p.stderr
    return d / "fuzz_panda"


def _fuzz(exe: Path, seed: int, calls: int) -> subprocess.CompletedProcess:
    return subprocess.run([str(exe), str(seed), str(calls)], capture_output=True, text=True, timeout=300,
                          env={**os.environ, **SANITIZER_ENV})


def _summary(line: str) -> dict[str, int]:
    m = re.fullmatch(
        r"fuzz_panda: seed (?P<seed>\d+), (?P<calls>\d+) calls; ok (?P<ok>\d+), contact (?P<contact>\d+), "
        r"bad_argument (?P<bad>\d+), nonfinite_input (?P<input>\d+), nonfinite_result (?P<result>\d+); "
        r"obstacle at a sphere centre (?P<centre_contact>\d+)/(?P<centre>\d+) contact, around the base "
        r"(?P<base_contact>\d+)/(?P<base>\d+) contact, plane above the robot (?P<plane_contact>\d+)/(?P<plane>\d+) "
        r"contact, box around the robot (?P<box_contact>\d+)/(?P<box>\d+) contact; disabled-slot checks "
        r"(?P<disabled>\d+), NULL-default checks (?P<defaults>\d+); checksum (?P<checksum>[0-9a-f]{16})", line.strip())
    assert m, line
    return {k: (int(v, 16) if k == "checksum" else int(v)) for k, v in m.groupdict().items()}


def test_fuzzed_c_api_keeps_its_contract_under_sanitizers(fuzzer):
    """Random states of the dynamic world (moving obstacles, planes, boxes, a moving goal), NaN/inf/1e300/denormals
    in every input, every NULL argument, bad counts of every family, penetration of each kind and disabled slots
    of each family: no sanitizer report, no contract violation (the fuzzer checks every call), every case
    exercised."""
    p = _fuzz(fuzzer, FUZZ_SEED, FUZZ_CALLS)
    assert p.returncode == 0 and p.stderr == "", f"exit {p.returncode}\n{p.stdout}\n{p.stderr}"
    s = _summary(p.stdout)
    assert s["seed"] == FUZZ_SEED and s["calls"] >= FUZZ_CALLS
    # every status the header documents was produced, and every kind of case ran
    for key in ("ok", "contact", "bad", "input", "result", "centre", "base", "plane", "box", "disabled", "defaults"):
        assert s[key] > 0, (key, p.stdout)
    # a sphere of radius 1 around the Panda's base swallows its elbow sphere in every configuration (the
    # fuzzer itself requires contact of an obstacle centred on the hand sphere, of a plane above the robot and
    # of a box around it)
    assert s["base_contact"] == s["base"] and s["centre_contact"] == s["centre"]
    assert s["plane_contact"] == s["plane"] and s["box_contact"] == s["box"]


def test_fuzzer_is_deterministic_per_seed(fuzzer):
    runs = [_fuzz(fuzzer, seed, 3000) for seed in (7, 7, 8)]
    assert all(r.returncode == 0 for r in runs), [r.stderr for r in runs]
    first, again, other = (_summary(r.stdout) for r in runs)
    assert first == again
    assert first["checksum"] != other["checksum"]


#: a C program calling panda_compute with one array one double short: (declarations, the call's arguments)
SHORT_ARRAYS = {
    "q": ("double *q = calloc(PANDA_DOF - 1, sizeof(double)), *x = q;",
          "panda_compute(q, qdot, goal, NULL, NULL, qddot)"),
    "obstacles": ("double q[PANDA_DOF] = {0}, *x = calloc(2 * PANDA_OBSTACLE_STRIDE - 1, sizeof(double));\n"
                  "    panda_world w = {0};\n    w.obstacles = x;\n    w.n_obstacles = 2;",
                  "panda_compute(q, qdot, goal, &w, NULL, qddot)"),
    "boxes": ("double q[PANDA_DOF] = {0}, *x = calloc(PANDA_BOX_STRIDE - 1, sizeof(double));\n"
              "    panda_world w = {0};\n    w.boxes = x;\n    w.n_boxes = 1;",
              "panda_compute(q, qdot, goal, &w, NULL, qddot)"),
    "goal_velocity": ("double q[PANDA_DOF] = {0}, *x = calloc(PANDA_GOAL_MOTION_SIZE - 1, sizeof(double));\n"
                      "    panda_world w = {0};\n    w.goal_velocity = x;",
                      "panda_compute(q, qdot, goal, &w, NULL, qddot)"),
}


@pytest.mark.parametrize("array", list(SHORT_ARRAYS))
def test_sanitized_planner_reports_a_short_input_array(fuzzer, array):
    """The control: the planner objects are instrumented, so an input array one double short (what the
    fuzzer's exact-length heap blocks would expose), q or an array of the world, is a heap-buffer-overflow report
    and an abort."""
    d = fuzzer.parent
    src = d / f"short_{array}.c"
    decl, call = SHORT_ARRAYS[array]
    src.write_text('#include <stdlib.h>\n#include "panda.h"\nint main(void) {\n'
                   f"    {decl}\n"
                   "    double qdot[PANDA_DOF] = {0}, goal[PANDA_GOAL_SIZE] = {0}, qddot[PANDA_DOF];\n"
                   f"    int status = {call};\n"
                   "    free(x);\n    return status == PANDA_OK ? 0 : 3;\n}\n")
    planner = _build.build("panda")
    exe = d / f"short_{array}"
    p = _compile(["-std=c99", "-g", *SANITIZE, f"-I{planner.dir}", "-o", str(exe), str(src),
                  str(d / "panda.o"), str(d / "panda_tree.o"), "-lm"], d)
    assert p.returncode == 0, p.stderr
    run = subprocess.run([str(exe)], capture_output=True, text=True, env={**os.environ, **SANITIZER_ENV})
    assert run.returncode != 0
    assert "heap-buffer-overflow" in run.stderr and "panda_compute" in run.stderr, run.stderr

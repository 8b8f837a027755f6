"""The generated C under the compiler's scrutiny: every C file of a built planner compiles with
``-Wall -Wextra -Werror``, a seeded fuzzer of the C API (``templates/fuzz_planner.c.j2``) runs under
AddressSanitizer and UndefinedBehaviorSanitizer without a report or a violation of the header's contract
(``<name>_compute_work`` and ``<name>_velocity_command`` included), on the Panda and on the Panda on a
differential-drive base (``<name>_base_world_velocity`` too), and ``<name>_compute_work`` in 8 concurrent threads,
each with its own work area, equals ``<name>_compute_ex`` run serially, bit for bit, under ASan/UBSan and under
ThreadSanitizer."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
from pathlib import Path
from typing import Any

import numpy as np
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
#: calls of the fuzz test (compute_work's three calls next to every compute_ex count as calls)
FUZZ_CALLS = 200_000
#: calls of the differential-drive planner's fuzz test (its tree compiles in about 20 s under the sanitizers)
DIFF_DRIVE_FUZZ_CALLS = 50_000
#: calls of the fuzz test of a planner with a distance field (its sampled leaves; the other kinds are fuzzed above)
FIELD_FUZZ_CALLS = 1500
#: calls of the fuzz test of a planner with capsule slots (the other kinds are the Panda's, fuzzed above)
CAPSULE_FUZZ_CALLS = 20_000
#: ThreadSanitizer (it cannot be combined with AddressSanitizer): its reports are errors and end the process
TSAN = ("-fsanitize=thread",)
TSAN_ENV = {"TSAN_OPTIONS": "halt_on_error=1:abort_on_error=1"}
#: the threaded test: threads, steps per thread (each its own seeded states), the seed of the states
THREADS, THREAD_STEPS, THREAD_SEED = 8, 200, 8080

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


def _tsan_problem(tmp: Path) -> str | None:
    """Why ThreadSanitizer cannot build or run a threaded program here (its runtime missing, or a memory layout
    it refuses), or None when it can."""
    src = tmp / "tsan_probe.c"
    src.write_text("#include <pthread.h>\nstatic void *run(void *a) { return a; }\n"
                   "int main(void) { pthread_t t; if (pthread_create(&t, 0, run, 0)) return 1; "
                   "return pthread_join(t, 0); }\n")
    p = _compile([*TSAN, "-pthread", "-o", str(tmp / "tsan_probe"), str(src)], tmp)
    if p.returncode != 0:
        return (f"{CC} cannot link with {' '.join(TSAN)} (ThreadSanitizer runtime not installed): "
                f"{p.stderr.strip()[:300]}")
    run = subprocess.run([str(tmp / "tsan_probe")], capture_output=True, text=True, env={**os.environ, **TSAN_ENV})
    if run.returncode != 0:
        return f"a program built with {' '.join(TSAN)} does not run here: {run.stderr.strip()[:300]}"
    return None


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


def _make_fuzzer(tmp_path_factory, spec: str) -> Path:
    """The fuzzer of a shipped spec's planner (or a spec file's, tests/_build.py), linked with the planner's
    sources, all compiled with the sanitizers."""
    if CC is None:
        pytest.skip("a C compiler (cc or gcc) is needed")
    d = tmp_path_factory.mktemp(f"fuzz_{Path(spec).stem}")
    if not _sanitizers_link(d):
        pytest.skip(f"{CC} cannot build programs with {' '.join(SANITIZE)} (sanitizer runtimes not installed)")
    planner = _build.build(spec)
    robot = planner.name
    src = d / f"fuzz_{robot}.c"
    src.write_text(render_template("fuzz_planner.c.j2", load_manifest(planner.dir)))
    flags = ["-std=c99", "-O1", "-g", "-fno-omit-frame-pointer", *SANITIZE, f"-I{planner.dir}", "-Wall", "-Wextra",
             "-Werror", "-pedantic"]
    objs = []
    for c in (src, planner.dir / f"{robot}.c", planner.dir / f"{robot}_tree.c"):
        obj = d / (c.stem + ".o")
        p = _compile([*flags, "-c", "-o", str(obj), str(c)], d)
        assert p.returncode == 0, f"{c.name}:\n{p.stderr}"
        objs.append(str(obj))
    p = _compile([*SANITIZE, "-o", str(d / f"fuzz_{robot}"), *objs, "-lm"], d)
    assert p.returncode == 0, p.stderr
    return d / f"fuzz_{robot}"


@needs_cc
def test_wrapper_of_a_differential_drive_compiles_with_werror(tmp_path):
    """The wrapper of boxer_panda (its velocity command and base world velocity, qdot and qddot of N_VELOCITY
    doubles) at -O2 under -Wall -Wextra -Werror -pedantic, C99 and C11 (its CasADi tree is generated as any
    other's, and compiled warning-free by fabgen build: the build log is clean)."""
    planner = _build.build("boxer_panda")
    for std in ("-std=c99", "-std=c11"):
        p = _compile([std, "-O2", "-Wall", "-Wextra", "-Werror", "-pedantic", "-c", "-o", str(tmp_path / "w.o"),
                      str(planner.dir / "boxer_panda.c")], planner.dir)
        assert p.returncode == 0, p.stderr
    log = (planner.dir / "build.log").read_text()
    assert log.count("-Wall -Wextra") == 2 and "warning" not in log, log


@pytest.fixture(scope="module")
def fuzzer(tmp_path_factory) -> Path:
    """The fuzzer of the Panda planner."""
    return _make_fuzzer(tmp_path_factory, "panda")


def _fuzz(exe: Path, seed: int, calls: int) -> subprocess.CompletedProcess:
    return subprocess.run([str(exe), str(seed), str(calls)], capture_output=True, text=True, timeout=300,
                          env={**os.environ, **SANITIZER_ENV})


def _summary(line: str, robot: str = "panda") -> dict[str, Any]:
    """The fuzzer's summary line as numbers; ``cases`` maps each world kind's port to (contacts, penetration
    cases) of its contact slot (WorldKind.c_contact_slot)."""
    m = re.fullmatch(
        rf"fuzz_{robot}: seed (?P<seed>\d+), (?P<calls>\d+) calls; ok (?P<ok>\d+), contact (?P<contact>\d+), "
        r"bad_argument (?P<bad>\d+), nonfinite_input (?P<input>\d+), nonfinite_result (?P<result>\d+); "
        r"contact cases(?P<cases>( \w+ \d+/\d+)+); disabled-slot checks "
        r"(?P<disabled>\d+), NULL-default checks (?P<defaults>\d+); compute_work checks (?P<work>\d+), bad work area "
        r"checks (?P<bad_work>\d+); velocity_command checks (?P<command>\d+) \((?P<clipped>\d+) clipped\), "
        r"base_world_velocity checks (?P<base_velocity>\d+); checksum (?P<checksum>[0-9a-f]{16})", line.strip())
    assert m, line
    out: dict[str, Any] = {k: (int(v, 16) if k == "checksum" else int(v)) for k, v in m.groupdict().items()
                           if k != "cases"}
    out["cases"] = {port: (int(a), int(b)) for port, a, b in re.findall(r"(\w+) (\d+)/(\d+)", m["cases"])}
    return out


def _every_contact_case_is_contact(s: dict[str, Any], ports: list[str]) -> None:
    """Every kind's penetration case ran and gave contact each time (the fuzzer itself fails a certain contact
    that is not reported; for these robots the uncertain ones, a sphere or pole of radius 1 at the base,
    swallow a collision sphere in every configuration too)."""
    assert sorted(s["cases"]) == sorted(ports)
    for port, (contacts, cases) in s["cases"].items():
        assert cases > 0 and contacts == cases, (port, s["cases"])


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
    for key in ("ok", "contact", "bad", "input", "result", "disabled", "defaults", "work", "command", "clipped"):
        assert s[key] > 0, (key, p.stdout)
    # compute_work ran next to every compute_ex (bit for bit), each time also with a NULL and a misaligned work area
    assert s["bad_work"] == 2 * s["work"], p.stdout
    # velocity commands inside the limits (exactly qdot + dt qddot) and clipped ones; a fixed base has no base velocity
    assert s["clipped"] < s["command"] and s["base_velocity"] == 0, p.stdout
    _every_contact_case_is_contact(s, ["obstacles", "planes", "boxes"])


def test_fuzzed_c_api_with_capsules_keeps_its_contract(tmp_path_factory):
    """A planner with an optional world kind (two capsule slots, fabgen/world/capsule.py) and two collision
    capsules on the robot (their leaves against every kind), with the broad phase on (``influence``: the slots
    the fuzzer draws are near and far), under the same fuzzer: random, moving, degenerate (a = b) and disabled
    capsules among the other kinds, its count's bad values, and no sanitizer report or contract violation."""
    spec = _build.spec_file("panda", "panda_broad_capsules", max_capsules=2, influence=0.3,
                            collision_capsules=tuple(tuple(c.items()) for c in _build.ROBOT_CAPSULES))
    exe = _make_fuzzer(tmp_path_factory, spec)
    p = _fuzz(exe, FUZZ_SEED, CAPSULE_FUZZ_CALLS)
    assert p.returncode == 0 and p.stderr == "", f"exit {p.returncode}\n{p.stdout}\n{p.stderr}"
    s = _summary(p.stdout, "panda_broad_capsules")
    assert s["calls"] >= CAPSULE_FUZZ_CALLS
    for key in ("ok", "contact", "bad", "input", "result", "disabled", "defaults", "work"):
        assert s[key] > 0, (key, p.stdout)
    _every_contact_case_is_contact(s, ["obstacles", "planes", "boxes", "capsules"])


def test_fuzzed_c_api_with_a_distance_field_keeps_its_contract(tmp_path_factory):
    """A planner with a per-sphere world kind (the distance field, fabgen/world/field.py: slot i is collision
    sphere i's) under the same fuzzer: random, disabled and penetrating samples among the other kinds (disabled
    ones appended after the used ones), its count's bad values, and no sanitizer report or contract violation."""
    exe = _make_fuzzer(tmp_path_factory, _build.spec_file("panda", "panda_field", distance_field=True))
    p = _fuzz(exe, FUZZ_SEED, FIELD_FUZZ_CALLS)
    assert p.returncode == 0 and p.stderr == "", f"exit {p.returncode}\n{p.stdout}\n{p.stderr}"
    s = _summary(p.stdout, "panda_field")
    assert s["calls"] >= FIELD_FUZZ_CALLS
    for key in ("ok", "contact", "bad", "input", "disabled", "defaults", "work"):
        assert s[key] > 0, (key, p.stdout)
    _every_contact_case_is_contact(s, ["obstacles", "planes", "boxes", "field"])


@pytest.fixture(scope="module")
def diff_drive_fuzzer(tmp_path_factory) -> Path:
    """The fuzzer of the Panda on the differential-drive Boxer base (boxer_panda)."""
    return _make_fuzzer(tmp_path_factory, "boxer_panda")


def test_fuzzed_c_api_of_a_differential_drive_keeps_its_contract(diff_drive_fuzzer):
    """The same contract for a planner whose qdot and qddot hold u = (v, omega, qdot_arm) and udot (N_VELOCITY =
    DOF - 1 doubles, exact-size heap blocks), the robot anywhere in the plane (the penetration cases around its
    pose), and its base_world_velocity (J_nh(q)[0:3] u, NULL and NaN/inf arguments)."""
    p = _fuzz(diff_drive_fuzzer, FUZZ_SEED, DIFF_DRIVE_FUZZ_CALLS)
    assert p.returncode == 0 and p.stderr == "", f"exit {p.returncode}\n{p.stdout}\n{p.stderr}"
    s = _summary(p.stdout, "boxer_panda")
    assert s["seed"] == FUZZ_SEED and s["calls"] >= DIFF_DRIVE_FUZZ_CALLS
    for key in ("ok", "contact", "bad", "input", "result", "disabled", "defaults", "work", "command", "clipped",
                "base_velocity"):
        assert s[key] > 0, (key, p.stdout)
    assert s["bad_work"] == 2 * s["work"] and s["clipped"] < s["command"], p.stdout
    # a sphere of radius 1 at the base's pose swallows the footprint spheres in every configuration
    _every_contact_case_is_contact(s, ["obstacles", "planes", "boxes"])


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
                   "    double qdot[PANDA_N_VELOCITY] = {0}, goal[PANDA_GOAL_SIZE] = {0}, qddot[PANDA_N_VELOCITY];\n"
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


#: a C program: THREADS threads, each with its own malloc'ed work area full of garbage, step panda_compute_work on
#: their own states (a barrier starts them together); then panda_compute_ex on every state, serially, is the
#: reference the threads' status, qddot and diagnostics must equal bit for bit
THREADED_C = r"""/* threads_panda.c: panda_compute_work in concurrent threads against panda_compute_ex run serially.
 *
 *     threads_panda INPUTS COUNTS THREADS STEPS
 *
 * INPUTS: THREADS * STEPS packed input vectors (PANDA_N_INPUTS doubles each, the layout of panda_layout),
 * COUNTS: as many rows of PANDA_N_WORLD_COUNTS ints; thread t steps rows t * STEPS .. (t + 1) * STEPS - 1.
 * Prints one summary line; exits 0 when every threaded result equals the serial one bit for bit, else 1.
 */
#define _POSIX_C_SOURCE 200809L
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "panda.h"

#define N_IN PANDA_N_INPUTS
#define N_COUNTS PANDA_N_WORLD_COUNTS

/* offsets of the input ports in a packed input vector (from panda_layout, before any thread starts) */
static int g_offset[PANDA_N_INPUT_PORTS];

typedef struct {
    const double *in;          /* steps packed input vectors */
    const int *counts;         /* steps rows of counts */
    int steps;
    double *qddot;             /* steps x PANDA_N_VELOCITY */
    panda_diagnostics *diag;   /* steps */
    int *status;               /* steps */
    pthread_barrier_t *start;
    int out_of_memory;
} Job;

/* one step of packed input x: panda_compute_work in work, or panda_compute_ex where work is NULL */
static int step(const double *x, const int *counts, double *qddot, panda_diagnostics *d, void *work)
{
    panda_world w;
    const double *q = x + g_offset[PANDA_PORT_Q], *qdot = x + g_offset[PANDA_PORT_QDOT];
    const double *goal = x + g_offset[PANDA_PORT_GOAL], *params = x + g_offset[PANDA_PORT_PARAMS];
    w.goal_velocity = x + g_offset[PANDA_PORT_GOAL_VELOCITY];
    w.goal_acceleration = x + g_offset[PANDA_PORT_GOAL_ACCELERATION];
    w.obstacles = x + g_offset[PANDA_PORT_OBSTACLES];
    w.n_obstacles = counts[PANDA_COUNT_OBSTACLES];
    w.planes = x + g_offset[PANDA_PORT_PLANES];
    w.n_planes = counts[PANDA_COUNT_PLANES];
    w.boxes = x + g_offset[PANDA_PORT_BOXES];
    w.n_boxes = counts[PANDA_COUNT_BOXES];
    if (work) return panda_compute_work(q, qdot, goal, &w, params, qddot, d, work);
    return panda_compute_ex(q, qdot, goal, &w, params, qddot, d);
}

static void *run(void *arg)
{
    Job *job = (Job *)arg;
    const size_t size = panda_work_size();
    unsigned char *work = (unsigned char *)malloc(size);
    int i;
    if (work) memset(work, 0xa5, size);   /* garbage: the work area needs no initialisation */
    job->out_of_memory = !work;
    pthread_barrier_wait(job->start);
    for (i = 0; work && i < job->steps; ++i) {
        job->status[i] = step(job->in + (size_t)i * N_IN, job->counts + (size_t)i * N_COUNTS,
                              job->qddot + (size_t)i * PANDA_N_VELOCITY, job->diag + i, work);
    }
    free(work);
    return NULL;
}

static void *read_file(const char *path, size_t bytes)
{
    FILE *f = fopen(path, "rb");
    void *p = malloc(bytes ? bytes : 1);
    size_t got = 0;
    if (f && p) got = fread(p, 1, bytes, f);
    if (f) fclose(f);
    if (!f || !p || got != bytes) {
        fprintf(stderr, "threads_panda: cannot read %lu bytes of %s\n", (unsigned long)bytes, path);
        exit(2);
    }
    return p;
}

int main(int argc, char **argv)
{
    int sizes[PANDA_N_INPUT_PORTS], out_offsets[PANDA_N_OUTPUT_PORTS], out_sizes[PANDA_N_OUTPUT_PORTS];
    int n_threads, steps, n, i, t, mismatches = 0, ok = 0, contact = 0, other = 0;
    double *in, *qddot, ref_qddot[PANDA_N_VELOCITY];
    int *counts, *status;
    panda_diagnostics *diag, ref_diag;
    pthread_t *threads;
    Job *jobs;
    pthread_barrier_t start;
    if (argc != 5 || (n_threads = atoi(argv[3])) < 1 || (steps = atoi(argv[4])) < 1) {
        fprintf(stderr, "usage: %s INPUTS COUNTS THREADS STEPS\n", argv[0]);
        return 2;
    }
    if (panda_layout(g_offset, sizes, PANDA_N_INPUT_PORTS, out_offsets, out_sizes, PANDA_N_OUTPUT_PORTS) != PANDA_OK)
        return 2;
    n = n_threads * steps;
    in = (double *)read_file(argv[1], (size_t)n * N_IN * sizeof(double));
    counts = (int *)read_file(argv[2], (size_t)n * N_COUNTS * sizeof(int));
    qddot = (double *)calloc((size_t)n * PANDA_N_VELOCITY, sizeof(double));
    diag = (panda_diagnostics *)calloc((size_t)n, sizeof(panda_diagnostics));
    status = (int *)calloc((size_t)n, sizeof(int));
    threads = (pthread_t *)calloc((size_t)n_threads, sizeof(pthread_t));
    jobs = (Job *)calloc((size_t)n_threads, sizeof(Job));
    if (!qddot || !diag || !status || !threads || !jobs || pthread_barrier_init(&start, NULL, (unsigned)n_threads))
        return 2;
    for (t = 0; t < n_threads; ++t) {
        const size_t first = (size_t)t * steps;
        Job job = {0};
        job.in = in + first * N_IN;
        job.counts = counts + first * N_COUNTS;
        job.steps = steps;
        job.qddot = qddot + first * PANDA_N_VELOCITY;
        job.diag = diag + first;
        job.status = status + first;
        job.start = &start;
        jobs[t] = job;
        if (pthread_create(&threads[t], NULL, run, &jobs[t]) != 0) return 2;
    }
    for (t = 0; t < n_threads; ++t) {
        if (pthread_join(threads[t], NULL) != 0 || jobs[t].out_of_memory) return 2;
    }
    /* the reference: panda_compute_ex, one state after the other */
    for (i = 0; i < n; ++i) {
        const int ref = step(in + (size_t)i * N_IN, counts + (size_t)i * N_COUNTS, ref_qddot, &ref_diag, NULL);
        if (ref != status[i] || memcmp(ref_qddot, qddot + (size_t)i * PANDA_N_VELOCITY, sizeof ref_qddot) != 0 ||
            memcmp(&ref_diag, &diag[i], sizeof ref_diag) != 0) {
            if (mismatches < 5) fprintf(stderr, "state %d (thread %d): status %d, serial %d\n", i, i / steps,
                                        status[i], ref);
            ++mismatches;
        }
        ok += ref == PANDA_OK;
        contact += ref == PANDA_ERR_CONTACT;
        other += ref != PANDA_OK && ref != PANDA_ERR_CONTACT;
    }
    printf("threads_panda: %d threads x %d steps; ok %d, contact %d, other %d; mismatches %d\n", n_threads, steps,
           ok, contact, other, mismatches);
    pthread_barrier_destroy(&start);
    free(in);
    free(counts);
    free(qddot);
    free(diag);
    free(status);
    free(threads);
    free(jobs);
    return mismatches ? 1 : 0;
}
"""


def _thread_inputs(d: Path, manifest: dict) -> tuple[Path, Path]:
    """THREADS * THREAD_STEPS seeded states of the dynamic world (tests/_build.py random_states: moving obstacles,
    planes, boxes, a moving goal, per-state counts) as packed input vectors and rows of counts, in two files."""
    lay = manifest["layout"]
    assert [p["name"] for p in lay["inputs"]] == list(_build.INPUTS)   # the packed order
    n = THREADS * THREAD_STEPS
    st = _build.random_states(manifest, n, seed=THREAD_SEED)
    packed = np.concatenate([np.asarray(st[name], dtype=np.float64).reshape(n, -1) for name in _build.INPUTS], axis=1)
    assert packed.shape[1] == sum(p["size"] for p in lay["inputs"])
    counts = np.stack([st[f"n_{fam['port']}"] for fam in manifest["world"]], axis=1).astype(np.intc)
    inputs, count_file = d / "thread_inputs.bin", d / "thread_counts.bin"
    inputs.write_bytes(np.ascontiguousarray(packed).tobytes())
    count_file.write_bytes(np.ascontiguousarray(counts).tobytes())
    return inputs, count_file


def _check_threads(exe: Path, inputs: Path, counts: Path, env: dict[str, str]) -> None:
    """Run the threaded program: exit 0, no sanitizer report, every threaded result the serial one, and the states
    a mix of free and contact ones."""
    run = subprocess.run([str(exe), str(inputs), str(counts), str(THREADS), str(THREAD_STEPS)], capture_output=True,
                         text=True, timeout=300, env={**os.environ, **env})
    assert run.returncode == 0 and run.stderr == "", f"exit {run.returncode}\n{run.stdout}\n{run.stderr}"
    m = re.fullmatch(r"threads_panda: (\d+) threads x (\d+) steps; ok (\d+), contact (\d+), other (\d+); "
                     r"mismatches (\d+)", run.stdout.strip())
    assert m, run.stdout
    threads, steps, ok, contact, other, mismatches = map(int, m.groups())
    assert (threads, steps, mismatches) == (THREADS, THREAD_STEPS, 0)
    assert ok + contact + other == THREADS * THREAD_STEPS and ok > 0 and contact > 0 and other == 0, run.stdout


def test_compute_work_in_threads_equals_compute_ex(fuzzer, tmp_path):
    """8 threads, each with its own malloc'ed work area (garbage-filled), step panda_compute_work 200 times on their
    own seeded states of the dynamic world, concurrently, under AddressSanitizer and UndefinedBehaviorSanitizer:
    status, qddot and diagnostics equal those of panda_compute_ex run serially, bit for bit."""
    d = fuzzer.parent
    planner = _build.build("panda")
    src = tmp_path / "threads_panda.c"
    src.write_text(THREADED_C)
    exe = tmp_path / "threads_panda"
    p = _compile(["-std=c99", "-O1", "-g", "-pthread", *SANITIZE, f"-I{planner.dir}", "-Wall", "-Wextra", "-Werror",
                  "-o", str(exe), str(src), str(d / "panda.o"), str(d / "panda_tree.o"), "-lm"], tmp_path)
    assert p.returncode == 0, p.stderr
    _check_threads(exe, *_thread_inputs(tmp_path, load_manifest(planner.dir)), SANITIZER_ENV)


@needs_cc
def test_compute_work_in_threads_is_race_free_under_thread_sanitizer(tmp_path):
    """The same threaded program, the planner compiled with ThreadSanitizer: no data race is reported (the library
    keeps no mutable global state), and the threaded results equal the serial ones bit for bit."""
    problem = _tsan_problem(tmp_path)
    if problem:
        pytest.skip(problem)
    planner = _build.build("panda")
    src = tmp_path / "threads_panda.c"
    src.write_text(THREADED_C)
    objs = []
    for c in (src, planner.dir / "panda.c", planner.dir / "panda_tree.c"):
        obj = tmp_path / (c.stem + ".o")
        p = _compile(["-std=c99", "-O1", "-g", "-pthread", *TSAN, f"-I{planner.dir}", "-c", "-o", str(obj), str(c)],
                     tmp_path)
        assert p.returncode == 0, f"{c.name}:\n{p.stderr}"
        objs.append(str(obj))
    exe = tmp_path / "threads_panda"
    p = _compile([*TSAN, "-pthread", "-o", str(exe), *objs, "-lm"], tmp_path)
    assert p.returncode == 0, p.stderr
    _check_threads(exe, *_thread_inputs(tmp_path, load_manifest(planner.dir)), TSAN_ENV)

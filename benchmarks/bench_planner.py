"""Benchmark of the generated planner: build time, C size, and the time of one step in C, through ctypes and
through the CasADi Function from Python, for the static world and the dynamic one.

Rows, side by side in one run (Panda spec, every slot in use):

* ``static`` 1, 10, 15 and 50 sphere slots, no plane or box slot (``max_planes = max_boxes = 0``): spheres at
  rest, the goal at rest;
* ``dynamic inputs`` the 10-slot static build's step on moving spheres and a moving goal (velocity and
  acceleration of each): the same code on other values;
* ``world`` 10 moving spheres + 1 plane + 4 boxes and a moving goal (the shipped spec's plane and box slots);
* ``large`` 1000 sphere slots, all in use; ``used 10/1000`` the same build with 10 of them in use (the step's
  cost follows the slots in use);
* ``native`` 10 and 50 slots built with ``fabgen build --native`` (``-march=native``: this CPU only);
* ``boxer_panda`` the mobile manipulator (``fabgen/specs/boxer_panda.yaml``: differential drive, 10 coordinates,
  u = (v, omega, qdot_arm), the base's six footprint spheres) with 10 moving spheres, the floor plane and its
  2 box slots, a moving goal; compared with ``world`` (the Panda's 10 + 1 + 4) of the same run;
* ``baseline`` 10 and 50 slots built from ``--baseline`` (default: the revision before the staged step) in a git worktree, timed with the same C program interleaved with the rows above: the targets'
  ratios are to these figures of the same run.

For each:

* build: a fresh ``build_planner`` (``force=True``), split into symbolic (tree), codegen (CasADi C, templates,
  manifest) and compile (gcc -O1), and the size of the generated tree C file;
* C: median over rounds of the time per ``<name>_compute`` call, timed inside a C program
  (``templates/bench_planner.c.j2``, ``clock_gettime`` around 64 consecutive calls on different states);
* ctypes: :meth:`fabgen.Planner.compute` (validated numpy arguments; the world rows by keyword),
  :meth:`fabgen.Planner.step_world` on a :class:`fabgen.layout.WorldInputs` (dynamic rows), and
  :meth:`PlannerBuffers.step` (inputs written in place, one foreign call), the same 64 states per round;
* CasADi: the tree's ``casadi.Function`` called from Python with DM arguments.

Every timing is the smallest of 3 medians (the machine is shared; the three are measured interleaved).

Targets (2 cores), of the staged step: C step <= 6 us at 10 slots and <= 20 us at 50, each <= 0.7x the baseline of the
same run; 1000 slots build in <= 10 s, step <= 150 us, linear (its per-slot cost within 1.5x of the 10-50 one),
10 used of 1000 <= 1.2x 10 of 10; the work area (``<name>_work_size()``) the same at 10 and 1000 slots. Earlier:
10 obstacles <= 10 us in C, ctypes <= 1.3x C, 50 obstacles <= 40 us in C, build <= 10 s at
10 and <= 20 s at 50, C size 50/10 <= 1.5; of the dynamic world: the dynamic inputs cost at most 1.3x the static step at the
same slot count (the 10-slot build on moving values; and the world's 15 slots, 10 spheres + 1 plane + 4 boxes,
against 15 static sphere slots), and the SX instruction count at 50 sphere slots within 1.5x of 10. Prints a
table and writes benchmarks/results/bench_planner.json.

    python benchmarks/bench_planner.py [--rounds 200] [--baseline 0f3453d | none] [--sizes 1 10 15 50 1000]
        [--opt FLAGS] [--out FILE]

``--sizes`` replaces the slot counts 1, 10, 15, 50 and 1000 of the rows (a smoke test runs tiny ones; the targets
keep their names and bounds), ``--baseline none`` leaves out the baseline rows and their targets, ``--opt`` sets
the rows' compiler flags (a smoke test builds at ``-O0``).
"""

from __future__ import annotations

import argparse
import ctypes
import dataclasses
import functools
import json
import os
import platform
import subprocess
import tempfile
import time
from pathlib import Path

import casadi as ca
import numpy as np

from fabgen.codegen import build_planner
from fabgen.codegen.compile import DEFAULT_OPT, NATIVE_FLAGS, find_compiler
from fabgen.codegen.render import render_template
from fabgen.fabric import build_tree
from fabgen.layout import WorldInputs, planner_layout
from fabgen.runtime import Planner
from fabgen.scenarios.scenario import ROBOT_SETUPS, TABLE_OBSTACLE_HIGH, TABLE_OBSTACLE_LOW, TABLE_RADIUS_RANGE
from fabgen.spec import PlannerSpec, load_spec

#: the sphere slot counts of the rows: one, ten, fifteen (the world's 10 + 1 + 4), fifty, large
SIZES = (1, 10, 15, 50, 1000)


def rows_for(one: int, ten: int, fifteen: int, fifty: int, large: int) -> tuple:
    """(row name, sphere slots, plane slots, box slots, dynamic values[, sphere slots in use]); "dynamic inputs"
    reuses the static ``ten``-slot build and "used 10/1000" the large one."""
    return (("static", one, 0, 0, False), ("static", ten, 0, 0, False), ("static", fifteen, 0, 0, False),
            ("static", fifty, 0, 0, False), ("dynamic inputs", ten, 0, 0, True), ("world", ten, 1, 4, True),
            ("large", large, 0, 0, False), ("used 10/1000", large, 0, 0, False, ten), ("native", ten, 0, 0, False),
            ("native", fifty, 0, 0, False), ("boxer_panda", ten, 1, 2, True))


ROWS = rows_for(*SIZES)
#: the revision before the staged step (the baseline of its targets)
BASELINE = "0f3453d"
#: the slot counts the baseline is built with
BASELINE_SLOTS = (10, 50)
N_STATES = 64
REPEATS = 3
PANDA = ROBOT_SETUPS["panda"]
Q0 = np.array(PANDA.start)
RESULTS = Path(__file__).parent / "results" / "bench_planner.json"
#: the table top at the base height and four shelf boards beside the ring goals (centre, half extents, yaw)
TABLE = np.array([[0.0, 0.0, 1.0, 0.0]])
SHELF = np.array([[0.55, -0.45, z, 0.15, 0.25, 0.01, 0.3] for z in (0.15, 0.35, 0.55, 0.75)])
#: the floor of a mobile manipulator's world, and boxer_panda's arm root in the frame of its planned point
#: (the mount 0.1503 m ahead of the axle and 0.3159 m up, the point 0.2 m ahead of the axle)
FLOOR = np.array([[0.0, 0.0, 1.0, 0.0]])
ARM_ROOT = np.array([0.1503 - 0.2, 0.0, 0.3159])
#: how far the table's spheres are moved forward for the mobile row [m]: the base's footprint spheres reach
#: 0.39 m ahead of the arm's root, the table's spheres start 0.05 m ahead of it
BASE_CLEARANCE = 0.4


def panda_spec(n_obstacles: int, n_planes: int, n_boxes: int, name: str = "panda") -> PlannerSpec:
    """The shipped Panda spec (or ``name``, e.g. ``boxer_panda``) with the given slot counts."""
    return dataclasses.replace(load_spec(name), max_obstacles=n_obstacles, max_planes=n_planes, max_boxes=n_boxes)


def make_states(planner: Planner, n_obstacles: int, seed: int = 0, *, dynamic: bool = False, n_planes: int = 0,
                n_boxes: int = 0) -> np.ndarray:
    """(N_STATES, N_INPUTS) packed inputs: states near the paper's start pose, a goal of the ring scenario,
    ``n_obstacles`` spheres drawn like the table scenario's, the first ``n_planes`` rows of :data:`TABLE` and
    ``n_boxes`` of :data:`SHELF`; ``dynamic``: the spheres move (velocity ~ N(0, 0.2) m/s, acceleration ~
    N(0, 0.5) m/s^2) and so does the goal (~ N(0, 0.1) m/s, ~ N(0, 0.3) m/s^2). Unused slots are disabled.

    A planner on a mobile base gets the base at a random pose within 0.5 m of the origin (the arm's world is
    then around it, moved by the base's pose and the mount height), u ~ N(0, 0.3), and the floor as its plane."""
    rng = np.random.default_rng(seed)
    offsets = {p["name"]: (p["offset"], p["size"]) for p in planner.manifest["layout"]["inputs"]}
    layout = planner_layout(planner.dof, planner.max_obstacles, planner.goal_size, planner.max_planes,
                            planner.max_boxes, table=planner.table, base=planner.base,
                            slots={k.port: planner.world_slots[k.port] for k in planner.kinds if not k.always_compiled})
    mobile = planner.base != "fixed"
    n_in = sum(s for _, s in offsets.values())
    out = np.zeros((N_STATES, n_in))
    obst = np.zeros((n_obstacles, 10))
    obst[:, :3] = rng.uniform(TABLE_OBSTACLE_LOW, TABLE_OBSTACLE_HIGH, (n_obstacles, 3))
    obst[:, 3] = rng.uniform(*TABLE_RADIUS_RANGE, n_obstacles)
    for i in range(N_STATES):
        if dynamic:
            obst[:, 4:7] = rng.normal(0, 0.2, (n_obstacles, 3))
            obst[:, 7:] = rng.normal(0, 0.5, (n_obstacles, 3))
        q = Q0 + rng.normal(0, 0.2, 7)
        goal = np.r_[rng.uniform(*PANDA.ring_goal), 1.0, 0.0, 0.0]
        moved, boxes = obst.copy(), SHELF[:n_boxes].copy()
        if mobile:   # the arm's scene carried by the base: moved with the arm's root at the base's pose
            pose = np.r_[rng.uniform(-0.5, 0.5, 2), rng.uniform(-np.pi, np.pi)]
            q = np.r_[pose, q]
            c, s_ = np.cos(pose[2]), np.sin(pose[2])
            R = np.array([[c, -s_, 0], [s_, c, 0], [0, 0, 1]])
            moved[:, 0] += BASE_CLEARANCE   # the table's spheres in front of the base, not inside its body
            for rows in (moved, boxes, goal[None, :3]):
                rows[:, :3] = np.r_[pose[:2], 0] + (rows[:, :3] + ARM_ROOT) @ R.T
            boxes[:, 6] += pose[2]
            goal[3:6] = R @ goal[3:6]
        world = WorldInputs(goal_velocity=rng.normal(0, 0.1, 3) if dynamic else np.zeros(3),
                            goal_acceleration=rng.normal(0, 0.3, 3) if dynamic else np.zeros(3),
                            obstacles=moved, planes=(FLOOR if mobile else TABLE)[:n_planes], boxes=boxes)
        row = {"q": q, "qdot": rng.normal(0, 0.3, planner.n_velocity), "goal": goal,
               "params": planner.table.manual_vector(), **world.packed(layout)}
        for name, (off, size) in offsets.items():
            out[i, off:off + size] = row[name]
    return out


def time_in_c(build, planner: Planner, packed: np.ndarray, n_obstacles: int, rounds: int, cc: str, n_planes: int = 0,
              n_boxes: int = 0) -> dict:
    d = Path(build.dir)
    src = d / f"bench_{build.name}.c"
    src.write_text(render_template("bench_planner.c.j2", planner.manifest))
    exe = d / f"bench_{build.name}"
    subprocess.run([cc, "-std=c99", "-O1", "-Wall", "-Wextra", f"-I{d}", "-o", str(exe), str(src), f"-L{d}",
                    f"-l{build.name}", f"-Wl,-rpath,{d}"], check=True)
    states = d / "bench_states.bin"
    packed.astype(np.float64).tofile(states)
    out = subprocess.run([str(exe), str(states), str(n_obstacles), str(rounds), str(n_planes), str(n_boxes)],
                         check=True, capture_output=True, text=True).stdout
    return json.loads(out)


def _median_per_call(fn, rounds: int, n: int) -> float:
    fn()  # warm up
    times = []
    for _ in range(rounds):
        t0 = time.perf_counter()
        fn()
        times.append((time.perf_counter() - t0) / n)
    return float(np.median(times) * 1e6)


def time_ctypes(planner: Planner, packed: np.ndarray, n_obstacles: int, rounds: int, n_planes: int = 0,
                n_boxes: int = 0, dynamic: bool = False) -> dict:
    """Planner.compute (obstacles as (k, 4) rows at rest, or (k, 10) rows and the world by keyword when
    ``dynamic``), Planner.step_world (dynamic only) and PlannerBuffers.step, per call [us]."""
    off = {p["name"]: (p["offset"], p["size"]) for p in planner.manifest["layout"]["inputs"]}
    cols = {k: [np.ascontiguousarray(packed[i, o:o + s]) for i in range(N_STATES)] for k, (o, s) in off.items()}
    width = 10 if dynamic else 4
    obst = [np.ascontiguousarray(c.reshape(-1, 10)[:n_obstacles, :width]) for c in cols["obstacles"]]
    q, qd, g = cols["q"], cols["qdot"], cols["goal"]
    compute = planner.compute
    out = {}
    if dynamic:
        worlds = [WorldInputs(goal_velocity=cols["goal_velocity"][i], goal_acceleration=cols["goal_acceleration"][i],
                              obstacles=obst[i], planes=cols["planes"][i].reshape(-1, 4)[:n_planes],
                              boxes=cols["boxes"][i].reshape(-1, 7)[:n_boxes]) for i in range(N_STATES)]

        def convenience():
            for i in range(N_STATES):
                w = worlds[i]
                compute(q[i], qd[i], g[i], w.obstacles, goal_velocity=w.goal_velocity,
                        goal_acceleration=w.goal_acceleration, planes=w.planes, boxes=w.boxes)

        step_world = planner.step_world

        def simulator():
            for i in range(N_STATES):
                step_world(q[i], qd[i], g[i], worlds[i])

        out["step_world_us"] = _median_per_call(simulator, rounds, N_STATES)
    else:
        def convenience():
            for i in range(N_STATES):
                compute(q[i], qd[i], g[i], obst[i])

    buffers = [planner.buffers() for _ in range(N_STATES)]
    for i, b in enumerate(buffers):
        b.inp[:] = packed[i]
        b.n_obstacles, b.n_planes, b.n_boxes = n_obstacles, n_planes, n_boxes
    steps = [b.step for b in buffers]

    def fast():
        for s in steps:
            s()

    out["compute_us"] = _median_per_call(convenience, rounds, N_STATES)
    out["buffers_step_us"] = _median_per_call(fast, rounds, N_STATES)
    return out


@functools.lru_cache(maxsize=None)
def _tree_function(n_obstacles: int, n_planes: int, n_boxes: int, name: str = "panda") -> ca.Function:
    return build_tree(panda_spec(n_obstacles, n_planes, n_boxes, name)).function


def time_casadi(slots: tuple[int, int, int, str], packed: np.ndarray, rounds: int) -> float:
    f = _tree_function(*slots)
    sizes = [f.size1_in(i) for i in range(f.n_in())]
    bounds = np.cumsum([0] + sizes)
    args = [[ca.DM(packed[i, bounds[k]:bounds[k + 1]]) for k in range(f.n_in())] for i in range(N_STATES)]

    def run():
        for a in args:
            f(*a)

    return _median_per_call(run, rounds, N_STATES)


def measure(row: tuple, rounds: int, workdir: Path, cc: str, builds: dict, base_opt: str = DEFAULT_OPT) -> dict:
    """One row of :data:`ROWS`; ``builds`` caches the build of each slot count and flags (``dynamic inputs``
    reuses the static build, ``used 10/1000`` the large one)."""
    name, n, n_planes, n_boxes, dynamic, *used = row
    n_used = used[0] if used else n
    native = name == "native"
    spec_name = "boxer_panda" if name == "boxer_panda" else "panda"
    key = (spec_name, n, n_planes, n_boxes, native)
    if key not in builds:
        opt = base_opt + (" " + " ".join(NATIVE_FLAGS) if native else "")
        build = build_planner(panda_spec(n, n_planes, n_boxes, spec_name), force=True, cc=cc, opt=opt,
                              out_dir=workdir / f"{spec_name}_{n}_{n_planes}_{n_boxes}{'_native' if native else ''}")
        builds[key] = (build, Planner(build.dir))
    build, planner = builds[key]
    packed = make_states(planner, n_used, dynamic=dynamic, n_planes=n_planes, n_boxes=n_boxes)
    # a shared machine: each figure is the smallest of REPEATS medians, measured interleaved
    cs, pys, cass = [], [], []
    python = n <= 50 and not native      # the Python rows of the large and native builds add nothing
    for _ in range(REPEATS):
        cs.append(time_in_c(build, planner, packed, n_used, rounds, cc, n_planes, n_boxes))
        if python:
            pys.append(time_ctypes(planner, packed, n_used, max(rounds // 2, 20), n_planes, n_boxes, dynamic))
            cass.append(time_casadi((n, n_planes, n_boxes, spec_name), packed, max(rounds // 20, 5)))
    c = min(cs, key=lambda r: r["median_us"])
    py = {k: min(r[k] for r in pys) for k in pys[0]} if pys else {}
    t = build.timings
    return {"row": name, "obstacles": n, "used": n_used, "planes": n_planes, "boxes": n_boxes, "dynamic": dynamic,
            "opt": " ".join(planner.manifest["build"]["opt"]), "sx_instructions": build.n_instructions,
            "c_bytes": build.c_bytes, "work_bytes": work_size(planner), "symbolic_s": t["symbolic"],
            "codegen_s": t["codegen"], "compile_s": t["compile"], "build_s": t["total"], "c_step_us": c["median_us"],
            "c_step_min_us": c["min_us"], "ctypes_compute_us": py.get("compute_us"),
            "ctypes_step_world_us": py.get("step_world_us"), "ctypes_buffers_us": py.get("buffers_step_us"),
            "casadi_python_us": min(cass) if cass else None, "c_failures": c["failures"]}


def work_size(planner: Planner) -> int:
    """``<name>_work_size()``: the bytes of the step's work area (on the stack of ``<name>_compute``)."""
    fn = getattr(planner._lib, f"{planner.name}_work_size")
    fn.restype, fn.argtypes = ctypes.c_size_t, []
    return int(fn())


def measure_baseline(rev: str, rounds: int, workdir: Path, cc: str,
                     slots: tuple[int, ...] = BASELINE_SLOTS) -> list[dict]:
    """The C step of the Panda at ``slots`` (:data:`BASELINE_SLOTS`) built from revision ``rev`` (bench_ab's build in a
    fresh interpreter on a git worktree), timed like the rows (smallest of REPEATS medians)."""
    import bench_ab

    worktree = workdir / "baseline"
    subprocess.run(["git", "worktree", "add", "--detach", str(worktree), rev], cwd=bench_ab.ROOT, check=True,
                   capture_output=True)
    try:
        builds = {n: bench_ab._prepare(worktree, workdir / f"baseline_{n}", n, (0, 0), cc) for n in slots}
        return [{"row": "baseline", "revision": rev, "obstacles": n, "used": n, "planes": 0, "boxes": 0,
                 "sx_instructions": b["sx_instructions"],
                 "c_step_us": min(bench_ab._time(b, n, (0, 0), rounds) for _ in range(REPEATS))}
                for n, b in builds.items()]
    finally:
        subprocess.run(["git", "worktree", "remove", "--force", str(worktree)], cwd=bench_ab.ROOT, check=False,
                       capture_output=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=200, help="timing rounds of 64 calls in C [200]")
    ap.add_argument("--baseline", default=BASELINE,
                    help=f"git revision of the baseline rows, or none [{BASELINE}]")
    ap.add_argument("--sizes", type=int, nargs=5, default=list(SIZES), metavar=("ONE", "TEN", "FIFTEEN", "FIFTY", "LARGE"),
                    help="sphere slot counts of the rows [1 10 15 50 1000]")
    ap.add_argument("--opt", default=DEFAULT_OPT, help=f"compiler flags of the rows' builds [{DEFAULT_OPT}]")
    ap.add_argument("--out", default=str(RESULTS), help="the JSON file to write [benchmarks/results/bench_planner.json]")
    args = ap.parse_args()
    one, ten_, fifteen, fifty_, large_ = args.sizes
    if not (0 < one < ten_ < fifteen < fifty_ < large_):
        ap.error(f"--sizes must increase from 1 up: got {' '.join(map(str, args.sizes))}")
    compiler = find_compiler()
    builds: dict = {}
    base_slots = (ten_, fifty_)
    with_baseline = args.baseline.lower() != "none"
    with tempfile.TemporaryDirectory(prefix="fabgen-bench-") as tmp:
        base = (measure_baseline(args.baseline, args.rounds, Path(tmp), compiler.path, base_slots) if with_baseline
                else [])
        rows = [measure(row, args.rounds, Path(tmp), compiler.path, builds, args.opt) for row in rows_for(*args.sizes)]
        # the baseline once more after the rows, so that it is interleaved with them; the faster figure counts
        if with_baseline:
            again = measure_baseline(args.baseline, args.rounds, Path(tmp) / "again", compiler.path, base_slots)
            for r, a in zip(base, again):
                r["c_step_us"] = min(r["c_step_us"], a["c_step_us"])
    static = {r["obstacles"]: r for r in rows if r["row"] == "static"}
    baseline = {r["obstacles"]: r for r in base}
    native = {r["obstacles"]: r for r in rows if r["row"] == "native"}
    large = next(r for r in rows if r["row"] == "large")
    used10 = next(r for r in rows if r["row"] == "used 10/1000")
    dyn = next(r for r in rows if r["row"] == "dynamic inputs")
    world = next(r for r in rows if r["row"] == "world")
    boxer = next(r for r in rows if r["row"] == "boxer_panda")

    head = (f"{'row':<14} {'obst':>4} {'pl':>2} {'box':>3} {'SX instr':>8} {'C KiB':>6} {'symb s':>6} {'cgen s':>6} "
            f"{'cc s':>5} {'build s':>7} {'C us':>6} {'ctypes us':>9} {'ratio':>5} {'world us':>8} {'buffers us':>10} "
            f"{'ratio':>5} {'CasADi us':>9}")
    print(head)

    def opt(v, fmt: str) -> str:
        return "-" if v is None else format(v, fmt)

    for r in rows:
        cu = r["c_step_us"]
        print(f"{r['row']:<14} {r['obstacles']:>4} {r['planes']:>2} {r['boxes']:>3} {r['sx_instructions']:>8} "
              f"{r['c_bytes'] / 1024:>6.0f} {r['symbolic_s']:>6.2f} {r['codegen_s']:>6.2f} {r['compile_s']:>5.2f} "
              f"{r['build_s']:>7.2f} {cu:>6.2f} {opt(r['ctypes_compute_us'], '.2f'):>9} "
              f"{opt(r['ctypes_compute_us'] and r['ctypes_compute_us'] / cu, '.2f'):>5} "
              f"{opt(r['ctypes_step_world_us'], '.2f'):>8} {opt(r['ctypes_buffers_us'], '.2f'):>10} "
              f"{opt(r['ctypes_buffers_us'] and r['ctypes_buffers_us'] / cu, '.2f'):>5} "
              f"{opt(r['casadi_python_us'], '.1f'):>9}")
    for r in base:
        print(f"{'baseline':<14} {r['obstacles']:>4} {0:>2} {0:>3} {r['sx_instructions']:>8} {'':>6} {'':>6} {'':>6} "
              f"{'':>5} {'':>7} {r['c_step_us']:>6.2f}   (revision {r['revision']})")
    print(f"  work area: {static[ten_]['work_bytes']} bytes at {ten_} slots, {large['work_bytes']} at {large_}")
    ten, fifty = static[ten_], static[fifty_]
    with_base = ten_ in baseline and fifty_ in baseline
    ratios = {
        "dynamic_inputs_10 / static_10 (C step)": dyn["c_step_us"] / ten["c_step_us"],
        "world_10+1+4 / static_15 (C step)": world["c_step_us"] / static[fifteen]["c_step_us"],
        "world_10+1+4 / static_10 (C step)": world["c_step_us"] / ten["c_step_us"],
        "sx_instructions_50 / 10": fifty["sx_instructions"] / ten["sx_instructions"],
        # the staged step
        **({"c_step_10 / baseline_10": ten["c_step_us"] / baseline[ten_]["c_step_us"],
            "c_step_50 / baseline_50": fifty["c_step_us"] / baseline[fifty_]["c_step_us"]} if with_base else {}),
        "native_10 / c_step_10": native[ten_]["c_step_us"] / ten["c_step_us"],
        "native_50 / c_step_50": native[fifty_]["c_step_us"] / fifty["c_step_us"],
        "per_slot_10_1000 / per_slot_10_50": ((large["c_step_us"] - ten["c_step_us"]) / (large_ - ten_))
                                            / ((fifty["c_step_us"] - ten["c_step_us"]) / (fifty_ - ten_)),
        "used_10_of_1000 / static_10": used10["c_step_us"] / ten["c_step_us"],
        "work_bytes_1000 / 10": large["work_bytes"] / static[ten_]["work_bytes"],
        # the mobile manipulator
        "boxer_panda_10+1+2 / world_10+1+4 (C step)": boxer["c_step_us"] / world["c_step_us"],
        "boxer_panda build / world build": boxer["build_s"] / world["build_s"],
    }
    checks = {
        "c_step_10_us <= 10": (ten["c_step_us"], ten["c_step_us"] <= 10),
        "ctypes_compute_10 / c <= 1.3": (ten["ctypes_compute_us"] / ten["c_step_us"],
                                         ten["ctypes_compute_us"] / ten["c_step_us"] <= 1.3),
        "ctypes_buffers_10 / c <= 1.3": (ten["ctypes_buffers_us"] / ten["c_step_us"],
                                         ten["ctypes_buffers_us"] / ten["c_step_us"] <= 1.3),
        "c_step_50_us <= 40": (fifty["c_step_us"], fifty["c_step_us"] <= 40),
        "build_10_s <= 10": (ten["build_s"], ten["build_s"] <= 10),
        "build_50_s <= 20": (fifty["build_s"], fifty["build_s"] <= 20),
        "c_bytes_50 / 10 <= 1.5": (fifty["c_bytes"] / ten["c_bytes"], fifty["c_bytes"] / ten["c_bytes"] <= 1.5),
        # the dynamic world
        "dynamic_inputs_10 / static_10 <= 1.3": (ratios["dynamic_inputs_10 / static_10 (C step)"],
                                                 ratios["dynamic_inputs_10 / static_10 (C step)"] <= 1.3),
        "world_10+1+4 / static_15 <= 1.3": (ratios["world_10+1+4 / static_15 (C step)"],
                                            ratios["world_10+1+4 / static_15 (C step)"] <= 1.3),
        "sx_instructions_50 / 10 <= 1.5": (ratios["sx_instructions_50 / 10"], ratios["sx_instructions_50 / 10"] <= 1.5),
        "ctypes_step_world / c <= 1.3 (world)": (world["ctypes_step_world_us"] / world["c_step_us"],
                                                 world["ctypes_step_world_us"] / world["c_step_us"] <= 1.3),
        # the staged step
        "c_step_10_us <= 6": (ten["c_step_us"], ten["c_step_us"] <= 6),
        **({"c_step_10 / baseline_10 <= 0.7": (ratios["c_step_10 / baseline_10"],
                                               ratios["c_step_10 / baseline_10"] <= 0.7)} if with_base else {}),
        "c_step_50_us <= 20": (fifty["c_step_us"], fifty["c_step_us"] <= 20),
        **({"c_step_50 / baseline_50 <= 0.7": (ratios["c_step_50 / baseline_50"],
                                               ratios["c_step_50 / baseline_50"] <= 0.7)} if with_base else {}),
        "build_1000_s <= 10": (large["build_s"], large["build_s"] <= 10),
        "c_step_1000_us <= 150": (large["c_step_us"], large["c_step_us"] <= 150),
        "per-slot cost 10-1000 / 10-50 <= 1.5 (linear)": (ratios["per_slot_10_1000 / per_slot_10_50"],
                                                         ratios["per_slot_10_1000 / per_slot_10_50"] <= 1.5),
        "used 10 of 1000 / 10 of 10 <= 1.2": (ratios["used_10_of_1000 / static_10"],
                                             ratios["used_10_of_1000 / static_10"] <= 1.2),
        "work bytes 1000 / 10 == 1": (ratios["work_bytes_1000 / 10"], ratios["work_bytes_1000 / 10"] == 1),
    }
    print(f"  (world_10+1+4 / static_10, C step: {ratios['world_10+1+4 / static_10 (C step)']:.3f}: the cost of "
          "adding a plane and four boxes)")
    print(f"  boxer_panda (10 coordinates, 14 spheres, 10 moving obstacles + floor + 2 boxes): C step "
          f"{boxer['c_step_us']:.2f} us, {ratios['boxer_panda_10+1+2 / world_10+1+4 (C step)']:.2f}x the Panda's world row; "
          f"build {boxer['build_s']:.2f} s")
    for name, (value, ok) in checks.items():
        print(f"  {'PASS' if ok else 'MISS'}  {name}: {value:.3f}")
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps({
        "machine": {"platform": platform.platform(), "cpus": os.cpu_count(), "compiler": compiler.identity(),
                    "casadi": ca.__version__},
        "sizes": args.sizes, "states_per_round": N_STATES, "rows": rows, "baseline": base, "ratios": ratios,
        "targets": {k: {"value": v, "pass": ok} for k, (v, ok) in checks.items()}}, indent=2) + "\n")
    print(f"wrote {out}")


if __name__ == "__main__":
    main()

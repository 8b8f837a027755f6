"""Benchmark of the generated planner: build time, C size, and the time of one step in C, through ctypes and
through the CasADi Function from Python.

Panda spec with 1, 10 and 50 obstacle slots, every slot in use, side by side in one run. For each:

* build: a fresh ``build_planner`` (``force=True``), split into symbolic (tree), codegen (CasADi C, templates,
  manifest) and compile (gcc -O1), and the size of the generated tree C file;
* C: median over rounds of the time per ``<name>_compute`` call, timed inside a C program
  (``templates/bench_planner.c.j2``, ``clock_gettime`` around 64 consecutive calls on different states);
* ctypes: :meth:`fabgen.Planner.compute` (validated numpy arguments) and :meth:`PlannerBuffers.step` (inputs
  written in place, one foreign call), the same 64 states per round;
* CasADi: the tree's ``casadi.Function`` called from Python with DM arguments.

Every timing is the smallest of 3 medians (the machine is shared; the three are measured interleaved).

Targets (2 cores): 10 obstacles <= 10 us in C, ctypes <= 1.3x C, 50 obstacles <= 40 us in C, build <= 10 s at
10 and <= 20 s at 50, C size 50/10 <= 1.5. Prints a table and writes benchmarks/results/bench_planner.json.

    python benchmarks/bench_planner.py [--rounds 200]
"""

from __future__ import annotations

import argparse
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
from fabgen.codegen.compile import find_compiler
from fabgen.codegen.render import render_template
from fabgen.fabric import build_tree
from fabgen.params import manual_vector
from fabgen.runtime import Planner
from fabgen.sim.scenarios import ROBOT_SETUPS, TABLE_OBSTACLE_HIGH, TABLE_OBSTACLE_LOW, TABLE_RADIUS_RANGE

SLOTS = (1, 10, 50)
N_STATES = 64
REPEATS = 3
PANDA = ROBOT_SETUPS["panda"]
Q0 = np.array(PANDA.start)
RESULTS = Path(__file__).parent / "results" / "bench_planner.json"


def make_states(planner: Planner, n_obstacles: int, seed: int = 0) -> np.ndarray:
    """(N_STATES, N_INPUTS) packed inputs: states near the paper's start pose, a goal of the ring scenario and
    ``n_obstacles`` spheres drawn like the table scenario's."""
    rng = np.random.default_rng(seed)
    offsets = {p["name"]: (p["offset"], p["size"]) for p in planner.manifest["layout"]["inputs"]}
    n_in = sum(s for _, s in offsets.values())
    out = np.zeros((N_STATES, n_in))
    obst = np.zeros((n_obstacles, 4))
    obst[:, :3] = rng.uniform(TABLE_OBSTACLE_LOW, TABLE_OBSTACLE_HIGH, (n_obstacles, 3))
    obst[:, 3] = rng.uniform(*TABLE_RADIUS_RANGE, n_obstacles)
    for i in range(N_STATES):
        row = {"q": Q0 + rng.normal(0, 0.2, 7), "qdot": rng.normal(0, 0.3, 7),
               "goal": np.r_[rng.uniform(*PANDA.ring_goal), 1.0, 0.0, 0.0],
               "obstacles": np.r_[obst.ravel(), np.zeros(4 * (planner.max_obstacles - n_obstacles))],
               "params": manual_vector()}
        for name, (off, size) in offsets.items():
            out[i, off:off + size] = row[name]
    return out


def time_in_c(build, planner: Planner, packed: np.ndarray, n_obstacles: int, rounds: int, cc: str) -> dict:
    d = Path(build.dir)
    src = d / f"bench_{build.name}.c"
    src.write_text(render_template("bench_planner.c.j2", planner.manifest))
    exe = d / f"bench_{build.name}"
    subprocess.run([cc, "-std=c99", "-O1", "-Wall", "-Wextra", f"-I{d}", "-o", str(exe), str(src), f"-L{d}",
                    f"-l{build.name}", f"-Wl,-rpath,{d}"], check=True)
    states = d / "bench_states.bin"
    packed.astype(np.float64).tofile(states)
    out = subprocess.run([str(exe), str(states), str(n_obstacles), str(rounds)], check=True, capture_output=True,
                         text=True).stdout
    return json.loads(out)


def _median_per_call(fn, rounds: int, n: int) -> float:
    fn()  # warm up
    times = []
    for _ in range(rounds):
        t0 = time.perf_counter()
        fn()
        times.append((time.perf_counter() - t0) / n)
    return float(np.median(times) * 1e6)


def time_ctypes(planner: Planner, packed: np.ndarray, n_obstacles: int, rounds: int) -> dict:
    off = {p["name"]: (p["offset"], p["size"]) for p in planner.manifest["layout"]["inputs"]}
    cols = {k: [np.ascontiguousarray(packed[i, o:o + s]) for i in range(N_STATES)] for k, (o, s) in off.items()}
    obst = [c[:4 * n_obstacles].reshape(n_obstacles, 4) for c in cols["obstacles"]]
    q, qd, g = cols["q"], cols["qdot"], cols["goal"]
    compute = planner.compute

    def convenience():
        for i in range(N_STATES):
            compute(q[i], qd[i], g[i], obst[i])

    buffers = [planner.buffers() for _ in range(N_STATES)]
    for i, b in enumerate(buffers):
        b.inp[:] = packed[i]
        b.n_obstacles = n_obstacles
    steps = [b.step for b in buffers]

    def fast():
        for s in steps:
            s()

    return {"compute_us": _median_per_call(convenience, rounds, N_STATES),
            "buffers_step_us": _median_per_call(fast, rounds, N_STATES)}


@functools.lru_cache(maxsize=None)
def _tree_function(n_obstacles_slots: int) -> ca.Function:
    return build_tree("panda", max_obstacles=n_obstacles_slots).function


def time_casadi(n_obstacles_slots: int, packed: np.ndarray, rounds: int) -> float:
    f = _tree_function(n_obstacles_slots)
    sizes = [f.size1_in(i) for i in range(f.n_in())]
    bounds = np.cumsum([0] + sizes)
    args = [[ca.DM(packed[i, bounds[k]:bounds[k + 1]]) for k in range(f.n_in())] for i in range(N_STATES)]

    def run():
        for a in args:
            f(*a)

    return _median_per_call(run, rounds, N_STATES)


def measure(n: int, rounds: int, workdir: Path, cc: str) -> dict:
    build = build_planner("panda", out_dir=workdir / f"panda_{n}", max_obstacles=n, force=True, cc=cc)
    planner = Planner(build.dir)
    packed = make_states(planner, n)
    # a shared machine: each figure is the smallest of REPEATS medians, measured interleaved
    cs, pys, cass = [], [], []
    for _ in range(REPEATS):
        cs.append(time_in_c(build, planner, packed, n, rounds, cc))
        pys.append(time_ctypes(planner, packed, n, max(rounds // 2, 20)))
        cass.append(time_casadi(n, packed, max(rounds // 20, 5)))
    c = min(cs, key=lambda r: r["median_us"])
    py = {k: min(r[k] for r in pys) for k in pys[0]}
    cas = min(cass)
    t = build.timings
    return {"obstacles": n, "sx_instructions": build.n_instructions, "c_bytes": build.c_bytes,
            "symbolic_s": t["symbolic"], "codegen_s": t["codegen"], "compile_s": t["compile"],
            "build_s": t["total"], "c_step_us": c["median_us"], "c_step_min_us": c["min_us"],
            "ctypes_compute_us": py["compute_us"], "ctypes_buffers_us": py["buffers_step_us"],
            "casadi_python_us": cas, "c_failures": c["failures"]}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=200, help="timing rounds of 64 calls in C [200]")
    args = ap.parse_args()
    compiler = find_compiler()
    with tempfile.TemporaryDirectory(prefix="fabgen-bench-") as tmp:
        rows = [measure(n, args.rounds, Path(tmp), compiler.path) for n in SLOTS]
    by = {r["obstacles"]: r for r in rows}

    head = (f"{'obst':>4} {'SX instr':>8} {'C KiB':>6} {'symb s':>6} {'cgen s':>6} {'cc s':>5} {'build s':>7} "
            f"{'C us':>6} {'ctypes us':>9} {'ratio':>5} {'buffers us':>10} {'ratio':>5} {'CasADi us':>9}")
    print(head)
    for r in rows:
        print(f"{r['obstacles']:>4} {r['sx_instructions']:>8} {r['c_bytes'] / 1024:>6.0f} {r['symbolic_s']:>6.2f} "
              f"{r['codegen_s']:>6.2f} {r['compile_s']:>5.2f} {r['build_s']:>7.2f} {r['c_step_us']:>6.2f} "
              f"{r['ctypes_compute_us']:>9.2f} {r['ctypes_compute_us'] / r['c_step_us']:>5.2f} "
              f"{r['ctypes_buffers_us']:>10.2f} {r['ctypes_buffers_us'] / r['c_step_us']:>5.2f} "
              f"{r['casadi_python_us']:>9.1f}")
    ten, fifty = by[10], by[50]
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
    }
    for name, (value, ok) in checks.items():
        print(f"  {'PASS' if ok else 'MISS'}  {name}: {value:.3f}")
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    RESULTS.write_text(json.dumps({
        "machine": {"platform": platform.platform(), "cpus": os.cpu_count(), "compiler": compiler.identity(),
                    "casadi": ca.__version__},
        "states_per_round": N_STATES, "rows": rows,
        "targets": {k: {"value": v, "pass": ok} for k, (v, ok) in checks.items()}}, indent=2) + "\n")
    print(f"wrote {RESULTS}")


if __name__ == "__main__":
    main()

"""Benchmark of the symbolic tree: SX instructions, build time and CasADi evaluation time from Python.

Panda spec with 1, 10 and 50 obstacle slots. Targets: instructions at 50 slots <= 1.5x those at 10;
build <= 3 s at 50 slots. Prints a table and writes benchmarks/results/bench_tree.json.

    python benchmarks/bench_tree.py
"""

from __future__ import annotations

import json
import platform
import time
from pathlib import Path

import casadi as ca
import numpy as np

from fabgen.fabric import build_tree
from fabgen.params import manual_vector
from fabgen.sim.scenarios import ROBOT_SETUPS

SLOTS = (1, 10, 50)
Q0 = np.array(ROBOT_SETUPS["panda"].start)


def measure(n: int, repeats: int = 200) -> dict:
    t0 = time.perf_counter()
    tree = build_tree("panda", max_obstacles=n)
    build = time.perf_counter() - t0
    rng = np.random.default_rng(0)
    obst = np.concatenate([np.r_[rng.uniform(-0.8, 0.8, 3), 0.05] for _ in range(n)])
    args = [ca.DM(Q0), ca.DM(np.full(7, 0.1)), ca.DM([0.6, 0, 0.65, 1, 0, 0]), ca.DM(obst), ca.DM(manual_vector())]
    tree.function(*args)
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        tree.function(*args)
        times.append(time.perf_counter() - t)
    return {"obstacles": n, "sx_instructions": tree.n_instructions, "build_s": build,
            "casadi_eval_us": float(np.median(times) * 1e6)}


def main() -> None:
    rows = [measure(n) for n in SLOTS]
    by = {r["obstacles"]: r for r in rows}
    ratio = by[50]["sx_instructions"] / by[10]["sx_instructions"]
    print(f"{'obstacles':>9} {'SX instr':>9} {'build [s]':>9} {'CasADi eval [us]':>17}")
    for r in rows:
        print(f"{r['obstacles']:>9} {r['sx_instructions']:>9} {r['build_s']:>9.3f} {r['casadi_eval_us']:>17.1f}")
    targets = {"instructions_50_over_10": ratio, "instructions_target": 1.5,
               "build_50_s": by[50]["build_s"], "build_target_s": 3.0,
               "pass": ratio <= 1.5 and by[50]["build_s"] <= 3.0}
    print(f"instructions 50/10 = {ratio:.3f} (target <= 1.5); build at 50 = {by[50]['build_s']:.3f} s (target <= 3 s)")
    out = Path(__file__).parent / "results" / "bench_tree.json"
    out.write_text(json.dumps({"machine": platform.platform(), "rows": rows, "targets": targets}, indent=2))
    print(f"wrote {out}")


if __name__ == "__main__":
    main()

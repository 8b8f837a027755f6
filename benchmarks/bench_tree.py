"""Benchmark of the symbolic tree: SX instructions, build time and CasADi evaluation time from Python.

Panda spec with 1, 10 and 50 obstacle slots (``--slots``), every slot in use by a sphere at rest. Targets, each
relative to the 10-slot tree of the same run: SX instructions at the most slots <= 1.5x those at 10 (the
leaves are mapped, not unrolled); build at the most slots <= 3x the 10-slot build. Prints a table with each
target's pass or miss and writes ``benchmarks/results/bench_tree.json`` (``--out``).

    python benchmarks/bench_tree.py [--slots 1 10 50] [--repeats 200] [--out FILE]
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from pathlib import Path

import casadi as ca
import numpy as np

from fabgen.fabric import build_tree
from fabgen.scenarios.setups import ROBOT_SETUPS

RESULTS = Path(__file__).parent / "results" / "bench_tree.json"
Q0 = np.array(ROBOT_SETUPS["panda"].start)
#: the targets: the most slots' figure over the 10-slot figure of the same run
TARGETS = {"sx_instructions": 1.5, "build_s": 3.0}


def measure(n: int, repeats: int) -> dict:
    t0 = time.perf_counter()
    tree = build_tree("panda", max_obstacles=n)
    build = time.perf_counter() - t0
    rng = np.random.default_rng(0)
    obstacles = np.c_[rng.uniform(-0.8, 0.8, (n, 3)), np.full(n, 0.05)]
    args = [ca.DM(a) for a in tree.args(Q0, np.full(7, 0.1), np.array([0.6, 0, 0.65, 1, 0, 0]), obstacles)]
    tree.function(*args)
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        tree.function(*args)
        times.append(time.perf_counter() - t)
    return {"obstacles": n, "sx_instructions": tree.function.n_instructions(), "build_s": round(build, 4),
            "casadi_eval_us": round(float(np.median(times) * 1e6), 2)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--slots", type=int, nargs="+", default=[1, 10, 50], help="obstacle slots (10 among them)")
    ap.add_argument("--repeats", type=int, default=200, help="evaluations timed per tree [200]")
    ap.add_argument("--out", default=str(RESULTS), help="the JSON file to write")
    args = ap.parse_args()
    if 10 not in args.slots:
        ap.error("--slots must include 10, the baseline of the targets")
    rows = [measure(n, args.repeats) for n in args.slots]
    base = next(r for r in rows if r["obstacles"] == 10)
    most = max(rows, key=lambda r: r["obstacles"])
    print(f"{'obstacles':>9} {'SX instr':>9} {'build [s]':>9} {'CasADi eval [us]':>17}")
    for r in rows:
        print(f"{r['obstacles']:>9} {r['sx_instructions']:>9} {r['build_s']:>9.3f} {r['casadi_eval_us']:>17.1f}")
    targets = {}
    for key, limit in TARGETS.items():
        ratio = most[key] / base[key]
        targets[key] = {"slots": most["obstacles"], "ratio_to_10_slots": round(ratio, 3), "target": limit,
                        "met": ratio <= limit}
        print(f"target {key} at {most['obstacles']} slots <= {limit}x the 10-slot tree: {ratio:.3f}x "
              f"({'met' if ratio <= limit else 'MISSED'})")
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps({"benchmark": "tree", "machine": platform.platform(), "rows": rows,
                               "targets": targets}, indent=2) + "\n")
    print(f"wrote {out}")


if __name__ == "__main__":
    main()

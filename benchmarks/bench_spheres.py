"""Benchmark of ``fabgen spheres``: sphere counts, the tolerance achieved and the fitting time per robot, and the
size of the planner tree the written spec builds.

Robots: panda, ur5, ur10, xarm7 (example-robot-data's collision meshes; the xArm7's are its visual meshes) and
iiwa7 (fabgen's primitive model). Fits: the default tolerance (0.04 m), 0.03 m, and at most 2 spheres per link.
Per row: spheres written (links fixed to the world carry spheres only for a self-collision pair), obstacle
spheres, the most on one link, self-collision pairs and their sphere-pair leaves, the largest excess (how far a
sphere reaches beyond its link's geometry, measured on the spheres' points) and the largest uncovered distance
(how far a fresh surface point lies outside every sphere), the fitting time (geometry, fit, pairs), and the tree's
build time and SX instructions. Target: the excess within the tolerance on every link (the fit's guarantee).
Prints a table and writes benchmarks/results/bench_spheres.json.

    python benchmarks/bench_spheres.py [--robots panda ur5 ...] [--out FILE]
"""

from __future__ import annotations

import argparse
import json
import platform
import tempfile
import time
from pathlib import Path

from fabgen.fabric import build_tree
from fabgen.spec import load_spec
from fabgen.spheres import DEFAULT_TOLERANCE, fit_robot, spec_yaml

ROBOTS = ("panda", "ur5", "ur10", "xarm7", "iiwa7")
FITS = ({"tolerance": DEFAULT_TOLERANCE}, {"tolerance": 0.03}, {"per_link": 2})


def measure(robot: str, options: dict, folder: Path) -> dict:
    fit = fit_robot(robot, **options)
    out = folder / f"{robot}.yaml"
    out.write_text(spec_yaml(fit, out))
    spec = load_spec(out)
    t0 = time.perf_counter()
    tree = build_tree(spec)
    tree_s = time.perf_counter() - t0
    kept = {link: fit.fits[link] for link in fit.kept_links}
    return {"robot": robot, "fit": options, "spheres": len(spec.collision_spheres),
            "obstacle_spheres": len(spec.obstacle_spheres()),
            "most_on_a_link": max(len(fit.spheres(link)) for link in kept),
            "pairs": len(spec.self_collision_pairs), "pair_leaves": len(spec.sphere_pairs()),
            "tolerance_max": max(f.tolerance for f in kept.values()),
            "excess_max": max(f.excess for f in kept.values()),
            "uncovered_max": max(f.uncovered for f in kept.values()),
            "within_tolerance": all(f.excess <= f.tolerance + 1e-9 for f in kept.values()),
            "fit_s": fit.seconds, "tree_s": tree_s, "sx_instructions": tree.n_instructions,
            "goal": fit.goal, "warnings": fit.warnings}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--robots", nargs="+", default=list(ROBOTS), help=f"robots to fit [{' '.join(ROBOTS)}]")
    ap.add_argument("--out", default=str(Path(__file__).parent / "results" / "bench_spheres.json"),
                    help="the JSON file to write [benchmarks/results/bench_spheres.json]")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as folder:
        rows = [measure(robot, options, Path(folder)) for robot in args.robots for options in FITS]
    print(f"{'robot':7s} {'fit':16s} {'spheres':>7s} {'obst.':>5s} {'max/link':>8s} {'pairs':>5s} {'leaves':>6s} "
          f"{'tol. [m]':>8s} {'excess':>7s} {'uncov.':>7s} {'fit [s]':>7s} {'tree [s]':>8s} {'SX instr':>9s}")
    for r in rows:
        how = ", ".join(f"{k}={v:g}" for k, v in r["fit"].items())
        print(f"{r['robot']:7s} {how:16s} {r['spheres']:7d} {r['obstacle_spheres']:5d} {r['most_on_a_link']:8d} "
              f"{r['pairs']:5d} {r['pair_leaves']:6d} {r['tolerance_max']:8.3f} {r['excess_max']:7.3f} "
              f"{r['uncovered_max']:7.3f} {r['fit_s']:7.1f} {r['tree_s']:8.2f} {r['sx_instructions']:9d}")
    passed = all(r["within_tolerance"] for r in rows)
    print(f"excess within the tolerance on every link: {passed}")
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps({"machine": platform.platform(), "rows": rows,
                               "targets": {"excess_within_tolerance": passed, "pass": passed}}, indent=2))
    print(f"wrote {out}")


if __name__ == "__main__":
    main()

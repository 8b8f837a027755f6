"""The sweep of sphere slots in use for the broad phase: the C step of a Panda planner with 10 000 sphere slots
against 10 .. 10 000 of them in use (20 near the robot, the rest spread over a room, ``bench_broad_phase.py``'s
``20 near + far`` world; fewer than 20: all near), with every slot acting and with the broad phase, beside the
10-slot step of the same run (the ``every`` planner on 10 near spheres), and for comparison a distance field's step
(the same spec with ``distance_field: true``, sampled from a 128^3 grid built from a cloud on the largest world's
sphere surfaces: its cost does not depend on how many made the field).

Timing as ``bench_broad_phase.py`` (``templates/bench_planner.c.j2``, the smallest of 3 medians over rounds);
the field step is sampled and computed in C by ``templates/bench_field.c.j2``. No target of its own (the broad
phase's are ``bench_broad_phase.py``'s). Prints a table and writes benchmarks/results/bench_broad_phase_sweep.json.

    python benchmarks/bench_broad_phase_sweep.py [--counts 10 30 100 300 1000 3000 10000] [--rounds 100]
        [--states 16] [--influence 0.5] [--out FILE]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import platform
import sys
import tempfile
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from bench_broad_phase import near_spheres, packed, states, world  # noqa: E402
from bench_field import LOWER, UPPER, time_steps  # noqa: E402
from bench_planner import REPEATS, make_states, time_in_c  # noqa: E402

from fabgen.codegen import build_planner  # noqa: E402
from fabgen.codegen.compile import find_compiler  # noqa: E402
from fabgen.field import DistanceField  # noqa: E402
from fabgen.runtime import Planner  # noqa: E402
from fabgen.spec import MAX_OBSTACLES, load_spec  # noqa: E402

RESULTS = Path(__file__).parent / "results" / "bench_broad_phase_sweep.json"


#: points per sphere of the field's cloud (a Fibonacci lattice on its surface)
SURFACE_POINTS = 16


def surface_points(rows: np.ndarray) -> np.ndarray:
    """:data:`SURFACE_POINTS` points on the surface of each sphere of ``rows`` (centre x, y, z, radius first)."""
    k = np.arange(SURFACE_POINTS) + 0.5
    z = 1.0 - 2.0 * k / SURFACE_POINTS
    phi = np.pi * (1.0 + 5 ** 0.5) * k
    unit = np.c_[np.sqrt(1.0 - z * z) * np.cos(phi), np.sqrt(1.0 - z * z) * np.sin(phi), z]
    return (rows[:, None, :3] + rows[:, None, 3:4] * unit[None]).reshape(-1, 3)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--counts", type=int, nargs="*", default=[10, 30, 100, 300, 1000, 3000, 10000])
    ap.add_argument("--rounds", type=int, default=100)
    ap.add_argument("--states", type=int, default=16)
    ap.add_argument("--influence", type=float, default=0.5)
    ap.add_argument("--out", type=Path, default=RESULTS)
    args = ap.parse_args()
    compiler = find_compiler()
    base = load_spec("panda")
    work = Path(tempfile.mkdtemp(prefix="fabgen-sweep-"))
    slots = max(max(args.counts), 10)
    builds, planners = {}, {}
    for label, influence in (("every", None), ("broad", args.influence)):
        spec = dataclasses.replace(base, name=f"panda_{label}", max_obstacles=min(slots, MAX_OBSTACLES),
                                   influence=influence)
        builds[label] = build_planner(spec, out_dir=work / label, force=True)
        planners[label] = Planner(builds[label].dir)
    field_spec = dataclasses.replace(base, name="panda_field",
                                     world_slots={"distance_field": sum(s.obstacles for s in base.collision_spheres)})
    field_build = build_planner(field_spec, out_dir=work / "field", force=True)
    field_planner = Planner(field_build.dir)
    st = states(planners["every"], args.states, seed=0)
    rng = np.random.default_rng(1)
    near10 = [near_spheres(rng, st["spheres"][i], 10, args.influence) for i in range(args.states)]

    def c_step(label: str, obstacles: list[np.ndarray], used: int) -> float:
        data = packed(planners[label], st, obstacles)
        return min(time_in_c(builds[label], planners[label], data, used, args.rounds, compiler.path)["median_us"]
                   for _ in range(REPEATS))

    baseline = c_step("every", near10, 10)
    field_states = make_states(field_planner, field_planner.max_obstacles, seed=0)
    h = float(np.max(UPPER - LOWER)) / 127
    rows = []
    for n in args.counts:
        obstacles = [world("20 near + far", n, st, i, args.influence, rng) if n >= 20 else
                     near_spheres(rng, st["spheres"][i], n, args.influence) for i in range(args.states)]
        row = {"in_use": n, "every_us": c_step("every", obstacles, n), "broad_us": c_step("broad", obstacles, n)}
        for k in ("every", "broad"):
            row[f"{k}_ratio"] = row[f"{k}_us"] / baseline
        rows.append(row)
        print(f"{n:6d} in use: every {row['every_us']:9.2f} us ({row['every_ratio']:7.2f}x)  broad "
              f"{row['broad_us']:8.2f} us ({row['broad_ratio']:6.2f}x)", flush=True)
    # the field of the largest world's spheres as a cloud on their surfaces (its step does not depend on how
    # many spheres made the field; the exact field of 10 000 spheres on 2M samples would take minutes)
    field = DistanceField.from_points(surface_points(obstacles[0]), LOWER, (128, 128, 128), h)
    runs = [time_steps(field_build, field_planner, field_states, field, args.rounds, compiler.path)
            for _ in range(REPEATS)]
    field_us = min(r["field"]["median_us"] for r in runs)
    print(f"field (128^3, any number of spheres): {field_us:.2f} us ({field_us / baseline:.2f}x)")
    result = {"machine": {"platform": platform.platform(), "cpus": os.cpu_count(), "compiler": compiler.identity()},
              "slots": min(slots, MAX_OBSTACLES), "influence": args.influence, "states": args.states,
              "rounds": args.rounds, "baseline_us": baseline, "rows": rows,
              "field": {"us": field_us, "ratio": field_us / baseline, "samples": 128}}
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=1) + "\n")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()

"""Benchmark of planning against a distance field: building a field from a point cloud, and the planner step
against a 128^3 field beside the 10-slot sphere step of the same run and planner.

* **Cloud to field**: a cloud of ``--points`` (100 000) points on the surfaces of the ring scenario's kind of
  world (spheres of radius 0.05-0.15 m and a table top) into grids of 64^3 and 128^3 samples over a 1.6 m cube
  (:meth:`fabgen.field.DistanceField.from_points`: the ``edt`` package's transform on every core), the median of
  ``--repeats`` builds; beside it SciPy's ``distance_transform_edt`` on the same marks (the transform alone).
* **Planner step**: the shipped Panda spec with ``distance_field: true`` (and its 10 sphere slots), built in
  this run; states near the paper's start pose with a ring goal and 10 spheres drawn like the table scenario's
  (benchmarks/bench_planner.py's ``make_states``); the field of those spheres at 128^3 (float32). Timed in C
  (``templates/bench_field.c.j2``: ``clock_gettime`` around consecutive calls, median over rounds, the smallest
  of 3 medians): ``spheres`` (``panda_field_compute`` with the 10 sphere slots), ``field``
  (``panda_field_field_samples`` then ``panda_field_compute`` on the samples only) and ``samples`` (the sampler
  alone).

Targets (2 cores): field update into 64^3 <= 30 ms and into 128^3 <= 100 ms; the step against the 128^3 field
<= 1.5x the 10-slot sphere step of the same run. Prints a table and writes benchmarks/results/bench_field.json.

    python benchmarks/bench_field.py [--rounds 200] [--repeats 5] [--points 100000] [--out FILE]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from bench_planner import REPEATS, make_states  # noqa: E402

from fabgen.codegen import build_planner  # noqa: E402
from fabgen.codegen.compile import find_compiler  # noqa: E402
from fabgen.codegen.render import render_template  # noqa: E402
from fabgen.field import DistanceField  # noqa: E402
from fabgen.runtime import Planner  # noqa: E402
from fabgen.spec import load_spec  # noqa: E402

RESULTS = Path(__file__).parent / "results" / "bench_field.json"
#: the cube the grids cover [m]: the Panda's workspace about its base
LOWER, UPPER = np.array([-0.6, -0.8, -0.1]), np.array([1.0, 0.8, 1.5])
TARGETS = {"cloud to 64^3 field <= 30 ms": 30.0, "cloud to 128^3 field <= 100 ms": 100.0,
           "step against a 128^3 field <= 1.5x the 10-slot sphere step": 1.5}


def cloud(n: int, rng: np.random.Generator) -> np.ndarray:
    """``n`` points: 80 % on 8 spheres in front of the arm, 20 % on the table top (z = 0)."""
    centres = rng.uniform([0.3, -0.5, 0.1], [0.8, 0.5, 1.0], (8, 3))
    radii = rng.uniform(0.05, 0.15, 8)
    k = int(0.8 * n)
    u = rng.normal(size=(k, 3))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    which = rng.integers(0, 8, k)
    spheres = centres[which] + radii[which, None] * u
    table = np.c_[rng.uniform(LOWER[0], UPPER[0], n - k), rng.uniform(LOWER[1], UPPER[1], n - k), np.zeros(n - k)]
    return np.concatenate([spheres, table])


def time_cloud(points: np.ndarray, n: int, repeats: int) -> dict:
    """Median and minimum [ms] of building the ``n^3`` field from ``points``, and of SciPy's transform alone on
    the same marks."""
    from scipy import ndimage

    h = float(np.max(UPPER - LOWER)) / (n - 1)
    dims = (n, n, n)
    DistanceField.from_points(points, LOWER, dims, h)   # warm up (imports, thread pool)
    ours, theirs = [], []
    for _ in range(repeats):
        t0 = time.perf_counter()
        field = DistanceField.from_points(points, LOWER, dims, h)
        ours.append(time.perf_counter() - t0)
        marked = field.values == 0
        t0 = time.perf_counter()
        ndimage.distance_transform_edt(~marked, sampling=h)
        theirs.append(time.perf_counter() - t0)
    return {"samples": n, "resolution_m": h, "median_ms": 1e3 * float(np.median(ours)), "min_ms": 1e3 * min(ours),
            "scipy_transform_median_ms": 1e3 * float(np.median(theirs))}


def time_steps(build, planner: Planner, states: np.ndarray, field: DistanceField, rounds: int, cc: str) -> dict:
    d = Path(build.dir)
    src = d / f"bench_field_{build.name}.c"
    src.write_text(render_template("bench_field.c.j2", planner.manifest))
    exe = d / f"bench_field_{build.name}"
    subprocess.run([cc, "-std=c99", "-O1", "-Wall", "-Wextra", "-Werror", f"-I{d}", "-o", str(exe), str(src),
                    f"-L{d}", f"-l{build.name}", f"-Wl,-rpath,{d}"], check=True)
    states_file, grid_file = d / "bench_states.bin", d / "bench_grid.bin"
    states.astype(np.float64).tofile(states_file)
    field.values.astype(np.float32).tofile(grid_file)
    args = [str(exe), str(states_file), str(grid_file), *map(str, field.dims), *map(repr, field.origin.tolist()),
            repr(field.resolution), str(planner.max_obstacles), str(rounds)]
    return json.loads(subprocess.run(args, check=True, capture_output=True, text=True).stdout)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--rounds", type=int, default=200)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--points", type=int, default=100_000)
    ap.add_argument("--out", type=Path, default=RESULTS)
    args = ap.parse_args()
    rng = np.random.default_rng(0)
    points = cloud(args.points, rng)
    clouds = [time_cloud(points, n, args.repeats) for n in (64, 128)]

    compiler = find_compiler()
    spec = dataclasses.replace(load_spec("panda"), name="panda_field",
                               world_slots={"distance_field": sum(s.obstacles for s in load_spec("panda").collision_spheres)})
    build = build_planner(spec, out_dir=Path(tempfile.mkdtemp(prefix="fabgen-field-")) / "panda_field", force=True)
    planner = Planner(build.dir)
    states = make_states(planner, planner.max_obstacles, seed=0)
    at, size = planner._offsets["obstacles"]
    spheres = states[0, at:at + size].reshape(-1, 10)[:, :4]
    h = float(np.max(UPPER - LOWER)) / 127
    field = DistanceField.from_world({"obstacles": spheres}, LOWER, (128, 128, 128), h, dtype=np.float32)
    runs = [time_steps(build, planner, states, field, args.rounds, compiler.path) for _ in range(REPEATS)]
    if any(r["failures"] for r in runs):
        raise SystemExit(f"planner steps failed: {runs}")
    step = {k: min(r[k]["median_us"] for r in runs) for k in ("spheres", "field", "samples")}

    keys = list(TARGETS)
    values = {keys[0]: clouds[0]["median_ms"], keys[1]: clouds[1]["median_ms"],
              keys[2]: step["field"] / step["spheres"]}
    result = {
        "machine": {"platform": platform.platform(), "cpus": os.cpu_count(), "compiler": compiler.identity()},
        "points": args.points, "repeats": args.repeats, "rounds": args.rounds, "clouds": clouds,
        "steps_us": step, "grid": {"samples": list(field.dims), "resolution_m": field.resolution, "dtype": "float32"},
        "targets": {k: {"value": v, "bound": TARGETS[k], "pass": bool(v <= TARGETS[k])} for k, v in values.items()},
    }
    print(f"{'grid':>6} {'resolution':>10} {'field [ms]':>11} {'scipy transform [ms]':>21}")
    for c in clouds:
        print(f"{c['samples']:>4}^3 {1e3 * c['resolution_m']:8.1f}mm {c['median_ms']:11.1f} "
              f"{c['scipy_transform_median_ms']:21.1f}")
    print(f"\n{'step':10} {'C [us]':>8} {'/ spheres':>10}")
    for k, v in step.items():
        print(f"{k:10} {v:8.2f} {v / step['spheres']:10.2f}")
    print()
    for k, t in result["targets"].items():
        print(f"{'PASS' if t['pass'] else 'MISS'}  {k}: {t['value']:.2f} (bound {t['bound']:g})")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=1) + "\n")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()

"""Wall time of ``fabgen tune``: 60 trials on ring with 600-step episodes, with 1 and 2 worker processes.

Run: ``.venv/bin/python benchmarks/bench_tune.py [--trials 60] [--jobs 1 2]``; prints a table and writes
``benchmarks/results/bench_tune.json``. Target: at most 20 s for 60 trials on 2 cores. Each run is a fresh
study on a fresh SQLite file (the manual parameters as trial 0, TPE seed 0), so storage and process start-up
are included.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import tempfile
import time
from pathlib import Path

from fabgen.codegen.build import build_planner
from fabgen.tune.objective import EpisodeRecipe
from fabgen.tune.study import StudyConfig, run_study

RESULTS = Path(__file__).resolve().parent / "results" / "bench_tune.json"
TARGET_S = 20.0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--trials", type=int, default=60)
    ap.add_argument("--jobs", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--duration", type=float, default=30.0, help="episode length [s] (30 s = 600 steps)")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        build = build_planner("panda", out_dir=Path(tmp) / "panda", max_obstacles=10)
        build_s = time.perf_counter() - t0
        recipe = EpisodeRecipe(str(build.dir), "ring", seed=0, duration=args.duration)
        t0 = time.perf_counter()
        episode_s = min(_episode(recipe) for _ in range(3))
        rows = []
        for jobs in args.jobs:
            config = StudyConfig(storage=str(Path(tmp) / f"bench_j{jobs}.db"), study_name="bench", n_trials=args.trials,
                                 seed=0, jobs=jobs, progress=False)
            outcome = run_study(config, recipe)
            best = min(t.value for t in outcome.study.get_trials() if t.value is not None)
            rows.append({"jobs": jobs, "trials": outcome.new_trials, "wall_s": round(outcome.wall_s, 2),
                         "per_trial_ms": round(1000 * outcome.wall_s / outcome.new_trials, 1),
                         "best_cost": round(best, 4)})
    print(f"panda ring, {round(args.duration / 0.05)}-step episodes; one episode {1000 * episode_s:.0f} ms; "
          f"planner build {build_s:.1f} s; {os.cpu_count()} CPUs")
    print(f"{'jobs':>4s} {'trials':>6s} {'wall [s]':>9s} {'per trial [ms]':>15s} {'best cost':>10s}")
    for r in rows:
        print(f"{r['jobs']:>4d} {r['trials']:>6d} {r['wall_s']:>9.2f} {r['per_trial_ms']:>15.1f} {r['best_cost']:>10.4f}")
    result = {"benchmark": "tune", "scenario": "ring", "steps": round(args.duration / 0.05),
              "episode_ms": round(1000 * episode_s, 1), "target_s": TARGET_S, "rows": rows,
              "cpus": os.cpu_count(), "platform": platform.platform(), "python": platform.python_version()}
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    RESULTS.write_text(json.dumps(result, indent=2) + "\n")
    print(f"wrote {RESULTS}")


def _episode(recipe: EpisodeRecipe) -> float:
    """Seconds of one manual-parameter episode (scene compiled beforehand)."""
    from fabgen.params import manual_vector

    objective = recipe.build()
    t0 = time.perf_counter()
    objective(manual_vector())
    return time.perf_counter() - t0


if __name__ == "__main__":
    main()

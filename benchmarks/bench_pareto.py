"""Which multi-objective sampler `fabgen tune --objectives` uses: TPE's multi-objective mode against NSGA-II
(and random search as the floor) on the Panda ring scenario, at the trial budget of the paper.

Run: ``.venv/bin/python benchmarks/bench_pareto.py [--trials 40] [--seeds 5] [--objectives dist,path,clear]
[--out FILE]``; prints a table and writes ``benchmarks/results/bench_pareto_<trials>.json``.

Every run is a fresh study of ``--trials`` trials on a fresh SQLite file opened as ``fabgen tune`` opens it
(:func:`fabgen.tune.storage.open_storage`), the manual parameters first (as ``fabgen tune`` enqueues them), over the
Table 1 search space, on the 600-step ring episode of scenario seed 0; samplers are seeded ``0 .. seeds-1``,
TPE with the constant liar as for parallel workers. TPE is run in both of its modes: multivariate (one joint
density over all parameters, Optuna's default for a single objective, and what every fabgen study uses) and
independent (one density per parameter, Optuna's default for several objectives; it reads the storage for
every parameter, so its cost per trial grows faster with the trials). Two measures of a run's
front, and its wall time:

* the hypervolume of the region the front dominates, bounded by a reference point ``r`` common to every run
  (the worst value of each objective over all completed trials of all runs without a planner failure), as a
  fraction of the box between ``r`` and the ideal point (the best value of each objective over all runs):
  larger is better, 1 would be one trial best in every objective at once;
* the least paper-weighted cost ``0.7 c_dist + 0.1 c_path + 0.2 c_clear`` on the front, what ``--pick
  dist=0.7,path=0.1,clear=0.2`` returns (:mod:`fabgen.tune.pareto`).

NSGA-II's default population (50) is larger than the budget, so its first generation is all of a 40-trial
study: it is run as well with a population of 10 (four generations).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import tempfile
import time
from pathlib import Path
from typing import Callable

import numpy as np
import optuna

from fabgen.codegen.build import build_planner
from fabgen.params import manual_vector
from fabgen.sim.metrics import W_CLEAR, W_DIST, W_PATH
from fabgen.tune.objective import EpisodeRecipe, parse_objectives
from fabgen.tune.search_space import suggest, tuned_values
from fabgen.tune.storage import open_storage, storage_url

RESULTS = Path(__file__).resolve().parent / "results"

SAMPLERS: dict[str, Callable[[int], optuna.samplers.BaseSampler]] = {
    "TPE multivariate": lambda seed: optuna.samplers.TPESampler(seed=seed, constant_liar=True, multivariate=True),
    "TPE independent": lambda seed: optuna.samplers.TPESampler(seed=seed, constant_liar=True, multivariate=False),
    "NSGA-II (population 50)": lambda seed: optuna.samplers.NSGAIISampler(seed=seed),
    "NSGA-II (population 10)": lambda seed: optuna.samplers.NSGAIISampler(seed=seed, population_size=10),
    "random": lambda seed: optuna.samplers.RandomSampler(seed=seed),
}


def hypervolume(points: np.ndarray, ref: np.ndarray) -> float:
    """Exact hypervolume of the union of the boxes ``[p, ref]`` (minimization; points not below ``ref`` in
    every coordinate add nothing), by slicing along the last coordinate: between two consecutive values of
    it, the section is the (d-1)-dimensional hypervolume of the points at or below the slice."""
    points = points[np.all(points < ref, axis=1)]
    if len(points) == 0:
        return 0.0
    if points.shape[1] == 1:
        return float(ref[0] - points[:, 0].min())
    order = np.argsort(points[:, -1])
    points = points[order]
    levels = np.append(points[:, -1], ref[-1])
    return float(sum((levels[k + 1] - levels[k]) * hypervolume(points[:k + 1, :-1], ref[:-1])
                     for k in range(len(points)) if levels[k + 1] > levels[k]))


def run(sampler: optuna.samplers.BaseSampler, objective, objectives: tuple[str, ...], trials: int, db: Path) -> dict:
    """One study on a fresh SQLite file ``db``: the values and planner failures of its trials, its front, its
    wall time."""
    study = optuna.create_study(storage=open_storage(storage_url(db)), directions=["minimize"] * len(objectives),
                                sampler=sampler)
    study.enqueue_trial(tuned_values(manual_vector()))
    failed: dict[int, bool] = {}

    def f(trial: optuna.Trial) -> list[float]:
        ev = objective(suggest(trial))
        failed[trial.number] = ev.failed
        return [ev.values[n] for n in objectives]

    t0 = time.perf_counter()
    study.optimize(f, n_trials=trials)
    wall = time.perf_counter() - t0
    values = np.array([t.values for t in study.trials])
    return {"values": values, "failed": np.array([failed[t.number] for t in study.trials]),
            "front": sorted(t.number for t in study.best_trials), "wall_s": wall}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--trials", type=int, default=40)
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--objectives", default="dist,path,clear")
    ap.add_argument("--out", default=None, help="the JSON file to write [benchmarks/results/bench_pareto_<trials>.json]")
    args = ap.parse_args()
    if args.trials < 2 or args.seeds < 2:
        ap.error("--trials and --seeds must be >= 2 (a front, and a spread across seeds)")
    objectives = parse_objectives(args.objectives)
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    with tempfile.TemporaryDirectory() as tmp:
        build = build_planner("panda", out_dir=Path(tmp) / "panda", max_obstacles=10)
        objective = EpisodeRecipe(str(build.dir), "ring", seed=0, objectives=objectives).build()
        runs = {name: [run(make(seed), objective, objectives, args.trials, Path(tmp) / f"{i}-{seed}.db")
                       for seed in range(args.seeds)]
                for i, (name, make) in enumerate(SAMPLERS.items())}
    ok = np.concatenate([r["values"][~r["failed"]] for rs in runs.values() for r in rs])
    ref, ideal = ok.max(axis=0), ok.min(axis=0)
    box = float(np.prod(ref - ideal))
    weights = {"dist": W_DIST, "path": W_PATH, "clear": W_CLEAR}
    w = np.array([weights.get(n, 0.0) for n in objectives])
    w = w / w.sum()
    rows = []
    for name, rs in runs.items():
        hv = [hypervolume(r["values"][r["front"]], ref) / box for r in rs]
        best = [float((r["values"][r["front"]] @ w).min()) for r in rs]
        rows.append({"sampler": name, "hypervolume": [round(h, 4) for h in hv],
                     "hypervolume_mean": round(statistics.mean(hv), 4),
                     "hypervolume_sd": round(statistics.stdev(hv), 4),
                     "front_size": [len(r["front"]) for r in rs], "best_weighted": [round(b, 4) for b in best],
                     "best_weighted_mean": round(statistics.mean(best), 4),
                     "planner_failures": [int(r["failed"].sum()) for r in rs],
                     "wall_s_mean": round(statistics.mean(r["wall_s"] for r in rs), 2)})
    print(f"panda ring, objectives {','.join(objectives)}, {args.trials} trials (manual first), sampler seeds "
          f"0..{args.seeds - 1}; reference point {np.round(ref, 3).tolist()}, ideal {np.round(ideal, 3).tolist()}")
    print(f"{'sampler':24s} {'hypervolume':>17s} {'front':>6s} {'best weighted':>14s} {'failures':>8s} "
          f"{'wall [s]':>9s}")
    for r in rows:
        print(f"{r['sampler']:24s} {r['hypervolume_mean']:>9.4f} ± {r['hypervolume_sd']:.4f} "
              f"{statistics.mean(r['front_size']):>6.1f} {r['best_weighted_mean']:>14.4f} "
              f"{statistics.mean(r['planner_failures']):>8.1f} {r['wall_s_mean']:>9.2f}")
    result = {"benchmark": "pareto_sampler", "scenario": "ring", "objectives": list(objectives), "trials": args.trials,
              "seeds": args.seeds, "reference_point": ref.tolist(), "ideal_point": ideal.tolist(),
              "weights": dict(zip(objectives, w.tolist())), "rows": rows, "cpus": os.cpu_count(),
              "platform": platform.platform(), "python": platform.python_version(), "optuna": optuna.__version__}
    path = Path(args.out) if args.out else RESULTS / f"bench_pareto_{args.trials}.json"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(result, indent=2) + "\n")
    print(f"wrote {path}")


if __name__ == "__main__":
    main()

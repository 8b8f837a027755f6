"""Benchmark of the sampler's cost per trial in ``fabgen tune``: TPE's suggestion time against the number of trials,
and the options that cut it, with the quality they give.

Samplers: fabgen's (:func:`fabgen.tune.samplers.make_sampler`: Optuna's TPE, its defaults, the constant liar)
and the same with one option changed: ``independent`` (``multivariate=False``: one density per parameter instead
of a joint one), ``n_ei 8`` (8 candidates of the expected improvement instead of 24) and both.

Cost: a study of ``--trials`` trials (default 1000) in memory on fabgen's search space of the arm (18
parameters, :func:`fabgen.tune.search_space.suggest`), its objective a cheap function of the parameters (the
squared distance of their normalized values from a point of the space), so only the sampler is timed: the
mean time of ``study.ask`` + the suggestions of a trial over trials 1-60, 61-240 and 241-1000, beside a
ring episode of the same run (in C and in Python; what a trial costs besides the sampling).

Quality: 60-trial studies of the Panda ring objective (the default protocol: the fixed scene of seed 0, the manual
set as trial 0) for ``--quality-seeds`` sampler seeds, the tuned set's held-out cost on ``--held-out`` ring seeds
(1000 ...), paired against the default sampler's on the same seeds; also fabgen's sampler with each next trial
sampled before the current one's cost is known (``sampled ahead``: what ``fabgen tune``'s one worker does to
sample while the episodes run, :class:`fabgen.tune.workers._Ahead`; a batch of two suggestions, as two workers
see each other's running trials).

    python benchmarks/bench_sampling.py [--trials 1000] [--quality-seeds 3] [--held-out 20] [--out FILE]

Writes ``benchmarks/results/bench_sampling.json``.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np
import optuna

from fabgen.codegen.build import build_planner
from fabgen.params import manual_vector
from fabgen.sim.episode import Simulator
from fabgen.sim.policy import PlannerPolicy
from fabgen.scenarios.scenario import make_scenario
from fabgen.spec import load_robot_for
from fabgen.tune.objective import EpisodeRecipe
from fabgen.tune.samplers import make_sampler
from fabgen.tune.search_space import search_space, suggest, vector_from_trial_params

RESULTS = Path(__file__).parent / "results" / "bench_sampling.json"
#: the options changed from fabgen's sampler
OPTIONS = {"fabgen": {}, "independent": {"multivariate": False}, "n_ei 8": {"n_ei_candidates": 8},
           "independent, n_ei 8": {"multivariate": False, "n_ei_candidates": 8}}
WINDOWS = ((1, 60), (61, 240), (241, 1000))
HELD_OUT = 1000


def sampler(name: str, seed: int) -> optuna.samplers.BaseSampler:
    if not OPTIONS[name]:
        return make_sampler(seed)
    return optuna.samplers.TPESampler(seed=seed, constant_liar=True, **OPTIONS[name])


def _normalized(trial: optuna.trial.FrozenTrial | optuna.Trial, space: dict) -> np.ndarray:
    out = []
    for name, d in space.items():
        v = trial.params[name]
        lo, hi = d.low, d.high
        if getattr(d, "log", False):
            v, lo, hi = math.log(v), math.log(lo), math.log(hi)
        out.append((v - lo) / (hi - lo))
    return np.array(out)


def sampling_cost(name: str, trials: int) -> dict:
    """Mean ask + suggest time per window of trials, on a cheap objective."""
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    space = search_space()
    study = optuna.create_study(sampler=sampler(name, 0))
    times = []
    for _ in range(trials):
        t0 = time.perf_counter()
        trial = study.ask()
        suggest(trial)
        times.append(time.perf_counter() - t0)
        study.tell(trial, float(np.sum((_normalized(trial, space) - 0.3) ** 2)))
    return {f"{a}-{b}": round(1e3 * statistics.mean(times[a - 1:b]), 3)
            for a, b in WINDOWS if len(times) >= b or (len(times) >= a and b == WINDOWS[-1][1])}


def quality(name: str, planner: str, seeds: int, held_out: list[Simulator], policy: PlannerPolicy,
            ahead: bool = False) -> list[dict]:
    """The tuned set of 60-trial ring studies and its held-out cost, per sampler seed; ``ahead``: each next trial
    is asked and sampled before the current one is told, as ``fabgen tune``'s one worker does
    (:class:`fabgen.tune.workers._Ahead`: there in a thread while the episodes run)."""
    objective = EpisodeRecipe(planner, "ring").build()
    out = []
    for seed in range(seeds):
        study = optuna.create_study(sampler=sampler(name, seed))
        study.enqueue_trial(dict(zip(search_space(), manual_vector())), skip_if_exists=True)
        t0 = time.perf_counter()
        trial = study.ask()
        params = suggest(trial)
        for i in range(60):
            if ahead and i < 59:   # the next one sampled with this one running
                following = study.ask()
                following_params = suggest(following)
            ev = objective(params)
            study.tell(trial, ev.cost)
            if i < 59:
                trial, params = (following, following_params) if ahead else (study.ask(), None)
                if params is None:
                    params = suggest(trial)
        wall = time.perf_counter() - t0
        best = vector_from_trial_params(study.best_trial.params)
        costs = [sim.run(policy, best).metrics.cost for sim in held_out]
        out.append({"seed": seed, "wall_s": round(wall, 3), "best_tuning_cost": study.best_value,
                    "held_out_costs": costs, "held_out_mean": float(np.mean(costs))})
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=1000, help="trials of the cost measurement [1000]")
    ap.add_argument("--quality-seeds", type=int, default=3, help="sampler seeds of the quality studies [3]")
    ap.add_argument("--held-out", type=int, default=20, help="held-out ring seeds of the quality [20]")
    ap.add_argument("--out", default=str(RESULTS), help="the JSON file [benchmarks/results/bench_sampling.json]")
    args = ap.parse_args()
    if args.trials < 1 or args.quality_seeds < 0 or args.held_out < 1:
        ap.error("--trials and --held-out must be >= 1, --quality-seeds >= 0")
    out: dict = {"benchmark": "sampling", "trials": args.trials, "options": OPTIONS, "held_out": args.held_out,
                 "machine": {"cpus": os.cpu_count(), "platform": platform.platform(),
                             "load_average": [round(x, 2) for x in os.getloadavg()]}}
    cost = {}
    for name in OPTIONS:
        cost[name] = sampling_cost(name, args.trials)
        print(f"{name}: {cost[name]} ms per trial", flush=True)
    out["sampling_ms"] = cost
    with tempfile.TemporaryDirectory() as tmp:
        planner = str(build_planner("panda", out_dir=Path(tmp) / "panda", max_obstacles=10).dir)
        policy = PlannerPolicy(planner)
        robot = load_robot_for(policy.spec)
        ring = Simulator(policy.spec, make_scenario("ring", robot, 0, spec=policy.spec), robot=robot)
        episode = {e: statistics.median(ring.run(policy, engine=e).wall_time for _ in range(5)) for e in ("c", "python")}
        out["episode_ms"] = {e: round(1e3 * t, 2) for e, t in episode.items()}
        held_out = [Simulator(policy.spec, make_scenario("ring", robot, HELD_OUT + i, spec=policy.spec), robot=robot)
                    for i in range(args.held_out)]
        out["quality"] = {name: quality(name, planner, args.quality_seeds, held_out, policy) for name in OPTIONS} \
            if args.quality_seeds else {}
        if args.quality_seeds:
            out["quality"]["fabgen, sampled ahead"] = quality("fabgen", planner, args.quality_seeds, held_out,
                                                              policy, ahead=True)
    print(f"\nring episode: C {out['episode_ms']['c']} ms, Python {out['episode_ms']['python']} ms")
    windows = list(next(iter(cost.values())))
    print(f"{'sampler':22s} " + " ".join(f"{'trials ' + w + ' [ms]':>20s}" for w in windows)
          + f" {'/ C episode at the last':>24s}")
    for name, c in cost.items():
        print(f"{name:22s} " + " ".join(f"{c[w]:>20.2f}" for w in windows)
              + f" {c[windows[-1]] / out['episode_ms']['c']:>24.2f}")
    if out["quality"]:
        ref = out["quality"]["fabgen"]
        print(f"\n{'sampler':22s} {'held-out mean':>13s} {'- fabgen (paired)':>18s} {'+-':>7s} {'study [s]':>9s}")
        summary = {}
        for name, rows in out["quality"].items():
            diffs = [a - b for r, q in zip(rows, ref) for a, b in zip(r["held_out_costs"], q["held_out_costs"])]
            mean = float(np.mean([r["held_out_mean"] for r in rows]))
            se = float(np.std(diffs, ddof=1) / math.sqrt(len(diffs))) if len(diffs) > 1 else 0.0
            summary[name] = {"held_out_mean": mean, "paired_difference": float(np.mean(diffs)), "paired_se": se,
                             "study_s": float(np.mean([r["wall_s"] for r in rows]))}
            print(f"{name:22s} {mean:>13.4f} {summary[name]['paired_difference']:>18.4f} {se:>7.4f} "
                  f"{summary[name]['study_s']:>9.2f}")
        out["quality_summary"] = summary
    path = Path(args.out)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(out, indent=2) + "\n")
    print(f"wrote {path}")


if __name__ == "__main__":
    main()

"""The sampler of ``fabgen tune`` by measurement: every sampler of ``--sampler`` on the same budget, seeds and
held-out episodes.

For each (robot, scenario) of :data:`PAIRS` and each sampler of :data:`fabgen.tune.objective.SAMPLERS`, one study
of ``--trials`` trials (the manual set first, as ``fabgen tune`` starts; no warm start) per sampler seed of
``--seeds`` (1, 2, 3), on the same tuning episodes (``--episodes K`` scenarios from seed 0), one worker. At the
checkpoints of :data:`CHECKPOINTS` (fractions of the budget) the best trial so far (feasible first, then the lowest
tuning cost: what ``best.yaml`` would hold without the validation) runs the :data:`HELD_OUT` held-out seeds
(``fabgen evaluate``'s test seeds); its mean cost is the held-out cost the sampler has reached by that trial, and
by the wall time of that trial's completion (from the study's first trial's start).

Per pair and sampler: the held-out cost at each checkpoint (mean over the sampler seeds), the study's wall time,
and the paired difference from ``tpe`` at the budget (over every sampler seed and held-out seed). The ranking
is by the held-out cost at the budget as a fraction of the manual set's, averaged over the pairs. A sampler that
cannot run here (``gp`` without PyTorch) is reported with the reason.

Constraints: ``tpe``, ``tpe-independent`` and ``gp`` rank infeasible trials last, ``cmaes`` and ``random`` see
their cost as is; the best trial at a checkpoint is feasible first for all.

Run: ``.venv/bin/python benchmarks/bench_samplers.py [--trials 60] [--episodes 1] [--seeds 3]``; writes
``benchmarks/results/bench_samplers.json`` (docs/tuning.md, block ``sampler-comparison``).
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from bench_protocol import paired  # noqa: E402
from bench_tune import machine  # noqa: E402
from fabgen.codegen.build import build_planner  # noqa: E402
from fabgen.tune.evaluate import evaluate_sets  # noqa: E402
from fabgen.tune.objective import SAMPLERS, TEST_SEED_OFFSET, EpisodeRecipe, Weights, planner_table  # noqa: E402
from fabgen.tune.report import feasible, finite_complete, trial_vector  # noqa: E402
from fabgen.tune.samplers import SamplerError, make_sampler  # noqa: E402
from fabgen.tune.study import StudyConfig, run_study  # noqa: E402

PAIRS = (("panda", "ring"), ("panda", "table"), ("panda", "dynamic"), ("ur5", "ring"), ("ur5", "table"),
         ("ur5", "dynamic"))
#: fractions of the budget at which the best trial so far is evaluated on the held-out seeds
CHECKPOINTS = (0.25, 0.5, 1.0)
HELD_OUT = 20
RESULTS = ROOT / "benchmarks" / "results" / "bench_samplers.json"


def _best_by(trials: list[Any], n: int) -> Any:
    """The best of the first ``n`` trials: feasible first, then the lowest tuning cost."""
    first = [t for t in trials if t.number < n]
    return min(first, key=lambda t: (not feasible(t), t.value, t.number))


def _study(planner: str, scenario: str, episodes: int, trials: int, sampler: str, seed: int,
           storage: Path) -> tuple[list[Any], float]:
    config = StudyConfig(storage=str(storage), study_name="s", n_trials=trials, seed=seed, progress=False,
                         table=planner_table(planner), sampler=sampler)
    out = run_study(config, EpisodeRecipe(planner, scenario, seed=0, episodes=episodes))
    trials = sorted(finite_complete(out.study), key=lambda t: t.number)
    # wall time from the first trial's start: the objective's build (scenes, draws) is every sampler's alike
    return trials, min(t.datetime_start for t in trials).timestamp()


def run_pair(robot: str, scenario: str, args: argparse.Namespace, builds: Path, tmp: Path) -> dict[str, Any]:
    planner = str(build_planner(robot, out_dir=builds / robot).dir)
    table = planner_table(planner)
    seeds = [TEST_SEED_OFFSET + i for i in range(HELD_OUT)]
    weights = Weights.parse(None)
    manual = evaluate_sets(planner, scenario, {"manual": table.manual_vector()}, seeds, weights, jobs=2)[0]
    row: dict[str, Any] = {"robot": robot, "scenario": scenario, "manual_cost": float(np.mean(manual.costs)),
                           "samplers": {}}
    held: dict[tuple[str, int], list[float]] = {}   # (sampler, seed) -> held-out costs at the budget
    for name in SAMPLERS:
        try:
            make_sampler(0, 1, name)
        except SamplerError as e:
            row["samplers"][name] = {"not_run": str(e)}
            print(f"{robot} {scenario} {name}: not run: {e}", flush=True)
            continue
        studies = []
        for seed in range(1, args.seeds + 1):
            trials, t0 = _study(planner, scenario, args.episodes, args.trials, name, seed,
                                tmp / f"{robot}-{scenario}-{name}-{seed}.journal")
            points = []
            sets, at = {}, []
            for frac in CHECKPOINTS:
                n = max(1, round(frac * args.trials))
                best = _best_by(trials, n)
                sets[f"trial {best.number}"] = trial_vector(best, table)
                at.append((n, best))
            results = {r.label: r for r in evaluate_sets(planner, scenario, sets, seeds, weights, jobs=2)}
            for n, best in at:
                r = results[f"trial {best.number}"]
                done = max(t.datetime_complete.timestamp() for t in trials if t.number < n) - t0
                points.append({"trials": n, "best_trial": best.number, "feasible": feasible(best),
                               "held_out_cost": float(np.mean(r.costs)), "wall_s": done})
            held[(name, seed)] = list(results[f"trial {at[-1][1].number}"].costs)
            wall = max(t.datetime_complete.timestamp() for t in trials) - t0
            studies.append({"seed": seed, "wall_s": wall, "points": points})
            print(f"{robot} {scenario} {name} seed {seed}: held-out {points[-1]['held_out_cost']:.4f} "
                  f"(manual {row['manual_cost']:.4f}), {wall:.1f} s", flush=True)
        at_budget = [s["points"][-1]["held_out_cost"] for s in studies]
        row["samplers"][name] = {
            "studies": studies, "held_out_cost": float(np.mean(at_budget)),
            "by_checkpoint": [float(np.mean([s["points"][i]["held_out_cost"] for s in studies]))
                              for i in range(len(CHECKPOINTS))],
            "wall_s": float(np.mean([s["wall_s"] for s in studies])),
            "over_manual": float(np.mean(at_budget)) / row["manual_cost"]}
    for name, entry in row["samplers"].items():
        if "not_run" not in entry and name != "tpe" and "not_run" not in row["samplers"]["tpe"]:
            a = [c for s in range(1, args.seeds + 1) for c in held[(name, s)]]
            b = [c for s in range(1, args.seeds + 1) for c in held[("tpe", s)]]
            entry["minus_tpe"] = paired(a, b)
    return row


def ranking(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Samplers by the held-out cost at the budget over the manual set's, averaged over the pairs (those that
    ran on every pair)."""
    names = [n for n in SAMPLERS if all("not_run" not in r["samplers"][n] for r in rows)]
    out = [{"sampler": n, "over_manual": float(np.mean([r["samplers"][n]["over_manual"] for r in rows])),
            "wall_s": float(np.mean([r["samplers"][n]["wall_s"] for r in rows]))} for n in names]
    return sorted(out, key=lambda e: e["over_manual"])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--trials", type=int, default=60)
    ap.add_argument("--episodes", type=int, default=1, metavar="K")
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--pairs", default=None, help="comma-separated robot:scenario subset [all]")
    ap.add_argument("--build-dir", default=None, help="where the planners are built [a temporary folder]")
    ap.add_argument("--out", default=str(RESULTS))
    args = ap.parse_args()
    pairs = PAIRS if args.pairs is None else tuple(tuple(p.split(":")) for p in args.pairs.split(","))
    rows = []
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp_name:
        tmp = Path(tmp_name)
        builds = Path(args.build_dir) if args.build_dir else tmp / "builds"
        for robot, scenario in pairs:
            rows.append(run_pair(robot, scenario, args, builds, tmp))
    out = {"benchmark": "samplers", "trials": args.trials, "episodes": args.episodes, "seeds": args.seeds,
           "held_out": HELD_OUT, "checkpoints": list(CHECKPOINTS), "rows": rows, "ranking": ranking(rows),
           "total_s": time.perf_counter() - t0, "machine": machine()}
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(out, indent=2) + "\n")
    for r in rows:
        print(f"\n{r['robot']} {r['scenario']}: manual {r['manual_cost']:.4f}")
        for name, e in r["samplers"].items():
            if "not_run" in e:
                print(f"  {name:16s} not run: {e['not_run']}")
                continue
            d = e.get("minus_tpe")
            print(f"  {name:16s} " + "  ".join(f"{c:.4f}" for c in e["by_checkpoint"]) + f"  {e['wall_s']:6.1f} s"
                  + ("" if d is None else f"  - tpe {d['mean']:+.4f} +- {d['se']:.4f}"))
    print("\nranking (held-out cost at the budget / manual, mean over the pairs):")
    for e in out["ranking"]:
        print(f"  {e['sampler']:16s} {e['over_manual']:.4f}  {e['wall_s']:.1f} s per study")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()

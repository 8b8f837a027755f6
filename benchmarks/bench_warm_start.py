"""Warm starts (fabgen.tune.warm_start): how many trials a study started from a shipped tuned set saves to reach
the best cost a cold study reaches in 60 trials.

For each (robot, scenario) of :data:`PAIRS` and each sampler seed of ``--seeds`` (1, 2, 3: not the seed the
shipped sets were tuned with), three 60-trial studies of the same objective (the scenario at tuning seed
:data:`SCENARIO_SEED`, a world the shipped sets were not tuned on, which used seed 0):

* ``cold``: the manual trial, then TPE;
* ``own``: the manual trial, the robot's own shipped set for the scenario (the closest set: same robot and
  scenario), then TPE;
* ``transfer``: the same with the robot's own sets left out, so the closest is another robot's (the same
  scenario and joint count, else the same scenario, else the Panda's).

Reported per study: the trial (counting the manual trial 0) at which its best-so-far cost first reaches the cold
study's final best, or none within 60 (counted as 60 in the medians, and reported); per row, the median over the
seeds and the trials saved (the cold study's trial of its best minus the warm one's). Run: ``.venv/bin/python benchmarks/bench_warm_start.py [--seeds 3]
[--build-dir DIR]``; writes ``benchmarks/results/bench_warm_start.json``.
"""

from __future__ import annotations

import argparse
import json
import shutil
import statistics
import sys
import tempfile
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from fabgen.codegen.build import build_planner  # noqa: E402
from fabgen.codegen.manifest import load_manifest  # noqa: E402
from fabgen.tune.objective import EpisodeRecipe, planner_table  # noqa: E402
from fabgen.tune.study import StudyConfig, run_study  # noqa: E402
from fabgen.tune.warm_start import SHIPPED_DIR, closest  # noqa: E402
from bench_tune import machine  # noqa: E402

#: the (robot, scenario) rows: the four shipped arms, each on another scenario
PAIRS = (("panda", "ring"), ("ur5", "table"), ("iiwa7", "shelf"), ("xarm7", "dynamic"))
#: the tuning scenario's seed (the shipped sets were tuned on seed 0)
SCENARIO_SEED = 3
TRIALS = 60


def _curve(planner: str, scenario: str, seed: int, initial: tuple, storage: Path) -> tuple[list[float], float | None]:
    """The best-so-far cost after each trial of a 60-trial study (trial 0 the manual set), and the warm start's
    own cost (None without one: none given, or a set equal to the manual one)."""
    config = StudyConfig(storage=str(storage), study_name="s", n_trials=TRIALS, seed=seed, progress=False,
                         table=planner_table(planner), initial=initial)
    trials = sorted(run_study(config, EpisodeRecipe(planner, scenario, seed=SCENARIO_SEED)).study.get_trials(),
                    key=lambda t: t.number)
    out, best = [], float("inf")
    for t in trials:
        if t.value is not None:
            best = min(best, t.value)
        out.append(best)
    return out, next((t.value for t in trials if t.user_attrs.get("source") == "warm start"), None)


def _reached(curve: list[float], target: float) -> int | None:
    """The first trial whose best-so-far is at most ``target``, None if none is."""
    return next((i for i, v in enumerate(curve) if v <= target + 1e-12), None)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--build-dir", default=None, help="where the planners are built [a temporary folder]")
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "bench_warm_start.json"))
    args = ap.parse_args()
    rows = []
    with tempfile.TemporaryDirectory() as tmp_name:
        tmp = Path(tmp_name)
        builds = Path(args.build_dir) if args.build_dir else tmp / "builds"
        for robot, scenario in PAIRS:
            planner = str(build_planner(robot, out_dir=builds / robot).dir)
            table, dof = planner_table(planner), int(load_manifest(planner)["layout"]["dof"])
            others = tmp / f"without-{robot}"
            others.mkdir()
            for f in SHIPPED_DIR.glob("*.yaml"):
                if not f.name.startswith(f"{robot}-"):
                    shutil.copy(f, others / f.name)
            own = closest(robot, scenario, dof, table)
            transfer = closest(robot, scenario, dof, table, others)
            studies: dict[str, list[dict[str, Any]]] = {"cold": [], "own": [], "transfer": []}
            for seed in range(1, args.seeds + 1):
                cold, _ = _curve(planner, scenario, seed, (), tmp / f"{robot}-{seed}-cold.journal")
                target = cold[-1]
                found = _reached(cold, target)
                studies["cold"].append({"seed": seed, "best": target, "reached": found})
                for label, start in (("own", own), ("transfer", transfer)):
                    curve, warm = _curve(planner, scenario, seed, (start,), tmp / f"{robot}-{seed}-{label}.journal")
                    studies[label].append({"seed": seed, "best": curve[-1], "reached": _reached(curve, target),
                                           "warm_start_cost": warm})
                print(f"{robot} {scenario} seed {seed}: cold best {target:.4f} at trial {found}; "
                      + "; ".join(f"{k} reaches it at trial {v[-1]['reached']} (best {v[-1]['best']:.4f})"
                                  for k, v in studies.items() if k != "cold"), flush=True)

            def med(label: str) -> float:   # a study that never reaches the cold best counts as all its trials
                return statistics.median(TRIALS if s["reached"] is None else s["reached"] for s in studies[label])

            rows.append({"robot": robot, "scenario": scenario, "own_set": own.label, "transfer_set": transfer.label,
                         "studies": studies, "median_reached": {k: med(k) for k in studies},
                         "median_saved": {k: med("cold") - med(k) for k in ("own", "transfer")},
                         "not_reached": {k: sum(s["reached"] is None for s in studies[k]) for k in ("own", "transfer")}})
    out = {"benchmark": "warm_start", "trials": TRIALS, "scenario_seed": SCENARIO_SEED, "seeds": args.seeds,
           "rows": rows, "machine": machine()}
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(out, indent=2) + "\n")
    print(f"\n{'robot':8s} {'scenario':10s} {'cold':>6s} {'own':>6s} {'transfer (set)':>30s}")
    for r in rows:
        m = r["median_reached"]
        print(f"{r['robot']:8s} {r['scenario']:10s} {m['cold']!s:>6s} {m['own']!s:>6s} "
              f"{str(m['transfer']) + ' (' + r['transfer_set'] + ')':>30s}")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()

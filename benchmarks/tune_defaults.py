"""``fabgen tune`` with its defaults on every built-in scenario: does its ``best.yaml`` beat the manual set on
episodes it never saw?

For each scenario of :data:`SCENARIOS` (the arm scenarios on the Panda, the mobile ones on the Boxer+Panda), one
``fabgen tune PLANNER --scenario S`` with every other option at its default (the measured protocol, one worker,
the warm start, the validation), timed from start to exit; then its ``best.yaml`` and the manual set run the same
:data:`HELD_OUT` held-out seeds (``fabgen evaluate``'s test seeds, from ``TEST_SEED_OFFSET``), paired: ``d_i =
c_best,i - c_manual,i``, its mean and standard error, the seeds where ``best.yaml`` is lower, and each set's
episodes that reach the goal without contact (clean).

Run: ``.venv/bin/python benchmarks/tune_defaults.py [--scenarios ring,table] [--build-dir DIR]``; writes
``benchmarks/results/tune_defaults.json`` (docs/results.md, block ``tune-defaults``).
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from bench_protocol import clean_episodes, paired, tune_command  # noqa: E402
from bench_tune import machine  # noqa: E402
from fabgen.codegen.build import build_planner  # noqa: E402
from fabgen.params_file import load_params_file  # noqa: E402
from fabgen.tune.evaluate import evaluate_sets  # noqa: E402
from fabgen.tune.objective import TEST_SEED_OFFSET, TUNING_PROTOCOLS, Weights, planner_table  # noqa: E402

SCENARIOS = (("ring", "panda"), ("table", "panda"), ("dynamic", "panda"), ("shelf", "panda"),
             ("tracking", "panda"), ("mobile_reach", "boxer_panda"), ("mobile_picking", "boxer_panda"))
HELD_OUT = 20
#: processes of the held-out episodes (the tuning runs with the command's default, one worker)
JOBS = 1
RESULTS = ROOT / "benchmarks" / "results" / "tune_defaults.json"


def run(scenario: str, robot: str, builds: Path, tmp: Path) -> dict[str, Any]:
    planner = str(build_planner(robot, out_dir=builds / robot).dir)
    table = planner_table(planner)
    out = tmp / scenario
    summary = tune_command(planner, scenario, tmp / f"{scenario}.journal", out)   # every option at its default
    wall = summary["command_s"]
    v = summary.get("validation") or {}
    sets = {"manual": table.manual_vector(), "best.yaml": load_params_file(out / "best.yaml", table)}
    seeds = [TEST_SEED_OFFSET + i for i in range(HELD_OUT)]
    results = {r.label: r for r in evaluate_sets(planner, scenario, sets, seeds, Weights.parse(None), jobs=JOBS)}
    best, manual = (np.asarray(results[k].costs, dtype=float) for k in ("best.yaml", "manual"))
    d = paired(best, manual)

    row = {"scenario": scenario, "robot": robot, "command_s": wall, "trials": summary["trials"],
           "new_trials": summary["new_trials"], "best_is_start": bool(v.get("is_start")),
           "chosen": v.get("chosen"), "validation_paired": v.get("paired"), "warm_starts": summary.get("warm_starts"),
           "manual_cost": float(manual.mean()), "best_cost": float(best.mean()),
           "minus_manual": d, "wins": bool(d["mean"] < -d["se"]),
           "clean": {label: clean_episodes(results[label]) for label in ("best.yaml", "manual")}}
    print(f"{scenario} ({robot}): {wall:.0f} s, best.yaml {row['chosen']}: {row['best_cost']:.4f} vs manual "
          f"{row['manual_cost']:.4f}, {d['mean']:+.4f} +- {d['se']:.4f}, clean {row['clean']['best.yaml']} vs "
          f"{row['clean']['manual']}", flush=True)
    return row


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scenarios", default=",".join(s for s, _ in SCENARIOS))
    ap.add_argument("--build-dir", default=None, help="where the planners are built [a temporary folder]")
    ap.add_argument("--out", default=str(RESULTS))
    args = ap.parse_args()
    wanted = args.scenarios.split(",")
    rows = []
    with tempfile.TemporaryDirectory() as tmp_name:
        tmp = Path(tmp_name)
        builds = Path(args.build_dir) if args.build_dir else tmp / "builds"
        for scenario, robot in SCENARIOS:
            if scenario in wanted:
                rows.append(run(scenario, robot, builds, tmp))
    k, n = TUNING_PROTOCOLS["measured"]
    out = {"benchmark": "tune_defaults", "episodes": k, "trials": n, "jobs": JOBS, "held_out": HELD_OUT,
           "rows": rows, "wins": sum(r["wins"] for r in rows),
           "not_worse": sum(r["best_cost"] <= r["manual_cost"] + 1e-12 for r in rows),
           "clean_not_worse": sum(r["clean"]["best.yaml"] >= r["clean"]["manual"] for r in rows),
           "machine": machine()}
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(out, indent=2) + "\n")
    print(f"\ntuned wins by more than the paired SE on {out['wins']} of {len(rows)}; held-out cost at most the "
          f"manual's on {out['not_worse']}; clean episodes at least the manual's on {out['clean_not_worse']}")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()

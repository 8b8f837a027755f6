"""The default tuning protocol by measurement: tuning episodes per trial ``K`` against the trial budget ``N``.

For each scenario of :data:`SCENARIOS` (the Panda's arm scenarios, the Boxer+Panda's ``mobile_reach``) and each
``K`` of :data:`KS`, one study grows through the budgets of :data:`BUDGETS`: ``fabgen tune PLANNER --scenario S
--episodes K --trials N --jobs 2`` for N = 60, then 120 (the same study resumed: its first 60 trials are the
60-trial study's), then 240. Each command validates and writes its ``best.yaml`` as a user's would; warm starts
are off (``--no-warm-start``: the search alone is measured, from the manual set). The wall time of ``(K, N)`` is
what one fresh command of that budget takes: the trial loops of its stages (``wall_s`` of each command's
summary) and the rest of its last command (start-up, validation, outputs). Every scenario the sweep draws (the
tuning seeds of the largest K, the validation's) is drawn and kept first, so no command's time holds a first draw
(a rerun's times: the scenario cache of ``fabgen/scenarios/cache.py``).

Every ``best.yaml`` and the manual set then run the same :data:`HELD_OUT` held-out seeds (``fabgen evaluate``'s
test seeds, from ``TEST_SEED_OFFSET``: never a tuning or a validation seed). Per scenario, the best of the sweep
is the ``(K, N)`` of lowest mean held-out cost, and each other one is compared with it paired over the seeds:
``d_i = c_i - c_best,i``; it is *within one paired standard error* where ``mean(d) <= sd(d) / sqrt(n)``.

The default (``fabgen tune``'s ``--episodes`` and ``--trials``) is the cheapest ``(K, N)`` in total wall time
that is within one paired standard error of the best on the most scenarios.

Run: ``.venv/bin/python benchmarks/bench_protocol.py [--scenarios ring,table] [--build-dir DIR]``; writes
``benchmarks/results/bench_protocol.json`` (the table of docs/tuning.md, block ``protocol-sweep``, is made from it
by ``scripts/docs_numbers.py``).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from bench_tune import _fabgen, _timed, machine  # noqa: E402
from fabgen.codegen.build import build_planner  # noqa: E402
from fabgen.params_file import load_params_file  # noqa: E402
from fabgen.tune.evaluate import evaluate_sets  # noqa: E402
from fabgen.scenarios.scenario import make_scenario  # noqa: E402
from fabgen.spec import load_robot_for, load_spec  # noqa: E402
from fabgen.tune.objective import TEST_SEED_OFFSET, Weights, planner_table  # noqa: E402
from fabgen.tune.selection import VALIDATION_EPISODES, drawable_seeds  # noqa: E402

#: (scenario, robot) of the sweep
SCENARIOS = (("ring", "panda"), ("table", "panda"), ("dynamic", "panda"), ("shelf", "panda"),
             ("mobile_reach", "boxer_panda"))
KS = (1, 3, 5, 10)
BUDGETS = (60, 120, 240)
HELD_OUT = 20
JOBS = 2
RESULTS = ROOT / "benchmarks" / "results" / "bench_protocol.json"


def tune_command(planner: str, scenario: str, storage: Path, out: Path, *options: str) -> dict[str, Any]:
    """``fabgen tune PLANNER --scenario S --json --quiet`` with ``options``: its summary, with its wall time from
    start to exit (``command_s``)."""
    wall, _, stdout = _timed([*_fabgen(), "tune", planner, "--scenario", scenario, *options, "--json", "--quiet",
                              "--storage", str(storage), "--out", str(out)])
    return {**json.loads(stdout), "command_s": wall}


def clean_episodes(result: Any) -> int:
    """A set's episodes (:class:`fabgen.tune.evaluate.SetResult`) that reach the goal without contact."""
    return sum(bool(e["success"]) and not e["contact_steps"] for e in result.episodes)


def paired(costs: np.ndarray, reference: np.ndarray) -> dict[str, float]:
    """``costs - reference`` per seed: its mean, standard error and the seeds where ``costs`` is lower."""
    d = np.asarray(costs, dtype=float) - np.asarray(reference, dtype=float)
    se = float(d.std(ddof=1) / math.sqrt(d.size)) if d.size > 1 else float("nan")
    return {"mean": float(d.mean()), "se": se, "lower_on": int((d < 0).sum()), "n": int(d.size)}


def sweep_scenario(scenario: str, robot: str, builds: Path, tmp: Path, ks: list[int],
                   budgets: list[int]) -> dict[str, Any]:
    planner = str(build_planner(robot, out_dir=builds / robot).dir)
    table = planner_table(planner)
    # every scenario the sweep draws, drawn (and kept) first: no command's time holds a first draw's IPOPT search
    spec = load_spec(Path(planner) / "spec.yaml")
    model = load_robot_for(spec)
    for seed in range(max(ks)):
        make_scenario(scenario, model, seed, spec=spec)
    drawable_seeds(scenario, model, spec, VALIDATION_EPISODES, list(range(max(ks))))
    configs: list[dict[str, Any]] = []
    for k in ks:
        storage = tmp / f"{scenario}-k{k}.journal"
        loop = 0.0
        for n in budgets:
            out = tmp / f"{scenario}-k{k}-n{n}"
            s = tune_command(planner, scenario, storage, out, "--episodes", str(k), "--trials", str(n), "--jobs",
                             str(JOBS), "--no-warm-start")
            loop += s["wall_s"]
            v = s.get("validation") or {}
            picked = v.get("chosen")
            configs.append({"episodes": k, "trials": n, "wall_s": loop + s["command_s"] - s["wall_s"],
                            "best_yaml": str(out / "best.yaml"), "picked": picked,
                            "validation": {key: v.get(key) for key in ("chosen", "is_start", "paired",
                                                                        "skipped_seeds")}})
            print(f"{scenario} K={k} N={n}: {configs[-1]['wall_s']:.1f} s, best.yaml {picked}", flush=True)
    sets = {"manual": table.manual_vector()}
    for c in configs:
        sets[f"K{c['episodes']}-N{c['trials']}"] = load_params_file(c["best_yaml"], table)
    seeds = [TEST_SEED_OFFSET + i for i in range(HELD_OUT)]
    results = evaluate_sets(planner, scenario, sets, seeds, Weights.parse(None), jobs=JOBS)
    costs = {r.label: np.asarray(r.costs, dtype=float) for r in results}
    clean = {r.label: clean_episodes(r) for r in results}
    labels = [f"K{c['episodes']}-N{c['trials']}" for c in configs]
    best = min(labels, key=lambda lab: costs[lab].mean())
    for c, lab in zip(configs, labels):
        c["held_out_cost"] = float(costs[lab].mean())
        c["held_out_clean"] = clean[lab]
        c["vs_best"] = paired(costs[lab], costs[best])
        c["within_se"] = lab == best or c["vs_best"]["mean"] <= c["vs_best"]["se"]
        c["vs_manual"] = paired(costs[lab], costs["manual"])
    return {"scenario": scenario, "robot": robot, "best": best, "manual_cost": float(costs["manual"].mean()),
            "manual_clean": clean["manual"], "configs": configs}


def choose(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """The default (module docstring): the most scenarios within one SE of the best, then the least wall time."""
    keys = [(c["episodes"], c["trials"]) for c in rows[0]["configs"]]
    score = {}
    for key in keys:
        cs = [next(c for c in r["configs"] if (c["episodes"], c["trials"]) == key) for r in rows]
        score[key] = (sum(c["within_se"] for c in cs), sum(c["wall_s"] for c in cs))
    key = min(keys, key=lambda kk: (-score[kk][0], score[kk][1]))
    return {"episodes": key[0], "trials": key[1], "within_se_on": score[key][0], "scenarios": len(rows),
            "wall_s": score[key][1],
            "ranking": [{"episodes": kk[0], "trials": kk[1], "within_se_on": score[kk][0], "wall_s": score[kk][1]}
                        for kk in sorted(keys, key=lambda kk: (-score[kk][0], score[kk][1]))]}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scenarios", default=",".join(s for s, _ in SCENARIOS),
                    help="comma-separated subset of the sweep's scenarios [all]")
    ap.add_argument("--episodes", default=",".join(map(str, KS)), help="comma-separated K of the sweep [%(default)s]")
    ap.add_argument("--budgets", default=",".join(map(str, BUDGETS)),
                    help="comma-separated trial budgets, increasing [%(default)s]")
    ap.add_argument("--build-dir", default=None, help="where the planners are built [a temporary folder]")
    ap.add_argument("--out", default=str(RESULTS))
    args = ap.parse_args()
    ks, budgets = [int(v) for v in args.episodes.split(",")], [int(v) for v in args.budgets.split(",")]
    if budgets != sorted(set(budgets)) or min(ks + budgets) < 1:
        raise SystemExit("--budgets must increase and every K and budget be at least 1")
    wanted = args.scenarios.split(",")
    unknown = sorted(set(wanted) - {s for s, _ in SCENARIOS})
    if unknown:
        raise SystemExit(f"--scenarios: not in the sweep: {', '.join(unknown)}")
    rows = []
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp_name:
        tmp = Path(tmp_name)
        builds = Path(args.build_dir) if args.build_dir else tmp / "builds"
        for scenario, robot in SCENARIOS:
            if scenario in wanted:
                rows.append(sweep_scenario(scenario, robot, builds, tmp, ks, budgets))
    out = {"benchmark": "protocol", "episodes": ks, "budgets": budgets, "held_out": HELD_OUT,
           "jobs": JOBS, "warm_start": False, "rows": rows, "default": choose(rows),
           "total_s": time.perf_counter() - t0, "machine": machine()}
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(out, indent=2) + "\n")
    for r in rows:
        print(f"\n{r['scenario']} ({r['robot']}): manual {r['manual_cost']:.4f}, best of the sweep {r['best']}")
        for c in r["configs"]:
            v = c["vs_best"]
            print(f"  K={c['episodes']:2d} N={c['trials']:3d}  {c['wall_s']:7.1f} s  held-out {c['held_out_cost']:.4f}"
                  f"  - best {v['mean']:+.4f} +- {v['se']:.4f}  {'within' if c['within_se'] else 'beyond'} 1 SE"
                  f"  clean {c['held_out_clean']}/{HELD_OUT}")
    d = out["default"]
    print(f"\ndefault: --episodes {d['episodes']} --trials {d['trials']} (within 1 SE of the best on "
          f"{d['within_se_on']} of {d['scenarios']} scenarios, {d['wall_s']:.0f} s over them)")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()

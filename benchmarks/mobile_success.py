"""Acceptance measurement of the mobile manipulator's scenarios: success without contact, slip and episode time.

The compiled ``boxer_panda`` planner (the Panda on the Boxer-like differential drive) and its holonomic variant
(the same spec with ``base: {type: holonomic}`` and the same limits) run seeds ``first .. first + n - 1`` of
``mobile_reach`` and ``mobile_picking`` with the manual parameters (or ``--params``); an episode counts when the
goal is reached (within 5 cm at the end) with no MuJoCo contact and no planner failure. Target: at
least 8 of 10 seeds of ``mobile_reach``. Reported per row, over the first 10 seeds and over all: the count, the
episodes with a contact, the mean final distance, the largest lateral slip of the differential drive's axle
(episodes with and without contact apart), the mean time to the goal and the episode wall time (mean, max), beside
the compiled Panda planner's ``ring`` episodes of the same seeds, measured in the same run (their wall time is the
reference: a fixed-base episode of 30 s).

    python benchmarks/mobile_success.py [--seeds 20] [--first-seed 0] [--params best.yaml]

Writes ``benchmarks/results/mobile_success.json`` (or ``--out``).
"""

from __future__ import annotations

import argparse
import json
import platform
import tempfile
from pathlib import Path

import numpy as np

from fabgen.codegen import build_planner
from fabgen.params import MOBILE_TABLE
from fabgen.params_file import load_params_file
from fabgen.sim.episode import Simulator
from fabgen.sim.policy import PlannerPolicy
from fabgen.scenarios.scenario import make_scenario
from fabgen.spec import load_robot_for, load_spec

TARGET_SUCCESS = 8      # of 10 seeds of mobile_reach


def episode_row(seed: int, result) -> dict:
    m = result.metrics
    return {"seed": seed, "ok": bool(m.success and m.contact_steps == 0 and m.failure is None),
            "success": m.success, "contact_steps": m.contact_steps, "max_penetration": m.max_penetration,
            "final_distance": m.final_distance, "time_to_goal": m.time_to_goal, "min_clearance": m.min_clearance,
            "tracking_lag": m.tracking_lag, "max_slip": m.max_slip, "failure": m.failure, "cost": m.cost,
            "wall_time": result.wall_time, "steps": m.steps, "planner_time_mean": m.planner_time_mean}


def summary(episodes: list[dict]) -> dict:
    slip_clean = [e["max_slip"] for e in episodes if e["max_slip"] is not None and e["contact_steps"] == 0]
    slip_contact = [e["max_slip"] for e in episodes if e["max_slip"] is not None and e["contact_steps"] > 0]
    ttg = [e["time_to_goal"] for e in episodes if e["time_to_goal"] is not None]
    wall = [e["wall_time"] for e in episodes]
    return {"ok": sum(e["ok"] for e in episodes), "n": len(episodes),
            "contacts": sum(e["contact_steps"] > 0 for e in episodes),
            "final_distance_mean": float(np.mean([e["final_distance"] for e in episodes])),
            "slip_max_without_contact": max(slip_clean) if slip_clean else None,
            "slip_max_with_contact": max(slip_contact) if slip_contact else None,
            "time_to_goal_mean": float(np.mean(ttg)) if ttg else None,
            "wall_time_mean": float(np.mean(wall)), "wall_time_max": float(np.max(wall)),
            "missed": [e["seed"] for e in episodes if not e["ok"]]}


def measure(label: str, policy: PlannerPolicy, scenario: str, seeds: list[int], params) -> dict:
    robot = load_robot_for(policy.spec)
    episodes = []
    for seed in seeds:
        sim = Simulator(policy.spec, make_scenario(scenario, robot, seed), robot=robot)
        episodes.append(episode_row(seed, sim.run(policy, params)))
    row = {"row": label, "scenario": scenario, "planner": policy.spec.name, "episodes": episodes,
           "first_10": summary(episodes[:10]), "all": summary(episodes)}
    print_row(label, row["first_10"], row["all"])
    return row


def _g(x, fmt: str) -> str:
    return "-" if x is None else format(x, fmt)


def print_row(label: str, ten: dict, every: dict) -> None:
    print(f"{label:>26} {ten['ok']:>3}/{ten['n']:<3} {every['ok']:>3}/{every['n']:<3} {every['contacts']:>8} "
          f"{every['final_distance_mean']:>9.4f} {_g(every['slip_max_without_contact'], '.1e'):>9} "
          f"{_g(every['slip_max_with_contact'], '.1e'):>9} {_g(every['time_to_goal_mean'], '.2f'):>6} "
          f"{every['wall_time_mean']:>7.3f} {every['wall_time_max']:>7.3f}  "
          f"{'' if not every['missed'] else 'missed: ' + ' '.join(map(str, every['missed']))}", flush=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seeds", type=int, default=20)
    parser.add_argument("--first-seed", type=int, default=0)
    parser.add_argument("--params", default=None, help="parameter file of the mobile planners [the manual values]")
    parser.add_argument("--out", default=str(Path(__file__).parent / "results" / "mobile_success.json"))
    args = parser.parse_args()
    params = load_params_file(args.params, MOBILE_TABLE) if args.params else None
    seeds = list(range(args.first_seed, args.first_seed + args.seeds))
    with tempfile.TemporaryDirectory() as tmp:
        diff_drive, holonomic = load_spec("boxer_panda"), load_spec("boxer_panda_holonomic")
        policies = {spec.name: PlannerPolicy(build_planner(spec, out_dir=Path(tmp) / spec.name).dir, spec=spec)
                    for spec in (diff_drive, holonomic, load_spec("panda"))}
        print(f"{'row':>26} {'ok/10':>7} {'ok/all':>7} {'contacts':>8} {'final [m]':>9} {'slip':>9} "
              f"{'slip(c)':>9} {'ttg [s]':>6} {'wall [s]':>7} {'max':>7}")
        rows = [measure("mobile_reach, diff drive", policies["boxer_panda"], "mobile_reach", seeds, params),
                measure("mobile_picking, diff drive", policies["boxer_panda"], "mobile_picking", seeds, params),
                measure("mobile_reach, holonomic", policies["boxer_panda_holonomic"], "mobile_reach", seeds, params),
                measure("mobile_picking, holonomic", policies["boxer_panda_holonomic"], "mobile_picking", seeds,
                        params),
                measure("ring, Panda (fixed base)", policies["panda"], "ring", seeds, None)]
    reach = rows[0]["first_10"]
    target = {"ok": reach["ok"], "need": TARGET_SUCCESS, "pass": reach["ok"] >= TARGET_SUCCESS}
    print(f"mobile_reach: {'pass' if target['pass'] else 'FAIL'} {target}")
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps({"machine": platform.platform(), "seeds": seeds, "params": args.params, "rows": rows,
                               "target": target}, indent=2))
    print(f"wrote {out}")


if __name__ == "__main__":
    main()

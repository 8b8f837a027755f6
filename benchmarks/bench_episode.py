"""Benchmark of the episode in C against the Python episode: agreement on many seeds of every built-in scenario,
and the wall time of each.

Every row runs the same episodes with ``engine="python"`` (the stages of :class:`fabgen.sim.episode._Episode`, the
reference) and ``engine="c"`` (:mod:`fabgen.sim.c_episode`) on one simulator per seed, at the manual parameters:
the shipped Panda spec (10 sphere slots) on ring, table, shelf, tracking and dynamic (also ``observe position``
and the hardware controller on ring and dynamic), the Boxer + Panda (a differential drive) on mobile_reach and
mobile_picking, and its holonomic variant on mobile_reach; ``--seeds`` seeds each (scenario seeds 0 ..
N - 1). Planners are built in this run with the default flags.

Per row: how many episodes agree to the bit (every trajectory array and every metric but the planner call
times), the largest cost difference over the contact-free episodes (those neither engine saw a contact in), and
whether success, contact (``contact_steps > 0``) and failure agree on all; the median episode wall time of each
engine and their ratio. Targets (the issue's): costs within 1e-9 on contact-free episodes, identical success and
contact flags on all.

    python benchmarks/bench_episode.py [--seeds 100] [--rows ring table ...] [--out FILE]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import tempfile
from pathlib import Path

import numpy as np

from fabgen.codegen import build_planner
from fabgen.sim.control import ControlConfig
from fabgen.sim.episode import Simulator
from fabgen.sim.policy import PlannerPolicy
from fabgen.scenarios.scenario import make_scenario
from fabgen.spec import load_robot_for

RESULTS = Path(__file__).parent / "results" / "bench_episode.json"
SEEDS = 100
COST_TOLERANCE = 1e-9
#: name -> (planner spec, scenario, observe, controller)
ROWS = {
    "ring": ("panda", "ring", "state", "ideal"),
    "table": ("panda", "table", "state", "ideal"),
    "shelf": ("panda", "shelf", "state", "ideal"),
    "tracking": ("panda", "tracking", "state", "ideal"),
    "dynamic": ("panda", "dynamic", "state", "ideal"),
    "dynamic position": ("panda", "dynamic", "position", "ideal"),
    "ring hardware": ("panda", "ring", "state", "hardware"),
    "dynamic hardware": ("panda", "dynamic", "state", "hardware"),
    "mobile_reach": ("boxer_panda", "mobile_reach", "state", "ideal"),
    "mobile_picking": ("boxer_panda", "mobile_picking", "state", "ideal"),
    "mobile_reach holonomic": ("boxer_panda_holonomic", "mobile_reach", "state", "ideal"),
}
ARRAYS = ("q", "qdot", "qddot", "ee", "spheres", "goal", "obstacles", "distance", "clearance", "penetration", "u",
          "slip", "capsules")


def _metrics(result) -> dict:
    m = result.metrics.to_dict()
    del m["planner_time_mean"], m["planner_time_max"]
    return m


def identical(a, b) -> bool:
    """Every trajectory array and every metric but the planner call times, to the bit."""
    for name in ARRAYS:
        x, y = getattr(a, name), getattr(b, name)
        if (x is None) != (y is None) or (x is not None and not np.array_equal(x, y)):
            return False
    return _metrics(a) == _metrics(b)


def measure(policy: PlannerPolicy, scenario: str, observe: str, controller: str, seeds: int) -> dict:
    robot = load_robot_for(policy.spec)
    control = ControlConfig(controller=controller)
    same, flags, cost_diffs, contact_free = 0, 0, [], 0
    walls: dict[str, list[float]] = {"python": [], "c": []}
    for seed in range(seeds):
        sim = Simulator(policy.spec, make_scenario(scenario, robot, seed, spec=policy.spec), control, robot=robot)
        python = sim.run(policy, observe=observe, engine="python")
        c = sim.run(policy, observe=observe, engine="c")
        walls["python"].append(python.wall_time)
        walls["c"].append(c.wall_time)
        same += identical(python, c)
        mp, mc = python.metrics, c.metrics
        flags += (mp.success == mc.success and (mp.contact_steps > 0) == (mc.contact_steps > 0)
                  and mp.failed == mc.failed)
        if mp.contact_steps == 0 and mc.contact_steps == 0:
            contact_free += 1
            cost_diffs.append(abs(mp.cost - mc.cost))
    worst = max(cost_diffs, default=0.0)
    py, cc = statistics.median(walls["python"]), statistics.median(walls["c"])
    return {"episodes": seeds, "identical": same, "contact_free": contact_free, "max_cost_difference": worst,
            "flags_agree": flags, "python_ms": 1e3 * py, "c_ms": 1e3 * cc, "speedup": py / cc,
            "pass": worst <= COST_TOLERANCE and flags == seeds}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=SEEDS, help=f"scenario seeds of each row [{SEEDS}]")
    ap.add_argument("--rows", nargs="+", default=list(ROWS), choices=list(ROWS), metavar="ROW",
                    help=f"rows to run [all: {', '.join(ROWS)}]")
    ap.add_argument("--out", default=str(RESULTS), help="the JSON file to write [benchmarks/results/bench_episode.json]")
    args = ap.parse_args()
    if args.seeds < 1:
        ap.error("--seeds must be >= 1")
    rows = {}
    with tempfile.TemporaryDirectory() as tmp:
        policies: dict[str, PlannerPolicy] = {}
        for name in args.rows:
            spec, scenario, observe, controller = ROWS[name]
            if spec not in policies:
                policies[spec] = PlannerPolicy(build_planner(spec, Path(tmp) / spec).dir)
            rows[name] = {"spec": spec, "scenario": scenario, "observe": observe, "controller": controller,
                          **measure(policies[spec], scenario, observe, controller, args.seeds)}
            r = rows[name]
            print(f"{name}: {r['identical']}/{r['episodes']} identical, max cost difference "
                  f"{r['max_cost_difference']:.1e}, {r['python_ms']:.1f} -> {r['c_ms']:.1f} ms", flush=True)
    print(f"\n{'row':<24} {'episodes':>8} {'identical':>9} {'contact-free':>12} {'max |dcost|':>11} {'flags agree':>11} "
          f"{'python [ms]':>11} {'c [ms]':>7} {'speedup':>7}  target")
    for name, r in rows.items():
        print(f"{name:<24} {r['episodes']:>8} {r['identical']:>9} {r['contact_free']:>12} "
              f"{r['max_cost_difference']:>11.1e} {r['flags_agree']:>11} {r['python_ms']:>11.1f} {r['c_ms']:>7.1f} "
              f"{r['speedup']:>7.2f}  {'pass' if r['pass'] else 'MISS'}")
    passed = all(r["pass"] for r in rows.values())
    print(f"costs within {COST_TOLERANCE:g} on contact-free episodes and the same success and contact flags on all: "
          f"{'pass' if passed else 'MISS'}")
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps({"benchmark": "episode", "seeds": args.seeds, "cost_tolerance": COST_TOLERANCE,
                               "machine": {"cpus": os.cpu_count(), "platform": platform.platform(),
                                           "load_average": [round(x, 2) for x in os.getloadavg()]},
                               "rows": rows, "pass": passed}, indent=2) + "\n")
    print(f"wrote {out}")


if __name__ == "__main__":
    main()

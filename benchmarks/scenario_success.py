"""Acceptance measurement of the dynamic world's scenarios: success without contact, and goal tracking lag.

The compiled Panda planner (the shipped spec: 10 sphere, 1 plane and 4 box slots) with the manual parameters
(or ``--params``) runs seeds ``first .. first + n - 1`` of ``dynamic``, ``shelf``, ``table`` and ``tracking``;
an episode counts when the goal is reached (within 5 cm at the end) with no MuJoCo contact and no planner
failure. Targets: at least 8 of 10 seeds of ``dynamic``, ``shelf`` and ``table``; tracking lag (the
mean goal distance over the last half of the episode, :func:`fabgen.sim.metrics.tracking_lag`) below 1 cm on
``tracking`` (peak goal speed 0.1 m/s), as the mean over the seeds (the worst seed is reported alongside).

Further rows, for the same seeds:

* ``dynamic, static world``: the planner is given the obstacles' positions only, with zero velocity and
  acceleration (``--observe static``; a dynamic leaf with a zero-velocity obstacle is the static leaf), i.e. the
  static-only planner re-planning on the moving positions each period;
* ``dynamic, observe position`` and ``tracking, observe position``: velocity and acceleration are
  finite-difference estimates of the positions (``fabgen sim --observe position``);
* ``circle 0.1 m/s`` and ``circle 0.3 m/s``: the tracking lag of a goal on a circle at constant speed (radius
  0.1 and 0.15 m in the plane x = const, about the centre of the seed's tracking path);
* ``line 0.1 m/s``: a goal at constant velocity, 0.1 m/s along +y from y = -0.3 m for 6 s (x, z of the seed's
  tracking centre); its lag is the mean distance over the last 3 s. (A straight line at 0.3 m/s leaves the
  workspace before the reaching transient is over.)

    python benchmarks/scenario_success.py [--seeds 10] [--first-seed 0] [--params best.yaml] [--build DIR]

Writes ``benchmarks/results/scenario_success.json`` (or ``--out``).
"""

from __future__ import annotations

import argparse
import json
import platform
import tempfile
from dataclasses import replace
from pathlib import Path

import numpy as np

from fabgen.codegen import build_planner
from fabgen.params_file import load_params_file
from fabgen.sim.episode import Simulator
from fabgen.scenarios.motions import Circular, Linear
from fabgen.sim.policy import PlannerPolicy
from fabgen.scenarios.scenario import make_scenario
from fabgen.spec import load_robot_for

TARGET_SUCCESS = 8      # of 10 seeds
TARGET_LAG = 0.01       # [m], the mean over the seeds
#: (label, scenario, observe)
ROWS = (("dynamic", "dynamic", "state"), ("shelf", "shelf", "state"), ("table", "table", "state"),
        ("tracking", "tracking", "state"), ("dynamic, static world", "dynamic", "static"),
        ("dynamic, observe position", "dynamic", "position"),
        ("tracking, observe position", "tracking", "position"))
#: constant-speed circles of the goal: (speed [m/s], radius [m])
CIRCLES = ((0.1, 0.1), (0.3, 0.15))


def circle_scenario(robot, seed: int, speed: float, radius: float):
    """A goal on a circle of ``radius`` at constant ``speed``, in the plane x = const, about a ring goal."""
    base = make_scenario("tracking", robot, seed)
    centre = np.array(base.goal) + base.goal_path.midrange   # the tracking path's centre
    start = centre + np.array([0.0, radius, 0.0])
    return replace(base, name=f"circle {speed:g} m/s", goal=tuple(float(v) for v in start),
                   goal_path=Circular(tuple(float(v) for v in centre), (1.0, 0.0, 0.0), speed / radius))


def line_scenario(robot, seed: int, speed: float = 0.1):
    """A goal at constant velocity ``speed`` along +y from y = -0.3 m, for 0.6 m."""
    base = make_scenario("tracking", robot, seed)
    centre = np.array(base.goal) + base.goal_path.midrange
    return replace(base, name=f"line {speed:g} m/s", goal=(float(centre[0]), -0.3, float(centre[2])),
                   goal_path=Linear((0.0, speed, 0.0)), duration=0.6 / speed)


def episode_row(m) -> dict:
    ok = bool(m.success and m.contact_steps == 0 and m.failure is None)
    return {"ok": ok, "success": m.success, "contact_steps": m.contact_steps, "max_penetration": m.max_penetration,
            "final_distance": m.final_distance, "min_clearance": m.min_clearance, "tracking_lag": m.tracking_lag,
            "time_to_goal": m.time_to_goal, "failure": m.failure, "cost": m.cost}


def measure(policy: PlannerPolicy, seeds: list[int], params) -> list[dict]:
    robot = load_robot_for(policy.spec)
    out = []
    cases = [(label, lambda s, n=name: make_scenario(n, robot, s), observe) for label, name, observe in ROWS]
    cases += [(f"circle {v:g} m/s", lambda s, v=v, r=r: circle_scenario(robot, s, v, r), "state")
              for v, r in CIRCLES]
    cases += [("line 0.1 m/s", lambda s: line_scenario(robot, s), "state")]
    for label, make, observe in cases:
        episodes = []
        for seed in seeds:
            sim = Simulator(policy.spec, make(seed), robot=robot)
            episodes.append({"seed": seed, **episode_row(sim.run(policy, params, observe=observe).metrics)})
        lags = [e["tracking_lag"] for e in episodes if e["tracking_lag"] is not None]
        out.append({"row": label, "observe": observe, "episodes": episodes,
                    "ok": sum(e["ok"] for e in episodes), "n": len(episodes),
                    "contacts": sum(e["contact_steps"] > 0 for e in episodes),
                    "min_clearance": float(np.min([e["min_clearance"] for e in episodes])),
                    "lag_mean": float(np.mean(lags)) if lags else None,
                    "lag_max": float(np.max(lags)) if lags else None})
        print_row(out[-1])
    return out


def print_row(r: dict) -> None:
    lag = "" if r["lag_mean"] is None else f"{1e3 * r['lag_mean']:8.2f} {1e3 * r['lag_max']:8.2f}"
    failed = [e["seed"] for e in r["episodes"] if not e["ok"]]
    print(f"{r['row']:>28} {r['ok']:>3}/{r['n']:<3} {r['contacts']:>8} {r['min_clearance']:>10.4f} {lag:>17}  "
          f"{'' if not failed else 'missed: ' + ' '.join(map(str, failed))}", flush=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seeds", type=int, default=10)
    parser.add_argument("--first-seed", type=int, default=0)
    parser.add_argument("--params", default=None, help="parameter file [the manual values]")
    parser.add_argument("--build", default=None, help="planner folder to reuse or write [a temporary one]")
    parser.add_argument("--out", default=str(Path(__file__).parent / "results" / "scenario_success.json"))
    args = parser.parse_args()
    params = load_params_file(args.params) if args.params else None
    seeds = list(range(args.first_seed, args.first_seed + args.seeds))
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(args.build) if args.build else Path(tmp) / "panda"
        policy = PlannerPolicy(build_planner("panda", out_dir=folder).dir)
        print(f"{'row':>28} {'ok':>7} {'contacts':>8} {'min clear':>10} {'lag mean/max mm':>17}")
        rows = measure(policy, seeds, params)
    by = {r["row"]: r for r in rows}
    need = round(TARGET_SUCCESS * len(seeds) / 10)
    targets = {name: {"ok": by[name]["ok"], "need": need, "pass": by[name]["ok"] >= need}
               for name in ("dynamic", "shelf", "table")}
    targets["tracking"] = {"lag_mean": by["tracking"]["lag_mean"], "lag_max": by["tracking"]["lag_max"],
                           "target": TARGET_LAG, "pass": by["tracking"]["lag_mean"] < TARGET_LAG}
    for name, t in targets.items():
        print(f"{name}: {'pass' if t['pass'] else 'FAIL'} {t}")
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps({"machine": platform.platform(), "seeds": seeds, "params": args.params, "rows": rows,
                               "targets": targets}, indent=2))
    print(f"wrote {out}")


if __name__ == "__main__":
    main()

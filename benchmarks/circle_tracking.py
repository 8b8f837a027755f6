"""Curved goal paths and velocity limits: the Panda following a goal that goes round a circle (the ``circle``
scenario: radius 0.15 m at 0.2 m/s about a centre in the ring goal box, the tool along the circle's normal) and
the ``tracking`` scenario's smooth paths (peak 0.1 m/s), with the manual parameters, on held-out seeds.

Per episode: the tracking lag (mean goal distance over the second half), the largest goal distance over the
second half, the largest share of a URDF velocity limit that the planner's command ``qdot + dt qddot`` asks
(``dt`` the control period, 0.05 s) and the control steps with a command at a limit (where the planner's bound
clamps). Targets (issue 22): on each of 10 circle seeds the lag at most 10 mm and the second half's largest
distance at most 25 mm; on every episode every command within the limits. The seeds
``--first-seed`` .. (100 by default) were not used while the reference acceleration, the posture term and the
circle scenario were designed (seeds 0-9 were). Prints a table and writes benchmarks/results/circle_tracking.json.

    python benchmarks/circle_tracking.py [--seeds 10] [--first-seed 100] [--out FILE]
"""

from __future__ import annotations

import argparse
import json
import platform
import tempfile
import time
from pathlib import Path

import numpy as np

from fabgen.codegen import build_planner
from fabgen.runtime import Planner
from fabgen.scenarios.scenario import make_scenario
from fabgen.sim.episode import _robot, _spec_key, run_episode
from fabgen.sim.policy import PlannerPolicy
from fabgen.spec import load_spec

RESULTS = Path(__file__).parent / "results" / "circle_tracking.json"
TARGET_LAG, TARGET_MAX = 0.010, 0.025
CONTROL_PERIOD = 0.05
#: a command within this share of a limit counts as one at the limit (the bound clamped it)
AT_LIMIT = 0.999


def episode(policy: PlannerPolicy, robot, name: str, seed: int) -> dict:
    sc = make_scenario(name, robot, seed, spec=policy.spec)
    res = run_episode(policy, sc)
    d = np.linalg.norm(res.ee - res.goal, axis=1)
    command = res.qdot[:-1] + CONTROL_PERIOD * res.qddot
    shares = np.max(np.abs(command) / policy.planner.velocity_limits, axis=1)
    return {"seed": seed, "lag": float(res.metrics.tracking_lag), "second_half_max": float(d[len(d) // 2:].max()),
            "command_share": float(shares.max()), "steps": len(shares),
            "steps_at_limit": int(np.sum(shares > AT_LIMIT)), "success": bool(res.metrics.success)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--first-seed", type=int, default=100)
    ap.add_argument("--out", type=Path, default=RESULTS)
    args = ap.parse_args()
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        build = build_planner(load_spec("panda"), Path(tmp) / "panda")
        policy = PlannerPolicy(Planner(build.dir))
        robot = _robot(policy.spec, _spec_key(policy.spec))
        seeds = range(args.first_seed, args.first_seed + args.seeds)
        runs = {name: [episode(policy, robot, name, s) for s in seeds] for name in ("circle", "tracking")}
    rows = {}
    for name, rs in runs.items():
        rows[name] = {"episodes": len(rs), "lag_mean": float(np.mean([r["lag"] for r in rs])),
                      "lag_max": float(np.max([r["lag"] for r in rs])),
                      "second_half_max": float(np.max([r["second_half_max"] for r in rs])),
                      "within_targets": sum(r["lag"] <= TARGET_LAG and r["second_half_max"] <= TARGET_MAX for r in rs),
                      "command_share_max": float(np.max([r["command_share"] for r in rs])),
                      "steps": sum(r["steps"] for r in rs), "steps_at_limit": sum(r["steps_at_limit"] for r in rs),
                      "runs": rs}
    circle = rows["circle"]
    targets = {
        "circle_lag": {"value": circle["within_targets"], "of": circle["episodes"],
                       "target": f"lag <= {TARGET_LAG * 1000:g} mm and second-half max <= {TARGET_MAX * 1000:g} mm "
                                 "on every seed", "pass": circle["within_targets"] == circle["episodes"]},
        "velocity_limits": {"value": max(r["command_share_max"] for r in rows.values()),
                            "target": "every command within the URDF limits (share <= 1)",
                            "pass": all(r["command_share_max"] <= 1 + 1e-9 for r in rows.values())}}
    print(f"{'scenario':10} {'seeds':>5} {'lag mean':>9} {'lag max':>8} {'2nd-half max':>12} {'in targets':>10} "
          f"{'command/limit':>13} {'steps at a limit':>16}")
    for name, r in rows.items():
        print(f"{name:10} {r['episodes']:5d} {r['lag_mean'] * 1000:7.1f}mm {r['lag_max'] * 1000:6.1f}mm "
              f"{r['second_half_max'] * 1000:10.1f}mm {r['within_targets']:6d}/{r['episodes']:<3d} "
              f"{r['command_share_max']:13.3f} {r['steps_at_limit']:7d} of {r['steps']:<6d}")
    for key, t in targets.items():
        print(f"target {key}: {t['target']}: {'PASS' if t['pass'] else 'MISS'} ({t['value']:.4g})")
    out = {"benchmark": "circle_tracking", "machine": platform.platform(), "python": platform.python_version(),
           "first_seed": args.first_seed, "seconds": time.perf_counter() - t0, "scenarios": rows, "targets": targets}
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(out, indent=1) + "\n")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()

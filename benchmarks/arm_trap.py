"""Acceptance measurement of an arm's way around (fabgen.sim.arm_route) on ``arm_trap``.

The compiled shipped Panda planner runs seeds ``0 .. 9`` (the seeds the way around was developed on) and the
held-out seeds ``10 .. 10 + held - 1`` of ``arm_trap`` (a goal behind a wall or inside a U), manual parameters,
reactive (the planner alone) and with the way around (``ArmRoutePolicy``); an episode counts when the goal is
reached (within 5 cm at the end) with no MuJoCo contact. Target: at least 9 of 10 of each ten held-out seeds with
the way around. The same seeds also run on the spec ``fabgen spheres panda --goal panda_hand`` writes (its spheres
cover the collision meshes: ``docs/spheres.md``), which tells a miss of the way around from a miss of the shipped
spec's coverage. Reported per row: the count, the episodes with a contact and which links touched, the sampling
planner's calls and paths found, and the episode wall time (the reactive rows' is the reference).

    python benchmarks/arm_trap.py [--seeds 10] [--held 20] [--no-fitted]

Writes ``benchmarks/results/arm_trap.json`` (or ``--out``).
"""

from __future__ import annotations

import argparse
import json
import platform
import tempfile
from pathlib import Path

import numpy as np

from fabgen.codegen import build_planner
from fabgen.scenarios.scenario import make_scenario
from fabgen.sim.arm_route import ArmRoutePolicy
from fabgen.sim.episode import Simulator
from fabgen.sim.policy import PlannerPolicy
from fabgen.spec import load_robot_for, load_spec
from fabgen.spheres import fit_robot, spec_yaml

HELD_OUT_FROM = 10   # the first held-out seed: seeds below it were the development seeds
TARGET = 9          # of each ten held-out seeds, with the way around


def episode(policy, spec, robot, seed: int) -> dict:
    sc = make_scenario("arm_trap", robot, seed, spec=spec)
    routed = isinstance(policy, ArmRoutePolicy)
    if routed:
        policy.reset()
        policy.seed = seed
    result = Simulator(spec, sc, robot=robot).run(policy)
    m = result.metrics
    return {"seed": seed, "shape": "U" if len(sc.boxes) == 3 else "wall",
            "ok": bool(m.success and m.contact_steps == 0), "success": m.success, "contact_steps": m.contact_steps,
            "contacts": sorted({c.link for c in m.contact_pairs}), "final_distance": m.final_distance,
            "min_clearance": m.min_clearance, "time_to_goal": m.time_to_goal,
            "plans": policy.plans if routed else None, "found": policy.found if routed else None,
            "wall_time": result.wall_time}


def row(label: str, policy, spec, robot, seeds: list[int]) -> dict:
    episodes = [episode(policy, spec, robot, s) for s in seeds]
    tens = [episodes[i:i + 10] for i in range(0, len(episodes), 10)]
    out = {"row": label, "spec": spec.name, "seeds": seeds, "episodes": episodes,
           "ok": sum(e["ok"] for e in episodes), "n": len(episodes),
           "ok_per_ten": [sum(e["ok"] for e in t) for t in tens],
           "contacts": sum(e["contact_steps"] > 0 for e in episodes),
           "wall_time_mean": float(np.mean([e["wall_time"] for e in episodes]))}
    missed = [f"{e['seed']} ({', '.join(e['contacts']) or 'no contact'})" for e in episodes if not e["ok"]]
    print(f"{label:>44} {out['ok']:>3}/{out['n']:<3} {' '.join(map(str, out['ok_per_ten'])):>9} "
          f"{out['contacts']:>8} {out['wall_time_mean']:>7.2f}  {'missed: ' + '; '.join(missed) if missed else ''}",
          flush=True)
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seeds", type=int, default=10, choices=range(1, HELD_OUT_FROM + 1), metavar="N",
                        help="development seeds, from 0 (at most 10)")
    parser.add_argument("--held", type=int, default=20, help="held-out seeds, from 10")
    parser.add_argument("--no-fitted", action="store_true", help="the shipped spec only")
    parser.add_argument("--out", default=str(Path(__file__).parent / "results" / "arm_trap.json"))
    args = parser.parse_args()
    development = list(range(args.seeds))
    held = list(range(HELD_OUT_FROM, HELD_OUT_FROM + args.held))
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        specs = [("shipped panda spec", load_spec("panda"))]
        if not args.no_fitted:
            fitted_file = Path(tmp) / "panda_fitted.yaml"
            fitted_file.write_text(spec_yaml(fit_robot("panda", goal="panda_hand"), fitted_file))
            specs.append(("fitted spec (fabgen spheres panda)", load_spec(fitted_file)))
        print(f"{'row':>44} {'ok':>7} {'per ten':>9} {'contacts':>8} {'wall [s]':>7}")
        for label, spec in specs:
            robot = load_robot_for(spec)
            policy = PlannerPolicy(build_planner(spec, out_dir=Path(tmp) / label.split()[0]).dir, spec=spec)
            routed = ArmRoutePolicy(policy)
            for seeds, which in ((development, "development"), (held, "held out")):
                rows.append(row(f"{label}, {which}, reactive", policy, spec, robot, seeds) | {"routed": False})
                rows.append(row(f"{label}, {which}, way around", routed, spec, robot, seeds) | {"routed": True})
    shipped = next(r for r in rows if r["row"] == "shipped panda spec, held out, way around")
    target = {"ok_per_ten": shipped["ok_per_ten"], "need": TARGET,
              "pass": all(k >= TARGET for k in shipped["ok_per_ten"])}
    print(f"held-out seeds with the way around, shipped spec: {'pass' if target['pass'] else 'MISS'} {target}")
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps({"machine": platform.platform(), "held_out": held, "rows": rows, "target": target},
                              indent=2))
    print(f"wrote {out}")


if __name__ == "__main__":
    main()

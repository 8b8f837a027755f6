"""The perceived-world experiment: the Panda on the ``perceived`` scenario (a goal on a table among crates, a cone,
a rock and two moving spheres), planning against the true primitives or against the field its depth camera
builds, with the manual and the shipped tuned parameters, on held-out seeds.

* ``true primitives``: the shipped Panda spec's planner given every object as a primitive (the spheres with their
  true motion, the crates as boxes, the cone and the rock as the boxes that cover them, the table top as a
  plane): ``observe="state"``;
* ``camera field``: the same spec with ``distance_field: true`` (and nothing else), planning against the field of
  what its camera sees (``observe="camera"``: the default fixed camera above and behind the base, 160 x 120
  pixels at 15 Hz, one period of latency, depth noise 2 mm at 1 m; the cloud's field on a 2 cm grid over the
  workspace box, its rate from the two latest fields: :mod:`fabgen.sim.perception`).

Parameters: the manual values and ``fabgen/tuned/panda-table.yaml`` (the shipped set tuned on the table
scenario, the nearest built-in: neither saw a perceived world). Seeds ``--first-seed`` .. (20 by default) were
not used while the scenario and the camera were designed (seeds 0-7 were).

Per case: episodes that reach the goal without contact, episodes with any contact, the smallest clearance
(median and minimum over the episodes, measured from the true geometry: the props' meshes themselves), the
mean cost. Target (issue 23): at least 8 of the first 10 seeds reach the goal without contact with the camera
field and the manual parameters. Prints a table and writes benchmarks/results/perceived.json.

    python benchmarks/perceived_success.py [--seeds 20] [--first-seed 100] [--duration 30] [--out FILE]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import platform
import tempfile
import time
from pathlib import Path

import numpy as np

from fabgen.codegen import build_planner
from fabgen.params_file import load_params_file
from fabgen.scenarios.scenario import make_scenario
from fabgen.sim.episode import _robot, _spec_key, run_episode
from fabgen.sim.perception import CloudField, FieldPolicy
from fabgen.sim.policy import PlannerPolicy
from fabgen.spec import load_spec

RESULTS = Path(__file__).parent / "results" / "perceived.json"
TUNED = Path(__file__).parents[1] / "fabgen" / "tuned" / "panda-table.yaml"
TARGET_SEEDS, TARGET_CLEAN = 10, 8


def summary(runs: list[dict]) -> dict:
    clear = np.array([r["min_clearance"] for r in runs])
    return {"episodes": len(runs), "clean": sum(r["success"] and r["contact_steps"] == 0 for r in runs),
            "with_contact": sum(r["contact_steps"] > 0 for r in runs),
            "min_clearance_median": float(np.median(clear)), "min_clearance_min": float(clear.min()),
            "cost_mean": float(np.mean([r["cost"] for r in runs]))}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seeds", type=int, default=20)
    ap.add_argument("--first-seed", type=int, default=100)
    ap.add_argument("--duration", type=float, default=30.0)
    ap.add_argument("--out", type=Path, default=RESULTS)
    args = ap.parse_args()
    work = Path(tempfile.mkdtemp(prefix="fabgen-perceived-"))
    spec = load_spec("panda")
    field_spec = dataclasses.replace(spec, name="panda_field",
                                     world_slots={"distance_field": sum(s.obstacles for s in spec.collision_spheres)})
    primitive = PlannerPolicy(build_planner(spec, out_dir=work / "panda").dir)
    field_dir = build_planner(field_spec, out_dir=work / "panda_field").dir
    params = {"manual": None, "tuned": load_params_file(TUNED)}
    robot = _robot(spec, _spec_key(spec))
    seeds = list(range(args.first_seed, args.first_seed + args.seeds))
    cases, t0 = [], time.perf_counter()
    for world in ("true primitives", "camera field"):
        for name, values in params.items():
            runs = []
            for seed in seeds:
                if world == "true primitives":
                    sc = make_scenario("perceived", robot, seed, args.duration, spec=spec)
                    m = run_episode(primitive, sc, values).metrics
                else:
                    policy = FieldPolicy(field_dir, CloudField())
                    sc = make_scenario("perceived", robot, seed, args.duration, spec=policy.spec)
                    m = run_episode(policy, sc, values, observe="camera").metrics
                runs.append({"seed": seed, "success": m.success, "contact_steps": m.contact_steps,
                             "min_clearance": m.min_clearance, "cost": m.cost, "final_distance": m.final_distance,
                             "contacts": [f"{p.link} / {p.other}" for p in m.contact_pairs[:3]]})
                print(f"{world:16} {name:6} seed {seed}: {'clean' if runs[-1]['success'] and not m.contact_steps else 'MISS '} "
                      f"clearance {m.min_clearance:+.4f} contacts {m.contact_steps:4d} cost {m.cost:.3f}", flush=True)
            cases.append({"world": world, "params": name, **summary(runs),
                          "first_10": summary(runs[:TARGET_SEEDS]), "runs": runs})
    wall = time.perf_counter() - t0
    camera_manual = next(c for c in cases if c["world"] == "camera field" and c["params"] == "manual")
    clean = camera_manual["first_10"]["clean"]
    result = {
        "machine": {"platform": platform.platform(), "cpus": os.cpu_count()}, "seeds": seeds,
        "duration_s": args.duration, "tuned_file": TUNED.name, "wall_s": wall, "cases": cases,
        "targets": {f"camera field, manual: clean of the first {TARGET_SEEDS} seeds >= {TARGET_CLEAN}":
                    {"value": clean, "bound": TARGET_CLEAN, "pass": bool(clean >= TARGET_CLEAN)}},
    }
    print(f"\n{'world':16} {'params':7} {'clean':>7} {'contact':>8} {'clear med':>10} {'clear min':>10} {'cost':>7}")
    for c in cases:
        print(f"{c['world']:16} {c['params']:7} {c['clean']:3d}/{c['episodes']:<3} {c['with_contact']:8d} "
              f"{c['min_clearance_median']:10.4f} {c['min_clearance_min']:10.4f} {c['cost_mean']:7.3f}")
    for k, t in result["targets"].items():
        print(f"{'PASS' if t['pass'] else 'MISS'}  {k}: {t['value']}")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=1) + "\n")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()

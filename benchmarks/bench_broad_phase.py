"""Benchmark of the broad phase (the spec's ``influence``): the C step against many sphere obstacles of which a
few are near the robot, beside the 10-slot step of the same run, and the error of the cut against letting every
slot act.

Two planners of the shipped Panda spec with 10 000 sphere slots, built in this run with the default flags:
``every`` (no influence: every slot in use acts, the shipped behaviour) and ``broad`` (``--influence``, 0.5 m).
States near the paper's start pose (``q ~ N(start, 0.2)``, ``qdot ~ N(0, 0.3)``, a ring goal). Worlds:

* ``10 near``: 10 spheres (radius 0.03-0.15 m) each within the influence of a collision sphere of the state (its
  surface 0.02 m to the influence away from that sphere's);
* ``20 near + far``: 20 such spheres and the rest (to 1000 or 10 000) spread over a room of 10 x 10 x 3 m outside
  the box |x|, |y| <= 1.6 m, z <= 2 m about the robot (a point cloud of a room, the near part being what the robot
  is about to touch);
* ``dense``: 1000 spheres spread over the box [-1, 1.2] x [-1, 1] x [0, 1.4] m about the arm, most of them inside
  the box the broad phase draws about the robot but beyond the influence of most spheres (no target: the case
  the broad phase helps least).

Timing: ``templates/bench_planner.c.j2`` (``clock_gettime`` around consecutive ``panda_compute`` calls, median
over rounds, the smallest of 3 such medians measured interleaved). Targets: 1000 sphere obstacles of
which 20 are near at <= 2x the 10-slot step of the same run, 10 000 at <= 4x; the baseline is the ``every``
planner's step on ``10 near`` (the shipped planner's 10-slot step).

Error: ``|qddot_broad - qddot_every| / (1 + |qddot_every|)`` (largest and median over states and joints) on
the ``dense`` world, from the two planners' C steps, at the manual parameters and at the search space's longest
tail (``k_*_col = 1``, ``beta_*_col = 1``), for the influence of the run and, from the trees' CasADi Functions
(``--influences``), for others; on random states and on near-contact ones (one sphere within 5 mm of contact).

Episodes: the shipped Panda spec (10 sphere slots, its plane and boxes) with every slot acting and with each of
``--episode-influences``, on ring, table and dynamic, ``--episode-seeds`` seeds each, at the manual parameters:
reached without contact, contacts, the smallest clearance, the cost and its paired difference to every slot.

Prints tables and writes ``benchmarks/results/bench_broad_phase.json``.

    python benchmarks/bench_broad_phase.py [--rounds 200] [--states 16] [--influence 0.5]
        [--influences 0.1 0.25 1 2] [--episode-seeds 10] [--episode-influences 0.1 0.25 0.5 1]
        [--opt FLAGS] [--out FILE]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import platform
import shlex
import sys
import tempfile
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from bench_planner import REPEATS, time_in_c, work_size  # noqa: E402

from fabgen.codegen import build_planner  # noqa: E402
from fabgen.codegen.compile import DEFAULT_OPT, find_compiler  # noqa: E402
from fabgen.fabric import build_tree  # noqa: E402
from fabgen.params import index  # noqa: E402
from fabgen.runtime import Planner  # noqa: E402
from fabgen.scenarios.scenario import ROBOT_SETUPS  # noqa: E402
from fabgen.spec import MAX_OBSTACLES, load_robot_for, load_spec  # noqa: E402

RESULTS = Path(__file__).parent / "results" / "bench_broad_phase.json"
PANDA = ROBOT_SETUPS["panda"]
#: (world, sphere slots in use) of the timed rows
WORLDS = (("10 near", 10), ("20 near + far", 1000), ("20 near + far", MAX_OBSTACLES), ("dense", 1000))
#: the room of the far spheres, and the box about the robot they stay out of [m]
ROOM = ((-5.0, -5.0, 0.0), (5.0, 5.0, 3.0))
KEEP_OUT = ((-1.6, -1.6, 0.0), (1.6, 1.6, 2.0))
DENSE = ((-1.0, -1.0, 0.0), (1.2, 1.0, 1.4))
RADIUS = (0.03, 0.15)
#: the search space's longest tail of the obstacle leaves (params.py's bounds)
LONG_TAIL = {"k_geo_col": 1.0, "k_fin_col": 1.0, "beta_geo_col": 1.0, "beta_fin_col": 1.0}


def states(planner: Planner, n: int, seed: int) -> dict[str, np.ndarray]:
    """``q``, ``qdot``, ``goal`` and the collision spheres ``(n, S, 4)`` of ``n`` states near the start pose."""
    rng = np.random.default_rng(seed)
    spec = load_spec("panda")
    q = np.array(PANDA.start) + rng.normal(0.0, 0.2, (n, planner.dof))
    goal = np.c_[rng.uniform(*PANDA.ring_goal, (n, 3)), np.tile([1.0, 0.0, 0.0], (n, 1))]
    spheres = load_robot_for(spec).sphere_states([s for s in spec.collision_spheres if s.obstacles], q)
    return {"q": q, "qdot": rng.normal(0.0, 0.3, (n, planner.dof)), "goal": goal, "spheres": spheres}


def near_spheres(rng: np.random.Generator, spheres: np.ndarray, k: int, influence: float,
                 gap: tuple[float, float] | None = None) -> np.ndarray:
    """``(k, 4)`` spheres each at a clearance in ``gap`` [0.02 m, influence) from a random collision sphere."""
    low, high = gap or (0.02, influence)
    out = np.zeros((k, 4))
    for i in range(k):
        s = spheres[rng.integers(len(spheres))]
        c, r = s[:3], s[3]
        d = rng.normal(size=3)
        ro = rng.uniform(*RADIUS)
        out[i, :3] = c + d / np.linalg.norm(d) * (r + ro + rng.uniform(low, high))
        out[i, 3] = ro
    return out


def spread(rng: np.random.Generator, k: int, box: tuple, keep_out: tuple | None = None) -> np.ndarray:
    """``(k, 4)`` spheres uniform in ``box``, outside ``keep_out``."""
    out = np.zeros((0, 4))
    while len(out) < k:
        c = rng.uniform(box[0], box[1], (2 * k, 3))
        if keep_out is not None:
            inside = np.all((c >= keep_out[0]) & (c <= keep_out[1]), axis=1)
            c = c[~inside]
        out = np.r_[out, np.c_[c, rng.uniform(*RADIUS, len(c))]]
    return out[:k]


def world(name: str, used: int, st: dict, i: int, influence: float, rng: np.random.Generator) -> np.ndarray:
    """The ``(used, 4)`` spheres of state ``i`` in world ``name``."""
    if name == "10 near":
        return near_spheres(rng, st["spheres"][i], used, influence)
    if name == "dense":
        return spread(rng, used, DENSE)
    return np.r_[near_spheres(rng, st["spheres"][i], 20, influence), spread(rng, used - 20, ROOM, KEEP_OUT)]


def packed(planner: Planner, st: dict, obstacles: list[np.ndarray], params: np.ndarray | None = None) -> np.ndarray:
    """(n, N_INPUTS) packed inputs of the states with their sphere rows (at rest, the other slots disabled)."""
    lay = planner.manifest["layout"]
    offsets = {p["name"]: (p["offset"], p["size"]) for p in lay["inputs"]}
    unused = np.array(planner.manifest["world"][0]["unused"])
    out = np.zeros((len(obstacles), sum(s for _, s in offsets.values())))
    for i, rows in enumerate(obstacles):
        slots = np.tile(unused, (planner.max_obstacles, 1))
        slots[:len(rows), :4] = rows
        slots[:len(rows), 4:] = 0.0
        values = {"q": st["q"][i], "qdot": st["qdot"][i], "goal": st["goal"][i], "obstacles": slots.ravel(),
                  "params": planner.table.manual_vector() if params is None else params,
                  "goal_velocity": np.zeros(3), "goal_acceleration": np.zeros(3)}
        for name, (off, size) in offsets.items():
            if name in values:
                out[i, off:off + size] = values[name]
    return out


def error(a: np.ndarray, b: np.ndarray) -> dict[str, float]:
    e = np.abs(a - b) / (1.0 + np.abs(b))
    return {"max": float(e.max()), "median": float(np.median(e))}


def long_tail_params(planner: Planner) -> np.ndarray:
    p = planner.table.manual_vector()
    for name, v in LONG_TAIL.items():
        p[index(name)] = v
    return p


def qddot_c(planner: Planner, st: dict, obstacles: list[np.ndarray], params: np.ndarray) -> np.ndarray:
    return np.array([planner.compute_ex(st["q"][i], st["qdot"][i], st["goal"][i], obstacles[i], params).qddot
                     for i in range(len(obstacles))])


def qddot_tree(tree, st: dict, obstacles: list[np.ndarray], params: np.ndarray) -> np.ndarray:
    n, slots = len(obstacles), tree.layout.max_obstacles
    rows = np.zeros((n, slots, 10))
    rows[:, :, 2], rows[:, :, 3] = -1000.0, 0.0
    for i, o in enumerate(obstacles):
        rows[i, :len(o), :4] = o
    args = {"q": st["q"][:n], "qdot": st["qdot"][:n], "goal": st["goal"][:n], "goal_velocity": np.zeros((n, 3)),
            "goal_acceleration": np.zeros((n, 3)), "obstacles": rows.reshape(n, -1), "params": np.tile(params, (n, 1)),
            "planes": np.zeros((n, 0)), "boxes": np.zeros((n, 0))}
    f = tree.function.map(n)
    out = f(*[np.asarray(args[p.name]).reshape(n, -1).T for p in tree.layout.inputs])
    return np.array(out[0]).T


def episodes(influences: list[float | None], seeds: list[int], work: Path, opt: tuple[str, ...]) -> list[dict]:
    """The shipped Panda (its 10 sphere slots, plane and boxes) with each influence on ring, table and dynamic at the
    manual parameters: per (influence, scenario) the episodes' success, contact, clearance and cost, and the cost's
    paired difference to every slot acting."""
    from fabgen.scenarios.scenario import make_scenario
    from fabgen.sim.episode import Simulator
    from fabgen.sim.policy import PlannerPolicy

    base = load_spec("panda")
    robot = load_robot_for(base)
    worlds = {(sc, seed): make_scenario(sc, robot, seed) for sc in ("ring", "table", "dynamic") for seed in seeds}
    out, costs = [], {}
    for influence in influences:
        label = "every" if influence is None else f"{influence:g}".replace(".", "_")
        spec = dataclasses.replace(base, name=f"panda_ep_{label}", influence=influence)
        policy = PlannerPolicy(build_planner(spec, out_dir=work / f"ep_{label}", opt=opt).dir)
        for sc in ("ring", "table", "dynamic"):
            ms = [Simulator(spec, worlds[sc, seed], robot=robot).run(policy).metrics for seed in seeds]
            costs[influence, sc] = np.array([m.cost for m in ms])
            diff = costs[influence, sc] - costs[None, sc] if None in influences else None
            out.append({"influence": influence, "scenario": sc, "episodes": len(ms),
                        "reached": sum(m.success and m.contact_steps == 0 for m in ms),
                        "contacts": sum(m.contact_steps > 0 for m in ms),
                        "min_clearance": float(min(m.min_clearance for m in ms)),
                        "cost_mean": float(np.mean(costs[influence, sc])),
                        "cost_minus_every": None if diff is None else
                        {"mean": float(diff.mean()), "max_abs": float(np.abs(diff).max())}})
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--rounds", type=int, default=200)
    ap.add_argument("--states", type=int, default=16)
    ap.add_argument("--influence", type=float, default=0.5)
    ap.add_argument("--influences", type=float, nargs="*", default=[0.1, 0.25, 1.0, 2.0])
    ap.add_argument("--episode-seeds", type=int, default=10, help="seeds per scenario of the episodes [10]")
    ap.add_argument("--episode-influences", type=float, nargs="*", default=[0.1, 0.25, 0.5, 1.0])
    ap.add_argument("--opt", default=DEFAULT_OPT)
    ap.add_argument("--out", type=Path, default=RESULTS)
    args = ap.parse_args()
    opt = tuple(shlex.split(args.opt))
    compiler = find_compiler()
    base = load_spec("panda")
    work = Path(tempfile.mkdtemp(prefix="fabgen-broad-"))
    builds, planners = {}, {}
    for label, influence in (("every", None), ("broad", args.influence)):
        spec = dataclasses.replace(base, name=f"panda_{label}", max_obstacles=MAX_OBSTACLES, influence=influence)
        builds[label] = build_planner(spec, out_dir=work / label, opt=opt, force=True)
        planners[label] = Planner(builds[label].dir)
    st = states(planners["every"], args.states, seed=0)
    rng = np.random.default_rng(1)
    worlds = {(name, used): [world(name, used, st, i, args.influence, rng) for i in range(args.states)]
              for name, used in WORLDS}

    rows = []
    for name, used in WORLDS:
        for label in ("every", "broad"):
            p = planners[label]
            data = packed(p, st, worlds[name, used])
            medians = [time_in_c(builds[label], p, data, used, args.rounds, compiler.path)["median_us"]
                       for _ in range(REPEATS)]
            rows.append({"planner": label, "world": name, "obstacles": used, "c_step_us": min(medians)})
    step = {(r["planner"], r["world"], r["obstacles"]): r["c_step_us"] for r in rows}
    baseline = step["every", "10 near", 10]
    for r in rows:
        r["ratio_to_10_slots"] = r["c_step_us"] / baseline

    # the error of the cut: C steps of both planners, then CasADi trees of other influences
    dense = worlds["dense", 1000]
    contact = [np.r_[near_spheres(rng, st["spheres"][i], 1, args.influence, gap=(0.0, 0.005)), o[1:]]
               for i, o in enumerate(dense)]
    errors = []
    for params_name in ("manual", "long tail"):
        params = planners["every"].table.manual_vector() if params_name == "manual" else long_tail_params(
            planners["every"])
        for case, obstacles in (("random", dense), ("near contact", contact)):
            ref = qddot_c(planners["every"], st, obstacles, params)
            errors.append({"influence": args.influence, "params": params_name, "states": case, "source": "C",
                           **error(qddot_c(planners["broad"], st, obstacles, params), ref)})
            ref_tree = qddot_tree(build_tree(dataclasses.replace(base, max_obstacles=1000)), st, obstacles, params)
            for influence in args.influences:
                tree = build_tree(dataclasses.replace(base, max_obstacles=1000, influence=influence))
                errors.append({"influence": influence, "params": params_name, "states": case, "source": "tree",
                               **error(qddot_tree(tree, st, obstacles, params), ref_tree)})

    runs = episodes([None, *args.episode_influences], list(range(args.episode_seeds)), work, opt)

    targets = {
        "1000 slots, 20 near <= 2x the 10-slot step": step["broad", "20 near + far", 1000] / baseline,
        "10000 slots, 20 near <= 4x the 10-slot step": step["broad", "20 near + far", MAX_OBSTACLES] / baseline,
    }
    bounds = {"1000 slots, 20 near <= 2x the 10-slot step": 2.0, "10000 slots, 20 near <= 4x the 10-slot step": 4.0}
    result = {
        "machine": {"platform": platform.platform(), "cpus": os.cpu_count(), "compiler": compiler.identity(),
                    "opt": list(opt)},
        "influence": args.influence, "states": args.states, "rounds": args.rounds,
        "work_bytes": {label: work_size(planners[label]) for label in planners},
        "rows": rows, "errors": errors, "episodes": runs,
        "targets": {k: {"value": v, "bound": bounds[k], "pass": bool(v <= bounds[k])} for k, v in targets.items()},
    }
    print(f"{'planner':8} {'world':16} {'slots':>6} {'C step [us]':>12} {'/ 10-slot':>10}")
    for r in rows:
        print(f"{r['planner']:8} {r['world']:16} {r['obstacles']:6d} {r['c_step_us']:12.2f} "
              f"{r['ratio_to_10_slots']:10.2f}")
    print(f"\n{'influence':>9} {'params':10} {'states':13} {'source':6} {'max error':>10} {'median':>10}")
    for e in errors:
        print(f"{e['influence']:9.2f} {e['params']:10} {e['states']:13} {e['source']:6} {e['max']:10.2e} "
              f"{e['median']:10.2e}")
    print(f"\n{'influence':>9} {'scenario':8} {'reached':>8} {'contacts':>8} {'min clear':>9} {'cost':>7} "
          f"{'- every':>8} {'max |d|':>8}")
    for e in runs:
        d = e["cost_minus_every"]
        print(f"{'every' if e['influence'] is None else e['influence']:>9} {e['scenario']:8} "
              f"{e['reached']:>4}/{e['episodes']:<3} {e['contacts']:8d} {e['min_clearance']:9.4f} {e['cost_mean']:7.4f} "
              f"{d['mean']:+8.4f} {d['max_abs']:8.4f}")
    print()
    for k, t in result["targets"].items():
        print(f"{'PASS' if t['pass'] else 'MISS'}  {k}: {t['value']:.2f}x")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=1) + "\n")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()

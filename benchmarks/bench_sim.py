"""Benchmark of the MuJoCo harness: wall time of one 600-step (30 s) Panda episode, split into planner and physics.

The compiled Panda planner (the shipped spec: 10 sphere, 1 plane and 4 box slots, manual parameters) runs the
reaching-in-ring and -on-table scenarios and the dynamic world's ``dynamic`` (two spheres crossing the path, mocap
bodies moved every physics step, the planner given their velocity and acceleration) (seed 0) through
:class:`fabgen.sim.episode.Simulator`; the scene is compiled once and each repetition resets it. ``planner`` is
the sum of the timed policy calls, ``physics`` the time of the same episode's ``mj_step`` calls replayed alone
(same controls and mocap positions, so the same contacts), ``loop`` the rest (state copies, commands, mocap
updates, contact checks). ``ratio`` is each episode's time over the ring episode's of the same run. Each scenario
runs twice: with fabgen's explicit contact pairs for sphere obstacles and planes (the default,
:attr:`fabgen.sim.control.ControlConfig.contact_pairs`) and with every contact through MuJoCo's broadphase
(``contacts`` column), which find the same contacts. Target: at most 0.15 s per ring episode.

    python benchmarks/bench_sim.py [--repeats 20] [--scenarios ring table dynamic] [--out FILE]
"""

from __future__ import annotations

import argparse
import json
import platform
import tempfile
import time
from pathlib import Path

import mujoco
import numpy as np

from fabgen.codegen import build_planner
from fabgen.sim.control import ControlConfig, velocity_command
from fabgen.sim.episode import Simulator
from fabgen.sim.policy import PlannerPolicy
from fabgen.scenarios.scenario import make_scenario
from fabgen.spec import load_robot_for

REPEATS = 20
TARGET_S = 0.15
SCENARIOS = ("ring", "table", "dynamic")


def physics_time(sim: Simulator, result) -> float:
    """Wall time of the episode's physics steps alone: the recorded commands replayed from the start state."""
    m, d = sim.model, sim.data
    nsub, dt, mocap = sim.control.substeps, sim.control.dt, sim.mocap_trajectory
    sim.reset()
    ctrl = d.ctrl
    t0 = time.perf_counter()
    for k in range(len(result.qddot)):
        velocity_command(result.qdot[k], result.qddot[k], dt, ctrl)
        if mocap is None:
            mujoco.mj_step(m, d, nstep=nsub)
            continue
        for j in range(nsub):   # the moving obstacles, as the episode moves them
            d.mocap_pos[:] = mocap[k * nsub + j]
            mujoco.mj_step(m, d)
    return time.perf_counter() - t0


def measure(policy: PlannerPolicy, scenario: str, pairs: bool = True, repeats: int = REPEATS) -> dict:
    robot = load_robot_for(policy.spec)
    sim = Simulator(policy.spec, make_scenario(scenario, robot, 0), ControlConfig(contact_pairs=pairs), robot=robot)
    sim.run(policy)  # warm-up
    walls, planners, physics = [], [], []
    for _ in range(repeats):
        r = sim.run(policy)
        walls.append(r.wall_time)
        planners.append(float(r.planner_time.sum()))
        physics.append(physics_time(sim, r))
    i = int(np.argsort(walls)[len(walls) // 2])  # the median episode, its parts
    return {"scenario": scenario, "contacts": "pairs" if pairs else "broadphase", "steps": r.metrics.steps,
            "timestep_s": sim.control.timestep,
            "substeps": sim.control.substeps, "episode_s": walls[i], "episode_min_s": min(walls),
            "planner_s": planners[i], "physics_s": float(np.median(physics)),
            "loop_s": walls[i] - planners[i] - float(np.median(physics)),
            "planner_step_us": 1e6 * planners[i] / r.metrics.steps,
            "mj_step_us": 1e6 * float(np.median(physics)) / (r.metrics.steps * sim.control.substeps),
            "success": r.metrics.success, "contact_steps": r.metrics.contact_steps}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=REPEATS, help=f"timed episodes of each row [{REPEATS}]")
    ap.add_argument("--scenarios", nargs="+", default=list(SCENARIOS), choices=SCENARIOS,
                    help="scenarios, ring among them [ring table dynamic]")
    ap.add_argument("--out", default=str(Path(__file__).parent / "results" / "bench_sim.json"),
                    help="the JSON file to write [benchmarks/results/bench_sim.json]")
    args = ap.parse_args()
    if "ring" not in args.scenarios or args.repeats < 1:
        ap.error("--scenarios must include ring (the rows' reference) and --repeats must be >= 1")
    scenarios = ["ring"] + [s for s in args.scenarios if s != "ring"]
    with tempfile.TemporaryDirectory() as tmp:
        policy = PlannerPolicy(build_planner("panda", Path(tmp) / "panda").dir)
        rows = [measure(policy, s, pairs, args.repeats) for s in scenarios for pairs in (True, False)]
    ring = rows[0]
    for r in rows:
        r["ratio_to_ring"] = r["episode_s"] / ring["episode_s"]
    print(f"{'scenario':>8} {'contacts':>10} {'steps':>5} {'episode [s]':>11} {'min [s]':>8} {'planner [s]':>11} "
          f"{'physics [s]':>11} {'loop [s]':>8} {'planner/step [us]':>17} {'mj_step [us]':>12} {'ratio':>6}")
    for r in rows:
        print(f"{r['scenario']:>8} {r['contacts']:>10} {r['steps']:>5} {r['episode_s']:>11.4f} {r['episode_min_s']:>8.4f} "
              f"{r['planner_s']:>11.4f} {r['physics_s']:>11.4f} {r['loop_s']:>8.4f} {r['planner_step_us']:>17.1f} "
              f"{r['mj_step_us']:>12.2f} {r['ratio_to_ring']:>6.2f}")
    targets = {"ring_episode_s": ring["episode_s"], "target_s": TARGET_S, "pass": ring["episode_s"] <= TARGET_S}
    print(f"ring episode {ring['episode_s']:.4f} s (median of {args.repeats}; target <= {TARGET_S} s: "
          f"{'pass' if targets['pass'] else 'MISS'}); physics step {ring['timestep_s'] * 1e3:g} ms, {ring['substeps']} "
          "per control step")
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps({"machine": platform.platform(), "repeats": args.repeats, "rows": rows,
                               "targets": targets}, indent=2))
    print(f"wrote {out}")


if __name__ == "__main__":
    main()

"""Benchmark of the MuJoCo scene's collision geometry and of the contact report.

Scene build (:func:`fabgen.sim.scene.build_scene`, the ring scenario's world) for the Panda (binary STL collision
meshes, MuJoCo's own loader) and kinova (COLLADA meshes, converted from coal's meshes into MuJoCo user meshes),
with the URDF's geometry and with the spec's spheres: ``first`` is the first build in the process (Pinocchio and
coal read the meshes), ``again`` the median of the next builds (the meshes come from coal's cached loader and the
converted arrays from the scene's own cache; MuJoCo still compiles each mesh and its convex hull).

The contact report (``metrics.contact_pairs``): Panda episodes (compiled planner, manual parameters, 30 s) of ring
seed 0 (no contact) and of the same world with a table the planner does not see at z = 0.3 m through the arm
(contact in every one of the 6000 physics steps, the worst case of the per-step cost), median wall time.

    python benchmarks/bench_scene.py [--repeats 10] [--out FILE]
"""

from __future__ import annotations

import argparse
import json
import platform
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from fabgen.codegen import build_planner
from fabgen.sim.control import ControlConfig
from fabgen.sim.episode import Simulator
from fabgen.sim.policy import PlannerPolicy
from fabgen.scenarios.scenario import make_scenario
from fabgen.scenarios import Table
from fabgen.sim.scene import build_scene
from fabgen.spec import load_robot_for, load_spec

REPEATS = 10
KINOVA_SPEC = """name: kinova
robot: kinova
collision_spheres:
  - {link: j2s6s200_link_4, radius: 0.06}
  - {link: j2s6s200_end_effector, radius: 0.06}
goal: {link: j2s6s200_end_effector}
"""


def build_times(spec_path: str | Path, repeats: int = REPEATS) -> list[dict]:
    """First and repeated scene builds of a spec, with the URDF's geometry and with its spheres."""
    spec = load_spec(spec_path)
    robot = load_robot_for(spec)
    world = make_scenario("ring", load_robot_for(load_spec("panda")), 0)   # the Panda's ring: the same world
    rows = []
    for collision in ("urdf", "spheres"):
        control = ControlConfig(collision=collision)
        times = []
        for _ in range(repeats + 1):
            t0 = time.perf_counter()
            scene = build_scene(robot, spec, obstacles=world.obstacle_array(), control=control)
            times.append(time.perf_counter() - t0)
        m = scene.model
        rows.append({"robot": spec.name, "collision": collision, "first_s": times[0],
                     "again_s": float(np.median(times[1:])), "meshes": int(m.nmesh),
                     "mesh_vertices": int(m.mesh_vertnum.sum()) if m.nmesh else 0,
                     "robot_geoms": int(scene.robot_geoms.sum())})
    return rows


def episode_times(policy: PlannerPolicy, repeats: int = REPEATS) -> list[dict]:
    """Median wall time of a Panda episode without contact and of one in contact at every physics step."""
    robot = load_robot_for(policy.spec)
    ring = make_scenario("ring", robot, 0)
    through = replace(ring, name="table through the arm",
                      table=Table(top=0.3, center=(0.4, 0.0), size=(1.6, 1.6, 0.05), plane=False))
    rows = []
    for scenario in (ring, through):
        sim = Simulator(policy.spec, scenario, ControlConfig(), robot=robot)
        r = sim.run(policy)   # warm-up
        walls = [sim.run(policy).wall_time for _ in range(repeats)]
        m = r.metrics
        rows.append({"scenario": scenario.name, "episode_s": float(np.median(walls)), "episode_min_s": min(walls),
                     "physics_steps": m.steps * sim.control.substeps, "contact_steps": m.contact_steps,
                     "pairs": [[p.link, p.other, p.steps] for p in m.contact_pairs]})
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=REPEATS, help=f"timed scene builds and episodes of each row [{REPEATS}]")
    ap.add_argument("--out", default=str(Path(__file__).parent / "results" / "bench_scene.json"),
                    help="the JSON file to write [benchmarks/results/bench_scene.json]")
    args = ap.parse_args()
    if args.repeats < 1:
        ap.error("--repeats must be >= 1")
    with tempfile.TemporaryDirectory() as tmp:
        kinova = Path(tmp) / "kinova.yaml"
        kinova.write_text(KINOVA_SPEC)
        builds = build_times("panda", args.repeats) + build_times(kinova, args.repeats)
        episodes = episode_times(PlannerPolicy(build_planner("panda", Path(tmp) / "panda").dir), args.repeats)
    print(f"{'robot':>8} {'collision':>9} {'first [s]':>9} {'again [s]':>9} {'meshes':>6} {'vertices':>8} "
          f"{'robot geoms':>11}")
    for r in builds:
        print(f"{r['robot']:>8} {r['collision']:>9} {r['first_s']:>9.4f} {r['again_s']:>9.4f} {r['meshes']:>6} "
              f"{r['mesh_vertices']:>8} {r['robot_geoms']:>11}")
    print(f"\n{'scenario':>22} {'episode [s]':>11} {'min [s]':>8} {'contact steps':>13} of {'physics steps':<13} "
          "pairs (most steps first)")
    for r in episodes:
        pairs = ", ".join(f"{a}/{b} {n}" for a, b, n in r["pairs"][:3]) or "-"
        print(f"{r['scenario']:>22} {r['episode_s']:>11.4f} {r['episode_min_s']:>8.4f} {r['contact_steps']:>13} of "
              f"{r['physics_steps']:<13} {pairs}")
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps({"machine": platform.platform(), "repeats": args.repeats, "builds": builds,
                               "episodes": episodes}, indent=2))
    print(f"wrote {out}")


if __name__ == "__main__":
    main()

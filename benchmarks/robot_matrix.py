"""The any-arm matrix measured: per robot of ``tests/test_robot_matrix.py``'s :data:`MATRIX`, the spec that
``fabgen spheres`` writes, its build, its step in C and its success on ``ring`` and ``table``.

Per robot:

* fit: ``fabgen spheres ROBOT`` at its default tolerance (0.04 m) or the matrix test's ``TOLERANCES``: spheres written (obstacle spheres), the most
  on one link, self-collision pairs, the largest excess and uncovered distance over the links, the fit time; the
  goal link, tool axis, actuated and locked joints;
* build: a fresh ``build_planner`` at the default ``-O2`` and at ``-O1`` (the tests' build): SX instructions,
  generated C size, symbolic, codegen and compile time;
* C step: ``<name>_compute`` timed inside a C program (``benchmarks/bench_planner.py``'s ``time_in_c``: median over
  rounds of 64 consecutive calls, the smallest of 3 medians) on 64 states of the robot's ring scenarios (seeds
  0-63: the start pose + N(0, 0.2) rad inside the limits, qdot ~ N(0, 0.3), the seed's goal and its 10 spheres),
  -O2 build; the same for the hand-made Panda spec (``fabgen/specs/panda.yaml``) in the same run: the ratio to it;
* episodes: with the manual parameters, seeds 0-9 of ``ring`` and ``table`` made with the spec (its setup and
  spheres: ``make_scenario(..., spec=)``), the scenarios' own length (30 s) on the -O2 build; an episode counts
  when the goal is reached (within 5 cm at the end) with no MuJoCo contact and no planner failure. It counts for
  the matrix test's :data:`DURATION` too when its time to the goal is at most that (the shorter episode is the
  same motion up to its end; a contact later than that would be missed: none of the counted episodes has one). Each failed seed gets a reason: the planner's failure, the contacts
  (robot link - what it touched, physics steps) or the goal distance at the end and the closest it came, and
  whether the start pose was already in contact or inside the planner's spheres' margin. Each seed's time to the
  goal is recorded (how long episodes need to be).

    python benchmarks/robot_matrix.py [--robots panda ur5 ...] [--rounds 200] [--duration S] [--states 64]
        [--seeds 10] [--build-only [tiago ...]] [--out FILE]

(``--states`` and ``--seeds`` shrink the timed states and the episodes' seeds for a smoke test: every state and
scenario is made feasible for the spec, a goal-pose search each.)

Then the build-only rows (:data:`BUILD_ONLY`, Tiago's arm): fit and both builds, against the targets of at most
2 MiB of C and 60 s at -O1.

Prints a table and writes ``benchmarks/results/robot_matrix.json`` (or ``--out``) with the machine. Build one planner
at a time: the machine's cores are shared.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import tempfile
import time
from pathlib import Path

import casadi as ca
import numpy as np
import pinocchio as pin

from fabgen.codegen import build_planner
from fabgen.codegen.compile import DEFAULT_OPT, find_compiler
from fabgen.layout import planner_layout
from fabgen.runtime import Planner
from fabgen.sim.episode import Simulator
from fabgen.sim.policy import PlannerPolicy
from fabgen.scenarios.scenario import ScenarioError, make_scenario
from fabgen.spec import load_robot_for, load_spec
from fabgen.spheres import fit_robot, spec_yaml

sys.path.insert(0, str(Path(__file__).parent))
sys.path.insert(0, str(Path(__file__).parent.parent / "tests"))
from bench_planner import N_STATES, REPEATS, time_in_c  # noqa: E402
from test_robot_matrix import DURATION, MATRIX, NEED, SCENARIOS, SEEDS, TOLERANCES, robot_source  # noqa: E402

RESULTS = Path(__file__).parent / "results" / "robot_matrix.json"
#: robots whose spec is fitted and built but not run (their scenarios' setup cannot be derived): their planner's
#: C size and -O1 build time, with the targets
BUILD_ONLY = ("tiago",)
BUILD_ONLY_C_BYTES = 2 * 2**20
BUILD_ONLY_SECONDS = 60.0
#: obstacle spheres in use in the timed states (a ring's)
TIMED_OBSTACLES = 10


def fit_row(name: str, folder: Path) -> tuple[dict, Path]:
    """``fabgen spheres NAME`` (the matrix test's tolerance) into ``folder/NAME.yaml``: the fit's figures and the
    spec file."""
    fit = fit_robot(robot_source(name, folder), tolerance=TOLERANCES.get(name))
    out = folder / f"{name}.yaml"
    out.write_text(spec_yaml(fit, out))
    spec = load_spec(out)
    kept = fit.kept_links
    return {"spheres": fit.sphere_count, "obstacle_spheres": len(spec.obstacle_spheres()),
            "max_per_link": max(len(fit.spheres(link)) for link in kept), "pairs": len(fit.pairs),
            "tolerance": fit.tolerance, "excess": max(fit.fits[link].excess for link in kept),
            "uncovered": max(fit.fits[link].uncovered for link in kept), "fit_s": fit.seconds,
            "goal": fit.goal, "tool_axis": list(fit.tool_axis), "joints": fit.joints, "locked": fit.locked,
            "warnings": fit.warnings}, out


def build_row(spec, out: Path, opt: str) -> tuple[dict, object]:
    build = build_planner(spec, out_dir=out, opt=opt, force=True)
    t = build.timings
    return {"opt": opt, "sx_instructions": build.n_instructions, "c_bytes": build.c_bytes, "symbolic_s": t["symbolic"],
            "codegen_s": t["codegen"], "compile_s": t["compile"], "build_s": t["total"]}, build


def timed_states(planner: Planner, spec, seed0: int = 0, n_states: int = N_STATES) -> tuple[np.ndarray, str]:
    """(n_states, inputs) packed inputs on the robot's ring scenarios (module docstring), and where they come
    from: the spec's ring scenarios, or, where the spec's setup cannot be made, the robot's without the spec (the
    Panda's goal boxes from the mid-range pose)."""
    robot = load_robot_for(spec)
    source = "ring scenarios of the spec"
    try:
        make_scenario("ring", robot, seed0, spec=spec)
    except ScenarioError as e:
        spec, source = None, f"ring scenarios without the spec ({e})"
    rng = np.random.default_rng(seed0)
    offsets = {p["name"]: (p["offset"], p["size"]) for p in planner.manifest["layout"]["inputs"]}
    layout = planner_layout(planner.dof, planner.max_obstacles, planner.goal_size, planner.max_planes,
                            planner.max_boxes, table=planner.table, base=planner.base)
    out = np.zeros((n_states, sum(s for _, s in offsets.values())))
    low, high = robot.sampling_box()
    for i in range(n_states):
        sc = make_scenario("ring", robot, seed0 + i, spec=spec)
        q = np.clip(np.array(sc.start) + rng.normal(0, 0.2, robot.dof), low, high)
        row = {"q": q, "qdot": rng.normal(0, 0.3, planner.n_velocity), "goal": sc.goal_vector(planner.goal_size),
               "params": planner.table.manual_vector(), **sc.world(0.0).packed(layout)}
        for key, (off, size) in offsets.items():
            out[i, off:off + size] = row[key]
    return out, source


def step_row(build, spec, rounds: int, cc: str, n_states: int = N_STATES) -> dict:
    planner = Planner(build.dir)
    packed, source = timed_states(planner, spec, n_states=n_states)
    runs = [time_in_c(build, planner, packed, TIMED_OBSTACLES, rounds, cc) for _ in range(REPEATS)]
    best = min(runs, key=lambda r: r["median_us"])
    return {"c_step_us": best["median_us"], "c_step_min_us": best["min_us"], "c_failures": best["failures"],
            "states": source}


def _pairs_text(pairs) -> str:
    """The three pairs in contact longest (``metrics.contact_pairs``: most steps first)."""
    return ", ".join(f"{p.link} - {p.other} ({p.steps} steps)" for p in pairs[:3]) + (
        f" and {len(pairs) - 3} more pairs" if len(pairs) > 3 else "")


#: a joint this close to a limit, as a fraction of its range, is at the limit
AT_LIMIT = 0.02


def self_gap(spec, robot, q: np.ndarray) -> tuple[tuple[str, str] | None, float]:
    """The spec's self-collision pair whose spheres are closest at ``q`` and their gap (Pinocchio's FK)."""
    if not spec.self_collision_pairs:
        return None, float("inf")
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, robot.pinocchio_q(q))
    world: dict[str, list[tuple[np.ndarray, float]]] = {}
    for s in spec.collision_spheres:
        M = data.oMf[robot.frame_id(s.link)]
        world.setdefault(s.link, []).append((M.translation + M.rotation @ np.array(s.offset), s.radius))
    gaps = {(a, b): min(np.linalg.norm(ca_ - cb) - ra - rb for ca_, ra in world[a] for cb, rb in world[b])
            for a, b in spec.self_collision_pairs}
    closest = min(gaps, key=gaps.get)
    return closest, float(gaps[closest])


def stall(result, sim: Simulator) -> str:
    """What holds an arm that stopped short, at its last state: its spheres' closest gap to an obstacle sphere
    and to each plane (the table's top), the joints at a limit, the tool axis' error."""
    spheres, radii = result.spheres[-1], sim.scene.sphere_radii
    links = [s.link for s in sim.spec.obstacle_spheres()]
    out = []
    obstacles = result.obstacles[-1]
    if len(obstacles):
        gap = (np.linalg.norm(spheres[:, None] - obstacles[None, :, :3], axis=2) - radii[:, None]
               - obstacles[None, :, 3])
        k, j = np.unravel_index(np.argmin(gap), gap.shape)
        out.append(f"{links[k]} {gap[k, j]:+.3f} m from obstacle {j}")
    planes = sim.scenario.plane_rows()
    table = sim.scenario.table is not None and sim.scenario.table.plane
    for i, (nx, ny, nz, d) in enumerate(planes):
        gap = spheres @ np.array([nx, ny, nz]) - d - radii
        k = int(np.argmin(gap))
        out.append(f"{links[k]} {gap[k]:+.3f} m from {'the table' if table and i == 0 else f'plane {i}'}")
    robot = sim.robot
    pair, gap = self_gap(sim.spec, robot, result.q[-1])
    if pair is not None:
        out.append(f"{pair[0]} {gap:+.3f} m from {pair[1]} (the closest self-collision pair)")
    span = robot.q_max - robot.q_min
    q = result.q[-1]
    held = [name for name, v, lo, hi, w, lim in zip(robot.joint_names, q, robot.q_min, robot.q_max, span,
                                                    robot.limited) if lim and min(v - lo, hi - v) < AT_LIMIT * w]
    out.append(f"at a limit: {', '.join(held)}" if held else "no joint at a limit")
    if result.metrics.final_axis_error is not None:
        out.append(f"tool axis {np.degrees(result.metrics.final_axis_error):.0f} deg off")
    return ", ".join(out)


def why_failed(result, sim: Simulator) -> str:
    """A failed episode's reason (module docstring)."""
    m = result.metrics
    parts = []
    if m.failure is not None:
        parts.append(f"planner failure: {m.failure}")
    if m.contact_steps:
        pairs = m.contact_pairs
        first = float(result.t[int(np.argmax(result.penetration > 0))]) if result.penetration.any() else None
        parts.append(f"contact in {m.contact_steps} physics steps" + (f" from t = {first:.2f} s" if first is not None
                                                                      else "")
                     + (f": {_pairs_text(pairs)}" if pairs else "") + f", {1e3 * m.max_penetration:.1f} mm deep")
    if not m.success and m.failure is None:
        parts.append(f"goal {m.final_distance:.3f} m away at the end (closest {float(result.distance.min()):.3f} m, "
                     f"{float(result.distance[0]):.3f} m at the start); at the end: {stall(result, sim)}")
    if result.penetration.size and result.penetration[:1].any():
        parts.append("the start pose is in contact")
    if float(result.clearance[0]) < 0:
        parts.append(f"the start pose's spheres overlap an obstacle by {-1e3 * float(result.clearance[0]):.0f} mm")
    return "; ".join(parts)


def episodes_row(spec, policy: PlannerPolicy, scenario: str, duration: float | None, seeds=SEEDS) -> dict:
    robot = load_robot_for(spec)
    episodes = []
    for seed in seeds:
        try:
            sc = make_scenario(scenario, robot, seed, duration, spec=spec)
            sim = Simulator(spec, sc, robot=robot)
        except Exception as e:   # a scene or scenario the robot cannot have: the reason is the row's
            episodes.append({"seed": seed, "ok": False, "why": f"{type(e).__name__}: {e}"})
            continue
        result = sim.run(policy)
        m = result.metrics
        ok = bool(m.success and m.contact_steps == 0 and m.failure is None)
        episodes.append({"seed": seed, "ok": ok, "success": m.success, "final_distance": m.final_distance,
                         "time_to_goal": m.time_to_goal, "contact_steps": m.contact_steps,
                         "max_penetration": m.max_penetration, "min_clearance": m.min_clearance,
                         "failure": m.failure, "wall_s": result.wall_time, "draws": getattr(sc, "draws", None),
                         "why": "" if ok else why_failed(result, sim)})
    reached = [e["time_to_goal"] for e in episodes if e["ok"]]
    return {"ok": sum(e["ok"] for e in episodes), "n": len(episodes), "episodes": episodes,
            f"ok_within_{DURATION:g}_s": sum(t is not None and t <= DURATION for t in reached),
            "time_to_goal_max": max(reached) if reached else None}


def measure(name: str, folder: Path, rounds: int, cc: str, duration: float | None, n_states: int = N_STATES,
            seeds=SEEDS) -> dict:
    row: dict = {"robot": name}
    fit, spec_file = fit_row(name, folder)
    row["fit"] = fit
    spec = load_spec(spec_file)
    row["build_O2"], build = build_row(spec, folder / "O2", DEFAULT_OPT)
    row["build_O1"], _ = build_row(spec, folder / "O1", "-O1")
    row["step"] = step_row(build, spec, rounds, cc, n_states)
    policy = PlannerPolicy(build.dir)
    for scenario in SCENARIOS:
        row[scenario] = episodes_row(spec, policy, scenario, duration, seeds)
    return row


def _opt(v: float | None) -> str:
    return "-" if v is None else f"{v:.1f}"


def print_row(r: dict, panda_us: float) -> None:
    f, o2, o1, s = r["fit"], r["build_O2"], r["build_O1"], r["step"]
    print(f"{r['robot']:<15} {f['spheres']:>4} ({f['obstacle_spheres']:>2}) {f['pairs']:>5} {f['tolerance']:>5.2f} "
          f"{f['fit_s']:>5.1f} {o2['sx_instructions']:>8} {o2['build_s']:>7.1f} {o1['build_s']:>7.1f} "
          f"{s['c_step_us']:>7.2f} {s['c_step_us'] / panda_us:>5.2f} "
          + " ".join(f"{r[sc]['ok']:>4}/10 {r[sc][f'ok_within_{DURATION:g}_s']:>3} {_opt(r[sc]['time_to_goal_max']):>5}"
                     for sc in SCENARIOS), flush=True)
    for scenario in SCENARIOS:
        reasons: dict[str, list[int]] = {}   # seeds that failed for the same reason, printed once
        for e in r[scenario]["episodes"]:
            if not e["ok"]:
                reasons.setdefault(e["why"], []).append(e["seed"])
        for why, seeds in reasons.items():
            print(f"    {scenario} seed{'s' if len(seeds) > 1 else ''} {' '.join(map(str, seeds))}: {why}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--robots", nargs="+", default=list(MATRIX), help="robots to measure [the matrix]")
    ap.add_argument("--rounds", type=int, default=200, help="timing rounds of 64 calls in C [200]")
    ap.add_argument("--duration", type=float, default=None, help="episode length [s] [the scenarios' own, 30]")
    ap.add_argument("--states", type=int, default=N_STATES, help=f"timed states of the C step [{N_STATES}]")
    ap.add_argument("--seeds", type=int, default=len(SEEDS), help=f"seeds 0..N-1 of each scenario [{len(SEEDS)}]")
    ap.add_argument("--build-only", nargs="*", default=list(BUILD_ONLY),
                    help=f"robots fitted and built, not run [{' '.join(BUILD_ONLY)}]")
    ap.add_argument("--out", default=str(RESULTS), help="the JSON file to write")
    args = ap.parse_args()
    if not 1 <= args.states <= N_STATES or args.seeds < 1:
        ap.error(f"--states must be in 1..{N_STATES} and --seeds >= 1")
    seeds = range(args.seeds)
    compiler = find_compiler()
    start = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="fabgen-matrix-") as tmp:
        folder = Path(tmp)
        panda_spec = load_spec("panda")
        panda_build_row, panda_build = build_row(panda_spec, folder / "panda_handmade", DEFAULT_OPT)
        panda = {"robot": "panda (fabgen/specs/panda.yaml)", "spheres": len(panda_spec.collision_spheres),
                 "pairs": len(panda_spec.self_collision_pairs), "build_O2": panda_build_row,
                 "step": step_row(panda_build, panda_spec, args.rounds, compiler.path, args.states)}
        panda_us = panda["step"]["c_step_us"]
        print(f"{'robot':<15} {'spheres (obst)':>9} {'pairs':>5} {'tol':>5} {'fit s':>5} {'SX instr':>8} "
              f"{'-O2 s':>7} {'-O1 s':>7} {'C us':>7} {'ratio':>5} "
              + " ".join(f"{sc:>7} {f'<={DURATION:g}s':>3} {'ttg':>5}" for sc in SCENARIOS))
        print(f"{'panda handmade':<15} {panda['spheres']:>4} {'':>4} {panda['pairs']:>5} {'':>5} {'':>5} "
              f"{panda_build_row['sx_instructions']:>8} {panda_build_row['build_s']:>7.1f} {'':>7} {panda_us:>7.2f} "
              f"{1.0:>5.2f}", flush=True)
        rows = []
        for name in args.robots:
            (folder / name).mkdir()
            rows.append(measure(name, folder / name, args.rounds, compiler.path, args.duration, args.states, seeds))
            print_row(rows[-1], panda_us)
        built = []
        for name in args.build_only:
            (folder / name).mkdir()
            fit, spec_file = fit_row(name, folder / name)
            spec = load_spec(spec_file)
            row = {"robot": name, "fit": fit, "build_O2": build_row(spec, folder / name / "O2", DEFAULT_OPT)[0],
                   "build_O1": build_row(spec, folder / name / "O1", "-O1")[0]}
            row["targets"] = {"c_bytes_at_most_2_MiB": row["build_O1"]["c_bytes"] <= BUILD_ONLY_C_BYTES,
                              "O1_build_at_most_60_s": row["build_O1"]["build_s"] <= BUILD_ONLY_SECONDS,
                              "O1_build_ratio_to_panda_handmade": row["build_O1"]["build_s"]
                              / panda_build_row["build_s"]}
            built.append(row)
            t = row["targets"]
            print(f"{name} (build only): {fit['spheres']} spheres ({fit['obstacle_spheres']} obstacle), "
                  f"{fit['pairs']} pairs; C {row['build_O1']['c_bytes'] / 2**20:.2f} MiB "
                  f"({'pass' if t['c_bytes_at_most_2_MiB'] else 'MISS'} <= 2 MiB); -O1 build "
                  f"{row['build_O1']['build_s']:.1f} s ({'pass' if t['O1_build_at_most_60_s'] else 'MISS'} <= 60 s, "
                  f"{t['O1_build_ratio_to_panda_handmade']:.1f}x the hand-made Panda's -O2 build); -O2 build "
                  f"{row['build_O2']['build_s']:.1f} s", flush=True)
    for r in rows:
        r["step"]["ratio_to_panda_handmade"] = r["step"]["c_step_us"] / panda_us
    passed = {r["robot"]: {s: r[s]["ok"] >= NEED for s in SCENARIOS} for r in rows}
    print(f"target: at least {NEED} of {len(seeds)} seeds of each scenario; passed: "
          + ", ".join(f"{k} ({', '.join(s for s, ok in v.items() if ok) or 'none'})" for k, v in passed.items()))
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps({
        "machine": {"platform": platform.platform(), "cpus": os.cpu_count(), "compiler": compiler.identity(),
                    "casadi": ca.__version__, "python": platform.python_version()},
        "duration_s": args.duration, "seeds": list(seeds), "need": NEED, "panda_handmade": panda, "rows": rows,
        "passed": passed, "build_only": built, "wall_s": time.perf_counter() - start}, indent=2, default=float)
        + "\n")
    print(f"wrote {out}")


if __name__ == "__main__":
    main()

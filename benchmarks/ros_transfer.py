"""Sim-to-real through the ROS 2 bridge: the Panda on the ring tuned in fabgen's own simulation against tuned
through ROS on the simulated robot, both with the same joint controller (``--controller``: the hardware proxy by
default, or the ideal servo), compared on held-out episodes.

Two studies of the same budget (``--trials``, ``--duration`` seconds per episode, the ring of ``--seed``, the
paper's protocol: no validation, the trial of lowest tuning cost):

* ``sim``: ``fabgen tune --controller C``, the episodes in process (the planner called directly);
* ``ros``: ``fabgen tune --backend ros`` through a bridge (``fabgen ros``, its own process) to a served simulated
  robot (``fabgen ros-sim --serve --controller C --timing realtime``, a third process): every period lasts
  its control period of wall time and takes the latest command the bridge sent, so the bridge's real latency
  (DDS both ways, its executor, its Python) is part of each episode, and so is the return to the start pose by
  the planner between trials (the joints drift in the planner's null space: each trial's ``start_error``; a
  return that does not settle in time is a reset of the simulated robot, counted in ``ros_resets``).

Then ``fabgen evaluate --controller C`` runs the manual set and both tuned sets on ``--seeds`` held-out
ring episodes (the test seeds of ``fabgen evaluate``, never a tuning seed), in process, and the script reports
each set's cost (mean and standard deviation over the episodes), success and contact rates, the paired
difference ``ros - sim`` (mean, its standard error, the episodes where ros is lower) and each study's wall time.
Writes ``benchmarks/results/ros_transfer.json`` (or ``--out``) with the machine and the settings.

    python benchmarks/ros_transfer.py [--trials 60] [--duration 15] [--seeds 20] [--seed 0] [--controller hardware]
                                      [--return-timeout 10] [--out FILE]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))
from _ros import ros_env, start_fabgen, stop  # noqa: E402   the tests' ROS processes: environment, start, stop
OUT = ROOT / "benchmarks" / "results" / "ros_transfer.json"


def machine() -> dict:
    return {"cpus": os.cpu_count(), "platform": platform.platform(), "python": platform.python_version(),
            "load_average": [round(x, 2) for x in os.getloadavg()]}


def fabgen(*args: str, env: dict | None = None, timeout: float = 7200) -> dict:
    p = subprocess.run([sys.executable, "-m", "fabgen.cli", *args], capture_output=True, text=True, env=env,
                       timeout=timeout)
    if p.returncode != 0:
        raise SystemExit(f"fabgen {' '.join(args[:2])} failed ({p.returncode}):\n{p.stderr[-3000:]}")
    return json.loads(p.stdout)


def study(summary: dict, wall: float) -> dict:
    return {"wall_s": round(wall, 2), "trials": summary["trials"], "best_trial": summary["best"]["trial"],
            "best_cost": summary["best"]["cost"], "manual_cost": summary["manual"]["cost"] if summary["manual"]
            else None, "not_counted": summary["not_counted"]}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--trials", type=int, default=60)
    ap.add_argument("--duration", type=float, default=15.0)
    ap.add_argument("--seeds", type=int, default=20)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--controller", default="hardware", choices=("ideal", "hardware"),
                    help="the joints' controller of both studies and of the held-out episodes [hardware]")
    ap.add_argument("--return-timeout", type=float, default=10.0,
                    help="seconds the planner has to bring the robot back before it is reset [10]")
    ap.add_argument("--planner", default=None, help="a built Panda planner with 10 sphere slots [built here]")
    ap.add_argument("--domain-id", type=int, default=1 + os.getpid() % 100)
    ap.add_argument("--out", default=str(OUT))
    a = ap.parse_args()
    work = Path(tempfile.mkdtemp(prefix="fabgen-ros-transfer-"))
    if a.planner is None:
        from fabgen.codegen.build import build_planner

        planner = str(build_planner("panda", out_dir=work / "panda", max_obstacles=10).dir)
    else:
        planner = a.planner
    common = ["--scenario", "ring", "--seed", str(a.seed), "--duration", f"{a.duration:g}", "--trials",
              str(a.trials), "--validation-episodes", "0", "--no-plots", "--json", "--quiet"]
    before = machine()
    t = time.perf_counter()
    sim = fabgen("tune", planner, *common, "--controller", a.controller, "--storage", str(work / "sim.journal"),
                 "--out", str(work / "sim"))
    sim_wall = time.perf_counter() - t

    env = ros_env(a.domain_id)
    bridge = start_fabgen(["ros", planner, "--ros-args", "-p", "marker_rate:=0.0"], a.domain_id, work / "bridge.log")
    robot = start_fabgen(["ros-sim", planner, "--scenario", "ring", "--seed", str(a.seed), "--serve", "--controller",
                          a.controller, "--timing", "realtime", "--duration", "3600"], a.domain_id, work / "robot.log")
    try:
        t = time.perf_counter()
        ros = fabgen("tune", planner, *common, "--backend", "ros", "--return-timeout", f"{a.return_timeout:g}",
                     "--storage", str(work / "ros.journal"),
                     "--out", str(work / "ros"), env=env)
        ros_wall = time.perf_counter() - t
    finally:
        for p in (robot, bridge):
            stop(p)
    import optuna

    storage = optuna.storages.JournalStorage(optuna.storages.journal.JournalFileBackend(str(work / "ros.journal")))
    trials = optuna.load_study(study_name=ros["study"], storage=storage).trials
    done = [t.user_attrs["metrics"] for t in trials if "metrics" in t.user_attrs]
    start_errors = [m["start_error"] for m in done]
    resets = int(sum(m.get("reset", 0.0) for m in done))

    ev = fabgen("evaluate", planner, "--scenario", "ring", "--duration", f"{a.duration:g}", "--controller",
                a.controller, "--params", "manual", str(work / "sim" / "best.yaml"), str(work / "ros" / "best.yaml"),
                "--seeds", str(a.seeds), "--json", "--quiet", "--out", str(work / "evaluate"))
    labels = [s["label"] for s in ev["sets"]]
    sets = {}
    for name, label in zip(("manual", "sim", "ros"), labels):
        s = next(x for x in ev["sets"] if x["label"] == label)
        sets[name] = {"label": label, "cost_mean": s["cost"]["mean"], "cost_std": s["cost"]["std"],
                      "success_rate": s["success_rate"], "contact_rate": s["contact_rate"],
                      "costs": [e["cost"] for e in ev["episodes"][label]]}
    d = np.array(sets["ros"]["costs"]) - np.array(sets["sim"]["costs"])
    out = {"benchmark": "ros_transfer", "machine": before,
           "settings": {"scenario": "ring", "seed": a.seed, "trials": a.trials, "duration_s": a.duration,
                        "held_out_seeds": ev["seeds"], "controller": a.controller, "ros_timing": "realtime",
                        "return_timeout_s": a.return_timeout},
           "studies": {"sim": study(sim, sim_wall), "ros": study(ros, ros_wall)},
           "ros_start_error": {"median": float(np.median(start_errors)), "max": float(np.max(start_errors))},
           "ros_resets": resets,
           "sets": sets,
           "paired_ros_minus_sim": {"mean": float(d.mean()), "se": float(d.std(ddof=1) / np.sqrt(len(d))),
                                    "ros_lower": int(np.sum(d < 0)), "episodes": len(d)}}
    Path(a.out).write_text(json.dumps(out, indent=2) + "\n")
    print(f"{'set':8s} {'cost':>16s} {'success':>8s} {'contact':>8s}")
    for name, s in sets.items():
        print(f"{name:8s} {s['cost_mean']:.4f} +- {s['cost_std']:.4f} {s['success_rate']:8.2f} "
              f"{s['contact_rate']:8.2f}")
    p = out["paired_ros_minus_sim"]
    print(f"ros - sim = {p['mean']:+.4f} +- {p['se']:.4f} over {p['episodes']} episodes, ros lower on "
          f"{p['ros_lower']}")
    print(f"study wall time: sim {sim_wall:.1f} s, ros {ros_wall:.1f} s; wrote {a.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
